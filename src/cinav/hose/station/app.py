"""The station's web front: FastAPI routes, the page, the WebSocket (thesis C.4.3, fig. C.18).

``GET /`` serves the one page (``page.html``: plain JavaScript, nothing from a CDN); ``/ws`` is
a WebSocket that pushes every step's frame (JPEG, base64) with the state the page shows and
takes the operator's messages (:mod:`cinav.hose.station.params`); ``POST /api/command`` takes
the same messages, ``GET /api/state`` and ``GET /api/frame.jpg`` give the latest state and
frame. Each page has its own sender task: it takes the newest frame from the page's bounded
queue (:class:`~cinav.hose.station.core.Subscriber`), draws the overlays and encodes it in a
worker thread, and sends it; while a page is slow its queue drops frames and the control
thread never waits.

Security: with a token (required by ``cinav hose station --host`` other than loopback) every
HTTP request and WebSocket must carry it (``?token=``, or ``Authorization: Bearer``); a
request without it gets 401, a WebSocket is closed with code 1008.

FastAPI and uvicorn are the optional extra ``station``; only this module imports them.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import secrets
import socket
from collections.abc import AsyncIterator
from importlib import resources
from typing import Any

import cv2

from cinav.errors import ConfigError
from cinav.hose.station.core import PageFrame, Station, Subscriber

try:
    from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
    from fastapi.concurrency import run_in_threadpool
    from fastapi.responses import HTMLResponse, JSONResponse, Response
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ConfigError(
        f"cinav hose station needs FastAPI and uvicorn ({exc}): pip install 'cinav[station]'"
    ) from None

__all__ = ["JPEG_QUALITY", "MAX_MESSAGE_BYTES", "create_app", "encode_frame", "serve"]

JPEG_QUALITY = 80
#: A page message is a few hundred bytes; longer ones are refused unread.
MAX_MESSAGE_BYTES = 64 * 1024


def page_html() -> str:
    """The page (one HTML file with its JavaScript)."""
    return resources.files("cinav.hose.station").joinpath("page.html").read_text("utf-8")


def jpeg(rgb: Any) -> bytes:
    ok, buf = cv2.imencode(".jpg", rgb[..., ::-1], [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    if not ok:  # pragma: no cover
        raise ConfigError("JPEG encoding failed")
    return buf.tobytes()


def encode_frame(station: Station, frame: PageFrame, sub: Subscriber | None = None) -> str:
    """The WebSocket text message of one frame: the JPEG view and the page's state."""
    image = base64.b64encode(jpeg(station.render(frame))).decode("ascii")
    msg = {"type": "frame", **frame.info, "image": image}
    if sub is not None:
        msg["dropped"] = sub.dropped
    return json.dumps(msg, separators=(",", ":"))


def _token_ok(expected: str | None, query: Any, headers: Any) -> bool:
    if expected is None:
        return True
    given = query.get("token") or ""
    auth = headers.get("authorization") or ""
    if auth.lower().startswith("bearer "):
        given = given or auth[7:].strip()
    return secrets.compare_digest(given.encode(), expected.encode())


def create_app(station: Station, *, token: str | None = None, run_thread: bool = True) -> FastAPI:
    """The FastAPI app over ``station``.

    Parameters
    ----------
    station : Station
    token : str, optional
        Required on every request when given.
    run_thread : bool
        Start the station's control thread with the app (and close the station, the robots
        stopped and the recordings closed, when the app shuts down).
    """

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        if run_thread:
            station.start()
        try:
            yield
        finally:
            await run_in_threadpool(station.close)

    app = FastAPI(title="cinav hose station", lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.station = station

    @app.middleware("http")
    async def check_token(request: Request, call_next: Any) -> Any:
        if not _token_ok(token, request.query_params, request.headers):
            return JSONResponse({"type": "error", "message": "missing or wrong token"}, 401)
        return await call_next(request)

    @app.get("/", response_class=HTMLResponse)
    async def index() -> str:
        return page_html()

    @app.get("/api/state")
    async def state() -> dict[str, Any]:
        latest = station.latest
        info: dict[str, Any] = dict(latest.info) if latest is not None else {}
        info["mode"] = station.mode
        info["params"] = await run_in_threadpool(station.params)
        info["status"] = station.status
        info["running"] = station.running
        info["steps"] = station.steps
        return info

    @app.get("/api/frame.jpg")
    async def frame_jpg() -> Response:
        latest = station.latest
        if latest is None:
            return JSONResponse({"type": "error", "message": "no frame yet"}, 404)
        data = await run_in_threadpool(lambda: jpeg(station.render(latest)))
        return Response(data, media_type="image/jpeg")

    @app.post("/api/command")
    async def command(request: Request) -> dict[str, Any]:
        body = await request.body()
        if len(body) > MAX_MESSAGE_BYTES:
            return {"type": "error", "ok": False, "message": "message: too long"}
        try:
            data = json.loads(body)
        except (ValueError, UnicodeDecodeError) as exc:
            return {"type": "error", "ok": False, "message": f"message: not JSON ({exc})"}
        return await run_in_threadpool(station.handle, data)

    @app.websocket("/ws")
    async def ws(websocket: WebSocket) -> None:
        if not _token_ok(token, websocket.query_params, websocket.headers):
            await websocket.close(code=1008)
            return
        await websocket.accept()
        sub = station.subscribe()
        loop = asyncio.get_running_loop()
        event = asyncio.Event()

        def wake() -> None:
            loop.call_soon_threadsafe(event.set)

        sub.wake = wake
        if len(sub):
            event.set()
        send_lock = asyncio.Lock()

        async def sender() -> None:
            while True:
                await event.wait()
                event.clear()
                frame = sub.latest()
                if frame is None:
                    continue
                text = await run_in_threadpool(encode_frame, station, frame, sub)
                async with send_lock:
                    await websocket.send_text(text)

        async def receiver() -> None:
            while True:
                raw = await websocket.receive_text()
                if len(raw) > MAX_MESSAGE_BYTES:
                    reply: dict[str, Any] = {"type": "error", "message": "message: too long"}
                else:
                    try:
                        data = json.loads(raw)
                    except ValueError as exc:
                        text = f"message: not JSON ({exc})"
                        reply = {"type": "error", "ok": False, "message": text}
                    else:
                        reply = await run_in_threadpool(station.handle, data)
                async with send_lock:
                    await websocket.send_text(json.dumps(reply))

        tasks = [asyncio.create_task(sender()), asyncio.create_task(receiver())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in tasks:
                task.cancel()
            for task in tasks:
                with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError):
                    await task
            sub.wake = None
            station.unsubscribe(sub)

    return app


def check_port(host: str, port: int) -> None:
    """Refuse a port that cannot be bound, with a one-line message."""
    if not 0 < int(port) < 65536:
        raise ConfigError(f"--port: expected 1..65535, got {port}")
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, int(port)))
        except OSError as exc:
            raise ConfigError(
                f"--host/--port: cannot listen on {host}:{port} ({exc.strerror})"
            ) from None


def serve(
    station: Station, *, host: str = "127.0.0.1", port: int = 8765, token: str | None = None,
    echo: Any = print,
) -> None:  # fmt: skip
    """Serve the station until Ctrl-C; then stop the robots and close the recordings.

    Prints the page's address (with the token when there is one).
    """
    import uvicorn

    check_port(host, port)
    app = create_app(station, token=token)
    shown = f"[{host}]" if ":" in host else host
    address = f"http://{shown}:{port}/" + (f"?token={token}" if token else "")
    echo(f"cinav hose station ({station.mode}): {address}  (Ctrl-C to stop)")
    try:
        uvicorn.run(app, host=host, port=int(port), log_level="warning")
    finally:
        files = station.close()
        for f in files:
            echo(f"wrote {f}")
        echo("station stopped: robots sent stop, recordings closed")
