"""python-can buses over cannelloni's TCP stream (`wire`): realtime across processes on a
machine without SocketCAN, and a CAN interface anywhere a cannelloni daemon bridges one.

- `CannelloniClient` connects to a cannelloni TCP server: `sea sim --bus
  cannelloni-server:...`, or the cannelloni daemon on a Linux host with a real interface
  (`cannelloni -I can0 -C s -l PORT`, TCP server mode).
- `CannelloniServer` listens for clients, as that daemon does, and is the bus for the side that
  serves (`sea sim`). It takes several clients at once, and like a CAN bus every client's frames
  reach the server's reader and every other client; the daemon itself takes one.

Both read in the caller's thread (no receive thread, no queue hand-over): `recv` reads what the
socket holds and hands the frames out one by one. `send_all` sends several frames in one write,
which the far side reads in one go; a frame is never split across writes by two senders.
Sockets carry TCP_NODELAY, so a lone frame is not held back. Nothing here binds to anything but
the address given.
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections import deque

import can

from .wire import BANNER, WireError, decode, encode

CONNECT_TIMEOUT = 2.0  # s: to connect and to hear the peer's banner
SEND_TIMEOUT = 1.0  # s: a peer that takes no bytes for this long is dropped (server) or an
#   error (client): a write cut short leaves the stream unreadable
READ_BYTES = 1 << 16


class PeerClosed(ConnectionError):
    """The connection is gone (closed by the peer, or unreadable): the bus cannot go on. Not a
    `can.CanError`, which callers take as transient."""


def parse_address(channel: str, server: bool = False) -> tuple[str, int]:
    """HOST:PORT or [IPv6]:PORT; port 0 (a free port, `port` tells which) for a server only."""
    if not isinstance(channel, str) or not channel:
        raise ValueError("expected HOST:PORT, e.g. 127.0.0.1:20000")
    if channel.startswith("["):
        host, sep, port = channel[1:].partition("]:")
    else:
        host, sep, port = channel.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"{channel!r}: expected HOST:PORT, e.g. 127.0.0.1:20000")
    number = int(port)
    if not (0 if server else 1) <= number <= 65535:
        raise ValueError(f"{channel!r}: the port must be 1..65535" + (" (or 0: any free one)"
                                                                      if server else ""))
    return host, number


def format_address(host: str, port: int) -> str:
    """HOST:PORT as `parse_address` reads it back (an IPv6 host in brackets)."""
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def _tune(sock: socket.socket) -> None:
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    sock.settimeout(SEND_TIMEOUT)  # reads only follow select(), so this bounds writes


class _Stream:
    """One connection's bytes both ways: the banner, then frames."""

    def __init__(self, sock: socket.socket, name: str) -> None:
        self.sock = sock
        self.name = name
        self.buf = bytearray()
        self.greeted = False  # the peer's banner has come
        self.broken: WireError | None = None  # bytes that are not cannelloni came: no more reads
        self.lock = threading.Lock()  # one writer at a time: frames are never interleaved

    def write(self, data: bytes) -> None:
        with self.lock:
            self.sock.sendall(data)

    def read(self, stamp: float) -> tuple[list[can.Message], bytes] | None:
        """What arrived: (the whole frames, their bytes); None when the peer has closed.
        WireError for a bad banner; after a bad frame, the frames before it, and `broken`."""
        try:
            chunk = self.sock.recv(READ_BYTES)
        except (BlockingIOError, InterruptedError, socket.timeout):
            return [], b""
        except OSError:
            return None
        if not chunk:
            return None
        buf = self.buf
        buf += chunk
        if not self.greeted:
            if len(buf) < len(BANNER):
                if not BANNER.startswith(bytes(buf)):
                    raise WireError(f"{self.name} did not open with cannelloni's banner: "
                                    f"{bytes(buf)!r}")
                return [], b""
            if buf[:len(BANNER)] != BANNER:
                raise WireError(f"{self.name} did not open with cannelloni's banner "
                                f"{BANNER.decode()!r}: {bytes(buf[:len(BANNER)])!r}")
            del buf[:len(BANNER)]
            self.greeted = True
        try:
            msgs, used = decode(buf, stamp, self.name)
        except WireError as exc:  # what came before the bad bytes, then the error
            self.broken = exc
            msgs, used = exc.frames, exc.used
        whole = bytes(buf[:used])
        del buf[:used]
        return msgs, whole

    def close(self) -> None:
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self.sock.close()


class CannelloniClient(can.BusABC):
    """A client of a cannelloni TCP server at channel "HOST:PORT"."""

    def __init__(self, channel: str, connect_timeout: float = CONNECT_TIMEOUT, **kwargs):
        host, port = parse_address(channel)
        self.address = format_address(host, port)  # the server's
        self.channel_info = f"cannelloni client of {self.address}"
        self._rx: deque = deque()
        self._closed = False
        where = f"the cannelloni server at {self.address}"
        try:
            sock = socket.create_connection((host, port), timeout=connect_timeout)
        except OSError as exc:
            raise can.CanInitializationError(f"cannot connect to {where}: "
                                             f"{exc.strerror or exc}") from exc
        self._stream = _Stream(sock, where)
        try:
            _tune(sock)
            sock.sendall(BANNER)
            deadline = time.monotonic() + connect_timeout
            while not self._stream.greeted:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([sock], [], [], left)[0]:
                    raise can.CanInitializationError(
                        f"{where} sent no cannelloni banner within {connect_timeout:g} s "
                        "(is it a cannelloni server in TCP mode?)")
                got = self._stream.read(time.time())
                if got is None:
                    raise can.CanInitializationError(
                        f"{where} closed the connection before its banner (does it serve "
                        "another client already?)")
                self._rx.extend(got[0])
        except WireError as exc:
            self._stream.close()
            raise can.CanInitializationError(str(exc)) from exc
        except BaseException:
            self._stream.close()
            raise
        super().__init__(channel=channel, **kwargs)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """One frame. With `timeout`, a server that has taken no bytes for that long (its
        socket's buffer is full) is a CanOperationError, and nothing of the frame is sent."""
        self._write(encode(msg), timeout)

    def send_all(self, msgs: list[can.Message]) -> None:
        """Several frames in order, in one write."""
        self._write(b"".join(map(encode, msgs)))

    def _write(self, data: bytes, timeout: float | None = None) -> None:
        if self._closed:
            raise can.CanOperationError(f"{self.channel_info}: the bus is shut down")
        if timeout is not None and not select.select([], [self._stream.sock], [], timeout)[1]:
            raise can.CanOperationError(f"{self._stream.name} has taken no bytes for "
                                        f"{timeout:g} s: frame not sent")
        try:
            self._stream.write(data)
        except OSError as exc:
            raise can.CanOperationError(f"sending to {self._stream.name} failed: "
                                        f"{exc.strerror or exc!r}") from exc

    def _recv_internal(self, timeout: float | None):
        if self._rx:
            return self._rx.popleft(), False
        if self._closed:
            raise PeerClosed(f"{self.channel_info}: the bus is shut down")
        broken = self._stream.broken
        if broken is not None:  # once the frames before the bad bytes are handed out
            raise PeerClosed(f"{self._stream.name} sent bytes that are not cannelloni: "
                             f"{broken}") from broken
        if not select.select([self._stream.sock], [], [], timeout)[0]:
            return None, False
        try:
            got = self._stream.read(time.time())
        except WireError as exc:
            raise PeerClosed(str(exc)) from exc
        if got is None:
            raise PeerClosed(f"{self._stream.name} closed the connection")
        self._rx.extend(got[0])
        return (self._rx.popleft(), False) if self._rx else (None, False)

    def shutdown(self) -> None:
        if not self._closed:
            self._closed = True
            self._stream.close()
        super().shutdown()


class CannelloniServer(can.BusABC):
    """A cannelloni TCP server listening at channel "HOST:PORT" (port 0: any free one, in
    `port`). Frames sent go to every client; each client's frames reach `recv` and the other
    clients. A client that sends no banner, a frame that is not cannelloni v1, or a client
    that takes no bytes for SEND_TIMEOUT is dropped; the others go on."""

    def __init__(self, channel: str, **kwargs):
        host, port = parse_address(channel, server=True)
        try:
            family = socket.AF_INET6 if ":" in host else socket.AF_INET
            self._listener = socket.socket(family, socket.SOCK_STREAM)
            self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._listener.bind((host, port))
            self._listener.listen(8)
        except OSError as exc:
            raise can.CanInitializationError(f"cannot listen on {host}:{port}: "
                                             f"{exc.strerror or exc}") from exc
        self.host, self.port = host, self._listener.getsockname()[1]
        self.address = format_address(host, self.port)  # the port taken, where 0 was asked
        self.channel_info = f"cannelloni server on {self.address}"
        self._peers: list[_Stream] = []  # replaced, never changed in place: senders iterate it
        self._rx: deque = deque()
        self._closed = False
        self.frames_unheard = 0  # frames sent while no client was connected
        self.dropped: list[str] = []  # why each dropped client went
        super().__init__(channel=self.address, **kwargs)

    @property
    def clients(self) -> int:
        """Clients connected and greeted."""
        return sum(p.greeted for p in self._peers)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self._write(encode(msg), 1)

    def send_all(self, msgs: list[can.Message]) -> None:
        """Several frames in order, in one write to each client."""
        self._write(b"".join(map(encode, msgs)), len(msgs))

    def _write(self, data: bytes, frames: int, skip: _Stream | None = None) -> None:
        if self._closed:
            raise can.CanOperationError(f"{self.channel_info}: the bus is shut down")
        heard = False
        for peer in self._peers:
            if peer is skip or not peer.greeted:
                continue
            try:
                peer.write(data)
                heard = True
            except OSError as exc:
                self._drop(peer, f"sending to it failed: {exc.strerror or exc!r}")
        if not heard and skip is None:
            self.frames_unheard += frames

    def _drop(self, peer: _Stream, why: str) -> None:
        if peer in self._peers:
            self._peers = [p for p in self._peers if p is not peer]
            self.dropped.append(f"{peer.name}: {why}")
            peer.close()

    def _accept(self) -> None:
        try:
            sock, addr = self._listener.accept()
        except OSError:
            return
        peer = _Stream(sock, f"client {addr[0]}:{addr[1]}")
        _tune(sock)
        try:
            peer.write(BANNER)
        except OSError as exc:
            peer.close()
            self.dropped.append(f"{peer.name}: the banner could not be sent: {exc!r}")
            return
        self._peers = self._peers + [peer]

    def _recv_internal(self, timeout: float | None):
        deadline = None if timeout is None else time.perf_counter() + timeout
        while not self._rx:
            if self._closed:
                raise PeerClosed(f"{self.channel_info}: the bus is shut down")
            left = None if deadline is None else max(0.0, deadline - time.perf_counter())
            socks = [self._listener] + [p.sock for p in self._peers]
            ready = select.select(socks, [], [], left)[0]
            if not ready:
                return None, False
            stamp = time.time()
            for sock in ready:
                if sock is self._listener:
                    self._accept()
                    continue
                peer = next((p for p in self._peers if p.sock is sock), None)
                if peer is None:
                    continue
                try:
                    got = peer.read(stamp)
                except WireError as exc:
                    self._drop(peer, str(exc))
                    continue
                if got is None:
                    self._drop(peer, "it closed the connection")
                    continue
                msgs, whole = got
                if msgs:
                    self._rx.extend(msgs)
                    if len(self._peers) > 1:  # a bus: the other clients hear it too
                        self._write(whole, len(msgs), skip=peer)
                if peer.broken is not None:
                    self._drop(peer, str(peer.broken))
        return self._rx.popleft(), False

    def shutdown(self) -> None:
        if not self._closed:
            self._closed = True
            for peer in self._peers:
                peer.close()
            self._peers = []
            self._listener.close()
        super().shutdown()
