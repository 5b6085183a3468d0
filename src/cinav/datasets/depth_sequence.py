"""Any depth dataset as the egomotion pipeline's input: one point cloud per frame, with poses.

The egomotion code (:mod:`cinav.egomotion.pipeline`) takes arrays; this module turns each
depth format cinav reads into a :class:`DepthSequence`: lazy (n, 3) clouds in millimetres (the
thesis's unit), the reference trajectory and the odometry where the data have them, and
whether the motion is the planar motion of a robot (clouds in the robot frame, z up) or a free
6-DoF motion (clouds in the camera frame: x right, y down, z forward). Pose conversions come
from :mod:`cinav.geometry` (``planar_to_matrices`` is its ``planar_mm_deg_to_matrices``,
re-exported here for one release).

* ToF walks (appendix E): the thesis's filters (eq. 3.1 reliability with a fixed or adaptive
  threshold, floor removal) and the camera-to-robot mount; planar; odometry from
  ``posiciones.txt``, reference from ``poses_true.txt`` when present.
* 7-Scenes and TUM RGB-D: the depth image back-projected, either on its native grid or
  resampled to the SR-3000's 176 × 144 grid (``grid="sr3000"``, :func:`resample_to_sr3000`);
  6-DoF; reference from the ground-truth poses.
* ROS bags: depth images (back-projected with the given intrinsics) or PointCloud2 clouds;
  planar when the bag has odometry.

``stride`` keeps every N-th frame.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cinav.errors import ConfigError, DatasetError
from cinav.geometry import planar_mm_deg_to_matrices as planar_to_matrices
from cinav.geometry import tq_to_se3

__all__ = ["GRIDS", "DepthSequence", "as_depth_sequence", "planar_to_matrices"]

GRIDS = ("native", "sr3000")


class _LazyClouds:
    def __init__(self, n: int, load: Callable[[int], np.ndarray]):
        self._n, self._load = n, load

    def __len__(self) -> int:
        return self._n

    def __getitem__(self, i: int) -> np.ndarray:
        if not -self._n <= i < self._n:
            raise IndexError(f"frame {i} out of range for {self._n} frames")
        return self._load(i % self._n)

    def __iter__(self):
        for i in range(self._n):
            yield self[i]


@dataclass
class DepthSequence:
    """Frames for :func:`cinav.egomotion.pipeline.run_egomotion`.

    Attributes
    ----------
    name : str
    clouds : sequence of ndarray (k_i, 3) float64, mm
        Lazy: ``clouds[i]`` reads frame ``i``.
    planar : bool
        True: robot-frame clouds (z up) of a robot moving on the floor.
    reference, odometry : ndarray (n, 4, 4) or None
        Poses (translation in metres) of the robot (planar) or the camera (6-DoF).
    timestamps : ndarray (n,)
        Seconds.
    frame_indices : ndarray (n,)
        Index of each kept frame in the dataset (``stride``).
    """

    name: str
    clouds: _LazyClouds
    planar: bool
    reference: np.ndarray | None
    odometry: np.ndarray | None
    timestamps: np.ndarray
    frame_indices: np.ndarray

    def __len__(self) -> int:
        return len(self.clouds)


def _backproject(depth_m: np.ndarray, intrinsics) -> np.ndarray:
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    h, w = depth_m.shape
    v, u = np.mgrid[0:h, 0:w]
    z = np.asarray(depth_m, dtype=np.float64)
    ok = np.isfinite(z) & (z > 0)
    z = z[ok]
    return np.column_stack([(u[ok] - cx) / fx * z, (v[ok] - cy) / fy * z, z]) * 1000.0


def _grid_points(distance, x, y, z) -> np.ndarray:
    ok = np.asarray(distance) > 0
    return np.column_stack([np.asarray(a)[ok] for a in (x, y, z)]).astype(np.float64)


def _check(grid: str, stride: int) -> None:
    if grid not in GRIDS:
        raise ConfigError(f"grid: expected one of {', '.join(GRIDS)}, got {grid!r}")
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise ConfigError(f"stride: expected an integer ≥ 1, got {stride!r}")


def _quat_to_matrix(tq: np.ndarray) -> np.ndarray:
    """TUM ground-truth rows ``tx ty tz qx qy qz qw`` (n, 7) → poses (n, 4, 4), NaN rows kept."""
    return tq_to_se3(tq[:, :3], tq[:, 3:7])


def as_depth_sequence(
    dataset,
    *,
    grid: str = "native",
    stride: int = 1,
    reliability: str | float = "thesis",
    intrinsics=None,
) -> DepthSequence:
    """Wrap a dataset object (or open a folder) as a :class:`DepthSequence`.

    Parameters
    ----------
    dataset : path or a loaded dataset
        A folder :func:`cinav.datasets.open` knows, or what it returned.
    grid : {"native", "sr3000"}
        For depth images: the image's own pixels, or the SR-3000's 176 × 144 rays.
    stride : int
        Keep every ``stride``-th frame.
    reliability : "thesis", "adaptive" or a number
        ToF walks only: the reliability threshold of eq. 3.1 (see
        :func:`cinav.tof.reliability.filter_points`).
    intrinsics : (fx, fy, cx, cy), optional
        For ROS bag depth images (default: the TUM/Kinect intrinsics).
    """
    _check(grid, stride)
    if isinstance(dataset, str | Path):
        from cinav.datasets import open as open_dataset

        dataset = open_dataset(dataset)
    from cinav.datasets.rosbag import RosbagDepthSequence
    from cinav.datasets.sevenscenes import SevenScenesSequence, resample_to_sr3000
    from cinav.datasets.tof_walk import TofWalk
    from cinav.datasets.tum import TUM_INTRINSICS, TumRgbdSequence

    if isinstance(dataset, TofWalk):
        from cinav.tof.reliability import RELIABILITY_THRESHOLD, filter_points

        thr = RELIABILITY_THRESHOLD if reliability == "thesis" else reliability
        idx = np.arange(0, len(dataset), stride)

        def load_tof(i: int) -> np.ndarray:
            f = dataset[int(idx[i])]
            return filter_points(f.amplitude, f.distance, f.x, f.y, f.z, threshold=thr)[1]

        ref = None if dataset.true_poses is None else planar_to_matrices(dataset.true_poses[idx])
        return DepthSequence(
            dataset.folder.name,
            _LazyClouds(len(idx), load_tof),
            True,
            ref,
            planar_to_matrices(dataset.odometry[idx]),
            idx / 25.0,
            idx,
        )
    if isinstance(dataset, SevenScenesSequence | TumRgbdSequence):
        idx = np.arange(0, len(dataset), stride)
        intr = dataset.intrinsics

        def load_depth(i: int) -> np.ndarray:
            depth = dataset[int(idx[i])].depth
            if grid == "sr3000":
                g = resample_to_sr3000(depth, intr)
                return _grid_points(g.distance, g.x, g.y, g.z)
            return _backproject(depth, intr)

        if isinstance(dataset, SevenScenesSequence):
            ref = dataset.poses[idx]
        else:
            ref = _quat_to_matrix(dataset.poses[idx])
        return DepthSequence(
            dataset.folder.name,
            _LazyClouds(len(idx), load_depth),
            False,
            ref,
            None,
            np.asarray(dataset.timestamps)[idx],
            idx,
        )
    if isinstance(dataset, RosbagDepthSequence):
        idx = np.arange(0, len(dataset), stride)
        intr = intrinsics or TUM_INTRINSICS

        def load_bag(i: int) -> np.ndarray:
            d = dataset[int(idx[i])]
            if dataset.kind == "cloud":
                p = np.asarray(d, dtype=np.float64)
                return p[np.isfinite(p).all(axis=1)] * 1000.0
            if grid == "sr3000":
                g = resample_to_sr3000(d, intr)
                return _grid_points(g.distance, g.x, g.y, g.z)
            return _backproject(d, intr)

        odo = None if dataset.odometry is None else planar_to_matrices(dataset.odometry[idx])
        return DepthSequence(
            dataset.path.name,
            _LazyClouds(len(idx), load_bag),
            False,
            None,
            odo,
            dataset.timestamps[idx],
            idx,
        )
    raise DatasetError(
        f"{type(dataset).__name__}: not a depth dataset (expected a ToF walk, 7-Scenes, "
        f"TUM RGB-D or ROS bag)"
    )
