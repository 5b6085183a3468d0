"""The thesis's 3D time-of-flight walks (appendix E.2): SR-3000 frames plus odometry.

A *ToF walk* is one drive of the Pioneer with the Swissranger SR-3000 (chapter 3, Algorithm 3.1)
stored as a folder holding:

* ``amplitudes.dat`` — n amplitude images, 144×176 ``uint16`` each;
* ``distancias.dat`` — n distance images, 144×176 ``uint16`` each (millimetres);
* ``x.dat``, ``y.dat``, ``z.dat`` — n coordinate images, 144×176 ``int16`` each (millimetres,
  raw camera orientation, i.e. rotated 90° clockwise, appendix E.2 note);
* ``posiciones.txt`` — odometry, one line ``x y θ`` per frame (mm, mm, degrees);
* ``secuencia.mat`` — the same data for Matlab (cells ``imagenesAmp``, ``imagenesDist``,
  ``imagenesX/Y/Z``, matrix ``posiciones`` n×3, cells ``secuenciaPuntos`` and
  ``secuenciaPuntosRobot`` of filtered k×3 clouds in camera and robot frames);
* ``poses_true.txt`` — our addition for simulated walks: exact poses, same format as
  ``posiciones.txt``.

The thesis does not state byte or matrix order. This module decides:

* **Byte order:** little-endian (``<u2`` / ``<i2``), the PC order of the recording laptop.
* **Matrix order:** each frame is a 144-row × 176-column matrix stored row-major (C order:
  row 0's 176 values, then row 1's, …); frames follow each other with no header or padding.
  A file of n frames therefore has exactly ``144·176·2·n`` bytes, which the reader checks.
* **posiciones.txt:** three whitespace-separated numbers per line; blank lines and lines
  starting with ``#``, ``%`` or ``//`` are comments. Files we write use single spaces, ``\\n``
  line ends and fixed decimals (x, y with 3, θ with 4).
* **secuencia.mat** is optional on reading (it is loaded only by :meth:`TofWalk.mat`); the
  ``.dat`` files and ``posiciones.txt`` are required.
"""

from __future__ import annotations

import operator
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cinav.datasets.optical_walk import ODOMETRY_FILE, TRUE_POSES_FILE
from cinav.errors import DatasetError, InputError
from cinav.io.atomic_folder import atomic_folder, write_file_synced
from cinav.io.files import check_folder, check_regular_file
from cinav.io.text import read_numeric_rows

__all__ = [
    "AMPLITUDE_FILE",
    "DISTANCE_FILE",
    "MAT_FILE",
    "ODOMETRY_FILE",
    "TOF_SHAPE",
    "TRUE_POSES_FILE",
    "TofFrame",
    "TofWalk",
    "looks_like_tof_walk",
    "read_tof_walk",
    "write_tof_walk",
]

#: numpy shape (rows, columns) of one SR-3000 frame: 144 high, 176 wide.
TOF_SHAPE: tuple[int, int] = (144, 176)
AMPLITUDE_FILE = "amplitudes.dat"
DISTANCE_FILE = "distancias.dat"
MAT_FILE = "secuencia.mat"

# file name -> (attribute, on-disk dtype); little-endian, see the module docstring.
_DAT_FILES: dict[str, tuple[str, str]] = {
    AMPLITUDE_FILE: ("amplitudes", "<u2"),
    DISTANCE_FILE: ("distances", "<u2"),
    "x.dat": ("x", "<i2"),
    "y.dat": ("y", "<i2"),
    "z.dat": ("z", "<i2"),
}
_FRAME_BYTES = TOF_SHAPE[0] * TOF_SHAPE[1] * 2


@dataclass(frozen=True)
class TofFrame:
    """One SR-3000 frame of a ToF walk: five (144, 176) images (views of the memmaps)."""

    amplitude: np.ndarray
    """uint16 amplitude image."""
    distance: np.ndarray
    """uint16 distance image, mm."""
    x: np.ndarray
    """int16 X coordinate, mm, raw (rotated) camera orientation."""
    y: np.ndarray
    """int16 Y coordinate, mm."""
    z: np.ndarray
    """int16 Z coordinate, mm."""


class TofWalk:
    """A ToF walk (appendix E.2) with lazy, memory-mapped frames.

    Build it with :func:`read_tof_walk`, which checks the file sizes.

    Attributes
    ----------
    folder : pathlib.Path
    amplitudes, distances : numpy.memmap of uint16, shape (n, 144, 176), read-only
    x, y, z : numpy.memmap of int16, shape (n, 144, 176), read-only
    odometry : ndarray of float64, shape (n, 3)
        x mm, y mm, θ degrees per frame (``posiciones.txt``).
    true_poses : ndarray of float64, shape (n, 3), or None
        ``poses_true.txt`` when present.

    Notes
    -----
    ``walk[i]`` returns a :class:`TofFrame` of views into the memmaps (no copy).
    """

    def __init__(self, folder, arrays: dict[str, np.ndarray], odometry, true_poses=None):
        self.folder = Path(folder)
        self.amplitudes = arrays["amplitudes"]
        self.distances = arrays["distances"]
        self.x = arrays["x"]
        self.y = arrays["y"]
        self.z = arrays["z"]
        self.odometry = np.asarray(odometry, dtype=np.float64).reshape(-1, 3)
        self.true_poses = (
            None if true_poses is None else np.asarray(true_poses, np.float64).reshape(-1, 3)
        )

    def __len__(self) -> int:
        return len(self.odometry)

    def __getitem__(self, index) -> TofFrame:
        try:
            i = operator.index(index)
        except TypeError:
            raise TypeError(
                f"ToF walk indices must be integers, not {type(index).__name__}"
            ) from None
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range for a ToF walk of {n} frames")
        return TofFrame(self.amplitudes[i], self.distances[i], self.x[i], self.y[i], self.z[i])

    def __iter__(self) -> Iterator[TofFrame]:
        for i in range(len(self)):
            yield self[i]

    def mat(self) -> dict:
        """Load ``secuencia.mat`` (scipy.io.loadmat); raises DatasetError if absent or bad."""
        import scipy.io

        path = check_regular_file(self.folder / MAT_FILE, what="secuencia.mat of appendix E.2")
        try:
            return scipy.io.loadmat(path)
        except Exception as exc:  # scipy raises ValueError, OSError, MatReadError, …
            raise DatasetError(f"{path}: not a readable Matlab .mat file ({exc})") from exc

    def __repr__(self) -> str:
        extra = ", true_poses" if self.true_poses is not None else ""
        return f"TofWalk({str(self.folder)!r}, {len(self)} frames{extra})"


def write_tof_walk(
    folder: str | os.PathLike[str],
    *,
    amplitudes,
    distances,
    x,
    y,
    z,
    odometry,
    true_poses=None,
    clouds_camera: Sequence | None = None,
    clouds_robot: Sequence | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a ToF walk folder (appendix E.2) atomically; return its path.

    Parameters
    ----------
    folder : path-like
        The walk folder to create.
    amplitudes, distances : array_like of uint16, shape (n, 144, 176)
        Amplitude and distance (mm) images.
    x, y, z : array_like of int16, shape (n, 144, 176)
        Coordinates in mm, raw camera orientation.
    odometry : array_like, shape (n, 3)
        x mm, y mm, θ degrees per frame.
    true_poses : array_like, shape (n, 3), optional
        Exact poses, written to ``poses_true.txt``.
    clouds_camera, clouds_robot : sequence of array_like (k_i, 3), optional
        Filtered clouds per frame (``secuenciaPuntos``, ``secuenciaPuntosRobot``); empty
        cells when not given.
    overwrite : bool, default False
        Replace an existing ToF walk folder.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InputError
        If a shape, dtype range or count is wrong.
    DatasetError
        If the folder exists (without ``overwrite``) or cannot be written.
    """
    images = {
        "amplitudes": _check_images(amplitudes, "amplitudes", np.uint16),
        "distances": _check_images(distances, "distances", np.uint16),
        "x": _check_images(x, "x", np.int16),
        "y": _check_images(y, "y", np.int16),
        "z": _check_images(z, "z", np.int16),
    }
    counts = {k: len(v) for k, v in images.items()}
    n = counts["amplitudes"]
    if len(set(counts.values())) != 1:
        raise InputError(f"write_tof_walk: image stacks must have equal frame counts, got {counts}")
    odo = _check_poses(odometry, "odometry", n)
    truth = None if true_poses is None else _check_poses(true_poses, "true_poses", n)
    cam = _check_clouds(clouds_camera, "clouds_camera", n)
    rob = _check_clouds(clouds_robot, "clouds_robot", n)

    target = Path(folder)
    with atomic_folder(target, overwrite=overwrite, replaceable=looks_like_tof_walk) as tmp:
        for name, (attr, dtype) in _DAT_FILES.items():
            # the checked stacks are C-contiguous native little-endian: written as they lie
            _write_buffers(tmp / name, [np.ascontiguousarray(images[attr], dtype=dtype)])
        write_file_synced(tmp / ODOMETRY_FILE, _format_poses(odo))
        if truth is not None:
            write_file_synced(tmp / TRUE_POSES_FILE, _format_poses(truth))
        variables: list[tuple[str, np.ndarray | bytes]] = [
            (_MAT_IMAGE_CELLS[attr], images[attr]) for attr in _MAT_IMAGE_CELLS
        ]
        variables += [
            ("posiciones", _mat_element("posiciones", odo)),
            ("secuenciaPuntos", _mat_element("secuenciaPuntos", _cell(cam))),
            ("secuenciaPuntosRobot", _mat_element("secuenciaPuntosRobot", _cell(rob))),
        ]
        _write_mat(tmp / MAT_FILE, variables)
    return target


#: zlib level and strategy of secuencia.mat's compressed elements. The frames are sensor noise
#: in their low bits, so string matching finds little: on a room-126 walk (CPU time, the raw
#: 16-bit cells) level 6, scipy's, takes 14.0 ms a frame for 70.6 % of the size, level 1
#: 7.5 ms for 71.1 %, Huffman coding alone 5.1 ms for 77.8 %. The writer is the larger half
#: of a simulated walk's time, so Huffman alone it is.
MAT_COMPRESSION_LEVEL = 1
MAT_COMPRESSION_STRATEGY = 2  # zlib.Z_HUFFMAN_ONLY
#: bytes of each independently deflated piece of one compressed element (see _deflate)
_DEFLATE_CHUNK = 4 * 2**20

# variable of secuencia.mat -> the image stack it holds, in the order they are written
_MAT_IMAGE_CELLS = {
    "amplitudes": "imagenesAmp",
    "distances": "imagenesDist",
    "x": "imagenesX",
    "y": "imagenesY",
    "z": "imagenesZ",
}
# MAT-5 data types (mi*) and array classes (mx*), MATLAB's "MAT-File Format", table 1-1 / 1-3
_MI_INT8, _MI_INT16, _MI_UINT16, _MI_INT32, _MI_UINT32 = 1, 3, 4, 5, 6
_MI_MATRIX, _MI_COMPRESSED = 14, 15
_MX_CELL, _MX_INT16, _MX_UINT16 = 1, 10, 11


def _cell(seq: Sequence[np.ndarray]) -> np.ndarray:
    out = np.empty((len(seq),), dtype=object)
    for k, item in enumerate(seq):
        out[k] = item
    return out.reshape(-1, 1)


def _mat_element(name: str, value: np.ndarray) -> bytes:
    """One top-level variable as scipy's MAT-5 writer lays it out, uncompressed."""
    from io import BytesIO

    from scipy.io.matlab._mio5 import MatFile5Writer, VarWriter5

    stream = BytesIO()
    writer = VarWriter5(MatFile5Writer(stream))
    writer.write_top(value, name.encode("latin1"), False)
    return stream.getvalue()


def _tag(mdtype: int, nbytes: int) -> np.ndarray:
    return np.array([mdtype, nbytes], dtype="<u4")


def _image_cell(name: str, stack: np.ndarray) -> np.ndarray:
    """An n×1 cell of 144×176 int16/uint16 matrices, byte for byte as scipy writes it.

    Built in one pass: the per-frame headers are the same for every frame, so the element is
    an (n, header + data) byte array whose data columns take the frames in MATLAB's
    column-major order.
    """
    n, rows, cols = stack.shape
    signed = stack.dtype == np.int16
    mi, mx = (_MI_INT16, _MX_INT16) if signed else (_MI_UINT16, _MX_UINT16)
    data_bytes = rows * cols * 2
    frame_header = np.concatenate(
        [
            _tag(_MI_MATRIX, 16 + 16 + 8 + 8 + data_bytes + (-data_bytes % 8)),
            _tag(_MI_UINT32, 8),
            np.array([mx, 0], "<u4"),
            _tag(_MI_INT32, 8),
            np.array([rows, cols], "<u4"),
            _tag(_MI_INT8, 0),  # empty name
            _tag(mi, data_bytes),
        ]
    ).view(np.uint8)
    per_frame = len(frame_header) + data_bytes + (-data_bytes % 8)
    encoded = name.encode("latin1")
    if len(encoded) <= 4:  # pragma: no cover - the cell names are longer
        raise ValueError("small-element names are not written by _image_cell")
    name_field = np.zeros(8 + len(encoded) + (-len(encoded) % 8), np.uint8)
    name_field[:8] = _tag(_MI_INT8, len(encoded)).view(np.uint8)
    name_field[8 : 8 + len(encoded)] = np.frombuffer(encoded, np.uint8)
    head = np.concatenate(
        [
            _tag(_MI_UINT32, 8).view(np.uint8),
            np.array([_MX_CELL, 0], "<u4").view(np.uint8),
            _tag(_MI_INT32, 8).view(np.uint8),
            np.array([n, 1], "<i4").view(np.uint8),
            name_field,
        ]
    )
    out = np.zeros(8 + len(head) + n * per_frame, np.uint8)
    out[:8] = _tag(_MI_MATRIX, len(out) - 8).view(np.uint8)
    out[8 : 8 + len(head)] = head
    body = out[8 + len(head) :].reshape(n, per_frame)
    body[:, : len(frame_header)] = frame_header
    data = body[:, len(frame_header) : len(frame_header) + data_bytes]
    # column-major frames: write the (n, cols, rows) transpose into the data columns
    data.view(stack.dtype.newbyteorder("<")).reshape(n, cols, rows)[...] = stack.transpose(0, 2, 1)
    return out


def _deflate(data: memoryview, level: int, pool) -> bytes:
    """zlib stream of ``data``, deflated in independent pieces on ``pool``'s threads.

    Each piece but the last ends with a full flush (byte-aligned, no back-references across
    it), so the concatenation is one valid deflate stream; the header and the Adler-32 of
    the whole data make it a zlib stream. The bytes depend on the piece size, not on the
    number of threads. zlib releases the GIL, so the pieces compress on all cores.
    """
    import zlib

    pieces = [data[i : i + _DEFLATE_CHUNK] for i in range(0, len(data), _DEFLATE_CHUNK)] or [data]

    def one(k: int) -> bytes:
        co = zlib.compressobj(level, zlib.DEFLATED, -15, 8, MAT_COMPRESSION_STRATEGY)
        last = k == len(pieces) - 1
        return co.compress(pieces[k]) + co.flush(zlib.Z_FINISH if last else zlib.Z_FULL_FLUSH)

    body = b"".join(pool.map(one, range(len(pieces))))
    # zlib header: deflate, 32 kB window; FLEVEL as zlib writes it (0: fastest or Huffman)
    fastest = level < 2 or MAT_COMPRESSION_STRATEGY >= zlib.Z_HUFFMAN_ONLY
    flevel = 0 if fastest else 1 if level < 6 else 2 if level == 6 else 3
    cmf = 0x78
    flg = flevel << 6
    flg += 31 - ((cmf << 8) + flg) % 31
    return bytes([cmf, flg]) + body + zlib.adler32(data).to_bytes(4, "big")


def _write_buffers(path: Path, buffers: Sequence[object]) -> None:
    """Create ``path`` and write the buffers in turn (no copies), then fsync."""
    with open(path, "xb") as fh:
        for buf in buffers:
            view = memoryview(buf)  # type: ignore[arg-type]
            if view.nbytes:
                fh.write(view.cast("B"))
        fh.flush()
        os.fsync(fh.fileno())


def _write_mat(path: Path, variables: Sequence[tuple[str, np.ndarray | bytes]]) -> None:
    """secuencia.mat: the MAT-5 header and one compressed element per variable.

    The layout is scipy.io.savemat's with ``do_compression=True`` (the tests compare the
    decompressed elements with scipy's); the image cells are built here in one pass instead
    of one scipy call per frame, and compressed at :data:`MAT_COMPRESSION_LEVEL` on all cores.
    """
    from concurrent.futures import ThreadPoolExecutor

    header = np.zeros(128, np.uint8)
    header[:116] = np.frombuffer(_MAT_HEADER_TEXT, np.uint8)
    header[124:126] = np.array([0x0100], "<u2").view(np.uint8)
    header[126:128] = np.frombuffer(b"IM", np.uint8)
    buffers: list[object] = [header]
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for name, value in variables:
            raw = _image_cell(name, value) if isinstance(value, np.ndarray) else value
            view = memoryview(raw)  # type: ignore[arg-type]
            packed = _deflate(view.cast("B") if view.nbytes else view, MAT_COMPRESSION_LEVEL, pool)
            buffers += [_tag(_MI_COMPRESSED, len(packed)), packed]
    _write_buffers(path, buffers)


_MAT_HEADER_TEXT = b"MATLAB 5.0 MAT-file, written by cinav (thesis appendix E.2)".ljust(116, b" ")


def read_tof_walk(folder: str | os.PathLike[str]) -> TofWalk:
    """Open a ToF walk folder (appendix E.2) with memory-mapped frames.

    Raises
    ------
    DatasetError
        If the folder or a required file is missing, a ``.dat`` file's size is not
        ``144·176·2·n`` bytes (n = lines of ``posiciones.txt``), or a pose file is malformed;
        the message names the file.
    """
    root = check_folder(folder, what="a ToF walk folder (appendix E.2)")
    odo = _read_pose_file(root / ODOMETRY_FILE)
    n = len(odo)
    truth = None
    if os.path.lexists(root / TRUE_POSES_FILE):  # optional; a link, folder or FIFO is an error
        check_regular_file(root / TRUE_POSES_FILE, what="the exact poses of the walk (optional)")
        truth = _read_pose_file(root / TRUE_POSES_FILE)
        if len(truth) != n:
            raise DatasetError(
                f"{root / TRUE_POSES_FILE}: {len(truth)} poses, but {ODOMETRY_FILE} has {n}"
            )
    arrays: dict[str, np.ndarray] = {}
    for name, (attr, dtype) in _DAT_FILES.items():
        path = root / name
        if not path.exists() and not path.is_symlink():
            raise DatasetError(f"{path}: no such file (required by the ToF walk format)")
        check_regular_file(path, what="a .dat file of 144×176 16-bit frames (appendix E.2)")
        size = path.stat().st_size
        expected = _FRAME_BYTES * n
        if size != expected:
            raise DatasetError(
                f"{path}: {size} bytes, expected {expected} = 144·176·2·{n} "
                f"({n} frames in {ODOMETRY_FILE})"
            )
        if n == 0:
            arrays[attr] = np.zeros((0, *TOF_SHAPE), dtype=dtype)
        else:
            try:
                arrays[attr] = np.memmap(path, dtype=dtype, mode="r", shape=(n, *TOF_SHAPE))
            except OSError as exc:
                raise DatasetError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return TofWalk(root, arrays, odo, truth)


def looks_like_tof_walk(path: str | os.PathLike[str]) -> bool:
    """True if ``path`` is a folder with ``distancias.dat`` and ``posiciones.txt``; never raises."""
    try:
        p = Path(path)
        # lexists: a distancias.dat that is a FIFO, a folder or a dangling link still marks a
        # ToF walk, so that its reader names that file (not another format's reader its own)
        return os.path.lexists(p / DISTANCE_FILE) and (p / ODOMETRY_FILE).is_file()
    except OSError:
        return False


def _check_images(arr, name: str, dtype) -> np.ndarray:
    a = np.asarray(arr)
    if a.ndim != 3 or a.shape[1:] != TOF_SHAPE:
        raise InputError(f"write_tof_walk: {name} must have shape (n, 144, 176), got {a.shape}")
    info = np.iinfo(dtype)
    if a.size and (
        not np.issubdtype(a.dtype, np.integer) or a.min() < info.min or a.max() > info.max
    ):
        raise InputError(
            f"write_tof_walk: {name} must be integers in [{info.min}, {info.max}] "
            f"({np.dtype(dtype).name}), got dtype {a.dtype}"
        )
    return a.astype(dtype, copy=False)


def _check_poses(poses, name: str, n: int) -> np.ndarray:
    p = np.asarray(poses, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) != n:
        raise InputError(f"write_tof_walk: {name} must have shape ({n}, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError(f"write_tof_walk: {name} must be finite")
    return p


def _check_clouds(clouds, name: str, n: int) -> list[np.ndarray]:
    if clouds is None:
        return [np.zeros((0, 3)) for _ in range(n)]
    out = [np.asarray(c, dtype=np.float64) for c in clouds]
    if len(out) != n:
        raise InputError(f"write_tof_walk: {name} must hold {n} clouds, got {len(out)}")
    for k, c in enumerate(out):
        if c.ndim != 2 or c.shape[1] != 3:
            raise InputError(f"write_tof_walk: {name}[{k}] must have shape (k, 3), got {c.shape}")
    return out


def _fixed(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    return "0." + "0" * decimals if text.lstrip("-").strip("0.") == "" else text


def _format_poses(poses: np.ndarray) -> bytes:
    lines = [f"{_fixed(x, 3)} {_fixed(y, 3)} {_fixed(t, 4)}\n" for x, y, t in poses]
    return "".join(lines).encode("ascii")


#: Bounds of a pose file's values: a walk spans metres, not 10 km (x, y in mm); the heading
#: may be unwrapped over many turns, but not over a million degrees.
_POSE_BOUNDS = np.array([1e7, 1e7, 1e6])


def _read_pose_file(path: Path) -> np.ndarray:
    rows, lines = read_numeric_rows(
        path, 3, "expected 3 fields 'x y θ' (mm, mm, degrees) per line", comments=("#", "%", "//")
    )
    beyond = np.abs(rows) > _POSE_BOUNDS
    if beyond.any():
        k = int(np.flatnonzero(beyond.any(axis=1))[0])
        raise DatasetError(
            f"{path}, line {lines[k]}: {rows[k].tolist()} lies beyond ±1e7 mm (x, y) or "
            f"±1e6 degrees (θ); expected a walk's poses"
        )
    return rows
