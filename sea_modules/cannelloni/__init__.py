"""CAN over TCP in cannelloni's stream format (docs/daemon.md, "Across processes"): the wire
format (`wire`) and python-can buses for both ends (`bus`)."""

from .bus import CannelloniClient, CannelloniServer, PeerClosed, format_address, parse_address
from .wire import WireError

__all__ = ["CannelloniClient", "CannelloniServer", "PeerClosed", "WireError", "format_address",
           "parse_address"]
