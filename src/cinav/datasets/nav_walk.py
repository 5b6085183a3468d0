"""Joint navigation walks: one drive with the ToF camera, the optical camera and odometry.

C.4.2 describes the robot program that, at each key press, "acquire[s] a frame from the 3D
camera and ask[s] the robot for odometry data … and an image from the on-board optical
camera". A *nav walk* folder keeps the three together, each in the thesis's own format:

* ``tof/`` — the SR-3000 frames, an appendix-E.2 ToF walk (:mod:`cinav.datasets.tof_walk`),
  with the odometry in its ``posiciones.txt`` and the exact poses in ``poses_true.txt``;
* ``optical/`` — the EVI-D30 images, an appendix-D.2 travel
  (:mod:`cinav.datasets.optical_walk`), frame ``i`` of it taken with ToF frame ``i``; its
  ``posiciones.txt`` holds the same odometry;
* ``nav_walk.json`` — ``{"format": "cinav-nav-walk", "format_version": 1, ...}``: what
  wrote it (floor, route, seed, the simulator's config) and ``start_pose_in_plan`` (x m,
  y m, θ rad of the first frame on the floor plan), so places can be drawn on the plan.

Poses (``odometry``, ``true_poses``): (n, 3) x mm, y mm, θ degrees in the start frame, as both
formats store them. The reader checks that the two halves have the same frame count and the
same odometry.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cinav.datasets.optical_walk import OpticalTravel, read_travel, write_travel
from cinav.datasets.tof_walk import TofFrame, TofWalk, read_tof_walk, write_tof_walk
from cinav.errors import DatasetError, InputError
from cinav.io.atomic_folder import atomic_folder, write_file_synced
from cinav.io.files import check_folder, read_text
from cinav.tof.mount import Mount

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "META_FILE",
    "NavFrame",
    "NavWalk",
    "check_nav_walk_target",
    "looks_like_nav_walk",
    "read_nav_walk",
    "write_nav_walk",
]

FORMAT = "cinav-nav-walk"
FORMAT_VERSION = 1
META_FILE = "nav_walk.json"
TOF_DIR = "tof"
OPTICAL_DIR = "optical"


@dataclass(frozen=True)
class NavFrame:
    """One frame of a nav walk: the ToF frame, the optical image and the odometry pose."""

    tof: TofFrame
    image: np.ndarray  # (242, 628) uint8
    odometry: np.ndarray  # (3,) x mm, y mm, θ deg


class NavWalk:
    """A nav walk (lazy frames): ``len(walk)``, ``walk[i]`` → :class:`NavFrame`.

    Attributes
    ----------
    folder : pathlib.Path
    tof : TofWalk
    optical : OpticalTravel
    odometry : ndarray (n, 3)
        x mm, y mm, θ degrees per frame, start frame.
    true_poses : ndarray (n, 3) or None
    meta : dict
        ``nav_walk.json``.
    """

    def __init__(self, folder, tof: TofWalk, optical: OpticalTravel, meta: dict[str, Any]):
        self.folder = Path(folder)
        self.tof, self.optical, self.meta = tof, optical, meta
        self.odometry = tof.odometry
        self.true_poses = tof.true_poses
        self._mount: Mount | None = None

    def __len__(self) -> int:
        return len(self.odometry)

    def __getitem__(self, index: int) -> NavFrame:
        return NavFrame(self.tof[index], self.optical[index], self.odometry[index])

    def __iter__(self) -> Iterator[NavFrame]:
        for i in range(len(self)):
            yield self[i]

    @property
    def start_pose_in_plan(self) -> np.ndarray | None:
        """(3,) x m, y m, θ rad of frame 0 on the floor plan, when recorded."""
        p = self.meta.get("start_pose_in_plan")
        return None if p is None else np.asarray(p, dtype=np.float64)

    def cloud(self, i: int) -> np.ndarray:
        """Frame ``i``'s cloud in the robot frame (mm): Algorithm 3.1's filters on the ToF
        frame (:func:`cinav.tof.reliability.filter_points`) and the recorded mount."""
        from cinav.tof.mount import Mount
        from cinav.tof.reliability import filter_points

        if self._mount is None:
            m = self.meta.get("config", {}).get("mount")
            self._mount = Mount.from_dict(m) if isinstance(m, dict) else Mount()
        f = self.tof[i]
        return filter_points(f.amplitude, f.distance, f.x, f.y, f.z, mount=self._mount)[1]

    def image(self, i: int) -> np.ndarray:
        """Frame ``i``'s optical image (242, 628) uint8."""
        return self.optical[i]

    def __repr__(self) -> str:
        return f"NavWalk({str(self.folder)!r}, {len(self)} frames)"


def looks_like_nav_walk(path: str | os.PathLike[str]) -> bool:
    """True if ``path`` is a folder with ``nav_walk.json`` and a ``tof/`` folder; never raises."""
    try:
        p = Path(path)
        return (p / META_FILE).is_file() and (p / TOF_DIR).is_dir()
    except OSError:
        return False


def check_nav_walk_target(folder: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Check that ``folder`` may be written (absent, empty, or a nav walk with ``overwrite``)."""
    p = Path(folder)
    try:
        exists = p.exists() or p.is_symlink()
        if exists:
            if not p.is_dir() or p.is_symlink():
                raise DatasetError(f"{p}: exists and is not a folder; refusing to replace it")
            empty = next(p.iterdir(), None) is None
            if not empty and not overwrite:
                raise DatasetError(f"{p}: already exists; pass overwrite=True to replace it")
            if not empty and not looks_like_nav_walk(p):
                raise DatasetError(
                    f"{p}: exists and is not a nav walk; refusing to replace it even with "
                    "overwrite=True"
                )
    except OSError as exc:
        raise DatasetError(f"{p}: not a usable folder ({exc.strerror or exc})") from None
    return p


def write_nav_walk(
    folder: str | os.PathLike[str],
    *,
    amplitudes,
    distances,
    x,
    y,
    z,
    images,
    odometry,
    true_poses=None,
    clouds_camera: Sequence | None = None,
    clouds_robot: Sequence | None = None,
    meta: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a nav walk folder atomically (``tof/``, ``optical/``, ``nav_walk.json``).

    The ToF stacks and clouds are those of :func:`~cinav.datasets.tof_walk.write_tof_walk`,
    ``images`` the (n, 242, 628) uint8 frames of
    :func:`~cinav.datasets.optical_walk.write_travel`; ``meta`` is merged into the JSON.

    Raises
    ------
    InputError
        If the counts differ or an array is malformed.
    DatasetError
        If the folder exists (without ``overwrite``) or is not a nav walk.
    """
    from cinav.io.atomic import to_jsonable

    n = len(odometry)
    if len(images) != n:
        raise InputError(f"write_nav_walk: {len(images)} images but {n} odometry rows")
    info = {"format": FORMAT, "format_version": FORMAT_VERSION, **(meta or {})}
    text = json.dumps(to_jsonable(info), indent=2, allow_nan=False) + "\n"
    with atomic_folder(folder, overwrite=overwrite, replaceable=looks_like_nav_walk) as tmp:
        write_tof_walk(
            tmp / TOF_DIR, amplitudes=amplitudes, distances=distances, x=x, y=y, z=z,
            odometry=odometry, true_poses=true_poses, clouds_camera=clouds_camera,
            clouds_robot=clouds_robot,
        )  # fmt: skip
        write_travel(tmp / OPTICAL_DIR, iter(images), odometry, true_poses=true_poses)
        write_file_synced(tmp / META_FILE, text.encode("utf-8"))
    return Path(folder)


def read_nav_walk(folder: str | os.PathLike[str]) -> NavWalk:
    """Open a nav walk folder; check that its two halves agree.

    Raises
    ------
    DatasetError
        If ``nav_walk.json`` is missing, not JSON or of another format or version, a half is
        missing or malformed (its reader's message), or the halves' frame counts or odometry
        differ; the message names the file.
    """
    root = check_folder(folder, what="a nav walk folder (tof/, optical/, nav_walk.json)")
    meta_path = root / META_FILE
    try:
        meta = json.loads(read_text(meta_path, what="the nav walk's metadata", max_bytes=1 << 20))
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{meta_path}: not JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise DatasetError(f"{meta_path}: expected a JSON object with format {FORMAT!r}")
    if meta.get("format_version") != FORMAT_VERSION:
        raise DatasetError(
            f"{meta_path}: format_version {meta.get('format_version')!r}, this cinav reads "
            f"{FORMAT_VERSION}"
        )
    tof = read_tof_walk(root / TOF_DIR)
    optical = read_travel(root / OPTICAL_DIR)
    if len(optical) != len(tof):
        raise DatasetError(
            f"{root / OPTICAL_DIR}: {len(optical)} images, but {root / TOF_DIR} has {len(tof)} "
            "ToF frames"
        )
    if not np.allclose(optical.odometry, tof.odometry, atol=1e-2):
        raise DatasetError(
            f"{root / OPTICAL_DIR / 'posiciones.txt'}: odometry differs from "
            f"{root / TOF_DIR / 'posiciones.txt'}"
        )
    return NavWalk(root, tof, optical, meta)
