"""The simulated rig's bus served to other processes: python-can-remote's websocket server on loopback.

    with SimRig(channel="axisrig-serve", lockstep=False) as rig, BusServer("axisrig-serve", port=0) as server:
        server.bus_section()   # {"interface": "remote", "channel": "ws://127.0.0.1:PORT/", "bitrate": ...}

Each client that connects (`can.Bus(interface="remote", channel="ws://127.0.0.1:PORT/")`,
so any python-can or canopen master) gets its own python-can `virtual` bus on
the simulation's channel in this process: it sees every frame the drives send,
the drives every frame it sends, as on one CAN bus. Frames go one websocket
message each over TCP (Nagle off on both ends), in order and none lost.

Why python-can-remote: a maintained bridge made for this (pure Python on
python-can, an interface plug-in that python-can finds by name), reliable and
ordered. python-can's `udp_multicast` gives no delivery or order guarantee and,
on a machine whose multicast route is not the loopback, sends its frames out of
the machine's network interface; `socketcand` needs its daemon on a SocketCAN
interface (none on this kernel); python-can-hub needs a native hub process.
"""
from __future__ import annotations

import logging
import threading

from can_remote import RemoteServer

from sim_bus.errors import SimConfigError

LOOPBACK = "127.0.0.1"
DEFAULT_PORT = 54701          # python-can-remote's own default
REMOTE_INTERFACE = "remote"   # python-can's name for python-can-remote's client


class BusServer:
    """python-can-remote's server for the virtual `channel`, on LOOPBACK:`port` (0: any free port)."""

    def __init__(self, channel: str, port: int = DEFAULT_PORT, bitrate: int = 1_000_000):
        if not 0 <= port <= 65535:
            raise SimConfigError("port", port, "must be in [0, 65535] (0: any free port)")
        self.channel = channel
        self.bitrate = bitrate
        logging.getLogger("can_remote").setLevel(logging.WARNING)   # a line per client and frame error only
        try:
            # the server's settings win over what a client asks for: every client is on the simulation
            self._server = RemoteServer(host=LOOPBACK, port=port, interface="virtual", channel=channel)
        except OSError as error:
            raise SimConfigError("port", port, f"cannot be served on {LOOPBACK} ({error.strerror})") from None
        self.port = self._server.server_address[1]
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        return f"ws://{LOOPBACK}:{self.port}/"

    def bus_section(self) -> dict:
        """The rig file's `bus:` section that reaches this server."""
        return {"interface": REMOTE_INTERFACE, "channel": self.url, "bitrate": self.bitrate}

    @property
    def clients(self) -> int:
        return len(self._server.clients)

    def __enter__(self) -> "BusServer":
        self._thread = threading.Thread(target=self._server.serve_forever, name=f"BusServer({self.url})", daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._server.shutdown()
        for client in list(self._server.clients):
            client.running = False        # its bus-to-client thread ends, its virtual bus is shut down
            client.close()                # the client sees the websocket close
        self._server.server_close()
        self._thread.join()
