"""The global camera of the real rig: OpenCV devices, streams and video files (thesis C.4.3).

C.4.3's "image acquisition device which provided global perception". :func:`open_source` opens
``0`` (a device index), a URL (``rtsp://``, ``http://``) or a video file; each source gives RGB
frames through ``read(timeout_s)``, None when no frame came in time, which
:class:`cinav.hose.loop.RigLoop` turns into a stop of the robots.

A device or a stream is read by a thread that keeps only the newest frame (a live camera's
frames are never queued: the loop gets the latest one). A video file is read frame by frame, in
order, one per ``read`` (it stands for a camera in tests and for a recorded session); at its end
``read`` gives None, like a camera that stopped.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from cinav.errors import InputError

__all__ = ["CaptureSource", "VideoFileSource", "open_source"]


class VideoFileSource:
    """A video file as the camera: one frame per :meth:`read`, None at its end.

    Parameters
    ----------
    path : path-like
    """

    def __init__(self, path: str | Path) -> None:
        p = Path(path)
        if not p.is_file():
            raise InputError(f"--camera: {p} is not a video file (nor a device index or URL)")
        cap = cv2.VideoCapture(str(p))
        if not cap.isOpened():
            raise InputError(f"--camera: OpenCV cannot read {p} as a video")
        self.path = p
        self._cap: Any = cap
        w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.frame_size = (w, h) if w > 0 and h > 0 else None
        self.frames_read = 0

    def read(self, timeout_s: float = 0.5) -> np.ndarray | None:
        """The next frame (RGB), or None after the last one."""
        if self._cap is None:
            return None
        ok, bgr = self._cap.read()
        if not ok or bgr is None:
            return None
        self.frames_read += 1
        return np.ascontiguousarray(bgr[..., ::-1])

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


class CaptureSource:
    """A live camera (device index or URL), read by a thread that keeps the newest frame.

    Parameters
    ----------
    spec : int or str
        ``cv2.VideoCapture``'s argument.
    open_timeout_s : float
        How long to wait for the first frame before giving up.
    """

    def __init__(self, spec: int | str, *, open_timeout_s: float = 5.0) -> None:
        cap = cv2.VideoCapture(spec)
        if not cap.isOpened():
            raise InputError(f"--camera: OpenCV cannot open camera {spec!r}")
        self.spec = spec
        self._cap: Any = cap
        self._cond = threading.Condition()
        self._frame: np.ndarray | None = None
        self._count = 0
        self._returned = 0
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="cinav-camera", daemon=True)
        self._thread.start()
        with self._cond:
            self._cond.wait_for(lambda: self._count > 0, timeout=open_timeout_s)
            if self._frame is None:
                self.close()
                raise InputError(f"--camera: camera {spec!r} gave no frame in {open_timeout_s} s")
            h, w = self._frame.shape[:2]
        self.frame_size = (w, h)

    def _run(self) -> None:
        while not self._stop:
            ok, bgr = self._cap.read()
            if not ok or bgr is None:
                time.sleep(0.01)  # a camera that stops: read() times out, the loop stops
                continue
            rgb = np.ascontiguousarray(bgr[..., ::-1])
            with self._cond:
                self._frame = rgb
                self._count += 1
                self._cond.notify_all()

    def read(self, timeout_s: float = 0.5) -> np.ndarray | None:
        """The newest frame not returned before, waiting up to ``timeout_s``; None if none."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._count > self._returned, timeout=timeout_s):
                return None
            self._returned = self._count
            return self._frame

    def close(self) -> None:
        self._stop = True
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=1.0)
        self._cap.release()


def open_source(spec: str) -> VideoFileSource | CaptureSource:
    """Open the ``--camera`` argument: a device index (``0``), a URL or a video file.

    Raises
    ------
    InputError
        When it can be opened as none of them.
    """
    text = str(spec).strip()
    if text.isdigit():
        return CaptureSource(int(text))
    if "://" in text:
        return CaptureSource(text)
    return VideoFileSource(text)
