"""TUM RGB-D benchmark sequences (depth part): ``depth.txt``, ``depth/*.png``, ``groundtruth.txt``.

Used like :mod:`cinav.datasets.sevenscenes` as real depth input for the ToF egomotion of
chapter 3 (e.g. the ``freiburg2_pioneer_*`` robot sequences). Layout:

* ``depth.txt`` — ``timestamp filename`` per line (``#`` comments), filenames relative to the
  sequence folder (``depth/1305031453.374112.png``);
* ``depth/*.png`` — 640×480 16-bit PNG, depth = value / 5000 m, 0 = no reading;
* ``groundtruth.txt`` — optional TUM trajectory (:func:`cinav.io.trajectory.read_tum_trajectory`).

Each depth frame is associated with the ground-truth pose of nearest timestamp when it lies
within ``max_difference`` (default 0.02 s, as TUM's ``associate.py``); otherwise its pose is NaN.
Default intrinsics are the ROS defaults TUM recommends for depth: fx = fy = 525, cx = 319.5,
cy = 239.5.
"""

from __future__ import annotations

import math
import operator
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cinav.datasets.sevenscenes import read_depth_png
from cinav.errors import ConfigError, DatasetError, InputError
from cinav.io.files import check_folder, check_regular_file, read_text
from cinav.io.trajectory import TumTrajectory, read_tum_trajectory

__all__ = [
    "DEPTH_FACTOR",
    "TUM_INTRINSICS",
    "TumFrame",
    "TumRgbdSequence",
    "associate",
    "looks_like_tum_rgbd",
    "read_tum_rgbd",
]

DEPTH_FACTOR = 5000.0
#: Timestamps are Unix seconds: anything from 1970 to the year 2286 (1e10 s).
_MAX_TIMESTAMP = 1e10
TUM_INTRINSICS: tuple[float, float, float, float] = (525.0, 525.0, 319.5, 239.5)


@dataclass(frozen=True)
class TumFrame:
    """Depth (h, w) float32 m (NaN invalid), timestamp s, pose (tx ty tz qx qy qz qw) or NaN."""

    depth: np.ndarray
    timestamp: float
    pose: np.ndarray


class TumRgbdSequence:
    """A TUM RGB-D sequence with lazy depth frames; build it with :func:`read_tum_rgbd`.

    Attributes
    ----------
    folder : pathlib.Path
    timestamps : ndarray (n,)
    depth_paths : tuple of pathlib.Path
    poses : ndarray (n, 7)
        ``tx ty tz qx qy qz qw`` of the associated ground truth, NaN rows when none.
    groundtruth : TumTrajectory or None
    intrinsics : (fx, fy, cx, cy)
    """

    def __init__(self, folder, timestamps, depth_paths, poses, groundtruth, intrinsics):
        self.folder = Path(folder)
        self.timestamps = np.asarray(timestamps, dtype=np.float64)
        self.depth_paths = tuple(Path(p) for p in depth_paths)
        self.poses = np.asarray(poses, dtype=np.float64).reshape(-1, 7)
        self.groundtruth = groundtruth
        self.intrinsics = intrinsics

    def __len__(self) -> int:
        return len(self.depth_paths)

    def __getitem__(self, index) -> TumFrame:
        i = operator.index(index)
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range for a sequence of {n} frames")
        return TumFrame(
            _read_depth(self.depth_paths[i]), float(self.timestamps[i]), self.poses[i].copy()
        )

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def __repr__(self) -> str:
        return f"TumRgbdSequence({str(self.folder)!r}, {len(self)} frames)"


def associate(query, reference, max_difference: float = 0.02) -> np.ndarray:
    """Index into sorted ``reference`` of the nearest timestamp per ``query``, -1 if too far.

    Examples
    --------
    >>> associate([0.0, 1.0, 2.05], [0.01, 1.5, 2.0]).tolist()
    [0, -1, -1]
    """
    q = np.asarray(query, dtype=np.float64)
    r = np.asarray(reference, dtype=np.float64)
    if isinstance(max_difference, bool) or not (
        isinstance(max_difference, (int, float, np.floating, np.integer))
        and math.isfinite(max_difference)
        and max_difference >= 0
    ):
        raise ConfigError(
            f"max_difference: expected a finite number of seconds >= 0, got {max_difference!r}"
        )
    if not (np.isfinite(q).all() and np.isfinite(r).all()):
        raise InputError("associate: timestamps must be finite")
    if len(r) == 0:
        return np.full(len(q), -1, dtype=np.int64)
    order = np.argsort(r, kind="stable")
    rs = r[order]
    j = np.clip(np.searchsorted(rs, q), 1, len(rs) - 1) if len(rs) > 1 else np.zeros(len(q), int)
    if len(rs) > 1:
        left_closer = np.abs(q - rs[j - 1]) <= np.abs(rs[j] - q)
        j = np.where(left_closer, j - 1, j)
    out = order[j]
    out[np.abs(r[out] - q) > max_difference] = -1
    return out.astype(np.int64)


def read_tum_rgbd(folder: str | os.PathLike[str], *, max_difference: float = 0.02):
    """Open a TUM RGB-D sequence folder (layout in the module docstring).

    Raises
    ------
    DatasetError
        If ``depth.txt`` is missing or malformed (file and line named), a listed depth file is
        missing, or ``groundtruth.txt`` is malformed.
    """
    root = check_folder(folder, what="a TUM RGB-D sequence folder")
    listing = root / "depth.txt"
    if not os.path.lexists(listing):
        raise DatasetError(f"{listing}: no such file (TUM RGB-D depth list)")
    associate([], [], max_difference)  # checks max_difference before any work
    text = read_text(listing, what="a TUM RGB-D depth list ('timestamp filename' per line)")
    stamps, paths = [], []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        fields = s.split()
        if len(fields) != 2:
            raise DatasetError(
                f"{listing}, line {lineno}: expected 'timestamp filename', got {len(fields)} fields"
            )
        try:
            t = float(fields[0])
        except ValueError:
            t = math.nan
        if not (math.isfinite(t) and 0 <= t < _MAX_TIMESTAMP):
            raise DatasetError(
                f"{listing}, line {lineno}: bad timestamp {fields[0]!r}; expected seconds "
                f"from 0 to {_MAX_TIMESTAMP:g}"
            )
        p = root / fields[1]
        rel = Path(fields[1])
        if rel.is_absolute() or ".." in rel.parts:
            raise DatasetError(
                f"{listing}, line {lineno}: {fields[1]!r} is outside the sequence folder; "
                "expected a path relative to it (e.g. depth/1305031453.374112.png)"
            )
        if not os.path.lexists(p):
            raise DatasetError(f"{listing}, line {lineno}: depth file {p} does not exist")
        check_regular_file(p, what=f"the depth image listed on line {lineno} of {listing}")
        stamps.append(t)
        paths.append(p)
    gt_path = root / "groundtruth.txt"
    has_gt = os.path.lexists(gt_path)  # a dangling link is an error, not "none"
    gt: TumTrajectory | None = read_tum_trajectory(gt_path) if has_gt else None
    poses = np.full((len(stamps), 7), np.nan)
    if gt is not None and len(gt):
        idx = associate(stamps, gt.timestamps, max_difference)
        ok = idx >= 0
        poses[ok, :3] = gt.positions[idx[ok]]
        poses[ok, 3:] = gt.quaternions[idx[ok]]
    return TumRgbdSequence(root, stamps, paths, poses, gt, TUM_INTRINSICS)


def looks_like_tum_rgbd(path: str | os.PathLike[str]) -> bool:
    """True if ``path`` holds ``depth.txt`` and a ``depth`` folder; never raises."""
    try:
        p = Path(path)
        return (p / "depth.txt").is_file() and (p / "depth").is_dir()
    except OSError:
        return False


def _read_depth(path: Path) -> np.ndarray:
    return read_depth_png(path, DEPTH_FACTOR, invalid=(0,))
