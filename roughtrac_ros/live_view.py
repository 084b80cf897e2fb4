"""The live view's servers (no ROS): Foxglove's WebSocket protocol through foxglove-sdk, read-only
(no client publishing, services or parameters advertised), and one self-contained HTML page for
the cab over plain HTTP with its state as JSON. Both bind to ``bind`` (localhost by default).
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any

from .graph import view
from .model.errors import RoughtracError


def _foxglove() -> Any:
    try:
        import foxglove
    except ImportError as exc:  # the view extra
        raise RoughtracError("the live view needs foxglove-sdk: pip install 'roughtrac_ros[view]'") from exc
    return foxglove


class JsonChannels:
    """A JSON channel per topic in a Foxglove context, made on the topic's first message."""

    def __init__(self) -> None:
        self._foxglove = _foxglove()
        self.context = self._foxglove.Context()
        self.channels: dict[str, Any] = {}
        self.lock = threading.Lock()

    def log(self, topic: str, schema: dict[str, Any] | Callable[[], dict[str, Any]], message: dict[str, Any],
            log_time_ns: int) -> None:
        """Send ``message`` on ``topic``'s channel, stamped ``log_time_ns`` (``schema``, or what makes it, is
        read for the topic's first message only)."""
        with self.lock:
            channel = self.channels.get(topic)
            if channel is None:
                spec = schema() if callable(schema) else schema
                channel = self.channels[topic] = self._foxglove.Channel(topic, schema=spec, context=self.context)
        channel.log(message, log_time=log_time_ns)

    def log_frame(self, topic: str, frame: Any, log_time_ns: int, checks: dict[str, str] | None = None) -> bool:
        """A frame of ``topic`` (absolute) as its named-field message; False for a topic that is no frame's."""
        layout = view.layout_of(topic)
        if layout is None:
            return False
        self.log(topic, lambda: view.schema(layout), view.message(layout, frame, checks), log_time_ns)
        return True


class FoxgloveChannels(JsonChannels):
    """A Foxglove WebSocket server for the channels."""

    def __init__(self, bind: str, port: int) -> None:
        super().__init__()
        try:
            self.server = self._foxglove.start_server(name="roughtrac", host=bind, port=port, capabilities=[],
                                                      context=self.context)
        except Exception as exc:
            raise RoughtracError(f"the Foxglove server cannot listen on {bind}:{port}: {exc}") from None

    @property
    def port(self) -> int:
        """The port it listens on (the one asked for, or the system's pick for 0)."""
        return int(self.server.port)

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()


class ViewRecording(JsonChannels):
    """The channels written to an MCAP file, as Foxglove opens it: the live view's, from a replay."""

    def __init__(self, path: Any) -> None:
        super().__init__()
        self.writer = self._foxglove.open_mcap(str(path), allow_overwrite=True, context=self.context)

    def close(self) -> None:
        """Finish the file."""
        self.writer.close()


def cab_page() -> bytes:
    """The cab page (roughtrac_ros/cab.html): no external URL, its script and styles inline."""
    return resources.files("roughtrac_ros").joinpath("cab.html").read_bytes()


class CabServer:
    """GET / is the cab page, GET /state.json what it shows now; nothing else is served or accepted."""

    def __init__(self, bind: str, port: int, snapshot: Callable[[], dict[str, Any]]) -> None:
        page = cab_page()

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                if self.path in ("/", "/index.html"):
                    self._send(200, "text/html; charset=utf-8", page)
                elif self.path.split("?")[0] == "/state.json":
                    self._send(200, "application/json", json.dumps(snapshot()).encode())
                else:
                    self._send(404, "text/plain", b"not found")

            def do_POST(self) -> None:
                self._send(405, "text/plain", b"read-only")

            do_PUT = do_DELETE = do_POST

            def _send(self, code: int, kind: str, body: bytes) -> None:
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, *args: Any) -> None:
                pass  # a request a second is no news

        try:
            self.httpd = ThreadingHTTPServer((bind, port), Handler)
        except OSError as exc:
            raise RoughtracError(f"the cab page cannot listen on {bind}:{port}: {exc.strerror or exc}") from None
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, name="cab-page", daemon=True)
        self.thread.start()

    @property
    def port(self) -> int:
        """The port it listens on."""
        return int(self.httpd.server_address[1])

    def close(self) -> None:
        """Stop serving."""
        self.httpd.shutdown()
        self.httpd.server_close()
