"""Microsoft 7-Scenes RGB-D sequences, and resampling them to an SR-3000-like grid (chapter 3).

No real SR-3000 walk with ground truth is available (``shared/data/tof/README.md``), so the
egomotion pipeline of chapter 3 is tested on a real Kinect v1 sequence from 7-Scenes, cut down to
the Swissranger's 176×144 rays and 47.5°×39.6° field of view by :func:`resample_to_sr3000`.

Layout read here (as redistributed by ``andyzeng/tsdf-fusion-python``; the original per-sequence
layout ``seq-XX/frame-XXXXXX.depth.png`` with the poses beside the images is accepted too):

* ``depth/frame-XXXXXX.depth.png`` — 640×480 16-bit PNG, millimetres along the optical axis
  (z-depth), 0 and 65535 = no reading;
* ``pose/frame-XXXXXX.pose.txt`` — a 4×4 camera-to-world matrix (metres; camera x right,
  y down, z forward). The rotation blocks are orthonormal only to ~1e-4, so the loader replaces
  each by its nearest rotation (SVD);
* ``camera-intrinsics.txt`` — optional 3×3 K; default fx = fy = 585, cx = 320, cy = 240.

No timestamps are stored: frame ``id`` is taken at ``id / 30`` s (Kinect rate).
"""

from __future__ import annotations

import math
import operator
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cinav.errors import DatasetError, InputError
from cinav.io.files import check_folder, open_image, read_text

__all__ = [
    "DEFAULT_INTRINSICS",
    "SR3000_FOV_DEG",
    "SR3000_MAX_RANGE_M",
    "SR3000_SHAPE",
    "SevenScenesFrame",
    "SevenScenesSequence",
    "Sr3000Grid",
    "looks_like_sevenscenes",
    "nearest_rotation",
    "read_sevenscenes",
    "resample_to_sr3000",
    "sr3000_rays",
]

#: 7-Scenes Kinect intrinsics (fx, fy, cx, cy) in pixels for 640×480.
DEFAULT_INTRINSICS: tuple[float, float, float, float] = (585.0, 585.0, 320.0, 240.0)
#: SR-3000 grid (rows, columns), field of view (horizontal, vertical) and non-ambiguous range.
SR3000_SHAPE: tuple[int, int] = (144, 176)
SR3000_FOV_DEG: tuple[float, float] = (47.5, 39.6)
SR3000_MAX_RANGE_M = 7.5
FPS = 30.0

_DEPTH_RE = re.compile(r"frame-(\d+)\.depth\.png", re.ASCII)


@dataclass(frozen=True)
class SevenScenesFrame:
    """One frame: z-depth (480, 640) float32 metres (NaN = invalid), 4×4 pose, id, time."""

    depth: np.ndarray
    pose: np.ndarray
    frame_id: int
    timestamp: float


class Sr3000Grid(NamedTuple):
    """An SR-3000-like frame: (144, 176) radial distance uint16 mm and x, y, z int16 mm.

    Camera frame x right, y down, z forward (not the thesis's raw 90°-rotated orientation);
    invalid rays have distance 0 and x = y = z = 0.
    """

    distance: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray


class SevenScenesSequence:
    """A 7-Scenes sequence with lazy depth frames; build it with :func:`read_sevenscenes`.

    Attributes
    ----------
    folder : pathlib.Path
    frame_ids : ndarray of int64, shape (n,)
    poses : ndarray of float64, shape (n, 4, 4)
        Camera-to-world, rotation blocks re-orthonormalised.
    timestamps : ndarray of float64, shape (n,)
        ``frame_id / 30``.
    intrinsics : tuple (fx, fy, cx, cy)
    depth_paths : tuple of pathlib.Path
    """

    def __init__(self, folder, depth_paths, frame_ids, poses, intrinsics):
        self.folder = Path(folder)
        self.depth_paths = tuple(Path(p) for p in depth_paths)
        self.frame_ids = np.asarray(frame_ids, dtype=np.int64)
        self.poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
        self.timestamps = self.frame_ids / FPS
        self.intrinsics = tuple(float(v) for v in intrinsics)

    def __len__(self) -> int:
        return len(self.depth_paths)

    def __getitem__(self, index) -> SevenScenesFrame:
        i = operator.index(index)
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range for a sequence of {n} frames")
        return SevenScenesFrame(
            read_depth_png(self.depth_paths[i]),
            self.poses[i].copy(),
            int(self.frame_ids[i]),
            float(self.timestamps[i]),
        )

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def sr3000(self, index) -> Sr3000Grid:
        """Frame ``index`` resampled with :func:`resample_to_sr3000`."""
        return resample_to_sr3000(self[index].depth, self.intrinsics)

    def __repr__(self) -> str:
        return f"SevenScenesSequence({str(self.folder)!r}, {len(self)} frames)"


def read_sevenscenes(folder: str | os.PathLike[str]) -> SevenScenesSequence:
    """Open a 7-Scenes sequence folder (layout in the module docstring).

    Poses are read and checked up front (each must be 4×4, finite, last row 0 0 0 1, rotation
    within 1e-2 of orthonormal before the SVD fix); depth images are read on access.

    Raises
    ------
    DatasetError
        If the folder has no depth frames, a depth frame lacks its pose file, or a pose or
        intrinsics file is malformed; the message names the file.
    """
    root = check_folder(folder, what="a 7-Scenes sequence folder")
    depth_dir = root / "depth" if (root / "depth").is_dir() else root
    pose_dir = root / "pose" if (root / "pose").is_dir() else depth_dir
    frames = sorted(
        (int(m.group(1)), p) for p in depth_dir.iterdir() if (m := _DEPTH_RE.fullmatch(p.name))
    )
    if not frames:
        raise DatasetError(f"{depth_dir}: no frame-XXXXXX.depth.png files (7-Scenes layout)")
    poses = []
    for _, depth_path in frames:
        stem = depth_path.name[: -len(".depth.png")]
        poses.append(_read_pose(pose_dir / f"{stem}.pose.txt"))
    intr_path = root / "camera-intrinsics.txt"
    # only a truly absent file means "use the defaults": a dangling link, a folder or a FIFO
    # under that name is an error, not a silent fallback
    present = os.path.lexists(intr_path)
    intrinsics = _read_intrinsics(intr_path) if present else DEFAULT_INTRINSICS
    return SevenScenesSequence(
        root, [p for _, p in frames], [f for f, _ in frames], np.stack(poses), intrinsics
    )


def looks_like_sevenscenes(path: str | os.PathLike[str]) -> bool:
    """True if ``path`` holds ``depth/frame-000000.depth.png``-style files; never raises."""
    try:
        p = Path(path)
        d = p / "depth" if (p / "depth").is_dir() else p
        if not d.is_dir():
            return False
        return any(_DEPTH_RE.fullmatch(c.name) for c in d.iterdir())
    except OSError:
        return False


#: A depth camera's frame: 4096 × 4096 pixels at most (Kinect 640×480, SR-3000 176×144).
_MAX_DEPTH_PIXELS = 4096 * 4096


def read_depth_png(
    path: Path, units_per_metre: float = 1000.0, *, invalid: tuple[int, ...] = (0, 65535)
) -> np.ndarray:
    """A 16-bit depth PNG → (h, w) float32 metres; the ``invalid`` values become NaN.

    7-Scenes stores millimetres with 0 and 65535 invalid (the defaults); TUM RGB-D stores
    1/5000 m with 0 invalid.
    """
    with open_image(path, what="a 16-bit depth PNG", max_pixels=_MAX_DEPTH_PIXELS) as im:
        if im.mode not in ("I;16", "I;16B", "I"):
            raise DatasetError(f"{path}: expected a 16-bit depth PNG, got mode {im.mode}")
        raw = np.asarray(im).astype(np.uint32)
    depth = raw.astype(np.float32) / np.float32(units_per_metre)
    depth[np.isin(raw, invalid)] = np.nan
    return depth


def nearest_rotation(R) -> np.ndarray:
    """The rotation matrix nearest to ``R`` in Frobenius norm (SVD, det forced to +1)."""
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=np.float64))
    D = np.eye(3)
    D[2, 2] = np.sign(np.linalg.det(U @ Vt))
    return U @ D @ Vt


def sr3000_rays(
    shape: tuple[int, int] = SR3000_SHAPE, fov_deg: tuple[float, float] = SR3000_FOV_DEG
) -> np.ndarray:
    """Unit ray directions (rows, cols, 3) of an SR-3000-like pinhole grid (x right, y down).

    The grid spans ``fov_deg`` (horizontal, vertical) edge to edge; pixel centres sit at
    half-pixel offsets.
    """
    rows, cols = shape
    fx = (cols / 2) / math.tan(math.radians(fov_deg[0]) / 2)
    fy = (rows / 2) / math.tan(math.radians(fov_deg[1]) / 2)
    u = (np.arange(cols) + 0.5 - cols / 2) / fx
    v = (np.arange(rows) + 0.5 - rows / 2) / fy
    d = np.stack(np.broadcast_arrays(u[None, :], v[:, None], np.ones((rows, cols))), axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def resample_to_sr3000(
    depth,
    intrinsics=DEFAULT_INTRINSICS,
    *,
    max_range: float = SR3000_MAX_RANGE_M,
) -> Sr3000Grid:
    """Cut a 144×176 SR-3000-like grid of radial ranges out of a z-depth image.

    Parameters
    ----------
    depth : array_like, shape (h, w)
        z-depth in metres; NaN, 0 or negative = invalid.
    intrinsics : (fx, fy, cx, cy)
        Pinhole intrinsics of ``depth`` in pixels.
    max_range : float, default 7.5
        Rays whose radial range exceeds this are invalid (SR-3000 non-ambiguous range).

    Returns
    -------
    Sr3000Grid
        distance uint16 mm (radial), x, y, z int16 mm in the camera frame; 0 where invalid or
        where the ray falls outside ``depth``.

    Notes
    -----
    Each ray of :func:`sr3000_rays` is projected into the depth image and takes the nearest
    pixel's z-depth; the radial range is ``z / cos`` of the ray's angle to the optical axis
    (``z / d_z`` for the unit direction ``d``). Phase wrap beyond 7.5 m is not simulated: such
    readings are dropped, as the thesis's reliability filter would mostly do.
    """
    d = np.asarray(depth, dtype=np.float64)
    if d.ndim != 2:
        raise InputError(f"resample_to_sr3000: depth must be 2-D, got shape {d.shape}")
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    rays = sr3000_rays()
    u = np.floor(fx * rays[..., 0] / rays[..., 2] + cx).astype(np.int64)
    v = np.floor(fy * rays[..., 1] / rays[..., 2] + cy).astype(np.int64)
    h, w = d.shape
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    z = np.full(SR3000_SHAPE, np.nan)
    z[inside] = d[v[inside], u[inside]]
    rng = z / rays[..., 2]
    ok = np.isfinite(rng) & (rng > 0) & (rng <= max_range)
    rng = np.where(ok, rng, 0.0)
    xyz = np.rint(rays * rng[..., None] * 1000.0)
    distance = np.rint(rng * 1000.0).astype(np.uint16)
    return Sr3000Grid(
        distance, xyz[..., 0].astype(np.int16), xyz[..., 1].astype(np.int16),
        xyz[..., 2].astype(np.int16),
    )  # fmt: skip


def _read_matrix(path: Path, shape: tuple[int, int], what: str) -> np.ndarray:
    if not os.path.lexists(path):
        raise DatasetError(f"{path}: no such file ({what})")
    text = read_text(path, what=f"a {what}", max_bytes=1 << 16)
    try:
        rows = [ln.split() for ln in text.splitlines() if ln.strip()]
        m = np.asarray([[float(v) for v in r] for r in rows], dtype=np.float64)
    except ValueError as exc:
        raise DatasetError(f"{path}: expected a {shape[0]}×{shape[1]} matrix of numbers") from exc
    if m.shape != shape or not np.all(np.isfinite(m)):
        raise DatasetError(
            f"{path}: expected a finite {shape[0]}×{shape[1]} matrix ({what}), "
            f"got shape {m.shape if m.ndim == 2 else len(rows)}"
        )
    return m


#: Camera positions within 1000 km, as for TUM trajectories (cinav.io.trajectory).
_MAX_POSITION_M = 1e6


def _read_pose(path: Path) -> np.ndarray:
    T = _read_matrix(path, (4, 4), "4×4 camera-to-world pose")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-6):
        raise DatasetError(f"{path}: last row of the pose must be 0 0 0 1, got {T[3].tolist()}")
    if np.abs(T[:3, 3]).max() > _MAX_POSITION_M:
        raise DatasetError(
            f"{path}: translation {T[:3, 3].tolist()} is beyond ±{_MAX_POSITION_M:g} m; "
            "expected a camera pose"
        )
    R = T[:3, :3]
    if np.abs(R @ R.T - np.eye(3)).max() > 1e-2 or np.linalg.det(R) < 0:
        raise DatasetError(f"{path}: the pose's rotation block is not close to a rotation")
    T = T.copy()
    T[:3, :3] = nearest_rotation(R)
    return T


#: Plausible pinhole intrinsics (pixels): a focal length of 1 to 100 000 pixels, the
#: principal point within ±100 000 pixels; anything else is a broken file, not a camera.
_FOCAL_RANGE = (1.0, 1e5)
_CENTRE_BOUND = 1e5


def _read_intrinsics(path: Path) -> tuple[float, float, float, float]:
    K = _read_matrix(path, (3, 3), "3×3 camera intrinsics K")
    fx, fy, cx, cy = float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])
    lo, hi = _FOCAL_RANGE
    if not (lo <= fx <= hi and lo <= fy <= hi):
        raise DatasetError(
            f"{path}: focal lengths fx = {fx:g}, fy = {fy:g} pixels; expected {lo:g} to {hi:g}"
        )
    if abs(cx) > _CENTRE_BOUND or abs(cy) > _CENTRE_BOUND:
        raise DatasetError(
            f"{path}: principal point ({cx:g}, {cy:g}) is beyond ±{_CENTRE_BOUND:g} pixels"
        )
    if not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0 or K[0, 1] != 0:
        # cinav's pinhole model has no skew: a non-zero K[0, 1] would be dropped silently
        raise DatasetError(f"{path}: expected K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]")
    return (fx, fy, cx, cy)
