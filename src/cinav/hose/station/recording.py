"""Recording a station session and playing it back (thesis C.4.3, figure C.18).

A recording is a folder holding the episode's overlay frames as MP4 (OpenCV) and/or GIF
(Pillow) and a JSON-lines log: a header (mode, config, camera model, the video's name), then
one line per frame (perception: boxes, centroids, hose segments, curvatures; the commands and
levels; radio statistics; the true state in the simulator) and one per operator action or
parameter change, in order. :class:`ReplayLoop` reads the log back and gives one
:class:`~cinav.hose.loop.StepResult` per logged frame, so that ``cinav hose replay LOG`` shows
it on the same page. Its frames come from the MP4 beside the log when there is one, else they
are rendered again from the logged true state (simulator sessions), else a grey canvas.

Files are written under a temporary name and renamed when closed: a session that crashes leaves
``*.part`` files, never a truncated file under the final name.
"""

from __future__ import annotations

import io
import json
import math
import os
from pathlib import Path
from typing import IO, Any

import cv2
import numpy as np

from cinav.errors import DatasetError, InputError
from cinav.hose.camera import OverheadCamera, render
from cinav.hose.loop import STAGES, EpisodeConfig, StepResult
from cinav.hose.perception import Perception
from cinav.hose.state import HoseState

__all__ = ["LOG_VERSION", "Recorder", "ReplayLoop", "SessionLog", "frame_record", "read_log"]

LOG_VERSION = 1
#: GIF frames kept in memory at most (half size, about 10 minutes at 10 Hz; then it stops).
MAX_GIF_FRAMES = 6000
_MAX_LOG_BYTES = 1 << 30


def _num(x: Any) -> Any:
    """Float or None (JSON has no NaN)."""
    v = float(x)
    return round(v, 6) if math.isfinite(v) else None


def _arr(a: Any, digits: int = 3) -> list:
    """Nested lists of rounded floats, None where not finite."""
    arr = np.round(np.asarray(a, dtype=float), digits)
    out = arr.astype(object)
    out[~np.isfinite(arr)] = None
    return out.tolist()


def frame_record(step: StepResult) -> dict[str, Any]:
    """One log line's content for ``step`` (JSON-ready; NaN as null)."""
    p = step.perception
    rec: dict[str, Any] = {
        "type": "frame",
        "frame": step.frame,
        "t": step.t,
        "boxes": _arr(p.boxes, 1),
        "centroids": _arr(p.centroids, 2),
        "segments": [None if s is None else np.asarray(s).astype(int).tolist() for s in p.segments],
        "curvature": [_num(c) for c in p.curvature],
        "curvature_floor": [_num(c) for c in p.curvature_floor],
        "chords": [_num(c) for c in step.chords],
        "levels": list(step.levels),
        "robot_states": list(step.robot_states),
        "commands": [list(c) for c in step.commands],
        "firmware_levels": list(step.firmware_levels),
        "radio": dict(step.radio),
        "halted": step.halted,
        "end_reason": step.end_reason,
        "fault": step.fault,
    }
    if step.state is not None:
        rec["state"] = {
            "t": float(step.state.t),
            "robots": _arr(step.state.robots, 5),
            "hose": _arr(step.state.hose, 5),
        }
    return rec


class SessionLog:
    """The JSON-lines log of a session, written line by line, renamed into place on close.

    Parameters
    ----------
    path : path-like
        The log's final name (``.jsonl``).
    header : dict
        The first line (``type: header`` and ``version`` are added).
    """

    def __init__(self, path: str | Path, header: dict[str, Any]) -> None:
        self.path = Path(path)
        self._part = self.path.with_name(self.path.name + ".part")
        self._fh: IO[str] | None = open(self._part, "w", encoding="utf-8")
        self.lines = 0
        self.write({"type": "header", "version": LOG_VERSION, **header})

    def write(self, record: dict[str, Any]) -> None:
        """Append one line (an object); flushed at once so a crash loses at most that line."""
        if self._fh is None:
            return
        self._fh.write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")
        self._fh.flush()
        self.lines += 1

    def close(self) -> Path:
        """Close and rename into place; returns the log's path."""
        if self._fh is not None:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()
            self._fh = None
            os.replace(self._part, self.path)
        return self.path


class Recorder:
    """Overlay frames of a session as MP4 (``cv2.VideoWriter``, ``mp4v``) and/or GIF.

    Parameters
    ----------
    folder : path-like
    stem : str
        Files ``stem.mp4`` and ``stem.gif``.
    formats : sequence of {'mp4', 'gif'}
    fps : float
        The camera rate (frames per second of the MP4; the GIF plays at the same rate).
    """

    def __init__(self, folder: str | Path, stem: str, formats: Any, fps: float) -> None:
        self.folder = Path(folder)
        self.stem = stem
        self.formats = tuple(dict.fromkeys(formats))
        bad = [f for f in self.formats if f not in ("mp4", "gif")]
        if bad or not self.formats:
            raise InputError(f"formats: expected some of mp4, gif, got {list(formats)}")
        self.fps = float(fps)
        self._writer: Any = None
        self._mp4_part = self.folder / f"{stem}.part.mp4"  # OpenCV picks the container by suffix
        self._gif: list[Any] = []
        self.frames = 0

    def add(self, rgb: np.ndarray) -> None:
        """Append one frame (RGB uint8)."""
        h, w = rgb.shape[:2]
        if "mp4" in self.formats:
            if self._writer is None:
                fourcc = cv2.VideoWriter_fourcc(*"mp4v")  # type: ignore[attr-defined]
                self._writer = cv2.VideoWriter(
                    str(self._mp4_part), fourcc, self.fps, (w, h)
                )  # fmt: skip
                if not self._writer.isOpened():
                    raise InputError(f"record: OpenCV cannot write MP4 to {self._mp4_part}")
            self._writer.write(np.ascontiguousarray(rgb[..., ::-1]))
        if "gif" in self.formats and len(self._gif) < MAX_GIF_FRAMES:
            from PIL import Image

            img = Image.fromarray(rgb).resize((max(1, w // 2), max(1, h // 2)))
            self._gif.append(img.convert("P", palette=Image.Palette.ADAPTIVE))
        self.frames += 1

    def close(self) -> list[Path]:
        """Finish the files; returns those written."""
        from cinav.io import atomic_write_bytes

        out = []
        if self._writer is not None:
            self._writer.release()
            self._writer = None
            final = self.folder / f"{self.stem}.mp4"
            os.replace(self._mp4_part, final)
            out.append(final)
        if self._gif:
            buf = io.BytesIO()
            self._gif[0].save(
                buf,
                format="GIF",
                save_all=True,
                append_images=self._gif[1:],
                duration=round(1000.0 / max(self.fps, 0.1)),
                loop=0,
            )
            out.append(atomic_write_bytes(self.folder / f"{self.stem}.gif", buf.getvalue()))
            self._gif = []
        return out


def read_log(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """The header and the other records of a session log, in order.

    Raises
    ------
    DatasetError
        Naming the file and the line when a line is not a JSON object, the first line is not a
        header of a known version, or a frame line lacks its fields.
    """
    from cinav.io.files import read_text

    p = Path(path)
    text = read_text(p, what="LOG (a station session log)", max_bytes=_MAX_LOG_BYTES)
    header: dict[str, Any] | None = None
    records: list[dict[str, Any]] = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise DatasetError(f"{p}, line {n}: expected a JSON object ({exc.msg})") from None
        if not isinstance(rec, dict):
            raise DatasetError(f"{p}, line {n}: expected a JSON object")
        if header is None:
            if rec.get("type") != "header" or rec.get("version") != LOG_VERSION:
                raise DatasetError(
                    f"{p}, line {n}: expected a header of log version {LOG_VERSION} first"
                )
            header = rec
            continue
        if rec.get("type") == "frame":
            missing = [k for k in ("frame", "t", "boxes", "curvature", "levels") if k not in rec]
            if missing:
                raise DatasetError(f"{p}, line {n}: frame record without {', '.join(missing)}")
        records.append(rec)
    if header is None:
        raise DatasetError(f"{p}: empty log, expected a header line")
    return header, records


def _nan(values: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.array(
        [np.nan if v is None else v for v in np.asarray(values, dtype=object).ravel()], float
    )
    return arr.reshape(shape)


class ReplayLoop:
    """A recorded session, one logged frame per :meth:`step` (what ``cinav hose replay`` shows).

    Parameters
    ----------
    path : path-like
        The session's JSON-lines log.

    Attributes
    ----------
    header : dict
    frames : list of dict
        The frame records.
    events : list of dict
        Operator actions and parameter changes, with the frame they came before.
    frame : int
        Index of the next frame to show.
    """

    halted = False

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.header, records = read_log(self.path)
        self.frames = [r for r in records if r.get("type") == "frame"]
        self.events = [r for r in records if r.get("type") != "frame"]
        if not self.frames:
            raise DatasetError(f"{self.path}: the log holds no frame")
        cfg = self.header.get("config")
        self.config = EpisodeConfig.from_dict(cfg, name="header.config") if cfg else EpisodeConfig()
        cam = self.header.get("camera") or {}
        size = (int(cam.get("width", 640)), int(cam.get("height", 480)))
        self.perception_camera = OverheadCamera(width=size[0], height=size[1])
        self.roi: tuple[int, int, int, int] | None = None
        self._video: Any = None
        video = self.header.get("video")
        if video and (self.path.parent / video).is_file():
            self._video_path: Path | None = self.path.parent / video
        else:
            self._video_path = None
        self.frame = 0
        self._open_video()

    def _open_video(self) -> None:
        if self._video is not None:
            self._video.release()
            self._video = None
        if self._video_path is not None:
            self._video = cv2.VideoCapture(str(self._video_path))

    @property
    def t(self) -> float:
        return float(self.frames[min(self.frame, len(self.frames) - 1)]["t"])

    @property
    def radio_stats(self) -> dict[str, int]:
        return dict(self.frames[max(0, min(self.frame - 1, len(self.frames) - 1))]["radio"])

    def end_reason(self) -> str | None:
        """``'end_of_log'`` after the last frame, else None."""
        return "end_of_log" if self.frame >= len(self.frames) else None

    def reset(self, seed: Any = None) -> None:
        """Back to the first frame."""
        self.frame = 0
        self._open_video()

    def _image(self, rec: dict[str, Any]) -> tuple[np.ndarray, bool]:
        """The frame's image and whether it already holds the overlays (a recorded MP4)."""
        cam = self.perception_camera
        if self._video is not None:
            ok, bgr = self._video.read()
            if ok and bgr is not None:
                return np.ascontiguousarray(bgr[..., ::-1]), True
        st = rec.get("state")
        if st is not None and (cam.width, cam.height) == (640, 480):
            state = HoseState(
                t=float(st["t"]),
                robots=np.asarray(st["robots"], float),
                hose=np.asarray(st["hose"], float),
            )
            return render(state, OverheadCamera(), rng=np.random.default_rng(0)), False
        return np.full((cam.height, cam.width, 3), 128, np.uint8), False

    def step(self) -> StepResult:
        """The next logged frame (the last one again after the end)."""
        k = min(self.frame, len(self.frames) - 1)
        rec = self.frames[k]
        image, drawn = self._image(rec)
        segs = [None if s is None else np.asarray(s, int) for s in rec.get("segments", [None] * 2)]
        perc = Perception(
            boxes=_nan(rec["boxes"], (3, 4)),
            centroids=_nan(rec.get("centroids", [[None] * 2] * 3), (3, 2)),
            segments=segs,
            curvature=_nan(rec["curvature"], (2,)),
            curvature_floor=_nan(rec.get("curvature_floor", [None, None]), (2,)),
        )
        st = rec.get("state")
        state = None
        if st is not None:
            state = HoseState(
                t=float(st["t"]),
                robots=np.asarray(st["robots"], float),
                hose=np.asarray(st["hose"], float),
            )
        result = StepResult(
            frame=int(rec["frame"]),
            t=float(rec["t"]),
            state=state,
            image=image,
            perception=perc,
            chords=_nan(rec.get("chords", [None, None]), (2,)),
            levels=tuple(rec["levels"]),
            robot_states=tuple(rec.get("robot_states", ["unseen"] * 3)),
            commands=tuple(tuple(c) for c in rec.get("commands", [])),
            firmware_levels=tuple(rec.get("firmware_levels", rec["levels"])),
            radio=dict(rec.get("radio", {})),
            halted=bool(rec.get("halted", False)),
            end_reason=rec.get("end_reason"),
            timings_ms=dict.fromkeys(STAGES, 0.0),
            fault=rec.get("fault"),
        )
        object.__setattr__(result, "_overlaid", drawn)
        self.frame = min(self.frame + 1, len(self.frames))
        return result

    def events_before(self, frame: int) -> list[dict[str, Any]]:
        """The operator actions and parameter changes logged just before ``frame``."""
        return [e for e in self.events if e.get("frame") == frame]

    def close(self) -> None:
        if self._video is not None:
            self._video.release()
            self._video = None
