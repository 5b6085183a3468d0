"""Hose-transport figures (thesis chapter 4): figure 4.5's strip of frames, an episode GIF, and
the control station's live view (figure C.18 with figure 4.2's overlays, :func:`station_overlay`).

Both take an :class:`~cinav.hose.episode.EpisodeResult` of an episode run with
``record_frames=True`` (its overlay frames) and return file bytes; the report and the CLI
write them. Drawing uses :class:`matplotlib.figure.Figure` directly: no backend is selected and
no process-wide state changes.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from cinav._checks import check_int, check_real
from cinav.errors import ConfigError
from cinav.hose.camera import OverheadCamera

if TYPE_CHECKING:
    from cinav.hose.episode import EpisodeResult
    from cinav.hose.loop import StepResult

__all__ = ["episode_gif", "figure_4_3", "figure_4_4", "figure_4_5", "station_overlay"]

#: The task area's floor (4.2.1, m) that :func:`figure_4_5` crops each frame to.
_TASK_AREA = np.array([[-1.2, -0.6], [2.1, -0.6], [2.1, 0.6], [-1.2, 0.6]])


def _frames(result: EpisodeResult) -> list[tuple[float, np.ndarray]]:
    frames = result.frames_recorded
    if not frames:
        raise ConfigError("result: no recorded frames; run the episode with record_frames=True")
    return frames


def _pick(frames: list[tuple[float, np.ndarray]], k: int) -> list[tuple[float, np.ndarray]]:
    """``k`` frames spread evenly over ``frames`` (all of them if there are no more)."""
    if len(frames) <= k:
        return list(frames)
    idx = np.round(np.linspace(0, len(frames) - 1, k)).astype(int)
    return [frames[i] for i in idx]


def episode_gif(result: EpisodeResult, *, scale: float = 0.5, fps: float | None = None) -> bytes:
    """An animated GIF of an episode's recorded overlay frames (Pillow), downsampled.

    Parameters
    ----------
    result : EpisodeResult
        Of an episode run with ``record_frames=True``.
    scale : float
        Size factor of the frames (0.5: 320 × 240).
    fps : float, optional
        Frames per second of the GIF; default real time times 4.

    Raises
    ------
    ConfigError
        When the episode recorded no frames.
    """
    from PIL import Image

    frames = _frames(result)
    scale = check_real("scale", scale, low=0.05, high=1.0)
    h, w = frames[0][1].shape[:2]
    size = (max(1, int(w * scale)), max(1, int(h * scale)))
    images = [Image.fromarray(img).resize(size, Image.Resampling.BILINEAR) for _, img in frames]
    if fps is None:
        dt = frames[1][0] - frames[0][0] if len(frames) > 1 else 1.0
        fps = 4.0 / max(dt, 1e-3)
    duration = round(1000.0 / check_real("fps", fps, low=0.1, high=100.0))
    buf = io.BytesIO()
    images[0].save(
        buf, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0
    )
    return buf.getvalue()


def figure_4_5(
    result: EpisodeResult, *, n_frames: int = 6, times: Sequence[float] | None = None
) -> bytes:
    """A strip of overlay frames of an episode, like the thesis's figure 4.5 (PNG bytes).

    Figure 4.5 shows six frames of one realisation, the robots marked with their state and the
    hose segments in red. Here: the recorded frames nearest to ``times`` (s), or ``n_frames``
    frames spread evenly over the recorded ones, each cropped to the task area's floor.

    Raises
    ------
    ConfigError
        When the episode recorded no frames.
    """
    from matplotlib.figure import Figure

    from cinav.viz.staircase import png_bytes

    frames = _frames(result)
    if times is None:
        frames = _pick(frames, check_int("n_frames", n_frames, low=1))
    else:
        stamps = np.array([t for t, _ in frames])
        frames = [frames[int(np.argmin(np.abs(stamps - float(t))))] for t in times]
    u0, v0, u1, v1 = _crop(frames[0][1].shape[:2])
    ncols = 2 if len(frames) > 1 else 1
    nrows = math.ceil(len(frames) / ncols)
    aspect = (v1 - v0) / (u1 - u0)
    fig = Figure(figsize=(6.0 * ncols, 6.0 * aspect * nrows + 0.35 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for j, ax in enumerate(axes.ravel()):
        ax.axis("off")
        if j < len(frames):
            t, img = frames[j]
            ax.imshow(img[v0:v1, u0:u1])
            ax.set_title(f"({chr(ord('a') + j)}) t = {t:.1f} s", fontsize=9)
    fig.tight_layout()
    return png_bytes(fig, dpi=100)


def _check_frame(image: np.ndarray) -> np.ndarray:
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise ConfigError(f"image: expected an (h, w, 3) uint8 frame, got {arr.shape} {arr.dtype}")
    return arr


def figure_4_3(image: np.ndarray) -> bytes:
    """Figure 4.3: a camera frame (a) and its specular-free image (b), eq. 4.1 (PNG bytes).

    "The RGB image is then transformed to HSV space and its intensity channel is replaced with
    the computed intensity image I, so that white/gray pixels become black ones" (4.3.2):
    :func:`cinav.hose.perception.specular_free`. Both are cropped to the task area.

    Parameters
    ----------
    image : ndarray, shape (h, w, 3), uint8
        An RGB camera frame (a rendered one, :func:`cinav.hose.camera.render`).
    """
    from matplotlib.figure import Figure

    from cinav.hose.perception import specular_free
    from cinav.viz.staircase import png_bytes

    img = _check_frame(image)
    u0, v0, u1, v1 = _crop(img.shape[:2])
    aspect = (v1 - v0) / (u1 - u0)
    fig = Figure(figsize=(12.0, 6.0 * aspect + 0.4))
    for ax, pic, title in zip(
        fig.subplots(1, 2),
        (img, specular_free(img)),
        ("(a) original", "(b) specular-free (eq. 4.1)"),
        strict=True,
    ):
        ax.imshow(pic[v0:v1, u0:u1])
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    return png_bytes(fig, dpi=100)


def figure_4_4(image: np.ndarray, boxes: np.ndarray) -> bytes:
    """Figure 4.4: the robot boxes ``R = {R_1, ..., R_n}`` found in the specular-free image.

    "Since we are looking for blue robots, they can be easily found in the SF image looking for
    the regions with highest intensities in the B channel. The result of this step is a
    collection of boxes" (4.3.2, Algorithm 4.1 step 2): the B channel of the specular-free
    image (a) and the frame with the boxes (b), cropped to the task area (PNG bytes).

    Parameters
    ----------
    image : ndarray, shape (h, w, 3), uint8
    boxes : ndarray, shape (n, 4)
        Pixel boxes ``(u0, v0, u1, v1)`` (:attr:`cinav.hose.perception.Perception.boxes`); NaN
        rows (robots not found) are skipped.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from cinav.hose.perception import specular_free
    from cinav.viz.staircase import png_bytes

    img = _check_frame(image)
    b = np.asarray(boxes, dtype=float)
    if b.ndim != 2 or b.shape[1] != 4:
        raise ConfigError(f"boxes: expected an (n, 4) array of pixel boxes, got {b.shape}")
    u0, v0, u1, v1 = _crop(img.shape[:2])
    aspect = (v1 - v0) / (u1 - u0)
    fig = Figure(figsize=(12.0, 6.0 * aspect + 0.4))
    ax_b, ax_r = fig.subplots(1, 2)
    ax_b.imshow(specular_free(img)[v0:v1, u0:u1, 2], cmap="gray")
    ax_b.set_title("(a) B channel of the specular-free image", fontsize=9)
    ax_r.imshow(img[v0:v1, u0:u1])
    ax_r.set_title("(b) robot boxes R_i (Algorithm 4.1, step 2)", fontsize=9)
    for i, box in enumerate(b):
        if not np.all(np.isfinite(box)):
            continue
        for ax in (ax_b, ax_r):
            ax.add_patch(
                Rectangle(
                    (box[0] - u0, box[1] - v0), box[2] - box[0], box[3] - box[1],
                    fill=False, edgecolor="lime", linewidth=1.5,
                )
            )  # fmt: skip
        ax_r.text(box[0] - u0, box[1] - v0 - 4, f"R{i + 1}", color="lime", fontsize=9)
    for ax in (ax_b, ax_r):
        ax.axis("off")
    fig.tight_layout()
    return png_bytes(fig, dpi=100)


def _crop(shape: tuple[int, int]) -> tuple[int, int, int, int]:
    """Pixel box ``(u0, v0, u1, v1)`` of the task area seen by the default camera, with
    margins for the robots' height and the labels above them (the whole frame otherwise)."""
    h, w = shape
    cam = OverheadCamera()
    if (h, w) != (cam.height, cam.width):
        return 0, 0, w, h
    corners = cam.floor_to_image(_TASK_AREA)
    u0, v0 = np.maximum(corners.min(axis=0) - np.array([30, 70]), 0).astype(int)
    u1, v1 = np.minimum(corners.max(axis=0) + np.array([30, 15]), [w, h]).astype(int)
    return int(u0), int(v0), int(u1), int(v1)


def station_overlay(
    step: StepResult,
    *,
    specular_free: bool = False,
    roi: Sequence[int] | None = None,
    points: Sequence[Sequence[float]] = (),
    overlaid: bool = False,
) -> np.ndarray:
    """The station's camera view of one step (thesis figure C.18, overlays of figure 4.2).

    Robot boxes with each robot's state, the hose skeleton of each segment in red and each
    curvature ``c = d_h / d_r`` (eq. 4.2, :func:`cinav.hose.camera.render_overlay`), on the
    frame or on its specular-free image (eq. 4.1, figure 4.3); the region of interest in
    yellow, clicked calibration corners in cyan, and a banner when the robots are halted or the
    rig has a fault.

    Parameters
    ----------
    step : StepResult
    specular_free : bool
        Draw on :func:`cinav.hose.perception.specular_free` of the frame.
    roi : (u0, v0, u1, v1), optional
    points : sequence of (u, v)
        Calibration corners clicked so far.
    overlaid : bool
        The frame already holds the overlays (a recorded video being replayed).

    Returns
    -------
    ndarray, shape (h, w, 3), uint8
    """
    import cv2

    from cinav.hose.camera import render_overlay
    from cinav.hose.perception import specular_free as sf_image

    image = sf_image(step.image) if specular_free else step.image
    labels = list(step.robot_states)
    out = image.copy() if overlaid else render_overlay(image, step.perception, labels)
    if roi is not None:
        u0, v0, u1, v1 = (int(v) for v in roi)
        cv2.rectangle(out, (u0, v0), (u1 - 1, v1 - 1), (255, 220, 0), 1)
    for k, (u, v) in enumerate(points):
        cv2.circle(out, (int(u), int(v)), 4, (0, 255, 255), 1, cv2.LINE_AA)
        cv2.putText(out, str(k + 1), (int(u) + 5, int(v) - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (0, 255, 255), 1, cv2.LINE_AA)  # fmt: skip
    banner = step.fault or ("EMERGENCY STOP" if step.halted else None)
    if banner:
        cv2.rectangle(out, (0, 0), (out.shape[1], 18), (200, 0, 0), -1)
        cv2.putText(out, banner[:90], (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255),
                    1, cv2.LINE_AA)  # fmt: skip
    return out
