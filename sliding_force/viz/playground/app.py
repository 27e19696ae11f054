"""The playground's web server: one page, its assets, one websocket, on loopback unless told otherwise.

One tornado server (tornado comes with meshcat) in a thread of this process serves the page
(``static/``: the page, its script and style, and a small plotting script of its own), Meshcat's
viewer script from the installed meshcat package, and ``/ws``: binary messages are the scene's
Meshcat commands (the page hands them to ``viewer.handle_command_bytearray``), text messages are
JSON (controls, samples and status to the page; commands from it).  No other socket is opened and
no other process started; nothing is fetched from the network.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from pathlib import Path

from ..server import LOOPBACK
from .runner import RTF_RANGE, Runner

__all__ = ["Playground", "STATIC"]

#: The page's own files.
STATIC = Path(__file__).with_name("static")


class Playground:
    """A recipe's run, live in the browser: the server and the running session.

    ::

        pg = Playground(Recipe.from_file("paper"))
        print(pg.start())          # the page's URL; the run goes on in a thread
        pg.command({"op": "set", "key": "scenario.force.mean", "value": 30})
        pg.stop()

    Args:
        recipe: The run (:class:`~sliding_force.recipe.Recipe`).
        host: Address the server listens on (default ``127.0.0.1``: this machine only).
        port: Its port (0: a free one).
        duration: Simulated time of a run [s] (it pauses at the end; reset starts again).
        out: Folder that ``save`` writes run folders into.
        rtf: Real-time factor at the start (simulated seconds per wall second, 0.1 to 10).
        fps: Frames drawn per second.
    """

    def __init__(self, recipe, *, host: str = LOOPBACK, port: int = 0, duration: float = 60.0,
                 out: str | Path = "runs/play", rtf: float = 1.0, fps: float = 30.0):
        if not RTF_RANGE[0] <= rtf <= RTF_RANGE[1]:
            raise ValueError(f"the real-time factor goes from {RTF_RANGE[0]:g} to {RTF_RANGE[1]:g}; got {rtf:g}")
        self.host, self.port = host, int(port)
        self.runner = Runner(recipe, duration=duration, out=out, fps=fps, rtf=rtf, publish=self._publish)
        self.runner.on_frame = self._on_frame
        self._clients: set = set()
        self._loop: asyncio.AbstractEventLoop | None = None  # the server's, set by its thread
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self.url: str | None = None

    # -- life ---------------------------------------------------------------------------------

    def start(self, timeout: float = 20.0) -> str:
        """Start the server and the run; return the page's URL.

        Raises:
            OSError: If the address cannot be listened on.
        """
        thread = threading.Thread(target=self._serve, name="sliding-force-play-server", daemon=True)
        self._thread = thread
        thread.start()
        if not self._ready.wait(timeout):
            raise OSError(f"the playground's server did not start within {timeout:g} s")
        if self._error is not None:
            raise self._error
        url = self.url
        if url is None:  # _serve sets it before it says it is ready, unless it failed (raised just above)
            raise OSError("the playground's server started without an address")
        self.runner.start()
        return url

    def stop(self) -> None:
        """Stop the run and the server (its socket closed)."""
        self.runner.stop()
        loop = self._loop
        if loop is not None:
            loop.call_soon_threadsafe(self._shutdown)
        if self._thread is not None:
            self._thread.join(5.0)

    def __enter__(self) -> Playground:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def command(self, message: dict, *, wait: bool = False) -> None:
        """A command as the page sends it (see :meth:`Runner.command`); ``wait``: return once it is applied."""
        if wait:
            self.runner.call(message)
        else:
            self.runner.command(message)

    def iframe(self, height: int = 720):
        """``IPython.display.IFrame`` of the page (a notebook cell)."""
        from IPython.display import IFrame

        return IFrame(self.url, width="100%", height=int(height))

    # -- the server's thread ---------------------------------------------------------------------

    def _serve(self) -> None:
        try:
            import tornado.httpserver
            import tornado.netutil
            import tornado.web

            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            self._loop = loop
            app = tornado.web.Application(self._routes(), websocket_ping_interval=10,
                                          log_function=lambda handler: None)  # no access log on the terminal
            sockets = tornado.netutil.bind_sockets(self.port, address=self.host)
            self._server = tornado.httpserver.HTTPServer(app)
            self._server.add_sockets(sockets)
            self.port = sockets[0].getsockname()[1]
            shown = f"[{self.host}]" if ":" in self.host else self.host
            self.url = f"http://{shown}:{self.port}/"
        except BaseException as exc:  # handed to start()
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        try:
            loop.run_forever()
        finally:
            loop.close()

    def _shutdown(self) -> None:
        self._server.stop()
        for ws in list(self._clients):
            ws.close()
        loop = asyncio.get_running_loop()  # the server's: this runs on it (call_soon_threadsafe from stop)
        loop.call_later(0.05, loop.stop)

    def _routes(self):
        import meshcat
        import tornado.web
        import tornado.websocket

        pg = self
        meshcat_dist = Path(meshcat.__file__).parent / "viewer" / "dist"

        class Page(tornado.web.RequestHandler):
            def get(self):
                self.set_header("Content-Type", "text/html; charset=utf-8")
                self.set_header("Cache-Control", "no-store")
                self.write((STATIC / "index.html").read_bytes())

        class NoIcon(tornado.web.RequestHandler):
            def get(self):
                self.set_status(204)

        class Status(tornado.web.RequestHandler):
            def get(self):
                self.set_header("Content-Type", "application/json")
                self.write(json.dumps(pg.runner.snapshot()))

        class Command(tornado.web.RequestHandler):
            def post(self):
                try:
                    message = json.loads(self.request.body or b"{}")
                except ValueError:
                    raise tornado.web.HTTPError(400, "the body is not JSON") from None
                pg.command(message)
                self.write({"queued": True})

        class Socket(tornado.websocket.WebSocketHandler):
            def open(self):
                self.set_nodelay(True)
                pg._clients.add(self)
                r = pg.runner
                _write(self, json.dumps({"type": "hello", "controls": r.controls_json(),
                                               "rtf_range": RTF_RANGE, **r.snapshot(),
                                               "history": list(r.history)}))
                for blob in r.window.tree():
                    _write(self, blob, binary=True)

            def on_message(self, message):
                if isinstance(message, bytes):
                    return
                try:
                    data = json.loads(message)
                except ValueError:
                    return
                if isinstance(data, dict):
                    pg.command(data)

            def on_close(self):
                pg._clients.discard(self)

        return [
            (r"/", Page),
            (r"/favicon.ico", NoIcon),
            (r"/api/status", Status),
            (r"/api/command", Command),
            (r"/ws", Socket),
            (r"/static/(.*)", tornado.web.StaticFileHandler, {"path": str(STATIC)}),
            (r"/meshcat/(main\.min\.js)", tornado.web.StaticFileHandler, {"path": str(meshcat_dist)}),
        ]

    # -- to the page (from the runner's thread) -------------------------------------------------------

    def _publish(self, message: dict) -> None:
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._send_all, json.dumps(message))

    def _on_frame(self) -> None:
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._flush_scene)

    def _flush_scene(self) -> None:
        blobs = self.runner.window.take()
        for blob in blobs:
            self._send_all(blob, binary=True)

    def _send_all(self, data, binary: bool = False) -> None:
        import tornado.websocket

        if not binary:
            self._flush_scene()
        for ws in list(self._clients):
            try:
                _write(ws, data, binary=binary)
            except tornado.websocket.WebSocketClosedError:
                self._clients.discard(ws)


def _write(ws, data, binary: bool = False) -> None:
    """``ws.write_message``, its future's failure (a tab closed while a message was on its way) taken."""
    future = ws.write_message(data, binary=binary)
    future.add_done_callback(lambda f: f.cancelled() or f.exception())


def wait_forever(playground: Playground) -> None:
    """Block until Ctrl-C (or SIGTERM, handled as Ctrl-C by the CLI); then stop the playground."""
    try:
        while True:
            time.sleep(0.5)
    finally:
        playground.stop()
