"""Datasets: one module per file format, a plain-dict registry and :func:`open`.

The data layer of the topological localisation of chapter 2: the thesis's optical walks
(appendix D, :mod:`cinav.datasets.optical_walk`) and public frame-aligned traversals such as
GardensPoint walking (:mod:`cinav.datasets.image_sequence`). Every loader checks the files up
front where that is cheap, reads frames lazily (``len(x)``, ``x[i]``) and raises
:class:`~cinav.errors.DatasetError` naming the file and what was expected.

:data:`FORMATS` maps a format name to ``(detect, load, description)``; :func:`open` tries the
detectors in that order and returns the first match's loader result. The order matters: a walk
folder (travels ``01``, ``02``, … of BMPs) also has several image subfolders, so
``"optical-walk"`` is tried before ``"frame-aligned"``. The ToF formats come before
``"optical-travel"`` (a ToF walk also has a ``posiciones.txt``) and ``"frame-aligned"`` (a TUM
RGB-D folder also has ``rgb/`` and ``depth/`` image subfolders).

Note that :func:`open` shadows the builtin inside this module (as ``tarfile.open`` and
``gzip.open`` do); ``from cinav.datasets import *`` therefore shadows it too.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from cinav.datasets.image_sequence import (
    FrameAlignedTraversals,
    ImageSequence,
    looks_like_frame_aligned,
    read_image_sequence,
    read_traversals,
)
from cinav.datasets.nav_walk import looks_like_nav_walk, read_nav_walk
from cinav.datasets.optical_walk import (
    FRAME_SHAPE,
    OpticalTravel,
    OpticalWalk,
    looks_like_travel,
    looks_like_walk,
    read_travel,
    read_walk,
    write_travel,
)
from cinav.datasets.rosbag import looks_like_rosbag, read_rosbag
from cinav.datasets.sevenscenes import looks_like_sevenscenes, read_sevenscenes
from cinav.datasets.tof_walk import looks_like_tof_walk, read_tof_walk
from cinav.datasets.tum import looks_like_tum_rgbd, read_tum_rgbd
from cinav.errors import DatasetError

__all__ = [
    "FORMATS",
    "FRAME_SHAPE",
    "DatasetFormat",
    "FrameAlignedTraversals",
    "ImageSequence",
    "OpticalTravel",
    "OpticalWalk",
    "detect_format",
    "open",
    "read_image_sequence",
    "read_travel",
    "read_traversals",
    "read_walk",
    "write_travel",
]


class DatasetFormat(NamedTuple):
    """One registry entry: a plain tuple ``(detect, load, description)``."""

    detect: Callable[[Path], bool]
    """``detect(path) -> bool``: cheap, never raises."""
    load: Callable[[Path], Any]
    """``load(path)``: the loader; raises :class:`DatasetError` on bad files."""
    description: str
    """One line for listings and error messages."""


FORMATS: dict[str, DatasetFormat] = {
    "nav-walk": DatasetFormat(
        looks_like_nav_walk,
        read_nav_walk,
        "joint nav walk (C.4.2): nav_walk.json + tof/ (appendix E.2) + optical/ (D.2)",
    ),
    "optical-walk": DatasetFormat(
        looks_like_walk,
        read_walk,
        "thesis walk (appendix D.3): travel folders 01, 02, … each an optical travel",
    ),
    "tof-walk": DatasetFormat(
        looks_like_tof_walk,
        read_tof_walk,
        "thesis ToF walk (appendix E.2): amplitudes/distancias/x/y/z.dat + posiciones.txt",
    ),
    "7scenes": DatasetFormat(
        looks_like_sevenscenes,
        read_sevenscenes,
        "7-Scenes RGB-D: depth/frame-XXXXXX.depth.png (mm) + pose/frame-XXXXXX.pose.txt",
    ),
    "tum-rgbd": DatasetFormat(
        looks_like_tum_rgbd,
        read_tum_rgbd,
        "TUM RGB-D: depth.txt + depth/*.png (value/5000 m) + groundtruth.txt",
    ),
    "rosbag": DatasetFormat(
        looks_like_rosbag,
        read_rosbag,
        "ROS 1 .bag or ROS 2 bag folder: depth Image/PointCloud2 + nav_msgs/Odometry "
        "(needs cinav[ros])",
    ),
    "optical-travel": DatasetFormat(
        looks_like_travel,
        read_travel,
        "thesis travel (appendix D.2): posiciones.txt + imagen_####.bmp (628×242 8-bit gray)",
    ),
    "frame-aligned": DatasetFormat(
        looks_like_frame_aligned,
        read_traversals,
        "two or more subfolders of JPEG/PNG/BMP images, equal counts, i-th frames same place",
    ),
}


def detect_format(path: str | os.PathLike[str]) -> str | None:
    """The name of the first format in :data:`FORMATS` whose detector accepts ``path``, or None.

    Examples
    --------
    >>> import tempfile
    >>> detect_format(tempfile.mkdtemp()) is None
    True
    """
    p = Path(path)
    for name, entry in FORMATS.items():
        try:
            if entry.detect(p):
                return name
        except OSError:  # a name too long, a link loop: no format's folder
            continue
    return None


def open(path: str | os.PathLike[str], *, format: str | None = None):
    """Open a dataset folder with the loader of its format.

    Parameters
    ----------
    path : str or path-like
        A dataset folder.
    format : str, optional
        A key of :data:`FORMATS` to use instead of detecting it.

    Returns
    -------
    OpticalWalk, OpticalTravel or FrameAlignedTraversals
        Whatever the format's loader returns.

    Raises
    ------
    DatasetError
        If ``path`` does not exist, no format recognises it, or ``format`` is unknown (the
        message lists the known formats with their descriptions), or the loader finds the
        files invalid.

    Examples
    --------
    >>> import tempfile
    >>> try:
    ...     open(tempfile.mkdtemp())
    ... except DatasetError as e:
    ...     print("known formats: optical-walk (" in str(e))
    True
    """
    p = Path(path)
    if format is not None:
        if format not in FORMATS:
            raise DatasetError(f"unknown dataset format {format!r}; {_known_formats()}")
        return FORMATS[format].load(p)
    try:
        p.stat()
    except FileNotFoundError:
        raise DatasetError(f"{p}: no such file or folder; {_known_formats()}") from None
    except OSError as exc:
        raise DatasetError(f"{p}: not a usable path ({exc.strerror or exc})") from None
    name = detect_format(p)
    if name is None:
        what = "folder" if p.is_dir() else "file"
        raise DatasetError(f"{p}: not a dataset {what} of a known format; {_known_formats()}")
    return FORMATS[name].load(p)


def _known_formats() -> str:
    return "known formats: " + "; ".join(
        f"{name} ({entry.description})" for name, entry in FORMATS.items()
    )
