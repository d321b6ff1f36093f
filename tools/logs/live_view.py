"""A run's live view: foxglove-sdk's WebSocket server on a log's context, its address and
Foxglove's link to it (docs/daemon.md, "Live view"). What a viewer publishes goes to a
listener of the caller's (the daemon's steering: tools.daemon.viewer_steering)."""

from __future__ import annotations

import errno

import foxglove
from foxglove.websocket import Capability, ServerListener

LIVE_NAME = "shape-compliance"


def start_live(name: str, host: str, port: int, context: foxglove.Context,
               listener: ServerListener | None = None, client_publish: bool = False):
    """foxglove-sdk's WebSocket server for `context`, with `listener` told of what its clients
    do (with `client_publish`, the clients may publish JSON to it); an OSError (EADDRINUSE for
    a port that is taken) where it cannot listen."""
    options = {}
    if client_publish:
        options = {"capabilities": [Capability.ClientPublish], "supported_encodings": ["json"]}
    try:
        return foxglove.start_server(name=name, host=host, port=port, context=context,
                                     server_listener=listener, **options)
    except Exception as exc:  # foxglove's own error type, with the OS's text in it
        text = str(exc)
        code = errno.EADDRINUSE if "in use" in text else errno.EADDRNOTAVAIL
        raise OSError(code, f"cannot serve the live view on {live_url(host, port)} ({text}; "
                            "a port of 0 takes any free one)") from exc


def live_url(host: str, port: int) -> str:
    return f"ws://{f'[{host}]' if ':' in host else host}:{port}"


def deep_link(url: str) -> str:
    """Foxglove's link that opens a live connection in its app (its "shareable links")."""
    return f"https://app.foxglove.dev/~/view?ds=foxglove-websocket&ds.url={url}&openIn=desktop"


def live_banner(host: str, port: int) -> str:
    """What a command prints when its live view listens: the address and the link."""
    url = live_url(host, port)
    return f"live view on {url}; open in Foxglove: {deep_link(url)}"
