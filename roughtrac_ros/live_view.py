"""The live view's servers (no ROS): Foxglove's WebSocket protocol through foxglove-sdk, read-only
(no client publishing, services or parameters advertised), and one self-contained HTML page for
the cab over plain HTTP with its state as JSON. Both bind to ``bind`` (localhost by default).
"""

from __future__ import annotations

import asyncio
import logging
import os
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
    """A Foxglove WebSocket server for the channels, reached through a FoxgloveGate on ``bind``:``port``
    (the SDK's own server listens on 127.0.0.1 beside it). A client that does not read holds at most
    FOXGLOVE_BACKLOG messages in the server, and the gate drops it when it stays so (GateLimits)."""

    def __init__(self, bind: str, port: int, limits: GateLimits | None = None) -> None:
        super().__init__()
        self.subscriptions = _Subscriptions()
        self.client_errors = _quiet_foxglove_clients()
        try:
            self.server = self._foxglove.start_server(name="roughtrac", host="127.0.0.1", port=0, capabilities=[],
                                                      context=self.context, server_listener=self.subscriptions,
                                                      message_backlog_size=FOXGLOVE_BACKLOG)
        except Exception as exc:
            raise RoughtracError(f"the Foxglove server cannot start: {exc}") from None
        try:
            self.gate = FoxgloveGate(bind, port, int(self.server.port), limits or GateLimits())
        except RoughtracError:
            self.server.stop()
            raise

    @property
    def port(self) -> int:
        """The port it listens on (the one asked for, or the system's pick for 0)."""
        return self.gate.port

    def close(self) -> None:
        """Stop the server."""
        self.gate.close()
        self.server.stop()


class _Count(logging.Handler):
    """Counts the records it gets, and shows none."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1


def _quiet_foxglove_clients() -> _Count:
    """foxglove-sdk logs each client's faults (a reset, a bad message, a handshake cut short) as
    errors; they are the client's, and normal on a network: counted, never printed. What fails in
    the server itself is raised to us instead."""
    logger = logging.getLogger("foxglove.websocket")
    for handler in logger.handlers:
        if isinstance(handler, _Count):
            return handler
    handler = _Count()
    logger.addHandler(handler)
    logger.propagate = False
    return handler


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


class LoopServer:
    """A TCP server on one asyncio loop in one thread of its own: a client costs a coroutine, never a
    thread, whatever it does. Subclasses answer in ``_serve``, calling ``_heard`` once the client's
    request is in. At most ``connections`` are served at once: a client beyond them takes the place
    of the oldest that has not finished its request yet (so a flood of half-open connections cannot
    keep a real client out), or, when every place is taken by a client being answered, is answered
    ``_refuse`` and closed straight away."""

    NAME = "server"

    def __init__(self, bind: str, port: int, connections: int, limit: int) -> None:
        self.connections = connections
        self.active = 0  # clients being served now (only the loop's thread changes it)
        self.refused = self.evicted = 0
        self.waiting: dict[asyncio.StreamWriter, None] = {}  # clients whose request is not in yet, oldest first
        self._evicted: set[asyncio.StreamWriter] = set()
        self.loop = asyncio.new_event_loop()
        self.loop.set_exception_handler(self._on_loop_error)
        try:
            self.server = self.loop.run_until_complete(asyncio.start_server(self._admit, bind, port, limit=limit, backlog=128))
        except OSError as exc:
            self.loop.close()
            why = os.strerror(exc.errno) if exc.errno else str(exc)  # asyncio words it at length
            raise RoughtracError(f"the {self.NAME} cannot listen on {bind}:{port}: {why}") from None
        self.thread = threading.Thread(target=self.loop.run_forever, name=f"roughtrac-{self.NAME}", daemon=True)
        self.thread.start()

    @property
    def port(self) -> int:
        """The port it listens on."""
        return int(self.server.sockets[0].getsockname()[1])

    async def _admit(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if self.active >= self.connections:
            if not self.waiting:
                self.refused += 1
                writer.write(self._refuse())
                writer.close()
                return
            oldest = next(iter(self.waiting))
            del self.waiting[oldest]
            oldest.transport.abort()  # its socket is closed now; its coroutine ends at its next await
            self._evicted.add(oldest)
            self.evicted += 1
            self.active -= 1
        self.active += 1
        self.waiting[writer] = None
        try:
            await self._serve(reader, writer)
        except (OSError, asyncio.TimeoutError, asyncio.IncompleteReadError, asyncio.LimitOverrunError):
            self._dropped()  # the client left, said nothing or read nothing: its business, not an error
        finally:
            if writer in self._evicted:
                self._evicted.discard(writer)  # its place went to the client that evicted it
            else:
                self.active -= 1
            self.waiting.pop(writer, None)
            writer.transport.abort()  # nothing left to send: free the socket now, whatever the client does

    def _heard(self, writer: asyncio.StreamWriter) -> None:
        """The client's request is in: from now on its place is its own."""
        self.waiting.pop(writer, None)

    def _refuse(self) -> bytes:
        return b""

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        raise NotImplementedError

    def _dropped(self) -> None:
        log.debug("%s: a client left before it was served", self.NAME)

    def _on_loop_error(self, loop: asyncio.AbstractEventLoop, context: dict[str, Any]) -> None:
        exc = context.get("exception")
        if isinstance(exc, (OSError, asyncio.TimeoutError, asyncio.IncompleteReadError)):
            self._dropped()
            return
        log.warning("%s: %s%s", self.NAME, context.get("message", "error"), f": {exc!r}" if exc else "")

    def close(self) -> None:
        """Stop serving and drop every client."""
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
    dropped: int = 0  # gone, silent or too slow before the answer was taken: normal, not an error
    too_large: int = 0


REASONS = {200: "OK", 404: "Not Found", 405: "Method Not Allowed", 431: "Request Header Fields Too Large",
           503: "Service Unavailable"}


def _response(code: int, kind: str, body: bytes, extra: str = "") -> bytes:
    head = (f"HTTP/1.1 {code} {REASONS[code]}\r\nContent-Type: {kind}\r\nContent-Length: {len(body)}\r\n"
            f"Cache-Control: no-store\r\nConnection: close\r\n{extra}\r\n")
    return head.encode("latin-1") + body


class CabServer(LoopServer):
    """GET / is the cab page, GET /state.json what it shows now; nothing else is served or accepted,
    within PageLimits. ``state`` hands over the newest state.json already encoded (the view renders
    it on its own thread): the server shares no lock with anything."""

    NAME = "cab page"

    def __init__(self, bind: str, port: int, state: Callable[[], bytes], limits: PageLimits = PageLimits()) -> None:
        self.page, self.state, self.limits = cab_page(), state, limits
        self.counts = PageCounts()
        super().__init__(bind, port, limits.connections, limits.request_bytes)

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

    def _refuse(self) -> bytes:
        return _response(503, "text/plain", b"busy")

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        try:
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), self.limits.request_timeout)
            self._heard(writer)
            answer = self._answer(head)
        except asyncio.LimitOverrunError:  # no end of the headers within request_bytes
            self.counts.too_large += 1
            answer = _response(431, "text/plain", b"request too large")
        writer.write(answer)
        await asyncio.wait_for(writer.drain(), self.limits.response_timeout)
        self.counts.served += 1

    def _dropped(self) -> None:
        self.counts.dropped += 1
        super()._dropped()


@dataclass(frozen=True)
class GateLimits:
    """What one Foxglove client may take: ``connections`` at once (more are closed at once), a
    handshake of at most ``request_bytes`` within ``request_timeout`` seconds, frames and messages
    from it of at most ``message_bytes`` (its subscriptions: the view takes nothing else), and
    ``slow_timeout`` seconds for it to take what is waiting for it before it is dropped."""

    connections: int = 16
    request_bytes: int = 8192
    request_timeout: float = 5.0
    message_bytes: int = 65536
    slow_timeout: float = 10.0


@dataclass
class GateCounts:
    """What the Foxglove gate did (the view's /diagnostics)."""

    clients: int = 0
    left: int = 0  # left, reset, or cut short their handshake: normal
    too_slow: int = 0
    too_large: int = 0


class FoxgloveGate(LoopServer):
    """Foxglove's WebSocket on ``bind``:``port``, relayed to foxglove-sdk's server on 127.0.0.1:``inner``
    within GateLimits: the SDK has no limit on clients, on what a client sends (a 16 MB frame cost
    340 MB) or on how long a client may read nothing. It reads the frames a client sends far enough
    to know their lengths; what the server sends passes as it is."""

    NAME = "Foxglove server"

    def __init__(self, bind: str, port: int, inner: int, limits: GateLimits) -> None:
        self.inner, self.limits = inner, limits
        self.counts = GateCounts()
        super().__init__(bind, port, limits.connections, limits.request_bytes)

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), self.limits.request_timeout)
        self._heard(writer)
        up_reader, up_writer = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", self.inner),
                                                      self.limits.request_timeout)
        try:
            up_writer.write(head)
            self.counts.clients += 1
            legs = [asyncio.ensure_future(self._to_client(up_reader, writer)),
                    asyncio.ensure_future(self._to_server(reader, up_writer))]
            done, pending = await asyncio.wait(legs, return_when=asyncio.FIRST_COMPLETED)
            for leg in pending:
                leg.cancel()
            for leg in done:
                leg.result()  # a leg's OSError is a client gone: counted by _admit
        finally:
            up_writer.transport.abort()

    def _dropped(self) -> None:
        self.counts.left += 1
        super()._dropped()

    async def _to_client(self, server: asyncio.StreamReader, client: asyncio.StreamWriter) -> None:
        while chunk := await server.read(1 << 16):
            client.write(chunk)
            try:  # drain() waits only while more than 64 kB wait for the client
                await asyncio.wait_for(client.drain(), self.limits.slow_timeout)
            except asyncio.TimeoutError:
                self.counts.too_slow += 1
                log.debug("Foxglove server: dropped a client that took nothing for %.0f s", self.limits.slow_timeout)
                return

    async def _to_server(self, client: asyncio.StreamReader, server: asyncio.StreamWriter) -> None:
        message = 0  # bytes of the message so far (a fragmented one spans frames)
        while True:
            head = await client.readexactly(2)
            size = head[1] & 0x7F
            extended = await client.readexactly({126: 2, 127: 8}.get(size, 0))
            if extended:
                size = int.from_bytes(extended, "big")
            mask = await client.readexactly(4 if head[1] & 0x80 else 0)
            opcode = head[0] & 0x0F
            if not opcode & 0x08:  # a control frame (close, ping, pong) stands alone, inside a message or not
                message = message + size if opcode == 0 else size  # opcode 0: a continuation
            if max(size, message) > self.limits.message_bytes:
                self.counts.too_large += 1
                log.debug("Foxglove server: dropped a client that sent a %d-byte message", max(size, message))
                return
            server.write(head + extended + mask + await client.readexactly(size))
            await server.drain()
