"""The thesis's optical image datasets (appendix D): walks, travels, frames and odometry.

A *travel* (D.2) is one drive of the Pioneer 2 along a walk: a folder holding one image per
stop, ``imagen_####.bmp`` (8-bit grayscale BMP, 628 wide × 242 high: deinterlaced NTSC with
the black rims cropped, table D.1), and ``posiciones.txt`` with the odometry of each image, one
line ``#image x y θ`` (millimetres, millimetres, degrees). A *walk* (D.3) is a folder of travels
``01`` … ``06``. These datasets feed the topological localisation of chapter 2 (sections 2.3–2.5).

The thesis leaves some details open; this module decides them as follows (and documents them
in each function):

* **Frame.** x, y and θ are relative to the robot's start pose: the origin is where it stood,
  the X axis and θ = 0° the direction it faced (figure D.3). We take the frame to be
  right-handed, as figure D.3 suggests: Y points to the robot's left and θ grows
  counter-clockwise, so a right turn decreases θ. θ is stored as accumulated, never wrapped.
* **Numbering.** Files we write are numbered from 1 (``imagen_0001.bmp`` on the first line).
  The reader accepts any contiguous numbering that starts at 0 or 1.
* **posiciones.txt syntax.** Four whitespace-separated fields per line; the image number may
  be written ``7`` or ``#7``. Blank lines and lines starting with ``%`` or ``//`` are comments;
  Windows line ends, a UTF-8 byte-order mark and a missing final newline are tolerated.
  Files we write use single spaces, ``\\n`` line ends and fixed decimals (x and y with 3, θ
  with 4), so that the same input always gives the same bytes.
* **True poses (our addition).** A simulated travel may also carry ``poses_true.txt``, the
  exact poses in the same four-field format, next to the (noisy) odometry of
  ``posiciones.txt``. The thesis's recorded travels had no such file.
* **Images.** A frame must be an 8-bit BMP of 628×242 that Pillow reads as mode ``"L"`` or as
  mode ``"P"`` with an all-gray palette (mapped through the palette). Colour (24-bit RGB,
  16-bit) BMPs are rejected even when their channels happen to be equal: the format is 8-bit
  grayscale, and a colour file in a travel folder is more likely a mistake than a dataset.
"""

from __future__ import annotations

import io
import math
import operator
import os
import re
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from cinav.errors import DatasetError, InputError
from cinav.io.atomic_folder import atomic_folder, write_file_synced
from cinav.io.files import (
    MAX_TEXT_BYTES,
    check_folder,
    check_regular_file,
    open_image,
    read_bytes,
    read_text,
)

__all__ = [
    "FRAME_SHAPE",
    "ODOMETRY_FILE",
    "TRUE_POSES_FILE",
    "OpticalTravel",
    "OpticalWalk",
    "image_file_name",
    "looks_like_travel",
    "looks_like_walk",
    "read_travel",
    "read_walk",
    "write_travel",
]

#: numpy shape (rows, columns) of every frame: 242 high, 628 wide (table D.1).
FRAME_SHAPE: tuple[int, int] = (242, 628)
#: The odometry file of a travel (D.3).
ODOMETRY_FILE = "posiciones.txt"
#: Our addition: exact poses of a simulated travel, same format as :data:`ODOMETRY_FILE`.
TRUE_POSES_FILE = "poses_true.txt"

_EXPECTED_IMAGE = "an 8-bit grayscale BMP of 628×242 pixels (width × height)"
_IMAGE_RE = re.compile(r"imagen_(\d+)\.bmp", re.IGNORECASE | re.ASCII)
_TRAVEL_RE = re.compile(r"\d\d", re.ASCII)
_NUMBER_RE = re.compile(r"#?(\d{1,9})", re.ASCII)  # a walk has far fewer images
_POSE_FIELDS = "'#image x y θ' (image number, x mm, y mm, θ degrees)"
#: Bounds of a pose file's values: a robot's walk spans metres, not 10 km (x, y in mm); the
#: heading may be unwrapped over many turns, but not over a million degrees.
_MAX_POSITION_MM = 1e7
_MAX_ANGLE_DEG = 1e6
#: A 628×242 8-bit BMP with its palette is 153 KB; a travel frame of more is not one.
_MAX_FRAME_BYTES = 16 << 20


def image_file_name(number: int) -> str:
    """The file name of image ``number``: ``imagen_0007.bmp`` (at least four digits).

    Examples
    --------
    >>> image_file_name(7), image_file_name(12345)
    ('imagen_0007.bmp', 'imagen_12345.bmp')
    """
    return f"imagen_{number:04d}.bmp"


class OpticalTravel:
    """One travel of an optical walk (thesis appendix D.2): lazy frames plus odometry.

    Build it with :func:`read_travel`, which checks the files; the constructor only checks that
    the lengths agree. Frames are read from disk only when accessed (``travel[i]``,
    iteration), and each access validates that image (see :func:`read_travel`).

    Parameters
    ----------
    folder : path-like
        The travel folder.
    image_paths : sequence of path-like
        One BMP file per frame, in travel order.
    odometry : array_like, shape (n, 3)
        x mm, y mm, θ degrees per frame (frame described in the module docstring).
    true_poses : array_like, shape (n, 3), optional
        Exact poses of a simulated travel (``poses_true.txt``), else None.
    numbers : array_like of int, shape (n,), optional
        The image numbers of ``posiciones.txt``; default ``1 … n``.

    Attributes
    ----------
    folder : pathlib.Path
    name : str
        The folder's name, e.g. ``"01"``.
    image_paths : tuple of pathlib.Path
    odometry : ndarray of float64, shape (n, 3), read-only
    true_poses : ndarray of float64, shape (n, 3), read-only, or None
    numbers : ndarray of int64, shape (n,), read-only

    Notes
    -----
    ``travel[i]`` accepts negative indices and returns a fresh (242, 628) uint8 array;
    ``travel[a:b:c]`` returns another lazy :class:`OpticalTravel` over those frames (with the
    matching odometry rows), e.g. ``travel[::10]`` for one frame in ten.
    """

    def __init__(
        self,
        folder: str | os.PathLike[str],
        image_paths: Sequence[str | os.PathLike[str]],
        odometry,
        true_poses=None,
        numbers=None,
    ) -> None:
        self.folder = Path(folder)
        self.image_paths = tuple(Path(p) for p in image_paths)
        self.odometry = _read_only(np.asarray(odometry, dtype=np.float64).reshape(-1, 3))
        self.true_poses = (
            None
            if true_poses is None
            else _read_only(np.asarray(true_poses, dtype=np.float64).reshape(-1, 3))
        )
        n = len(self.image_paths)
        if numbers is None:
            numbers = np.arange(1, n + 1)
        self.numbers = _read_only(np.asarray(numbers, dtype=np.int64).reshape(-1))
        lengths = {len(self.odometry), len(self.numbers), n}
        if self.true_poses is not None:
            lengths.add(len(self.true_poses))
        if len(lengths) != 1:
            raise InputError(
                "OpticalTravel: image_paths, odometry, numbers (and true_poses) must have the "
                f"same length, got {n}, {len(self.odometry)}, {len(self.numbers)}"
                + ("" if self.true_poses is None else f", {len(self.true_poses)}")
            )

    @property
    def name(self) -> str:
        return self.folder.name

    def __len__(self) -> int:
        return len(self.image_paths)

    def __getitem__(self, index):
        if isinstance(index, slice):
            return OpticalTravel(
                self.folder,
                self.image_paths[index],
                self.odometry[index],
                None if self.true_poses is None else self.true_poses[index],
                self.numbers[index],
            )
        try:
            i = operator.index(index)
        except TypeError:
            raise TypeError(
                f"travel indices must be integers or slices, not {type(index).__name__}"
            ) from None
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range for a travel of {n} frames")
        return _read_frame(self.image_paths[i])

    def __iter__(self) -> Iterator[np.ndarray]:
        for path in self.image_paths:
            yield _read_frame(path)

    def to_array(self) -> np.ndarray:
        """Read every frame: an (n, 242, 628) uint8 array (n × 152 kB of memory)."""
        out = np.empty((len(self), *FRAME_SHAPE), dtype=np.uint8)
        for k, path in enumerate(self.image_paths):
            out[k] = _read_frame(path)
        return out

    def __repr__(self) -> str:
        extra = ", true_poses" if self.true_poses is not None else ""
        return f"OpticalTravel({str(self.folder)!r}, {len(self)} frames{extra})"


class OpticalWalk:
    """A walk of the thesis (appendix D.3): its travels ``01``, ``02``, … in order.

    Build it with :func:`read_walk`.

    Parameters
    ----------
    folder : path-like
        The walk folder.
    travels : sequence of OpticalTravel

    Attributes
    ----------
    folder : pathlib.Path
    travels : tuple of OpticalTravel

    Notes
    -----
    ``walk[i]`` takes an integer (negative ones too) or a travel folder's name (``walk["02"]``).
    """

    def __init__(self, folder: str | os.PathLike[str], travels: Sequence[OpticalTravel]) -> None:
        self.folder = Path(folder)
        self.travels = tuple(travels)

    @property
    def name(self) -> str:
        return self.folder.name

    @property
    def names(self) -> tuple[str, ...]:
        """The travel folder names, e.g. ``("01", "02", …)``."""
        return tuple(t.name for t in self.travels)

    def __len__(self) -> int:
        return len(self.travels)

    def positions(self, index: int | str, source: str = "best") -> np.ndarray:
        """Positions (n, 2), mm, of a travel's frames for ground truth across travels.

        Parameters
        ----------
        index : int or str
            The travel (as for ``walk[index]``).
        source : {"best", "true", "odometry"}
            ``"true"``: ``poses_true.txt`` (simulated travels); ``"odometry"``:
            ``posiciones.txt``, as the thesis did (2.4: "ground truth = nearest landmark by
            odometry"); ``"best"``: the true poses when the travel has them, else odometry.

        Notes
        -----
        Each travel's poses are in its own start frame. When the walk folder has a
        ``walk.json`` written by :func:`cinav.simulate.optical_walk.simulate_walk`, its
        ``start_pose_in_plan`` puts every travel in the building's common frame; otherwise
        the start frames are taken as one (the thesis's assumption: every travel starts at
        the same place, facing the same way).
        """
        travel = self[index]
        if source not in ("best", "true", "odometry"):
            raise DatasetError(f"positions: source must be best, true or odometry, got {source!r}")
        if source == "true" and travel.true_poses is None:
            raise DatasetError(f"{travel.folder}: no {TRUE_POSES_FILE} (not a simulated travel)")
        use_true = source == "true" or (source == "best" and travel.true_poses is not None)
        poses = travel.true_poses if use_true and travel.true_poses is not None else travel.odometry
        start = self._start_in_plan(travel.name)
        if start is None:
            return np.array(poses[:, :2], dtype=np.float64)
        x0, y0, t0 = start[0], start[1], np.radians(start[2])
        c, s_ = np.cos(t0), np.sin(t0)
        x, y = poses[:, 0], poses[:, 1]
        return np.column_stack([x0 + c * x - s_ * y, y0 + s_ * x + c * y])

    def _start_in_plan(self, name: str) -> list[float] | None:
        meta_path = self.folder / "walk.json"
        if not os.path.lexists(meta_path):
            return None
        import json

        try:
            meta = json.loads(read_text(meta_path, what="a walk's walk.json", max_bytes=1 << 20))
            for t in meta.get("travels", []):
                if t.get("folder") == name and "start_pose_in_plan" in t:
                    return [float(v) for v in t["start_pose_in_plan"]]
        except (ValueError, TypeError, AttributeError) as exc:
            raise DatasetError(f"{meta_path}: not a valid walk.json ({exc})") from None
        return None

    def __getitem__(self, key) -> OpticalTravel:
        if isinstance(key, str):
            for travel in self.travels:
                if travel.name == key:
                    return travel
            raise KeyError(f"{self.folder}: no travel {key!r}; travels: {', '.join(self.names)}")
        return self.travels[key]

    def __iter__(self) -> Iterator[OpticalTravel]:
        return iter(self.travels)

    def __repr__(self) -> str:
        return f"OpticalWalk({str(self.folder)!r}, travels {', '.join(self.names)})"


def write_travel(
    folder: str | os.PathLike[str],
    frames: Iterable[np.ndarray],
    odometry,
    *,
    true_poses=None,
    overwrite: bool = False,
) -> Path:
    """Write one travel in the thesis's format (appendix D.2), atomically.

    Parameters
    ----------
    folder : str or path-like
        The travel folder to create, e.g. ``out/01``. Missing parents are created.
    frames : iterable of ndarray, each (242, 628) uint8
        The images in travel order. Consumed one at a time (a generator is never
        materialised), each written as ``imagen_0001.bmp``, ``imagen_0002.bmp``, …
    odometry : array_like, shape (n, 3)
        x mm, y mm, θ degrees per frame, written to ``posiciones.txt``; origin and θ = 0° at
        the start pose, Y to the left, θ counter-clockwise (module docstring).
    true_poses : array_like, shape (n, 3), optional
        Exact poses of a simulated travel, written to ``poses_true.txt`` (our addition).
    overwrite : bool, default False
        Replace an existing travel folder. Even then a non-empty folder without
        ``posiciones.txt`` is never replaced (protection against a mistyped path).

    Returns
    -------
    pathlib.Path
        ``folder``.

    Raises
    ------
    InputError
        If ``odometry`` or ``true_poses`` is not a finite (n, 3) array, a frame is not a
        (242, 628) uint8 array, or the number of frames differs from ``n``.
    DatasetError
        If ``folder`` exists and ``overwrite`` is False (see also ``overwrite``).

    Notes
    -----
    Everything is written into a hidden temporary folder beside ``folder`` and renamed into
    place at the end, so an error (e.g. raised by the frame generator) leaves neither
    ``folder`` nor a temporary folder behind. Images are 8-bit palette BMPs (Pillow mode
    ``"L"``, a gray ramp palette); pose lines read ``7 1234.500 -12.000 90.0000``: the image
    number, x and y with 3 decimals, θ with 4 (a rounded ``-0`` is written ``0``). The same
    input gives the same bytes.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "01"
    >>> frames = (np.full((242, 628), k, np.uint8) for k in range(2))
    >>> _ = write_travel(out, frames, [[0, 0, 0], [55.5, 0, -1.25]])
    >>> print((out / "posiciones.txt").read_text(), end="")
    1 0.000 0.000 0.0000
    2 55.500 0.000 -1.2500
    >>> int(read_travel(out)[1].max())
    1
    """
    odometry = _check_poses(odometry, "odometry")
    n = len(odometry)
    if true_poses is not None:
        true_poses = _check_poses(true_poses, "true_poses", n)
    numbers = range(1, n + 1)
    pose_files = {ODOMETRY_FILE: _format_poses(numbers, odometry)}
    if true_poses is not None:
        pose_files[TRUE_POSES_FILE] = _format_poses(numbers, true_poses)
    try:
        frame_iter = iter(frames)
    except TypeError:
        raise InputError(
            f"frames must be an iterable of (242, 628) uint8 arrays, got {type(frames).__name__}"
        ) from None

    target = Path(folder)
    with atomic_folder(target, overwrite=overwrite, replaceable=looks_like_travel) as tmp:
        count = 0
        for frame in frame_iter:
            if count == n:
                raise InputError(f"frames: more than {n} frames, but odometry has {n} rows")
            data = _encode_bmp(_check_frame(frame, count))
            write_file_synced(tmp / image_file_name(count + 1), data)
            count += 1
        if count != n:
            raise InputError(f"frames: {count} frames, but odometry has {n} rows")
        for name, text in pose_files.items():
            write_file_synced(tmp / name, text)
    return target


def read_travel(folder: str | os.PathLike[str]) -> OpticalTravel:
    """Open one travel (thesis appendix D.2): check its files now, read its frames lazily.

    Parameters
    ----------
    folder : str or path-like
        A folder with ``posiciones.txt`` and ``imagen_####.bmp`` files (optionally
        ``poses_true.txt``).

    Returns
    -------
    OpticalTravel
        ``len(travel)`` frames; ``travel.odometry`` (n, 3) float64 x mm, y mm, θ degrees;
        ``travel.true_poses`` (n, 3) or None.

    Raises
    ------
    DatasetError
        Naming the file (and line) at fault, if: the folder or ``posiciones.txt`` is missing;
        a line has not exactly 4 fields, a non-integer image number or a non-numeric or
        non-finite value; the numbers do not run ``0, 1, 2, …`` or ``1, 2, 3, …`` without
        gaps; an image listed is missing or an ``imagen_N.bmp`` is not listed (the first such
        file is named); ``poses_true.txt`` has a different count or numbering.

    Notes
    -----
    Up front only text files and the folder listing are read (cheap). Each frame access opens
    that BMP and raises :class:`DatasetError` naming the file, its actual size, bit depth and
    mode and the expected ones, unless it is an 8-bit BMP of 628×242 read by Pillow as mode
    ``"L"`` or as ``"P"`` with an all-gray palette (mapped through the palette). Image names
    are matched case-insensitively and by number, so ``IMAGEN_7.BMP`` is image 7. The pose
    syntax accepted (``N`` or ``#N``, ``%`` and ``//`` comments, blank lines) and the
    coordinate frame are described in the module docstring.
    """
    folder = check_folder(folder, what="an optical travel folder (appendix D.2)")
    odometry_path = folder / ODOMETRY_FILE
    check_regular_file(
        odometry_path,
        what=f"an optical travel (appendix D.2): a folder with {ODOMETRY_FILE} and "
        "imagen_####.bmp files",
    )
    numbers, odometry = _read_pose_file(odometry_path)
    images = _list_images(folder)
    span = f"{ODOMETRY_FILE} lists images {numbers[0]}–{numbers[-1]}"
    paths = []
    for number in numbers:
        path = images.get(number)
        if path is None:
            raise DatasetError(f"{folder / image_file_name(number)}: missing ({span})")
        paths.append(path)
    extra = sorted(set(images) - set(numbers))
    if extra:
        raise DatasetError(
            f"{images[extra[0]]}: image {extra[0]} has no line in {ODOMETRY_FILE} ({span}; "
            f"{len(extra)} unlisted image file{'s' if len(extra) > 1 else ''})"
        )
    true_poses = None
    true_path = folder / TRUE_POSES_FILE
    if os.path.lexists(true_path):  # optional, but a link, folder or FIFO there is an error
        check_regular_file(true_path, what=f"the exact poses {_POSE_FIELDS} (optional)")
        true_numbers, true_poses = _read_pose_file(true_path)
        if len(true_numbers) != len(numbers):
            raise DatasetError(
                f"{true_path}: {len(true_numbers)} poses, but {ODOMETRY_FILE} has {len(numbers)}"
            )
        if true_numbers[0] != numbers[0]:
            raise DatasetError(
                f"{true_path}: numbering starts at {true_numbers[0]}, but {ODOMETRY_FILE}'s "
                f"starts at {numbers[0]}"
            )
    return OpticalTravel(folder, paths, odometry, true_poses, numbers)


def read_walk(folder: str | os.PathLike[str]) -> OpticalWalk:
    """Open a walk (thesis appendix D.3): every two-digit travel folder in it, sorted.

    Parameters
    ----------
    folder : str or path-like
        A folder with travel folders ``01``, ``02``, … (the thesis has six; any number ≥ 1 is
        accepted, gaps included).

    Returns
    -------
    OpticalWalk

    Raises
    ------
    DatasetError
        If ``folder`` is missing or holds no two-digit folder (the message lists what it
        holds), or if a travel is invalid (see :func:`read_travel`).

    Notes
    -----
    Every travel is checked up front as :func:`read_travel` does; frames stay on disk.
    Entries whose names are not exactly two digits are ignored.
    """
    folder = check_folder(folder, what="an optical walk: a folder of travels 01, 02, …")
    try:
        entries = sorted(os.listdir(folder))
    except OSError as exc:
        raise DatasetError(f"{folder}: cannot list the folder ({exc.strerror or exc})") from None
    travel_dirs = [folder / e for e in entries if _TRAVEL_RE.fullmatch(e) and (folder / e).is_dir()]
    if not travel_dirs:
        shown = [e for e in entries if not e.startswith(".")]
        listing = ", ".join(shown[:10]) + (f", … ({len(shown)} entries)" if len(shown) > 10 else "")
        raise DatasetError(
            f"{folder}: no travel folders 01, 02, … (appendix D.3); "
            f"it holds {listing if shown else 'nothing'}"
        )
    return OpticalWalk(folder, [read_travel(d) for d in travel_dirs])


def looks_like_travel(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a folder holding ``posiciones.txt`` (cheap; never raises)."""
    try:
        return (Path(path) / ODOMETRY_FILE).is_file()
    except OSError:
        return False


def looks_like_walk(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` holds at least one two-digit travel folder (cheap; never raises)."""
    try:
        with os.scandir(path) as it:
            return any(
                e.is_dir() and _TRAVEL_RE.fullmatch(e.name) and looks_like_travel(e.path)
                for e in it
            )
    except OSError:
        return False


# --- poses -----------------------------------------------------------------------------------


def _check_poses(poses, name: str, n: int | None = None) -> np.ndarray:
    expected = f"({n}, 3)" if n is not None else "(n, 3) with n ≥ 1"
    try:
        arr = np.asarray(poses, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(
            f"{name} must be an array of shape {expected} (x mm, y mm, θ degrees): {exc}"
        ) from None
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0 or n not in (None, arr.shape[0]):
        raise InputError(
            f"{name} must have shape {expected} (x mm, y mm, θ degrees per frame), "
            f"got shape {arr.shape}"
        )
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise InputError(f"{name} row {int(np.argmax(bad))} is not finite: {arr[bad][0]}")
    return arr


def _fixed(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    if text.startswith("-") and float(text) == 0:
        return text[1:]
    return text


def _format_poses(numbers: Iterable[int], poses: np.ndarray) -> bytes:
    lines = [
        f"{k} {_fixed(x, 3)} {_fixed(y, 3)} {_fixed(t, 4)}\n"
        for k, (x, y, t) in zip(numbers, poses.tolist(), strict=True)
    ]
    return "".join(lines).encode("ascii")


def _read_pose_file(path: Path) -> tuple[list[int], np.ndarray]:
    """Image numbers and (n, 3) poses of a ``posiciones.txt``-style file, validated."""
    text = read_text(path, what=f"a pose file {_POSE_FIELDS}", max_bytes=MAX_TEXT_BYTES)
    numbers: list[int] = []
    linenos: list[int] = []
    poses: list[list[float]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith(("%", "//")):
            continue
        where = f"{path}, line {lineno}"
        fields = stripped.split()
        if len(fields) != 4:
            raise DatasetError(
                f"{where}: expected 4 fields {_POSE_FIELDS}, found {len(fields)}: "
                f"{_shorten(stripped)!r}"
            )
        match = _NUMBER_RE.fullmatch(fields[0])
        if match is None:
            raise DatasetError(
                f"{where}: the image number must be an integer such as 7 or #7, "
                f"got {fields[0]!r} in {_shorten(stripped)!r}"
            )
        values = []
        for label, field in zip(("x", "y", "θ"), fields[1:], strict=True):
            try:
                value = float(field)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise DatasetError(
                    f"{where}: {label} must be a finite number, got {field!r} "
                    f"in {_shorten(stripped)!r}"
                )
            bound = _MAX_ANGLE_DEG if label == "θ" else _MAX_POSITION_MM
            if abs(value) > bound:
                raise DatasetError(
                    f"{where}: {label} = {field} is beyond ±{bound:g} "
                    f"({'degrees' if label == 'θ' else 'mm, 10 km'}) in {_shorten(stripped)!r}"
                )
            values.append(value)
        numbers.append(int(match.group(1)))
        linenos.append(lineno)
        poses.append(values)
    if not numbers:
        raise DatasetError(f"{path}: no poses (the file is empty or holds only comments)")
    first = numbers[0]
    if first not in (0, 1):
        raise DatasetError(
            f"{path}, line {linenos[0]}: image numbering must start at 0 or 1, starts at {first}"
        )
    for k, (number, lineno) in enumerate(zip(numbers, linenos, strict=True)):
        if number != first + k:
            raise DatasetError(
                f"{path}, line {lineno}: image number {number} where {first + k} was expected "
                f"(numbers must run {first}, {first + 1}, {first + 2}, … without gaps)"
            )
    return numbers, np.asarray(poses, dtype=np.float64)


def _shorten(text: str, limit: int = 80) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


# --- images ----------------------------------------------------------------------------------


def _list_images(folder: Path) -> dict[int, Path]:
    images: dict[int, Path] = {}
    try:
        entries = list(os.scandir(folder))
    except OSError as exc:
        raise DatasetError(f"{folder}: cannot list the folder ({exc.strerror or exc})") from None
    for entry in entries:
        match = _IMAGE_RE.fullmatch(entry.name)
        if match is None:
            continue
        # a link loop, a dangling link, a FIFO or a folder named like a frame
        check_regular_file(entry.path, what="an 8-bit BMP frame of the travel")
        number = int(match.group(1))
        if number in images:
            first, second = sorted([images[number].name, entry.name])
            raise DatasetError(f"{folder}: two files for image {number}: {first} and {second}")
        images[number] = Path(entry.path)
    return images


def _check_frame(frame, index: int) -> np.ndarray:
    arr = np.asarray(frame)
    if arr.shape != FRAME_SHAPE or arr.dtype != np.uint8:
        raise InputError(
            f"frames[{index}] must be a (242, 628) uint8 array (8-bit grayscale, 628 wide × "
            f"242 high), got shape {arr.shape} dtype {arr.dtype}"
        )
    return arr


def _encode_bmp(frame: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(frame)).save(buffer, format="BMP")
    return buffer.getvalue()


def _bmp_bits_per_pixel(data: bytes) -> int | None:
    """Bits per pixel from a BMP header (12-byte OS/2 core header or a Windows one)."""
    if len(data) < 30:
        return None
    header_size = int.from_bytes(data[14:18], "little")
    offset = 24 if header_size == 12 else 28
    return int.from_bytes(data[offset : offset + 2], "little")


def _read_frame(path: Path) -> np.ndarray:
    """Read one travel frame, checking that it is an 8-bit grayscale 628×242 BMP."""
    if not path.exists() and not path.is_symlink():
        raise DatasetError(f"{path}: image file missing (it was there when the travel was read)")
    data = read_bytes(path, what=_EXPECTED_IMAGE, max_bytes=_MAX_FRAME_BYTES)
    if data[:2] != b"BM":
        raise DatasetError(
            f"{path}: not a BMP file (no 'BM' signature); expected {_EXPECTED_IMAGE}"
        )
    bits = _bmp_bits_per_pixel(data)
    with open_image(
        io.BytesIO(data), what=_EXPECTED_IMAGE, name=f"{path}: unreadable BMP", formats=["BMP"]
    ) as image:
        mode, size = image.mode, image.size
        palette = image.getpalette() if mode == "P" else None
        if size == (FRAME_SHAPE[1], FRAME_SHAPE[0]) and bits == 8 and mode in ("L", "P"):
            pixels = np.array(image, dtype=np.uint8)
        else:
            pixels = None
    if pixels is None:
        raise DatasetError(
            f"{path}: {size[0]}×{size[1]} pixels, {bits}-bit, Pillow mode {mode!r}; "
            f"expected {_EXPECTED_IMAGE} (mode 'L' or a gray palette 'P')"
        )
    if mode == "P":
        pixels = _through_gray_palette(pixels, palette, path)
    return pixels


def _through_gray_palette(indices: np.ndarray, palette: list[int] | None, path: Path):
    rgb = np.asarray(palette or [], dtype=np.int64).reshape(-1, 3)
    if not (rgb[:, 0] == rgb[:, 1]).all() or not (rgb[:, 1] == rgb[:, 2]).all():
        raise DatasetError(f"{path}: 8-bit BMP with a colour palette; expected {_EXPECTED_IMAGE}")
    if int(indices.max()) >= len(rgb):
        raise DatasetError(
            f"{path}: pixel value {int(indices.max())} beyond its {len(rgb)}-entry palette"
        )
    return rgb[:, 0].astype(np.uint8)[indices]


def _read_only(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr)  # own copy: the caller's array stays writeable and unshared
    arr.flags.writeable = False
    return arr
