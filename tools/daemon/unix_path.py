"""Unix socket paths longer than sun_path holds (107 bytes on Linux), as a deep pytest or log
folder makes them: the kernel resolves the name through an O_PATH handle on its folder
(/proc/self/fd/N/NAME, a short path), so the socket is bound and reached where it is."""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager

SUN_PATH_MAX = 107  # bytes of a path the kernel takes in sockaddr_un (108 with its NUL)


@contextmanager
def short_address(path: str) -> Iterator[str]:
    """An address for `path` that fits sun_path, valid inside the `with` (OSError if none)."""
    if len(os.fsencode(path)) <= SUN_PATH_MAX:
        yield path
        return
    folder, name = os.path.split(os.path.abspath(path))
    if not os.path.isdir("/proc/self/fd"):
        raise OSError(f"{path} is longer than a Unix socket address holds "
                      f"({SUN_PATH_MAX} bytes) and this system has no /proc to reach it by")
    fd = os.open(folder, os.O_PATH | os.O_DIRECTORY)
    try:
        short = f"/proc/self/fd/{fd}/{name}"
        if len(os.fsencode(short)) > SUN_PATH_MAX:
            raise OSError(f"the socket's name {name!r} alone is longer than a Unix socket "
                          f"address holds ({SUN_PATH_MAX} bytes): give a shorter one")
        yield short
    finally:
        os.close(fd)


def connect(sock: socket.socket, path: str) -> None:
    """sock.connect(path), for a path of any length."""
    with short_address(path) as address:
        sock.connect(address)


def bind(sock: socket.socket, path: str) -> None:
    """sock.bind(path), for a path of any length."""
    with short_address(path) as address:
        sock.bind(address)
