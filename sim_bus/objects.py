"""One drive's object dictionary: the EDS entries (types, access, limits, defaults) and their values.

Values live in a plain dict keyed by (index, subindex), so the firmware reads
them at the cost of a dict look-up. Encoding and decoding use canopen's
`ODVariable`; every check a master's request must pass is here and raises
`SdoAbort` with the CiA 301 abort code.
"""
from __future__ import annotations

from pathlib import Path

import canopen
from canopen.objectdictionary import ODArray, ODRecord, ODVariable, datatypes
from canopen.sdo.constants import (
    ABORT_LENGTH_NOT_MATCHED, ABORT_LENGTH_TOO_HIGH, ABORT_LENGTH_TOO_LOW, ABORT_NO_SUBINDEX,
    ABORT_NOT_IN_OD, ABORT_READ_WRITEONLY, ABORT_VALUE_TOO_HIGH, ABORT_VALUE_TOO_LOW, ABORT_WRITE_READONLY,
)

EDS_PATH = Path(__file__).resolve().parent.parent / "drives" / "axisrig_drive.eds"

ABORT_DEVICE_STATE = 0x0800_0022     # data cannot be transferred because of the present device state
ABORT_INVALID_VALUE = 0x0609_0030    # value range of parameter exceeded / invalid value


class SdoAbort(Exception):
    """A request the drive refuses: `code` is the SDO abort code it answers with."""

    def __init__(self, code: int, reason: str = ""):
        self.code = code
        super().__init__(f"SDO abort 0x{code:08X} {reason}".strip())


class ObjectStore:
    """Entries and values of one node's dictionary, read from the project's EDS."""

    def __init__(self, node_id: int, eds_path: Path = EDS_PATH):
        od = canopen.import_od(str(eds_path), node_id)
        self.entries: dict[tuple[int, int], ODVariable] = {}
        self.indices: set[int] = set()
        for obj in od.values():
            self.indices.add(obj.index)
            if isinstance(obj, (ODRecord, ODArray)):
                for var in obj.subindices.values():
                    self.entries[(obj.index, var.subindex)] = var
            else:
                self.entries[(obj.index, 0)] = obj
        self.values: dict[tuple[int, int], object] = {}
        self.reset(0x0000, 0xFFFF)

    def reset(self, first: int, last: int) -> None:
        """Restore the EDS defaults of the indices first..last (a reset node / communication)."""
        for key, var in self.entries.items():
            if first <= key[0] <= last:
                self.values[key] = _default(var)

    def entry(self, index: int, subindex: int) -> ODVariable:
        var = self.entries.get((index, subindex))
        if var is None:
            raise SdoAbort(ABORT_NO_SUBINDEX if index in self.indices else ABORT_NOT_IN_OD,
                           f"0x{index:04X}:{subindex}")
        return var

    def encode(self, index: int, subindex: int, value) -> bytes:
        """The bytes of a value as it goes on the bus."""
        return self.entry(index, subindex).encode_raw(value)

    def check_upload(self, index: int, subindex: int) -> ODVariable:
        var = self.entry(index, subindex)
        if not var.readable:
            raise SdoAbort(ABORT_READ_WRITEONLY)
        return var

    def decode_download(self, index: int, subindex: int, data: bytes):
        """A master's write, checked (access, length, limits) and decoded to a value."""
        var = self.entry(index, subindex)
        if not var.writable:
            raise SdoAbort(ABORT_WRITE_READONLY)
        size = _fixed_size(var)
        if size is not None and len(data) != size:
            if len(data) > size:
                raise SdoAbort(ABORT_LENGTH_TOO_HIGH)
            raise SdoAbort(ABORT_LENGTH_TOO_LOW if len(data) else ABORT_LENGTH_NOT_MATCHED)
        value = var.decode_raw(data)
        if var.max is not None and value > var.max:
            raise SdoAbort(ABORT_VALUE_TOO_HIGH)
        if var.min is not None and value < var.min:
            raise SdoAbort(ABORT_VALUE_TOO_LOW)
        return value


def _fixed_size(var: ODVariable) -> int | None:
    layout = ODVariable.STRUCT_TYPES.get(var.data_type)
    return None if layout is None else layout.size


def _default(var: ODVariable):
    if var.data_type == datatypes.DOMAIN:
        return b""
    if var.default is None:
        return "" if var.data_type == datatypes.VISIBLE_STRING else 0
    return var.default
