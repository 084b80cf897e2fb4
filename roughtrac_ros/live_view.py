"""The live view's servers (no ROS): Foxglove's WebSocket protocol through foxglove-sdk, read-only
(no client publishing, services or parameters advertised), and one self-contained HTML page for
the cab over plain HTTP with its state as JSON. Both bind to ``bind`` (localhost by default).
"""

from __future__ import annotations

import asyncio
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from typing import Any

from .graph import view
from .model.errors import RoughtracError

log = logging.getLogger("roughtrac.view")
# Messages a Foxglove client that does not read may hold in the server (foxglove-sdk's
# message_backlog_size; its default, 1024, let 150 such clients take 1 GB): a state or a PSD
# at 2 Hz, a few seconds of them.
FOXGLOVE_BACKLOG = 32


def _foxglove() -> Any:
    try:
        import foxglove
    except ImportError as exc:  # the view extra
        raise RoughtracError("the live view needs foxglove-sdk: pip install 'roughtrac_ros[view]'") from exc
    return foxglove


class JsonChannels:
    """A JSON channel per topic in a Foxglove context, made when its topic is first opened or logged."""

    def __init__(self) -> None:
        self._foxglove = _foxglove()
        self.context = self._foxglove.Context()
        self.channels: dict[str, Any] = {}
        self.lock = threading.Lock()  # the view's own: its thread and a replay's, never the graph's

    def open(self, topic: str, schema: dict[str, Any] | Callable[[], dict[str, Any]]) -> Any:
        """``topic``'s channel, made now if it is new (``schema``, or what makes it, is read then only):
        advertised before its first message, so a client that subscribes at once misses none."""
        with self.lock:
            channel = self.channels.get(topic)
            if channel is None:
                spec = schema() if callable(schema) else schema
                channel = self.channels[topic] = self._foxglove.Channel(topic, schema=spec, context=self.context)
        return channel

    def open_frame(self, topic: str) -> bool:
        """Open the channel of a frame topic (absolute); False for a topic that is no frame's."""
        layout = view.layout_of(topic)
        if layout is None:
            return False
        self.open(topic, lambda: view.schema(layout))
        return True

    def log(self, topic: str, schema: dict[str, Any] | Callable[[], dict[str, Any]], message: dict[str, Any],
            log_time_ns: int) -> None:
        """Send ``message`` on ``topic``'s channel, stamped ``log_time_ns``."""
        self.open(topic, schema).log(message, log_time=log_time_ns)

    def log_frame(self, topic: str, frame: Any, log_time_ns: int, checks: dict[str, str] | None = None) -> bool:
        """A frame of ``topic`` (absolute) as its named-field message; False for a topic that is no frame's."""
        layout = view.layout_of(topic)
        if layout is None:
            return False
        self.log(topic, lambda: view.schema(layout), view.message(layout, frame, checks), log_time_ns)
        return True


class _Subscriptions:
    """foxglove-sdk's ServerListener: how many channel subscriptions its clients hold now."""

    def __init__(self) -> None:
        self.count = 0

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.count += 1  # called after the subscription is in place: a message logged from now on reaches it

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self.count -= 1


class FoxgloveChannels(JsonChannels):
    """A Foxglove WebSocket server for the channels. A client that does not read holds at most
    FOXGLOVE_BACKLOG messages in the server (the oldest are dropped for newer ones)."""

    def __init__(self, bind: str, port: int) -> None:
        super().__init__()
        self.subscriptions = _Subscriptions()
        try:
            self.server = self._foxglove.start_server(name="roughtrac", host=bind, port=port, capabilities=[],
                                                      context=self.context, server_listener=self.subscriptions,
                                                      message_backlog_size=FOXGLOVE_BACKLOG)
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


@dataclass(frozen=True)
class PageLimits:
    """What one cab-page client may take of the server: it answers ``connections`` at once (more are
    told 503 at once), reads a request of at most ``request_bytes`` within ``request_timeout`` seconds,
    and gives up on a client that has not taken its answer within ``response_timeout`` seconds."""

    connections: int = 32
    request_bytes: int = 8192
    request_timeout: float = 3.0
    response_timeout: float = 10.0


@dataclass
class PageCounts:
    """What the cab page's server did (the view's /diagnostics)."""

    served: int = 0
    refused: int = 0  # over the connection limit
    dropped: int = 0  # gone, silent or too slow before the answer was taken: normal, not an error
    too_large: int = 0


REASONS = {200: "OK", 404: "Not Found", 405: "Method Not Allowed", 400: "Bad Request", 431: "Request Header Fields Too Large",
           503: "Service Unavailable"}


def _response(code: int, kind: str, body: bytes, extra: str = "") -> bytes:
    head = (f"HTTP/1.1 {code} {REASONS[code]}\r\nContent-Type: {kind}\r\nContent-Length: {len(body)}\r\n"
            f"Cache-Control: no-store\r\nConnection: close\r\n{extra}\r\n")
    return head.encode("latin-1") + body


class CabServer:
    """GET / is the cab page, GET /state.json what it shows now; nothing else is served or accepted.

    One thread with one asyncio loop serves every client, within PageLimits: a client that connects
    and says nothing, or never reads, costs a slot for a few seconds and no thread. ``state`` hands
    over the newest state.json, already encoded (the view renders it on its own thread): the server
    shares no lock with anything."""

    def __init__(self, bind: str, port: int, state: Callable[[], bytes], limits: PageLimits = PageLimits()) -> None:
        self.page, self.state, self.limits = cab_page(), state, limits
        self.counts = PageCounts()
        self.active = 0  # connections being answered now (the loop's thread alone changes it)
        self.loop = asyncio.new_event_loop()
        self.loop.set_exception_handler(self._on_loop_error)
        try:
            self.server = self.loop.run_until_complete(
                asyncio.start_server(self._serve, bind, port, limit=limits.request_bytes, backlog=128))
        except OSError as exc:
            self.loop.close()
            raise RoughtracError(f"the cab page cannot listen on {bind}:{port}: {exc.strerror or exc}") from None
        self.thread = threading.Thread(target=self.loop.run_forever, name="cab-page", daemon=True)
        self.thread.start()

    @property
    def port(self) -> int:
        """The port it listens on."""
        return int(self.server.sockets[0].getsockname()[1])

    def _answer(self, request: bytes) -> bytes:
        method, _, rest = request.partition(b" ")
        path = rest.split(b" ", 1)[0].decode("latin-1")
        if method != b"GET":
            return _response(405, "text/plain", b"read-only", "Allow: GET\r\n")
        if path in ("/", "/index.html"):
            return _response(200, "text/html; charset=utf-8", self.page)
        if path.split("?")[0] == "/state.json":
            return _response(200, "application/json", self.state())
        return _response(404, "text/plain", b"not found")

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if self.active >= self.limits.connections:
            self.counts.refused += 1
            writer.write(_response(503, "text/plain", b"busy"))
            writer.transport.abort() if writer.transport.get_write_buffer_size() else writer.close()
            return
        self.active += 1
        try:
            try:
                head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), self.limits.request_timeout)
                answer = self._answer(head)
            except (asyncio.LimitOverrunError, ValueError):  # a request over request_bytes
                self.counts.too_large += 1
                answer = _response(431, "text/plain", b"request too large")
            writer.write(answer)
            await asyncio.wait_for(writer.drain(), self.limits.response_timeout)
            self.counts.served += 1
        except (OSError, asyncio.TimeoutError, asyncio.IncompleteReadError):
            self.counts.dropped += 1  # the client left, said nothing or read nothing: its business, not an error
            log.debug("cab page: a client left before its answer was taken")
        finally:
            self.active -= 1
            writer.transport.abort()  # nothing left to send: free the socket now, whatever the client does

    def _on_loop_error(self, loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        exc = context.get("exception")
        if isinstance(exc, (OSError, asyncio.TimeoutError, asyncio.IncompleteReadError)):
            self.counts.dropped += 1
            return
        log.warning("cab page: %s%s", context.get("message", "error"), f": {exc!r}" if exc else "")

    def close(self) -> None:
        """Stop serving."""
        async def stop() -> None:
            self.server.close()
            for task in asyncio.all_tasks():
                if task is not asyncio.current_task():
                    task.cancel()

        if self.loop.is_running():
            asyncio.run_coroutine_threadsafe(stop(), self.loop).result(5.0)
            self.loop.call_soon_threadsafe(self.loop.stop)
            self.thread.join(5.0)
        if not self.loop.is_running():
            self.loop.close()
