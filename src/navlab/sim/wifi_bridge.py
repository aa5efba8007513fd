"""The virtual Pluto's Wi-Fi bridge: the ``+++AT`` configuration commands a Pluto's ESP8266 takes.

One :class:`VirtualBridge` per drone keeps its opmode and station settings across
connections. A TCP packet that begins with ``+++AT`` is a command (see
:mod:`navlab.msp.wifi`); the answer is text ending in ``OK``, ``ERROR`` or
``UNKNOWN COMMAND`` (CR LF); a mode change restarts the bridge, which closes the
connection after its ``OK``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["VirtualBridge"]

_OK = "OK\r\n"
_ERROR = "ERROR\r\n"


@dataclass(slots=True)
class VirtualBridge:
    """Opmode (1 station, 2 access point, 3 both) and the station's network."""

    mode: int = 2
    ssid: str = ""
    password: str = ""
    restarts: int = 0

    def handle(self, packet: bytes) -> tuple[bytes, bool]:
        """Answer one ``+++AT`` packet: (reply, whether the bridge restarts)."""
        line = packet.decode(errors="replace").replace("\r", " ").replace("\n", " ")
        args = line[len("+++AT") :].split()
        if not args:
            return _OK.encode(), False
        name, rest = args[0], args[1:]
        restart = False
        if "MODE".startswith(name):
            if not rest:
                reply = f"MODE={self.mode}\r\n{_OK}"
            elif len(rest) == 1 and rest[0] in ("1", "2", "3"):
                reply = _OK
                if int(rest[0]) != self.mode:
                    self.mode = int(rest[0])
                    self.restarts += 1
                    restart = True
            else:
                reply = _ERROR
        elif "STA".startswith(name):
            if not rest:
                reply = f"SSID={self.ssid} PASSWORD={self.password}\r\n{_OK}"
            elif len(rest) == 2:
                self.ssid, self.password = rest[0][:32], rest[1][:64]
                reply = _OK
            else:
                reply = _ERROR
        else:
            reply = "UNKNOWN COMMAND\r\n"
        return reply.encode(), restart
