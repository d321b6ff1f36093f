"""Bus specs: one string names a python-can bus (README, "Using it").

    virtual:NAME                 python-can's in-process virtual bus (tests, embedded simulator)
    socketcan:IFACE              Linux SocketCAN (vcan0, can0)
    remote:ws://127.0.0.1:PORT   a python-can-remote hub, across processes
    cannelloni:HOST:PORT         a cannelloni TCP server: `sea sim` (below), or the cannelloni
                                 daemon bridging a real interface (sea_modules.cannelloni)
    cannelloni-server:HOST:PORT  serve cannelloni's TCP stream there (`sea sim`'s side)
    INTERFACE:CHANNEL            any other python-can interface, e.g. pcan:PCAN_USBBUS1
"""

from __future__ import annotations

import re
import socket
from dataclasses import dataclass
from urllib.parse import urlsplit

import can

from .cannelloni import format_address, parse_address

# a spec's `remote:` is the hub, which our client of it opens (registered with python-can as
# the "hub" interface, beside cannelloni's two ends: pyproject.toml's can.interface entry
# points); every other interface is python-can's own name for it
_INTERFACE = {"remote": "hub"}
_IFACE = re.compile(r"^[A-Za-z0-9_.\-]{1,15}$")  # Linux IFNAMSIZ is 16 with the NUL


class BusUnavailable(OSError):
    """A well-formed bus spec that this machine cannot open: no such interface, no kernel
    support, a vendor library missing, no hub listening. The message names the cause and what
    to do; the interface's own error is its `__cause__`."""


# what to try when an interface's bus will not open
_HINTS = {
    "socketcan": "on a Linux host: modprobe vcan; ip link add vcan0 type vcan; ip link set vcan0 "
                 "up (or bring up can0: ip link set can0 up type can bitrate 1000000)",
    "remote": "is a hub running there? start one with `sea bus hub --port PORT`",
    "cannelloni": "is a cannelloni TCP server listening there? `sea sim --bus "
                  "cannelloni-server:HOST:PORT` is one, and so is `cannelloni -C s -l PORT`",
    "cannelloni-server": "is the address this machine's, and the port free?",
    "pcan": "install PEAK's PCAN-Basic library (libpcanbasic) and plug the adapter in",
    "kvaser": "install Kvaser's CANlib (linuxcan) and plug the adapter in",
    "vector": "install Vector's XL driver library",
}


@dataclass(frozen=True)
class BusSpec:
    interface: str
    channel: str

    def __str__(self) -> str:
        return f"{self.interface}:{self.channel}"


def af_can_available() -> bool:
    """True when this kernel can open a raw CAN socket (SocketCAN works)."""
    if not hasattr(socket, "AF_CAN"):
        return False
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
    except OSError:
        return False
    return True


def parse_bus_spec(spec: str) -> BusSpec:
    """Check a bus spec and split it; ValueError names the spec and what is wrong with it."""
    if not isinstance(spec, str) or ":" not in spec:
        raise ValueError(f"bad bus spec {spec!r}: expected INTERFACE:CHANNEL, e.g. virtual:sim")
    interface, channel = spec.split(":", 1)
    if not interface or not channel:
        raise ValueError(f"bad bus spec {spec!r}: interface and channel must both be given")
    if interface == "remote":
        url = urlsplit(channel)
        if url.scheme not in ("ws", "wss") or not url.hostname:
            raise ValueError(f"bad bus spec {spec!r}: expected remote:ws://HOST:PORT")
        try:
            port = url.port
        except ValueError:
            raise ValueError(f"bad bus spec {spec!r}: port is not a number 1..65535") from None
        if port is None:
            raise ValueError(f"bad bus spec {spec!r}: remote needs an explicit port")
        path = url.path or "/"
        return BusSpec("remote", f"{url.scheme}://{url.hostname}:{port}{path}")
    if interface in ("cannelloni", "cannelloni-server"):
        try:
            host, port = parse_address(channel, server=interface == "cannelloni-server")
        except ValueError as exc:
            raise ValueError(f"bad bus spec {spec!r}: {exc}") from None
        return BusSpec(interface, format_address(host, port))
    if interface == "socketcan" and not _IFACE.match(channel):
        raise ValueError(f"bad bus spec {spec!r}: {channel!r} is not a network interface name")
    if interface not in can.VALID_INTERFACES:
        known = ", ".join(sorted(can.VALID_INTERFACES | set(_INTERFACE)))
        raise ValueError(f"bad bus spec {spec!r}: unknown interface {interface!r} (known: {known})")
    return BusSpec(interface, channel)


def open_bus(spec: str, **kwargs) -> can.BusABC:
    """Open the python-can bus a spec names. Extra keyword arguments go to `can.Bus`.

    A malformed spec raises ValueError; a well-formed one the system cannot open raises
    `BusUnavailable` with the cause and a hint (the interface's own error chained to it).
    """
    parsed = parse_bus_spec(spec)
    hint = _HINTS.get(parsed.interface, "is its driver installed and the adapter plugged in?")
    if parsed.interface == "socketcan" and not af_can_available():
        raise BusUnavailable(f"cannot open {spec}: this kernel has no AF_CAN sockets "
                             f"(SocketCAN); {hint}")
    if parsed.interface == "virtual":
        kwargs.setdefault("receive_own_messages", False)
    try:
        return can.Bus(interface=_INTERFACE.get(parsed.interface, parsed.interface),
                       channel=parsed.channel, **kwargs)
    except Exception as exc:  # each interface fails its own way: OSError, CanError, and
        #   python-can's kvaser a NameError when CANlib is missing
        cause = ("its vendor library did not load" if isinstance(exc, NameError) else
                 getattr(exc, "strerror", None) or str(exc) or type(exc).__name__)
        raise BusUnavailable(f"cannot open {spec}: {cause.rstrip('.')}; {hint}") from exc
