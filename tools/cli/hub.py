"""`sea bus hub`: python-can-remote's server on a virtual bus, for other processes (the
README's cross-process recipe), bound to loopback unless `--host` says otherwise."""

from __future__ import annotations

import argparse
import signal
import sys
import threading


def hub(args: argparse.Namespace) -> int:
    """python-can-remote's server on a virtual bus, bound to loopback unless asked."""
    import logging

    from can_remote.server import RemoteServer

    class Hub(RemoteServer):
        def handle_error(self, request, client_address) -> None:
            """A client that went away mid-stream (killed: its socket reset) is one line,
            not socketserver's traceback; anything else is still reported whole."""
            exc = sys.exc_info()[1]
            while exc is not None and exc.__context__ is not None:
                exc = exc.__context__  # the first: what the client did, not the cleanup's
            if not isinstance(exc, OSError):
                return super().handle_error(request, client_address)
            print(f"sea bus hub: the client at {client_address[0]}:{client_address[1]} went "
                  f"away ({exc.strerror or exc}); serving the others", file=sys.stderr,
                  flush=True)

    logging.getLogger("can_remote").setLevel(logging.WARNING)
    server = Hub(args.host, args.port, interface="virtual", channel=args.channel)
    stop = threading.Event()

    def shut(*_):
        if not stop.is_set():
            stop.set()
            threading.Thread(target=server.shutdown, daemon=True).start()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, shut)
    host, port = server.server_address[:2]
    print(f"sea bus hub: serving virtual:{args.channel} on ws://{host}:{port}/ "
          f"(--bus remote:ws://{host}:{port})", flush=True)
    try:
        server.serve_forever(poll_interval=0.2)
    finally:
        server.server_close()
    return 0
