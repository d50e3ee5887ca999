"""MAVLink connection strings, in the syntax pymavlink's ``mavlink_connection`` takes.

Accepted forms (a subset of pymavlink's; everything else is a one-line :class:`ValueError`):

* ``udpin:HOST:PORT``  — bind and listen; replies go to the peers heard from (``udp:`` is an alias, as
  in pymavlink where ``udp:`` defaults to input). ``PORT`` 0 binds an ephemeral port.
* ``udpout:HOST:PORT`` — send to HOST:PORT from an ephemeral local port and receive the replies there.
* ``tcp:HOST:PORT``    — TCP client.
* ``tcpin:HOST:PORT``  — TCP server (one client at a time; ``PORT`` 0 = ephemeral).
* ``/dev/DEVICE[,BAUD]`` — serial port (also a pty slave such as ``/dev/pts/3,115200``).
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass
from typing import Literal

__all__ = ["URL_FORMS", "Endpoint", "is_loopback", "parse_url"]

Kind = Literal["udpin", "udpout", "tcp", "tcpin", "serial"]

URL_FORMS = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or /dev/DEVICE[,BAUD]"

_PREFIXES: dict[str, Kind] = {
    "udpin:": "udpin", "udp:": "udpin", "udpout:": "udpout", "tcpin:": "tcpin", "tcp:": "tcp",
}
_HOST_RE = re.compile(r"^[A-Za-z0-9._\-]+$")


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection string."""

    kind: Kind
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    @property
    def datagram(self) -> bool:
        """True for UDP (one MAVLink parse per datagram), False for byte streams."""
        return self.kind in ("udpin", "udpout")

    @property
    def server(self) -> bool:
        """True when this end binds/listens (udpin, tcpin)."""
        return self.kind in ("udpin", "tcpin")

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.device},{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str, default_baud: int) -> Endpoint:
    """Parse a pymavlink-style connection string.

    Parameters
    ----------
    url : str
        See the module docstring for the accepted forms.
    default_baud : int
        Baud rate of a serial URL without ``,BAUD``.

    Raises
    ------
    ValueError
        One line naming the bad URL and the accepted forms.
    """
    if not isinstance(url, str) or not url.strip():
        raise ValueError(f"empty MAVLink URL (expected {URL_FORMS})")
    url = url.strip()
    for prefix, kind in _PREFIXES.items():
        if url.startswith(prefix):
            return _parse_hostport(url, kind, url[len(prefix):])
    if url.startswith("/"):
        return _parse_serial(url, default_baud)
    raise ValueError(f"unsupported MAVLink URL '{url}' (expected {URL_FORMS})")


def _parse_hostport(url: str, kind: Kind, rest: str) -> Endpoint:
    parts = rest.split(":")
    if len(parts) != 2:
        raise ValueError(f"bad MAVLink URL '{url}': expected {kind}:HOST:PORT")
    host, port_s = parts
    if not host or not _HOST_RE.match(host):
        raise ValueError(f"bad MAVLink URL '{url}': invalid host '{host}'")
    if not port_s.isdigit():
        raise ValueError(f"bad MAVLink URL '{url}': port must be an integer, got '{port_s}'")
    port = int(port_s)
    lowest = 0 if kind in ("udpin", "tcpin") else 1
    if not lowest <= port <= 65535:
        raise ValueError(f"bad MAVLink URL '{url}': port must be in {lowest}..65535, got {port}")
    return Endpoint(kind=kind, host=host, port=port)


def _parse_serial(url: str, default_baud: int) -> Endpoint:
    device, sep, baud_s = url.partition(",")
    if not device or any(c.isspace() for c in device) or device.endswith("/"):
        raise ValueError(f"bad MAVLink URL '{url}': invalid serial device")
    if sep:
        if not baud_s.isdigit() or int(baud_s) <= 0:
            raise ValueError(f"bad MAVLink URL '{url}': baud must be a positive integer, got '{baud_s}'")
        baud = int(baud_s)
    else:
        baud = default_baud
    return Endpoint(kind="serial", device=device, baud=baud)


def is_loopback(ep: Endpoint) -> bool:
    """True if nobody off this machine can reach the link: a loopback UDP/TCP address, or a serial line
    (point to point, no address). ``0.0.0.0`` and host names other than ``localhost`` are not loopback."""
    if ep.kind == "serial":
        return True
    if ep.host == "localhost":
        return True
    try:
        return ipaddress.ip_address(ep.host).is_loopback
    except ValueError:
        return False
