"""The SDO server of one simulated drive: expedited, segmented and block transfer (CiA 301).

`on_request(data)` takes a request frame's 8 bytes and returns the response
frames' data. The dictionary side is two callables: `read(index, subindex) -> bytes`
and `write(index, subindex, data: bytes)`, both raising `SdoAbort`; whatever
they raise is answered with its abort code, so a bad request never stops the drive.
"""
from __future__ import annotations

import struct
from typing import Callable

from canopen.sdo.base import CrcXmodem
from canopen.sdo.constants import (
    ABORT_CRC_ERROR, ABORT_INVALID_BLOCK_SIZE, ABORT_INVALID_COMMAND_SPECIFIER, ABORT_INVALID_SEQUENCE_NUMBER,
    ABORT_TOGGLE_NOT_ALTERNATED,
)

from sim_bus.objects import SdoAbort

BLOCK_SIZE = 127


def _crc(data: bytes) -> int:
    crc = CrcXmodem()
    crc.process(data)
    return crc.final()


def _abort(index: int, subindex: int, code: int) -> bytes:
    return struct.pack("<BHBL", 0x80, index, subindex, code)


class SdoServer:
    """Transfer state of one SDO channel (one transfer at a time, as CiA 301 has it)."""

    def __init__(self, read: Callable[[int, int], bytes], write: Callable[[int, int, bytes], None]):
        self._read = read
        self._write = write
        self._clear()

    def _clear(self) -> None:
        self._mode = None          # None, "up", "down", "block_up", "block_down"
        self._index = self._subindex = 0
        self._data = bytearray()
        self._pos = 0
        self._toggle = 0
        self._size = None
        self._crc = False
        self._blksize = BLOCK_SIZE
        self._seq = 0
        self._block_start = 0
        self._last_block = False

    def on_request(self, data: bytes) -> list[bytes]:
        data = bytes(data).ljust(8, b"\0")
        try:
            return self._dispatch(data)
        except SdoAbort as abort:
            index, subindex = self._index, self._subindex
            self._clear()
            return [_abort(index, subindex, abort.code)]

    def _dispatch(self, data: bytes) -> list[bytes]:
        if self._mode == "block_down" and self._seq is not None:
            return self._block_download_segment(data)   # inside a block, every frame is a segment
        handler = {0: self._download_segment, 1: self._init_download, 2: self._init_upload,
                   3: self._upload_segment, 4: self._client_abort, 5: self._block_upload,
                   6: self._block_download}.get(data[0] >> 5)     # client command specifier
        if handler is None:
            raise SdoAbort(ABORT_INVALID_COMMAND_SPECIFIER)
        return handler(data)

    def _client_abort(self, data: bytes) -> list[bytes]:
        self._clear()
        return []

    def _start(self, data: bytes, mode: str) -> None:
        self._clear()
        self._index, self._subindex = struct.unpack_from("<HB", data, 1)
        self._mode = mode

    # ---- download (client writes)
    def _init_download(self, data: bytes) -> list[bytes]:
        self._start(data, "down")
        command = data[0]
        head = struct.pack("<BHB", 0x60, self._index, self._subindex) + bytes(4)
        if command & 0x02:                               # expedited
            n = 4 - ((command >> 2) & 3) if command & 0x01 else 4
            self._write(self._index, self._subindex, data[4:4 + n])
            self._clear()
            return [head]
        if command & 0x01:
            self._size = struct.unpack_from("<L", data, 4)[0]
        return [head]

    def _download_segment(self, data: bytes) -> list[bytes]:
        if self._mode != "down":
            raise SdoAbort(ABORT_INVALID_COMMAND_SPECIFIER)
        command = data[0]
        if (command >> 4) & 1 != self._toggle:
            raise SdoAbort(ABORT_TOGGLE_NOT_ALTERNATED)
        n = 7 - ((command >> 1) & 7)
        self._data += data[1:1 + n]
        response = bytes([0x20 | (self._toggle << 4)]) + bytes(7)
        self._toggle ^= 1
        if command & 0x01:                               # last segment
            self._write(self._index, self._subindex, bytes(self._data))
            self._clear()
        return [response]

    # ---- upload (client reads)
    def _init_upload(self, data: bytes) -> list[bytes]:
        self._start(data, "up")
        value = self._read(self._index, self._subindex)
        if len(value) <= 4:
            response = struct.pack("<BHB", 0x43 | ((4 - len(value)) << 2), self._index, self._subindex)
            self._clear()
            return [response + value.ljust(4, b"\0")]
        self._data = bytearray(value)
        return [struct.pack("<BHBL", 0x41, self._index, self._subindex, len(value))]

    def _upload_segment(self, data: bytes) -> list[bytes]:
        if self._mode != "up":
            raise SdoAbort(ABORT_INVALID_COMMAND_SPECIFIER)
        if (data[0] >> 4) & 1 != self._toggle:
            raise SdoAbort(ABORT_TOGGLE_NOT_ALTERNATED)
        chunk = self._data[self._pos:self._pos + 7]
        self._pos += len(chunk)
        last = self._pos >= len(self._data)
        command = (self._toggle << 4) | ((7 - len(chunk)) << 1) | (1 if last else 0)
        self._toggle ^= 1
        if last:
            self._clear()
        return [bytes([command]) + bytes(chunk).ljust(7, b"\0")]

    # ---- block upload
    def _block_upload(self, data: bytes) -> list[bytes]:
        cs = data[0] & 0x03
        if cs == 0:                                      # initiate
            self._start(data, "block_up")
            self._crc = bool(data[0] & 0x04)
            self._blksize = data[4]
            if not 1 <= self._blksize <= 127:
                raise SdoAbort(ABORT_INVALID_BLOCK_SIZE)
            self._data = bytearray(self._read(self._index, self._subindex))
            self._mode = "block_up_init"
            return [struct.pack("<BHBL", 0xC6, self._index, self._subindex, len(self._data))]
        if cs == 3 and self._mode == "block_up_init":    # start
            self._mode = "block_up"
            return self._upload_block()
        if cs == 2 and self._mode == "block_up":         # a block acknowledged
            ackseq, blksize = data[1], data[2]
            if ackseq > self._seq:
                raise SdoAbort(ABORT_INVALID_SEQUENCE_NUMBER)
            if not 1 <= blksize <= 127:
                raise SdoAbort(ABORT_INVALID_BLOCK_SIZE)
            self._pos = self._block_start + 7 * ackseq   # resend whatever was not acknowledged
            self._blksize = blksize
            if self._pos >= len(self._data) and self._last_block:
                unused = (7 - len(self._data) % 7) % 7 if self._data else 7
                crc = _crc(bytes(self._data)) if self._crc else 0
                self._mode = "block_up_end"
                return [struct.pack("<BH", 0xC1 | (unused << 2), crc) + bytes(5)]
            return self._upload_block()
        if cs == 1 and self._mode == "block_up_end":     # client ends the transfer
            self._clear()
            return []
        raise SdoAbort(ABORT_INVALID_COMMAND_SPECIFIER)

    def _upload_block(self) -> list[bytes]:
        frames = []
        self._block_start = self._pos
        self._last_block = False
        for seq in range(1, self._blksize + 1):
            chunk = self._data[self._pos:self._pos + 7]
            self._pos += len(chunk)
            last = self._pos >= len(self._data)
            frames.append(bytes([seq | (0x80 if last else 0)]) + bytes(chunk).ljust(7, b"\0"))
            self._seq = seq
            if last:
                self._last_block = True
                break
        return frames

    # ---- block download
    def _block_download(self, data: bytes) -> list[bytes]:
        cs = data[0] & 0x01
        if cs == 0:                                      # initiate
            self._start(data, "block_down")
            self._crc = bool(data[0] & 0x04)
            if data[0] & 0x02:
                self._size = struct.unpack_from("<L", data, 4)[0]
            self._seq = 0
            return [struct.pack("<BHBB", 0xA4, self._index, self._subindex, BLOCK_SIZE) + bytes(3)]
        if cs == 1 and self._mode == "block_down_end":   # end: bytes unused in the last segment, CRC
            unused = (data[0] >> 2) & 7
            if unused:
                del self._data[-unused:]
            crc, = struct.unpack_from("<H", data, 1)
            if self._crc and crc != _crc(bytes(self._data)):
                raise SdoAbort(ABORT_CRC_ERROR)
            self._write(self._index, self._subindex, bytes(self._data))
            self._clear()
            return [bytes([0xA1]) + bytes(7)]
        raise SdoAbort(ABORT_INVALID_COMMAND_SPECIFIER)

    def _block_download_segment(self, data: bytes) -> list[bytes]:
        seq = data[0] & 0x7F
        last = bool(data[0] & 0x80)
        if seq == self._seq + 1:
            self._seq = seq
            self._data += data[1:8]
        if last or seq >= BLOCK_SIZE:
            response = bytes([0xA2, self._seq, BLOCK_SIZE]) + bytes(5)
            complete = last and seq == self._seq
            self._seq = 0
            if complete:
                self._mode = "block_down_end"
                self._seq = None
            return [response]
        return []
