"""The control station without its web front: the control thread, the page queues, recording.

:class:`Station` is the control program of thesis C.4.3 (figure C.18): it drives a
:class:`~cinav.hose.loop.FrameLoop` (the simulator, :class:`~cinav.hose.loop.HoseLoop`, or the
rig, :class:`~cinav.hose.loop.RigLoop`) or a recorded session
(:class:`~cinav.hose.station.recording.ReplayLoop`) one frame per camera period on its own
thread, applies the operator's messages between two steps (validated,
:mod:`cinav.hose.station.params`), and hands every step to the pages' :class:`Subscriber`
queues. A queue holds at most ``size`` frames and drops the oldest when full: a slow or absent
page never slows the controller and never makes it queue frames without bound (the issue's
requirement). Encoding the frames for a page (overlays, JPEG) is the page's sender's work,
not the control thread's.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from datetime import datetime
from pathlib import Path
from typing import Any

from cinav.errors import CinavError, InputError
from cinav.hose.camera import OverheadCamera
from cinav.hose.control import ScriptedHand
from cinav.hose.loop import StepResult
from cinav.hose.station.calibration import calibrate_floor
from cinav.hose.station.params import (
    CONTROL_FIELDS,
    CalibrateMessage,
    ControlMessage,
    ParamsMessage,
    RecordMessage,
    RoiMessage,
    ViewMessage,
    parse_message,
)
from cinav.hose.station.recording import Recorder, SessionLog, frame_record

__all__ = ["MODES", "PageFrame", "Station", "Subscriber"]

MODES = ("sim", "rig", "replay")


@dataclass(frozen=True)
class PageFrame:
    """What a page gets of one step: the step and the station's state at that time."""

    step: StepResult
    info: dict[str, Any] = field(default_factory=dict)
    specular_free: bool = False
    roi: tuple[int, int, int, int] | None = None


class Subscriber:
    """One page's frame queue: at most ``size`` frames, the oldest dropped when it is full.

    Parameters
    ----------
    size : int
        Frames kept (≥ 1).

    Attributes
    ----------
    dropped : int
        Frames dropped because the page had not taken them.
    put_count : int
        Frames handed to this queue.
    max_len : int
        The most frames it ever held (never more than ``size``).
    wake : callable or None
        Called (from the control thread) after each :meth:`put`; a page's sender sets it.
    """

    def __init__(self, size: int = 2) -> None:
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise InputError(f"size: expected an int >= 1, got {size!r}")
        self.size = size
        self._items: deque[PageFrame] = deque(maxlen=size)
        self._lock = threading.Lock()
        self.dropped = 0
        self.put_count = 0
        self.max_len = 0
        self.wake: Callable[[], None] | None = None

    def put(self, item: PageFrame) -> None:
        """Add a frame without ever blocking; the oldest goes when the queue is full."""
        with self._lock:
            if len(self._items) == self.size:
                self.dropped += 1
            self._items.append(item)
            self.put_count += 1
            self.max_len = max(self.max_len, len(self._items))
        wake = self.wake
        if wake is not None:
            try:
                wake()
            except RuntimeError:  # the page's event loop has closed
                self.wake = None

    def get_nowait(self) -> PageFrame | None:
        """The oldest frame kept, or None."""
        with self._lock:
            return self._items.popleft() if self._items else None

    def latest(self) -> PageFrame | None:
        """The newest frame kept, dropping the older ones (a page wants only the newest)."""
        with self._lock:
            if not self._items:
                return None
            item = self._items.pop()
            self.dropped += len(self._items)
            self._items.clear()
            return item

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)


class Station:
    """The control program of C.4.3: one loop, its control thread, the operator's messages.

    Parameters
    ----------
    loop : FrameLoop or ReplayLoop
    mode : {'sim', 'rig', 'replay'}
    out_dir : path-like
        Recordings go to ``out_dir/session-<time>/``.
    realtime : bool
        Pace the steps at the camera rate (``config.camera_hz``); False: as fast as they run
        (tests, benchmarks).
    queue_size : int
        Frames each page's queue holds.
    record : sequence of {'mp4', 'gif'}, optional
        Start recording at once with these formats.

    Attributes
    ----------
    running : bool
        Stepping (start) or not (pause).
    steps : int
        Steps taken since the station started (resets included).
    status : str
        The last thing that happened, shown on the page.
    """

    def __init__(
        self,
        loop: Any,
        *,
        mode: str = "sim",
        out_dir: str | Path = ".",
        realtime: bool = True,
        queue_size: int = 2,
        record: Any = None,
    ) -> None:
        if mode not in MODES:
            raise InputError(f"mode: expected one of {MODES}, got {mode!r}")
        self.loop = loop
        self.mode = mode
        self.out_dir = Path(out_dir)
        self.realtime = bool(realtime)
        self.queue_size = int(queue_size)
        self.running = False
        self.steps = 0
        self.status = "paused: press start"
        self.specular_free = False
        self.latest: PageFrame | None = None
        self._lock = threading.RLock()
        self._subscribers: set[Subscriber] = set()
        self._step_once = False
        self._stamps: deque[float] = deque(maxlen=21)
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._recorder: Recorder | None = None
        self._log: SessionLog | None = None
        self.recording_dir: Path | None = None
        self._closed = False
        self._closed_files: list[Path] = []
        if record:
            self._start_recording(list(record))
        self._step_once = True  # show the first frame at once

    # ----------------------------------------------------------- pages
    def subscribe(self, size: int | None = None) -> Subscriber:
        """A new page queue; it gets the latest frame at once, then every step's."""
        sub = Subscriber(self.queue_size if size is None else size)
        with self._lock:
            self._subscribers.add(sub)
            if self.latest is not None:
                sub.put(self.latest)
        return sub

    def unsubscribe(self, sub: Subscriber) -> None:
        with self._lock:
            self._subscribers.discard(sub)

    @property
    def subscribers(self) -> int:
        return len(self._subscribers)

    # ------------------------------------------------------------ state
    @property
    def rate_hz(self) -> float:
        """Steps per second over the last 20 steps (NaN before two)."""
        s = self._stamps
        if len(s) < 2 or s[-1] <= s[0]:
            return math.nan
        return (len(s) - 1) / (s[-1] - s[0])

    def params(self) -> dict[str, Any]:
        """The on-line parameters in force (:class:`~cinav.hose.station.params.ParamsUpdate`)."""
        cfg = self.loop.config
        c = cfg.control
        out = {k: getattr(c, k) for k in CONTROL_FIELDS}
        out["radio_copies"] = cfg.radio_copies
        hand = ScriptedHand(list(cfg.hand_waypoints), interpolate=cfg.hand_interpolate)
        out["leader_heading_deg"] = round(math.degrees(hand.heading(self.loop.t)), 3)
        out["hand_waypoints"] = [[t, round(math.degrees(h), 3)] for t, h in cfg.hand_waypoints]
        return out

    def radio_table(self, radio: dict[str, int]) -> dict[str, int | None]:
        """Radio statistics for the page: commands sent, copies repeated, packets lost,
        commands executed (None where the rig cannot know)."""
        sent = int(radio.get("commands_sent", 0))
        packets = int(radio.get("packets", 0))
        return {
            "sent": sent,
            "packets": packets,
            "repeated": max(packets - sent, 0),
            "lost": radio.get("lost"),
            "executed": radio.get("executed"),
            "pending": radio.get("pending_packets"),
        }

    def _info(self, step: StepResult) -> dict[str, Any]:
        def num(x: float) -> float | None:
            return round(float(x), 4) if math.isfinite(x) else None

        return {
            "mode": self.mode,
            "frame": step.frame,
            "t": step.t,
            "running": self.running,
            "halted": step.halted,
            "fault": step.fault,
            "end_reason": step.end_reason,
            "status": self.status,
            "c": [num(v) for v in step.curvature],
            "c_floor": [num(v) for v in step.curvature_floor],
            "levels": list(step.levels),
            "firmware_levels": list(step.firmware_levels),
            "states": list(step.robot_states),
            "radio": self.radio_table(step.radio),
            "rate_hz": num(self.rate_hz),
            "steps": self.steps,
            "params": self.params(),
            "recording": None if self.recording_dir is None else str(self.recording_dir),
            "roi": None if self.loop.roi is None else list(self.loop.roi),
            "calibrated": type(self.loop.perception_camera).__name__ == "CalibratedCamera",
            "size": [self.loop.perception_camera.width, self.loop.perception_camera.height]
            if self.loop.perception_camera is not None
            else None,
        }

    # ------------------------------------------------------------- step
    def tick(self) -> StepResult | None:
        """One step if running (or a single step was asked for): step, log, record, publish."""
        with self._lock:
            if self._closed or not (self.running or self._step_once):
                return None
            self._step_once = False
            step = self.loop.step()
            self.steps += 1
            self._stamps.append(time.monotonic())
            if step.fault is not None:
                self.running = False
                self.status = f"stopped: {step.fault}"
            elif step.end_reason is not None and self.running:
                self.running = False
                self.status = f"episode ended: {step.end_reason}"
            frame = PageFrame(step, self._info(step), self.specular_free, self.loop.roi)
            if self._log is not None:
                self._log.write(frame_record(step))
            if self._recorder is not None:
                self._recorder.add(self._overlay(frame))
            self.latest = frame
            subs = list(self._subscribers)
        for sub in subs:
            sub.put(frame)
        return step

    @staticmethod
    def _overlay(frame: PageFrame) -> Any:
        from cinav.viz.hose import station_overlay

        return station_overlay(
            frame.step,
            specular_free=frame.specular_free,
            roi=frame.roi,
            overlaid=bool(getattr(frame.step, "_overlaid", False)),
        )

    def render(self, frame: PageFrame) -> Any:
        """The page's view of ``frame`` (overlays, ROI, banner), RGB."""
        return self._overlay(frame)

    def _period(self) -> float:
        if not self.realtime:
            return 0.0
        return 1.0 / float(self.loop.config.camera_hz)

    def run(self) -> None:
        """The control thread: a step every camera period while running, until :meth:`close`."""
        next_t = time.monotonic()
        while not self._stop.is_set():
            if not (self.running or self._step_once):
                self._wake.wait(0.05)
                self._wake.clear()
                next_t = time.monotonic()
                continue
            try:
                self.tick()
            except CinavError as exc:  # never a traceback on the page's account
                with self._lock:
                    self.running = False
                    self.status = f"stopped: {exc}"
            period = self._period()
            next_t = max(next_t + period, time.monotonic() - period)
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)

    def start(self) -> None:
        """Start the control thread (once)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self.run, name="cinav-station", daemon=True)
            self._thread.start()

    def close(self) -> list[Path]:
        """Clean shutdown: the robots get stop, the thread ends, recordings are closed.

        Returns the recorded files.
        """
        self._stop.set()
        self._wake.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        with self._lock:
            if self._closed:
                return list(self._closed_files)
            self._closed = True
            self.running = False
            if self.mode != "replay":
                try:
                    self.loop.emergency_stop()
                except CinavError:
                    pass
            files = self._stop_recording()
            close = getattr(self.loop, "close", None)
            if close is not None:
                close()
            self._closed_files = files
        return files

    # --------------------------------------------------------- messages
    def handle(self, data: Any) -> dict[str, Any]:
        """Apply one page message (any JSON value); never raises for a bad one.

        Returns
        -------
        dict
            ``{"type": "reply", "ok": True, "message": ..., "params": ...}`` or
            ``{"type": "error", "ok": False, "message": ...}``; on an error nothing changed.
        """
        try:
            msg = parse_message(data)
            with self._lock:
                if self._closed:
                    raise InputError("the station is shutting down")
                text = self._apply(msg)
                params = self.params()
        except CinavError as exc:
            return {"type": "error", "ok": False, "message": str(exc)}
        self._wake.set()
        return {"type": "reply", "ok": True, "message": text, "params": params}

    def _event(self, record: dict[str, Any]) -> None:
        if self._log is not None:
            self._log.write({"frame": self.loop.frame, "t": self.loop.t, **record})

    def _apply(self, msg: Any) -> str:
        if isinstance(msg, ControlMessage):
            return self._control(msg.action)
        if isinstance(msg, ViewMessage):
            self.specular_free = msg.specular_free
            return "specular-free view" if msg.specular_free else "camera view"
        if isinstance(msg, RecordMessage):
            if msg.action == "start":
                return self._start_recording(list(msg.formats))
            files = self._stop_recording()
            return "recorded " + ", ".join(str(f) for f in files) if files else "not recording"
        if self.mode == "replay":
            raise InputError("replay: the parameters and the camera set-up come from the log")
        if isinstance(msg, ParamsMessage):
            return self._set_params(msg.values.changes())
        if isinstance(msg, RoiMessage):
            self.loop.set_roi(msg.roi)
            self._event({"type": "roi", "roi": None if msg.roi is None else list(msg.roi)})
            return f"region of interest {self.loop.roi or 'whole frame'}"
        if isinstance(msg, CalibrateMessage):
            return self._calibrate(msg)
        raise InputError(f"message: unhandled {type(msg).__name__}")  # pragma: no cover

    def _control(self, action: str) -> str:
        loop = self.loop
        if action == "start":
            if loop.end_reason() is not None:
                raise InputError(f"the episode has ended ({loop.end_reason()}): press reset")
            self.running = True
            self.status = "running"
        elif action == "pause":
            self.running = False
            self.status = "paused"
        elif action == "step":
            self.running = False
            self._step_once = True
            self.status = "paused: single step"
        elif action == "reset":
            loop.reset()
            self.running = False
            self._step_once = True
            self.status = "reset: " + (
                "a new random start" if self.mode == "sim" else "from the start"
            )
        elif action == "estop":
            loop.emergency_stop()
            self.status = "EMERGENCY STOP: robots held; press release"
        elif action == "release":
            loop.release()
            self.status = "released" if self.running else "released (paused)"
        self._event({"type": "control", "action": action})
        return self.status

    def _set_params(self, changes: dict[str, Any]) -> str:
        loop = self.loop
        control = {k: changes[k] for k in CONTROL_FIELDS if k in changes}
        replace(loop.config.control, **control)  # the loop's checks first: nothing half-applied
        waypoints = None
        if "hand_waypoints" in changes:
            waypoints = [(t, math.radians(h)) for t, h in changes["hand_waypoints"]]
            ScriptedHand(waypoints)
        if control:
            loop.set_control(**control)
        if waypoints is not None:
            loop.set_hand_waypoints(waypoints)
        if "leader_heading_deg" in changes:
            loop.set_leader_heading(math.radians(changes["leader_heading_deg"]))
        if "radio_copies" in changes:
            loop.set_radio_copies(changes["radio_copies"])
        self._event({"type": "params", "changes": changes})
        if not changes:
            return "no change"
        return "set " + ", ".join(f"{k}={v}" for k, v in changes.items())

    def _calibrate(self, msg: CalibrateMessage) -> str:
        loop = self.loop
        cam = loop.perception_camera
        if cam is None:
            raise InputError("calibrate: no camera frame yet")
        if msg.reset:
            default = getattr(loop, "camera", None)
            if default is None:
                default = OverheadCamera(width=cam.width, height=cam.height)
            new = default
            loop.set_perception_camera(new)
            self._event({"type": "calibrate", "reset": True})
            return "camera model: the default"
        new = calibrate_floor(
            msg.image_points,
            msg.floor_points,
            width=cam.width,
            height=cam.height,
            focal_px=msg.focal_px or cam.focal_px,
        )
        loop.set_perception_camera(new)
        self._event({"type": "calibrate", "camera": new.to_dict()})
        return (
            f"floor calibrated: camera {new.stand_height_m:.2f} m high, tilt {new.tilt_deg:.1f}°, "
            f"looking at ({new.target_xy[0]:.2f}, {new.target_xy[1]:.2f}) m"
        )

    # -------------------------------------------------------- recording
    def _start_recording(self, formats: list[str]) -> str:
        if self.mode == "replay":
            raise InputError("replay: a replay is not recorded again")
        if self._log is not None:
            raise InputError(f"already recording to {self.recording_dir}")
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S-%f")
        folder = self.out_dir / f"session-{stamp}"
        try:
            folder.mkdir(parents=True, exist_ok=False)
        except OSError as exc:
            raise InputError(f"record: cannot create {folder} ({exc.strerror})") from None
        cam = self.loop.perception_camera
        self._recorder = Recorder(folder, "episode", formats, self.loop.config.camera_hz)
        header = {
            "mode": self.mode,
            "config": self.loop.config.to_dict(),
            "camera": None if cam is None else {"width": cam.width, "height": cam.height},
            "video": "episode.mp4" if "mp4" in formats else None,
            "started": datetime.now().isoformat(timespec="seconds"),
        }
        self._log = SessionLog(folder / "session.jsonl", header)
        self.recording_dir = folder
        return f"recording to {folder}"

    def _stop_recording(self) -> list[Path]:
        files: list[Path] = []
        if self._recorder is not None:
            files += self._recorder.close()
            self._recorder = None
        if self._log is not None:
            files.append(self._log.close())
            self._log = None
        self.recording_dir = None
        return files
