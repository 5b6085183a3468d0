"""Frame-aligned traversals: image folders whose i-th frames show the same place.

The public stand-ins for the thesis's corridor walks (chapter 2, appendix D) are place-recognition
sequences such as GardensPoint walking: the same route travelled several times (day/night,
left/right side), stored as one folder of images per traversal, with frame ``i`` of every
traversal taken at the same place. The index is then the place label, which gives the ground
truth of the localisation experiments (sections 2.4–2.5): a query frame ``i`` is correctly
localised at map frame ``j`` when ``|i − j| ≤ tolerance``.

Decisions:

* Images are the files ending in ``.jpg``, ``.jpeg``, ``.png`` or ``.bmp`` (any letter case),
  hidden files (``.name``, e.g. macOS ``._Image000.jpg``) excluded, in natural order
  (``Image2`` before ``Image10``). Frames are aligned by that order; names need not match.
* Frames are read lazily, one file per access, as 8-bit grayscale (Pillow's ITU-R 601-2 luma,
  ``L = 0.299 R + 0.587 G + 0.114 B``, alpha dropped), or as RGB with ``color=True``. 16-bit
  images are reduced to 8 bits by dropping the low byte (``v >> 8``); 32-bit integer and float
  images are rejected. Pixels are taken as stored (EXIF orientation is not applied).
* A parent folder may hold ``gp_pos.csv`` or ``positions.csv``: one comma-separated row of
  numbers per frame (GardensPoint's normalised route positions), exposed as ``positions``.
"""

from __future__ import annotations

import io
import operator
import os
import re
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from cinav.errors import DatasetError, InputError
from cinav.io.files import (
    MAX_IMAGE_PIXELS,
    check_folder,
    check_regular_file,
    open_image,
    read_text,
)

__all__ = [
    "IMAGE_EXTENSIONS",
    "POSITION_FILES",
    "FrameAlignedTraversals",
    "ImageSequence",
    "load_image",
    "looks_like_frame_aligned",
    "natural_key",
    "read_image_sequence",
    "read_traversals",
]

#: File name endings taken as images (compared in lower case).
IMAGE_EXTENSIONS: frozenset[str] = frozenset({".jpg", ".jpeg", ".png", ".bmp"})
#: Per-frame position files looked for in a parent folder, first found wins.
POSITION_FILES: tuple[str, ...] = ("gp_pos.csv", "positions.csv")

_DIGITS = re.compile(r"(\d+)", re.ASCII)
_SIXTEEN_BIT = frozenset({"I;16", "I;16L", "I;16B", "I;16N"})
_EXPECTED = (
    f"an 8- or 16-bit image of at most {MAX_IMAGE_PIXELS} pixels (PNG, JPEG, BMP, PGM, TIFF)"
)


def natural_key(name: str) -> tuple:
    """Sort key that orders digit runs by value: ``Image2`` < ``Image10``, case-insensitive.

    Examples
    --------
    >>> sorted(["Image10.jpg", "image1.jpg", "Image2.jpg"], key=natural_key)
    ['image1.jpg', 'Image2.jpg', 'Image10.jpg']
    """
    parts = _DIGITS.split(name)
    # re.split with a group alternates text, digits, text, …: same types at the same positions.
    return (
        tuple(int(p) if k % 2 else p.lower() for k, p in enumerate(parts)),
        name,
    )


class ImageSequence:
    """One traversal: a lazy sequence of image files.

    Build it with :func:`read_image_sequence` or :func:`read_traversals`.

    Parameters
    ----------
    paths : sequence of path-like
        The image files in frame order.
    name : str, optional
        Default: the parent folder's name of the first file.
    folder : path-like, optional
        Default: the parent folder of the first file.
    color : bool, default False
        Return (h, w, 3) RGB frames instead of (h, w) grayscale ones.

    Attributes
    ----------
    paths : tuple of pathlib.Path
    name : str
    folder : pathlib.Path
    color : bool

    Notes
    -----
    ``seq[i]`` (negative indices too) reads file ``i`` and returns a fresh uint8 array;
    ``seq[a:b:c]`` is another lazy :class:`ImageSequence`. Frames of one sequence may differ
    in size; nothing forces them equal except :meth:`to_array`.
    """

    def __init__(
        self,
        paths: Sequence[str | os.PathLike[str]],
        *,
        name: str | None = None,
        folder: str | os.PathLike[str] | None = None,
        color: bool = False,
    ) -> None:
        self.paths = tuple(Path(p) for p in paths)
        if folder is None:
            folder = self.paths[0].parent if self.paths else Path()
        self.folder = Path(folder)
        self.name = self.folder.name if name is None else str(name)
        self.color = bool(color)

    def __len__(self) -> int:
        return len(self.paths)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return ImageSequence(
                self.paths[index], name=self.name, folder=self.folder, color=self.color
            )
        try:
            i = operator.index(index)
        except TypeError:
            raise TypeError(
                f"frame indices must be integers or slices, not {type(index).__name__}"
            ) from None
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range for {self.name!r} of {n} frames")
        return load_image(self.paths[i], color=self.color)

    def __iter__(self) -> Iterator[np.ndarray]:
        for path in self.paths:
            yield load_image(path, color=self.color)

    @property
    def frame_shape(self) -> tuple[int, ...]:
        """Shape of the first frame, ``(h, w)`` or ``(h, w, 3)``, from its header only."""
        if not self.paths:
            raise DatasetError(f"{self.folder}: the sequence {self.name!r} has no frames")
        path = self.paths[0]
        with open_image(path, what=_EXPECTED) as image:
            width, height = image.size
        return (height, width, 3) if self.color else (height, width)

    def to_array(self) -> np.ndarray:
        """Read every frame into one (n, h, w[, 3]) uint8 array.

        Raises
        ------
        DatasetError
            If the frames do not all have the same size (naming the first that differs).
        """
        frames: list[np.ndarray] = []
        for path in self.paths:
            frame = load_image(path, color=self.color)
            if frames and frame.shape != frames[0].shape:
                raise DatasetError(
                    f"{path}: shape {frame.shape}, but {self.paths[0].name} has "
                    f"{frames[0].shape}; to_array needs frames of one size"
                )
            frames.append(frame)
        return np.stack(frames)

    def __repr__(self) -> str:
        return f"ImageSequence({self.name!r}, {len(self)} frames, folder={str(self.folder)!r})"


class FrameAlignedTraversals:
    """Several traversals of one route whose i-th frames show the same place.

    Build it with :func:`read_traversals`.

    Parameters
    ----------
    sequences : sequence of ImageSequence
        All of the same length, with distinct names.
    folder : path-like, optional
        The parent folder they were found in, if any.
    positions : array_like, shape (n_frames, k), optional
        A position per frame (e.g. GardensPoint's normalised route coordinates).

    Attributes
    ----------
    sequences : tuple of ImageSequence
    names : tuple of str
    folder : pathlib.Path or None
    positions : ndarray of float64, shape (n_frames, k), read-only, or None

    Notes
    -----
    ``len()`` is the number of traversals; ``trav["day_left"]`` or ``trav[0]`` gives one
    :class:`ImageSequence`; iteration yields the sequences. The ground truth is the frame index:
    frame ``i`` of any traversal and frame ``j`` of any other show the same place when
    ``|i − j| ≤ tolerance`` (:meth:`ground_truth`). It is symmetric and the same for every
    pair of traversals.
    """

    def __init__(
        self,
        sequences: Sequence[ImageSequence],
        *,
        folder: str | os.PathLike[str] | None = None,
        positions=None,
    ) -> None:
        self.sequences = tuple(sequences)
        self.names = tuple(s.name for s in self.sequences)
        if len(set(self.names)) != len(self.names):
            raise InputError(f"traversal names must be distinct, got {list(self.names)}")
        lengths = {len(s) for s in self.sequences}
        if len(lengths) > 1:
            raise InputError("all traversals must have the same number of frames")
        self.folder = None if folder is None else Path(folder)
        if positions is not None:
            positions = np.array(positions, dtype=np.float64)
            if positions.ndim == 1:
                positions = positions[:, None]
            if positions.ndim != 2 or len(positions) != self.n_frames:
                raise InputError(
                    f"positions must have one row per frame, shape ({self.n_frames}, k), "
                    f"got {positions.shape}"
                )
            positions.flags.writeable = False
        self.positions = positions

    @property
    def n_frames(self) -> int:
        """Frames per traversal."""
        return len(self.sequences[0]) if self.sequences else 0

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, key) -> ImageSequence:
        if isinstance(key, str):
            try:
                return self.sequences[self.names.index(key)]
            except ValueError:
                raise KeyError(
                    f"no traversal {key!r}; traversals: {', '.join(self.names)}"
                ) from None
        return self.sequences[key]

    def __iter__(self) -> Iterator[ImageSequence]:
        return iter(self.sequences)

    def __contains__(self, name) -> bool:
        return name in self.names

    def ground_truth(self, query_index, map_index=None, tolerance: int = 0):
        """The ground truth of frame-aligned traversals: same index within ``tolerance``.

        Parameters
        ----------
        query_index : int or array_like of int
            Frame index in the query traversal, ``0 ≤ i < n_frames``.
        map_index : int or array_like of int, optional
            Frame index in the map traversal. If given, the answer is whether the two show
            the same place (broadcasting ``query_index`` against it).
        tolerance : int, default 0
            How many frames apart still count as the same place (e.g. 2; VPR benchmarks
            often use a soft band of up to 8).

        Returns
        -------
        ndarray of intp, or bool, or ndarray of bool
            Without ``map_index`` (``query_index`` must then be one integer): the sorted map
            indices ``j`` with ``|i − j| ≤ tolerance``, clipped to ``[0, n_frames)``. With
            ``map_index``: ``|i − j| ≤ tolerance``, a bool for two integers, else an array.

        Raises
        ------
        InputError
            If an index is out of range or not an integer, or ``tolerance`` is negative.

        Examples
        --------
        With 10 frames per traversal (``trav`` from :func:`read_traversals`):
        ``trav.ground_truth(0, tolerance=2)`` → ``array([0, 1, 2])``;
        ``trav.ground_truth(5, 7, tolerance=2)`` → ``True``.
        """
        tolerance = _check_tolerance(tolerance)
        q = self._check_index(query_index, "query_index")
        if map_index is None:
            if q.ndim != 0:
                raise InputError(
                    "query_index must be one integer when map_index is not given, "
                    f"got shape {q.shape}"
                )
            i = int(q)
            return np.arange(max(0, i - tolerance), min(self.n_frames, i + tolerance + 1))
        m = self._check_index(map_index, "map_index")
        match = np.abs(q - m) <= tolerance
        return bool(match) if match.ndim == 0 else match

    def is_match(self, query_index: int, map_index: int, tolerance: int = 0) -> bool:
        """Whether query frame ``query_index`` and map frame ``map_index`` show the same place.

        The same rule as :meth:`ground_truth`: ``|query_index − map_index| ≤ tolerance``.
        """
        answer = self.ground_truth(query_index, map_index, tolerance)
        if not isinstance(answer, bool):
            raise InputError("is_match takes two integers; use ground_truth for arrays")
        return answer

    def ground_truth_matrix(self, tolerance: int = 0) -> np.ndarray:
        """The (n_frames, n_frames) bool matrix ``|i − j| ≤ tolerance`` (a band).

        Row ``i`` is query frame ``i``, column ``j`` map frame ``j``; for precision–recall
        evaluation of a full query × map similarity matrix.
        """
        tolerance = _check_tolerance(tolerance)
        idx = np.arange(self.n_frames)
        return np.abs(idx[:, None] - idx[None, :]) <= tolerance

    def _check_index(self, index, name: str) -> np.ndarray:
        arr = np.asarray(index)
        if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
            raise InputError(f"{name} must be an integer frame index, got {index!r}")
        if arr.size and (arr.min() < 0 or arr.max() >= self.n_frames):
            raise InputError(
                f"{name} must lie in [0, {self.n_frames}) (frames per traversal), got {index!r}"
            )
        return arr.astype(np.intp)

    def __repr__(self) -> str:
        return (
            f"FrameAlignedTraversals({', '.join(self.names)}; {self.n_frames} frames each"
            + ("" if self.folder is None else f"; folder={str(self.folder)!r}")
            + ")"
        )


def load_image(path: str | os.PathLike[str], *, color: bool = False) -> np.ndarray:
    """Read one image file as uint8: (h, w) grayscale, or (h, w, 3) RGB with ``color=True``.

    Raises
    ------
    DatasetError
        Naming the file, if it is missing, unreadable, or a 32-bit integer or float image.
    """
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise DatasetError(f"{path}: image file missing")
    with open_image(path, what=_EXPECTED) as image:
        mode = image.mode
        if mode in _SIXTEEN_BIT:
            gray = (np.array(image, dtype=np.uint16) >> 8).astype(np.uint8)
            return np.repeat(gray[..., None], 3, axis=2) if color else gray
        if mode in ("I", "F"):
            kind = "32-bit integer" if mode == "I" else "floating-point"
            raise DatasetError(
                f"{path}: {kind} image (Pillow mode {mode!r}); expected 8- or 16-bit pixels"
            )
        return np.array(image.convert("RGB" if color else "L"), dtype=np.uint8)


def read_image_sequence(
    folder: str | os.PathLike[str], *, name: str | None = None, color: bool = False
) -> ImageSequence:
    """Open a folder of images as one lazy :class:`ImageSequence`, in natural order.

    Parameters
    ----------
    folder : str or path-like
    name : str, optional
        Default: the folder's name.
    color : bool, default False
        Frames as (h, w, 3) RGB instead of (h, w) grayscale.

    Raises
    ------
    DatasetError
        If ``folder`` is missing or holds no image (JPEG/PNG/BMP) file.
    """
    folder = check_folder(folder, what="a folder of images")
    paths = _image_files(folder)
    if not paths:
        raise DatasetError(
            f"{folder}: no images (files ending in {', '.join(sorted(IMAGE_EXTENSIONS))})"
        )
    return ImageSequence(paths, name=name, folder=folder, color=color)


def read_traversals(
    folders_or_parent: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
    *,
    names: Sequence[str] | None = None,
    color: bool = False,
) -> FrameAlignedTraversals:
    """Open two or more frame-aligned traversals (folders of images, one per traversal).

    Parameters
    ----------
    folders_or_parent : str, path-like, or iterable of them
        Either a parent folder, whose subfolders holding at least one image are the
        traversals (in natural order of their names; other subfolders are ignored), or the
        traversal folders themselves.
    names : sequence of str, optional
        The traversals' names. With a parent folder: which subfolders to take, in this order
        (default: all). With a list of folders: a name for each (default: the folder names,
        which must then be distinct).
    color : bool, default False
        Frames as (h, w, 3) RGB instead of (h, w) grayscale.

    Returns
    -------
    FrameAlignedTraversals
        ``positions`` is filled from a parent's ``gp_pos.csv`` / ``positions.csv`` if present.

    Raises
    ------
    DatasetError
        If a folder is missing or has no images, fewer than two traversals are found, the
        traversals hold different numbers of images (each folder and its count is named), a
        name in ``names`` is no image subfolder of the parent, or a positions file does not
        have one numeric row per frame.
    InputError
        If ``names`` has the wrong length or repeats a name.

    Examples
    --------
    ``read_traversals("gardens_point_walking")`` → traversals ``day_left``, ``day_right``,
    ``night_right`` of 200 frames each; ``read_traversals(["a/day", "b/night"])`` → two.
    """
    parent: Path | None = None
    if isinstance(folders_or_parent, (str, os.PathLike)):
        parent = Path(folders_or_parent)
        if not parent.is_dir():
            what = "is not a folder" if parent.exists() else "no such folder"
            raise DatasetError(f"{parent}: {what}")
        available = {d.name: d for d in _image_subfolders(parent)}
        if names is None:
            labels = list(available)
        else:
            labels = _check_names(names)
            for label in labels:
                if label not in available:
                    raise DatasetError(
                        f"{parent}: no subfolder of images named {label!r}; image subfolders: "
                        f"{', '.join(available) or 'none'}"
                    )
        folders = [available[label] for label in labels]
        if len(folders) < 2:
            raise DatasetError(
                f"{parent}: frame-aligned traversals need at least 2 subfolders of images, "
                f"found {len(folders)}{': ' + ', '.join(labels) if labels else ''}"
            )
    else:
        folders = [Path(f) for f in folders_or_parent]
        if len(folders) < 2:
            raise InputError(f"read_traversals needs at least 2 folders, got {len(folders)}")
        if names is None:
            labels = [f.name for f in folders]
            if len(set(labels)) != len(labels):
                raise InputError(
                    f"folder names repeat ({', '.join(labels)}); pass names= to tell them apart"
                )
        else:
            labels = _check_names(names)
            if len(labels) != len(folders):
                raise InputError(f"names has {len(labels)} entries for {len(folders)} folders")
    sequences = [
        read_image_sequence(f, name=label, color=color)
        for f, label in zip(folders, labels, strict=True)
    ]
    counts = [len(s) for s in sequences]
    if len(set(counts)) > 1:
        listing = "; ".join(f"{s.folder}: {len(s)}" for s in sequences)
        raise DatasetError(
            f"frame-aligned traversals must hold the same number of images, got {listing}"
        )
    positions = None if parent is None else _read_positions(parent, counts[0])
    return FrameAlignedTraversals(sequences, folder=parent, positions=positions)


def looks_like_frame_aligned(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` has at least two subfolders holding images (cheap; never raises).

    Image counts are not compared here, so that :func:`read_traversals` can report a
    mismatch by folder and count rather than the folder going unrecognised.
    """
    try:
        found = 0
        with os.scandir(path) as it:
            for entry in it:
                if entry.is_dir() and not entry.name.startswith(".") and _has_image(entry.path):
                    found += 1
                    if found == 2:
                        return True
    except OSError:
        return False
    return False


def _is_image_name(name: str) -> bool:
    return not name.startswith(".") and os.path.splitext(name)[1].lower() in IMAGE_EXTENSIONS


def _image_files(folder: Path) -> list[Path]:
    """The image files of ``folder`` (subfolders named like images are skipped).

    Any other entry named like an image that is not a regular file (a link loop, a dangling
    link, a FIFO) is an error naming it, not a frame silently dropped.
    """
    try:
        with os.scandir(folder) as it:
            names = [e.name for e in it if _is_image_name(e.name) and not _is_folder(e)]
    except OSError as exc:
        raise DatasetError(f"{folder}: cannot list the folder ({exc.strerror or exc})") from None
    for n in names:
        check_regular_file(folder / n, what="an image file (JPEG, PNG or BMP)")
    return [folder / n for n in sorted(names, key=natural_key)]


def _is_folder(entry: os.DirEntry) -> bool:
    try:
        return entry.is_dir()
    except OSError:  # a link loop: not a folder (check_regular_file names it)
        return False


def _has_image(folder: str | os.PathLike[str]) -> bool:
    with os.scandir(folder) as it:
        return any(_is_image_name(e.name) and e.is_file() for e in it)


def _image_subfolders(parent: Path) -> list[Path]:
    with os.scandir(parent) as it:
        names = [
            e.name for e in it if e.is_dir() and not e.name.startswith(".") and _has_image(e.path)
        ]
    return [parent / n for n in sorted(names, key=natural_key)]


def _check_names(names: Sequence[str]) -> list[str]:
    if isinstance(names, str):
        raise InputError(f"names must be a sequence of strings, got the string {names!r}")
    labels = [str(n) for n in names]
    if len(set(labels)) != len(labels):
        raise InputError(f"names must be distinct, got {labels}")
    return labels


def _read_positions(parent: Path, n_frames: int) -> np.ndarray | None:
    for file_name in POSITION_FILES:
        path = parent / file_name
        if path.is_file():
            break
    else:
        return None
    expected = "one row of comma-separated numbers per frame"
    text = read_text(path, what=expected)
    try:
        positions = np.loadtxt(io.StringIO(text), delimiter=",", ndmin=2, dtype=np.float64)
    except ValueError as exc:
        raise DatasetError(f"{path}: expected {expected} ({exc})") from None
    if not np.isfinite(positions).all():
        row = int(np.flatnonzero(~np.isfinite(positions).all(axis=1))[0]) + 1
        raise DatasetError(f"{path}: row {row} holds NaN or infinity; expected finite numbers")
    if len(positions) != n_frames:
        raise DatasetError(
            f"{path}: {len(positions)} rows, but the traversals have {n_frames} frames each"
        )
    return positions


def _check_tolerance(tolerance) -> int:
    try:
        value = operator.index(tolerance)
    except TypeError:
        raise InputError(
            f"tolerance must be an integer number of frames, got {tolerance!r}"
        ) from None
    if value < 0:
        raise InputError(f"tolerance must be ≥ 0 frames, got {value}")
    return value
