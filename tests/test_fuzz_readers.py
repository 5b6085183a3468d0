"""Fuzz tests of every reader of outside data (issue 15): garbage raises CinavError, only.

Each test starts from a valid file written by cinav's own writer (or by Pillow / rosbags /
PyYAML for formats cinav only reads), mutates it (byte flips, truncation, insertion, header
fields set to huge values, text lines edited to hold NaN, infinities, 1e300, non-UTF-8 bytes or
very long runs) or replaces it by random bytes, and hands it to the reader. Two outcomes pass:

* the reader raises a :class:`~cinav.errors.CinavError`;
* the reader returns, and what it returns is valid for its format (shapes, dtypes, finite
  values, numbering): a mutation may well leave a valid file, but a reader that returns NaN
  poses or a wrong shape has accepted garbage, which fails.

Anything else (another exception, an invalid result) fails. The defects the fuzzing found
(a 5000-digit image number, a 7-Scenes translation of 1e300 m, an intrinsics skew of 1e300,
5000-digit integers and 5000 nested '[' in a JSON config) are fixed; their minimal inputs stay
as tests. A new defect can be held as an ``xfail(strict=True)`` test plus ``known=`` below.

There is no saved-map format in cinav yet (the issue's "map files"): nothing to fuzz there.

Profiles: the default (``derandomize=True``, a few dozen examples per reader) keeps the file
well under a minute; ``CINAV_FUZZ=long`` runs 2000 examples per reader with fresh randomness.
"""

from __future__ import annotations

import functools
import io
import json
import math
import os
import shutil
import struct
import tempfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from cinav.errors import CinavError

settings.register_profile(
    "fuzz-default",
    max_examples=40,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)
settings.register_profile(
    "fuzz-long",
    max_examples=2000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
_MODE = os.environ.get("CINAV_FUZZ", "")
FUZZ = settings.get_profile("fuzz-default" if _MODE in ("", "default") else "fuzz-long")


def fuzz(examples: int) -> Callable:
    """The active profile: ``examples`` by default, 2000 with ``CINAV_FUZZ=long``, N with
    ``CINAV_FUZZ=N`` (both of these with fresh randomness)."""
    if _MODE in ("", "default"):
        return settings(FUZZ, max_examples=examples)
    return settings(FUZZ, max_examples=int(_MODE) if _MODE.isdigit() else 2000)


# --- mutations -----------------------------------------------------------------------------

#: Values a text field is replaced by: each one a way a real file goes wrong.
BAD_TOKENS = [
    "nan", "NaN", "inf", "-inf", "1e300", "-1e300", "1e309", "", "0x10", "1,5", "1..2",
    "\x00", "é", "∞", "#", "%", "//", "-0", "+", "1e-400", "9" * 400, "1_000", " ", "\t",
]  # fmt: skip

#: Byte strings inserted into text files (non-UTF-8, BOMs, control bytes, long runs).
BAD_BYTES = [
    b"\xff\xfe", b"\xc3", b"\x80\x80", b"\xef\xbb\xbf", b"\x00", b"\r", b"\r\n", b"\n\n",
    b"1e300 ", b"nan ", b"inf ", b"7" * 100_000, b"x" * 100_000, b" " * 50_000,
]  # fmt: skip


@st.composite
def mutated_bytes(draw, base: bytes, *, header: tuple[tuple[int, str], ...] = ()) -> bytes:
    """``base`` with 1–4 byte-level mutations (header fields among them when given)."""
    data = bytearray(base)
    for _ in range(draw(st.integers(1, 4))):
        ops = ["flip", "truncate", "insert", "overwrite", "delete"] + (["header"] if header else [])
        op = draw(st.sampled_from(ops))
        pos = draw(st.integers(0, max(0, len(data) - 1)))
        if op == "flip" and data:
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif op == "truncate":
            del data[pos:]
        elif op == "insert":
            data[pos:pos] = draw(st.binary(min_size=1, max_size=64))
        elif op == "overwrite":
            chunk = draw(st.binary(min_size=1, max_size=16))
            data[pos : pos + len(chunk)] = chunk
        elif op == "delete":
            del data[pos : pos + draw(st.integers(1, 64))]
        elif op == "header":
            offset, fmt = draw(st.sampled_from(header))
            size = struct.calcsize(fmt)
            bits = 8 * size
            signed = fmt[-1].islower()
            lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if signed else (0, (1 << bits) - 1)
            value = draw(st.sampled_from([lo, hi, 0, 1, 2, -1 if signed else hi - 1, 65535 % hi]))
            value = draw(st.one_of(st.just(value), st.integers(lo, hi)))
            if len(data) >= offset + size:
                data[offset : offset + size] = struct.pack(fmt, value)
    return bytes(data)


@st.composite
def mutated_text(draw, base: str) -> bytes:
    """``base`` with 1–3 line edits: a field replaced, a line dropped, doubled or inserted."""
    lines = base.splitlines(keepends=True) or [""]
    for _ in range(draw(st.integers(1, 3))):
        k = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["field", "field", "drop", "double", "insert", "bytes"]))
        if op == "field":
            fields = lines[k].split()
            if fields:
                fields[draw(st.integers(0, len(fields) - 1))] = draw(st.sampled_from(BAD_TOKENS))
            else:
                fields = [draw(st.sampled_from(BAD_TOKENS))]
            lines[k] = " ".join(fields) + "\n"
        elif op == "drop" and len(lines) > 1:
            del lines[k]
        elif op == "double":
            lines.insert(k, lines[k])
        elif op == "insert":
            lines.insert(k, draw(st.text(max_size=40)) + "\n")
        elif op == "bytes":
            raw = lines[k].encode("utf-8", "surrogatepass")
            pos = draw(st.integers(0, len(raw)))
            raw = raw[:pos] + draw(st.sampled_from(BAD_BYTES)) + raw[pos:]
            lines[k] = raw.decode("latin-1")  # re-encoded below byte for byte
    out = bytearray()
    for line in lines:
        try:
            out += line.encode("latin-1")
        except UnicodeEncodeError:
            out += line.encode("utf-8", "surrogatepass")
    return bytes(out)


def garbage_or_mutation(base: bytes, **kw: Any) -> st.SearchStrategy[bytes]:
    return st.one_of(mutated_bytes(base, **kw), st.binary(max_size=2048))


def text_garbage(base: str) -> st.SearchStrategy[bytes]:
    return st.one_of(
        mutated_text(base),
        mutated_text(base),
        mutated_bytes(base.encode()),
        st.binary(max_size=512),
        st.text(max_size=200).map(lambda s: s.encode("utf-8", "surrogatepass")),
    )


def outcome(
    read: Callable[[], Any],
    check: Callable[[Any], None],
    known: Callable[[BaseException], bool] | None = None,
) -> str:
    """Run ``read``: a CinavError passes, a result must pass ``check``; say which happened.

    ``known`` names a defect already held by an ``xfail(strict=True)`` test below: such an
    exception is let through here, so that the rest of the reader stays fuzzed meanwhile.
    """
    try:
        result = read()
    except CinavError:
        return "refused"
    except Exception as exc:
        if known is not None and known(exc):
            return "known defect"
        raise
    check(result)
    return "accepted"


@functools.cache
def _scratch() -> Path:
    return Path(tempfile.mkdtemp(prefix="cinav-fuzz-"))


def fresh_dir() -> Path:
    """An empty folder for one example (hypothesis examples cannot share tmp_path)."""
    return Path(tempfile.mkdtemp(dir=_scratch()))


@pytest.fixture(scope="module", autouse=True)
def _cleanup():
    yield
    shutil.rmtree(_scratch(), ignore_errors=True)


def finite(a: Any) -> bool:
    return bool(np.all(np.isfinite(np.asarray(a, dtype=np.float64))))


# --- cinav.io.text.read_numeric_rows and cinav.io.trajectory.read_tum_trajectory ------------

TABLE = "# x y z\n1 2 3\n4.5 -6e2 7\n\n8, 9, 10\n"


def check_rows(result: tuple[np.ndarray, list[int]], n_fields: int = 3) -> None:
    rows, lines = result
    assert rows.dtype == np.float64 and rows.ndim == 2 and rows.shape[1] == n_fields
    assert finite(rows), rows
    assert len(lines) == len(rows) and lines == sorted(set(lines)) and all(n >= 1 for n in lines)


@fuzz(80)
@given(text_garbage(TABLE))
def test_read_numeric_rows(data: bytes) -> None:
    from cinav.io.text import read_numeric_rows

    path = fresh_dir() / "table.txt"
    path.write_bytes(data)
    outcome(lambda: read_numeric_rows(path, 3, "3 numbers per row"), check_rows)


def _tum_text() -> str:
    from cinav.io.trajectory import write_tum_trajectory

    path = fresh_dir() / "traj.txt"
    t = np.array([1305031453.0, 1305031453.5, 1305031454.0])
    q = np.array([[0, 0, 0, 1], [0, 0, 0.2, 0.98], [0.1, 0, 0, 0.99]])
    write_tum_trajectory(path, t, np.arange(9.0).reshape(3, 3), q, header="t tx ty tz qx qy qz qw")
    return path.read_text()


def check_tum(tr: Any) -> None:
    n = len(tr.timestamps)
    assert tr.timestamps.shape == (n,) and tr.positions.shape == (n, 3)
    assert tr.quaternions.shape == (n, 4)
    assert finite(tr.timestamps) and finite(tr.positions) and finite(tr.quaternions)
    np.testing.assert_allclose(np.linalg.norm(tr.quaternions, axis=1), 1.0, atol=1e-9)


@fuzz(80)
@given(st.data())
def test_read_tum_trajectory(data: st.DataObject) -> None:
    from cinav.io.trajectory import read_tum_trajectory

    path = fresh_dir() / "traj.txt"
    path.write_bytes(data.draw(text_garbage(_tum_text())))
    outcome(lambda: read_tum_trajectory(path), check_tum)


# --- optical walks (appendix D): posiciones.txt and imagen_####.bmp ------------------------


@functools.cache
def _travel_seed() -> tuple[str, bytes]:
    from cinav.datasets.optical_walk import write_travel

    out = fresh_dir() / "01"
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (242, 628), dtype=np.uint8) for _ in range(3)]
    write_travel(out, frames, [[0, 0, 0], [100.5, 2, -1.5], [200, 4, -3]])
    return (out / "posiciones.txt").read_text(), (out / "imagen_0001.bmp").read_bytes()


def check_travel(travel: Any) -> None:
    n = len(travel)
    assert n >= 1 and travel.odometry.shape == (n, 3) and finite(travel.odometry)
    assert len(travel.numbers) == n and travel.numbers[0] in (0, 1)
    assert np.array_equal(np.diff(travel.numbers), np.ones(n - 1))
    assert all(p.is_file() for p in travel.image_paths)


@fuzz(60)
@given(st.data())
def test_read_travel_posiciones(data: st.DataObject) -> None:
    from cinav.datasets.optical_walk import read_travel

    text, _ = _travel_seed()
    folder = fresh_dir() / "01"
    folder.mkdir()
    for k in (1, 2, 3):  # images are only listed, not read, when the travel is opened
        (folder / f"imagen_{k:04d}.bmp").write_bytes(b"")
    (folder / "posiciones.txt").write_bytes(data.draw(text_garbage(text)))
    outcome(lambda: read_travel(folder), check_travel)


def test_optical_image_number_of_5000_digits(tmp_path):
    from cinav.datasets.optical_walk import read_travel

    (tmp_path / "imagen_0001.bmp").write_bytes(b"")
    (tmp_path / "posiciones.txt").write_text("1" + "0" * 5000 + " 0 0 0\n")
    with pytest.raises(CinavError):
        read_travel(tmp_path)


#: BMP header fields: file size, pixel offset, header size, width, height, planes, bits per
#: pixel, compression, image size, colours used.
BMP_HEADER = (
    (2, "<I"), (10, "<I"), (14, "<I"), (18, "<i"), (22, "<i"), (26, "<H"), (28, "<H"),
    (30, "<I"), (34, "<I"), (46, "<I"),
)  # fmt: skip


def check_frame(frame: np.ndarray) -> None:
    assert isinstance(frame, np.ndarray) and frame.shape == (242, 628) and frame.dtype == np.uint8


@fuzz(60)
@given(st.data())
def test_optical_frame_bmp(data: st.DataObject) -> None:
    from cinav.datasets.optical_walk import read_travel

    _, bmp = _travel_seed()
    folder = fresh_dir() / "01"
    folder.mkdir()
    (folder / "posiciones.txt").write_text("1 0.000 0.000 0.0000\n")
    (folder / "imagen_0001.bmp").write_bytes(data.draw(garbage_or_mutation(bmp, header=BMP_HEADER)))
    travel = read_travel(folder)
    outcome(lambda: travel[0], check_frame)


# --- generic images: cinav.datasets.image_sequence.load_image / read_image_sequence ---------


def _encode(array: np.ndarray, fmt: str) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format=fmt)
    return buf.getvalue()


@functools.cache
def _image_seeds() -> dict[str, bytes]:
    rng = np.random.default_rng(1)
    gray = rng.integers(0, 256, (12, 16), dtype=np.uint8)
    rgb = rng.integers(0, 256, (12, 16, 3), dtype=np.uint8)
    deep = rng.integers(0, 65536, (12, 16)).astype(np.uint16)
    return {
        ".png": _encode(gray, "PNG"),
        ".bmp": _encode(rgb, "BMP"),
        ".jpg": _encode(rgb, "JPEG"),
        ".tif": _encode(deep, "PNG"),  # a 16-bit PNG under another name: content decides
    }


def check_image(image: np.ndarray, color: bool) -> None:
    assert isinstance(image, np.ndarray) and image.dtype == np.uint8
    assert image.ndim == (3 if color else 2) and min(image.shape[:2]) >= 1
    if color:
        assert image.shape[2] == 3


@fuzz(60)
@given(st.sampled_from([".png", ".bmp", ".jpg"]), st.booleans(), st.data())
def test_load_image(suffix: str, color: bool, data: st.DataObject) -> None:
    from cinav.datasets.image_sequence import load_image, read_image_sequence

    seeds = _image_seeds()
    base = (
        seeds[suffix]
        if suffix != ".png"
        else data.draw(st.sampled_from([seeds[".png"], seeds[".tif"]]))
    )
    header = PNG_HEADER if suffix == ".png" else BMP_HEADER if suffix == ".bmp" else ()
    folder = fresh_dir()
    path = folder / f"frame{suffix}"
    path.write_bytes(data.draw(garbage_or_mutation(base, header=header)))
    outcome(lambda: load_image(path, color=color), lambda im: check_image(im, color))
    seq = read_image_sequence(folder, color=color)
    assert len(seq) == 1
    outcome(lambda: seq[0], lambda im: check_image(im, color))


# --- 16-bit depth PNG: cinav.datasets.sevenscenes.read_depth_png ----------------------------

#: PNG IHDR fields: width, height, bit depth, colour type, compression, filter, interlace.
PNG_HEADER = ((16, ">I"), (20, ">I"), (24, ">B"), (25, ">B"), (26, ">B"), (27, ">B"), (28, ">B"))


def fix_png_crc(data: bytes) -> bytes:
    """Recompute the IHDR chunk's CRC, so that header edits reach Pillow's header checks."""
    if len(data) < 33 or data[12:16] != b"IHDR":
        return data
    crc = zlib.crc32(data[12:29]) & 0xFFFFFFFF
    return data[:29] + struct.pack(">I", crc) + data[33:]


@functools.cache
def _depth_png() -> bytes:
    depth = np.full((6, 8), 1500, np.uint16)
    depth[0, :3] = (0, 65535, 7500)
    return _encode(depth, "PNG")


def check_depth(depth: np.ndarray) -> None:
    assert isinstance(depth, np.ndarray) and depth.dtype == np.float32 and depth.ndim == 2
    assert min(depth.shape) >= 1
    ok = depth[~np.isnan(depth)]
    assert np.all(np.isfinite(ok)) and np.all(ok >= 0)


@fuzz(60)
@given(st.booleans(), st.data())
def test_read_depth_png(fix_crc: bool, data: st.DataObject) -> None:
    from cinav.datasets.sevenscenes import read_depth_png

    raw = data.draw(garbage_or_mutation(_depth_png(), header=PNG_HEADER))
    path = fresh_dir() / "frame-000000.depth.png"
    path.write_bytes(fix_png_crc(raw) if fix_crc else raw)
    outcome(lambda: read_depth_png(path), check_depth)


# --- 7-Scenes: pose and intrinsics text -----------------------------------------------------

POSE = "0.995004 -0.099833 0.0 0.5\n0.099833 0.995004 0.0 -0.2\n0.0 0.0 1.0 1.25\n0 0 0 1\n"
INTRINSICS = "585 0 320\n0 585 240\n0 0 1\n"


#: What a 7-Scenes pose can hold: positions within 1000 km (the bound of TUM files).
MAX_POSITION_M = 1e6


def check_sevenscenes(seq: Any) -> None:
    n = len(seq)
    assert n == 1 and seq.poses.shape == (n, 4, 4) and finite(seq.poses)
    assert np.abs(seq.poses[:, :3, 3]).max() <= MAX_POSITION_M, seq.poses
    R = seq.poses[:, :3, :3]
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-9
    )
    np.testing.assert_allclose(seq.poses[:, 3], [[0, 0, 0, 1]] * n)
    fx, fy, _, _ = seq.intrinsics
    assert all(math.isfinite(v) for v in seq.intrinsics) and fx > 0 and fy > 0
    check_depth(seq[0].depth)


@fuzz(60)
@given(st.sampled_from(["pose", "intrinsics"]), st.data())
def test_read_sevenscenes(which: str, data: st.DataObject) -> None:
    from cinav.datasets.sevenscenes import read_sevenscenes

    root = fresh_dir()
    (root / "depth").mkdir()
    (root / "pose").mkdir()
    (root / "depth" / "frame-000000.depth.png").write_bytes(_depth_png())
    pose, intr = POSE.encode(), INTRINSICS.encode()
    if which == "pose":
        pose = data.draw(text_garbage(POSE))
    else:
        intr = data.draw(text_garbage(INTRINSICS))
    (root / "pose" / "frame-000000.pose.txt").write_bytes(pose)
    (root / "camera-intrinsics.txt").write_bytes(intr)
    outcome(lambda: read_sevenscenes(root), check_sevenscenes)


def _sevenscenes_folder(root: Path, pose: str, intrinsics: str) -> Path:
    (root / "depth").mkdir(parents=True)
    (root / "pose").mkdir()
    (root / "depth" / "frame-000000.depth.png").write_bytes(_depth_png())
    (root / "pose" / "frame-000000.pose.txt").write_text(pose)
    (root / "camera-intrinsics.txt").write_text(intrinsics)
    return root


def test_sevenscenes_pose_translation_1e300(tmp_path):
    from cinav.datasets.sevenscenes import read_sevenscenes

    pose = "1 0 0 1e300\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"
    root = _sevenscenes_folder(tmp_path, pose, INTRINSICS)
    with pytest.raises(CinavError):
        read_sevenscenes(root)


def test_sevenscenes_intrinsics_skew_1e300(tmp_path):
    from cinav.datasets.sevenscenes import read_sevenscenes

    root = _sevenscenes_folder(tmp_path, POSE, "585 1e300 320\n0 585 240\n0 0 1\n")
    with pytest.raises(CinavError):
        read_sevenscenes(root)


# --- TUM RGB-D: depth.txt and groundtruth.txt -----------------------------------------------

DEPTH_TXT = (
    "# depth maps\n# timestamp filename\n"
    "1305031453.374112 depth/1305031453.374112.png\n1305031453.40 depth/1305031453.40.png\n"
)


def check_tum_rgbd(seq: Any) -> None:
    n = len(seq)
    assert seq.timestamps.shape == (n,) and finite(seq.timestamps)
    assert np.all((seq.timestamps >= 0) & (seq.timestamps < 1e10))
    assert seq.poses.shape == (n, 7) and all(p.is_file() for p in seq.depth_paths)
    has_pose = ~np.isnan(seq.poses).any(axis=1)
    assert finite(seq.poses[has_pose])  # a row is a pose, or NaN for "no ground truth near"
    if seq.groundtruth is not None:
        check_tum(seq.groundtruth)
    for k in range(n):
        check_depth(seq[k].depth)


@fuzz(60)
@given(st.sampled_from(["depth.txt", "groundtruth.txt"]), st.data())
def test_read_tum_rgbd(which: str, data: st.DataObject) -> None:
    from cinav.datasets.tum import read_tum_rgbd

    root = fresh_dir()
    (root / "depth").mkdir()
    for name in ("1305031453.374112.png", "1305031453.40.png"):
        (root / "depth" / name).write_bytes(_depth_png())
    listing, gt = DEPTH_TXT.encode(), _tum_text().encode()
    if which == "depth.txt":
        listing = data.draw(text_garbage(DEPTH_TXT))
    else:
        gt = data.draw(text_garbage(_tum_text()))
    (root / "depth.txt").write_bytes(listing)
    (root / "groundtruth.txt").write_bytes(gt)
    outcome(lambda: read_tum_rgbd(root), check_tum_rgbd)


# --- ToF walks (appendix E): .dat files, posiciones.txt, secuencia.mat ----------------------


@functools.cache
def _tof_seed() -> Path:
    from cinav.datasets.tof_walk import write_tof_walk

    rng = np.random.default_rng(2)
    n = 2
    u16 = rng.integers(0, 8000, (n, 144, 176)).astype(np.uint16)
    i16 = rng.integers(-3000, 3000, (n, 144, 176)).astype(np.int16)
    folder = fresh_dir() / "walk"
    write_tof_walk(
        folder, amplitudes=u16, distances=u16[::-1].copy(), x=i16, y=i16[::-1].copy(), z=i16,
        odometry=[[0, 0, 0], [50, 1, -2.5]], true_poses=[[0, 0, 0], [49, 1.5, -2.25]],
        clouds_camera=[rng.normal(size=(4, 3)), rng.normal(size=(2, 3))],
    )  # fmt: skip
    return folder


def _copy_tof() -> Path:
    folder = fresh_dir() / "walk"
    shutil.copytree(_tof_seed(), folder)
    return folder


def check_tof(walk: Any) -> None:
    n = len(walk)
    assert walk.odometry.shape == (n, 3) and finite(walk.odometry)
    if walk.true_poses is not None:
        assert walk.true_poses.shape == (n, 3) and finite(walk.true_poses)
    for name, dtype in (("amplitudes", np.uint16), ("distances", np.uint16), ("x", np.int16),
                        ("y", np.int16), ("z", np.int16)):  # fmt: skip
        arr = getattr(walk, name)
        assert arr.shape == (n, 144, 176) and arr.dtype == dtype, name
    for frame in walk:
        assert frame.distance.shape == (144, 176)


@fuzz(60)
@given(
    st.sampled_from(
        ["amplitudes.dat", "distancias.dat", "x.dat", "z.dat", "posiciones.txt", "poses_true.txt"]
    ),
    st.data(),
)
def test_read_tof_walk(name: str, data: st.DataObject) -> None:
    from cinav.datasets.tof_walk import read_tof_walk

    folder = _copy_tof()
    path = folder / name
    base = path.read_bytes()
    if name.endswith(".txt"):
        path.write_bytes(data.draw(text_garbage(base.decode())))
    else:  # sizes are what a .dat file can get wrong: every 16-bit value is a valid pixel
        path.write_bytes(data.draw(mutated_bytes(base)))
    outcome(lambda: read_tof_walk(folder), check_tof)


#: MAT-5 header: version and endianness, then the first element's data type and byte count.
MAT_HEADER = ((124, "<H"), (126, "<H"), (128, "<I"), (132, "<I"), (136, "<I"), (140, "<I"))
MAT_KEYS = ("imagenesAmp", "imagenesDist", "imagenesX", "imagenesY", "imagenesZ", "posiciones",
            "secuenciaPuntos", "secuenciaPuntosRobot")  # fmt: skip


def check_mat(mat: Any) -> None:
    """A secuencia.mat holds the E.2 variables; posiciones is the walk's n × 3 odometry."""
    assert isinstance(mat, dict)
    missing = [k for k in MAT_KEYS if k not in mat]
    assert not missing, f"secuencia.mat read without {missing}"
    pos = np.asarray(mat["posiciones"])
    assert pos.shape == (2, 3) and finite(pos), pos
    for key in MAT_KEYS[:5]:
        assert np.asarray(mat[key]).size == 2, key


@fuzz(50)
@given(st.data())
def test_tof_walk_mat(data: st.DataObject) -> None:
    from cinav.datasets.tof_walk import read_tof_walk

    folder = _copy_tof()
    path = folder / "secuencia.mat"
    path.write_bytes(data.draw(garbage_or_mutation(path.read_bytes(), header=MAT_HEADER)))
    walk = read_tof_walk(folder)
    outcome(walk.mat, check_mat)


# --- ROS bags (cinav.datasets.rosbag) -------------------------------------------------------


@functools.cache
def _bag_bytes() -> bytes:
    pytest.importorskip("rosbags")
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    path = fresh_dir() / "seed.bag"
    with Writer(path) as w:
        dconn = w.add_connection("/depth", "sensor_msgs/msg/Image", typestore=ts)
        oconn = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        for i in range(2):
            hdr = T["std_msgs/msg/Header"](
                seq=i, stamp=T["builtin_interfaces/msg/Time"](sec=i + 1, nanosec=0), frame_id="c"
            )
            mm = np.full((4, 5), 1000 + i, "<u2")
            img = T["sensor_msgs/msg/Image"](
                header=hdr, height=4, width=5, encoding="16UC1", is_bigendian=0, step=10,
                data=np.frombuffer(mm.tobytes(), np.uint8),
            )  # fmt: skip
            w.write(dconn, (i + 1) * 10**9, ts.serialize_ros1(img, dconn.msgtype))
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.1 * i, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            odom = T["nav_msgs/msg/Odometry"](
                header=hdr, child_frame_id="base",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    ),
                    covariance=np.zeros(36),
                ),
            )  # fmt: skip
            w.write(oconn, (i + 1) * 10**9, ts.serialize_ros1(odom, oconn.msgtype))
    return path.read_bytes()


def check_bag(seq: Any) -> None:
    n = len(seq)
    assert n >= 1 and seq.timestamps.shape == (n,) and finite(seq.timestamps)
    for d in seq.depth:
        d = np.asarray(d)
        assert d.ndim == 2 and d.size and (seq.kind == "image" or d.shape[1] == 3)
        ok = d[~np.isnan(d)]
        assert np.all(np.isfinite(ok)) and np.all(ok > 0)
    if seq.odometry is not None:
        assert seq.odometry.shape == (n, 3) and finite(seq.odometry), seq.odometry


def test_bag_seed_reads_back() -> None:
    """The seed the fuzzing mutates is itself a valid bag (else every mutation is refused)."""
    from cinav.datasets.rosbag import read_rosbag

    path = fresh_dir() / "seed.bag"
    path.write_bytes(_bag_bytes())
    seq = read_rosbag(path)
    check_bag(seq)
    assert len(seq) == 2 and np.allclose(seq.depth[1], 1.001)


@fuzz(50)
@given(st.data())
def test_read_rosbag(data: st.DataObject) -> None:
    from cinav.datasets.rosbag import read_rosbag

    path = fresh_dir() / "walk.bag"
    path.write_bytes(data.draw(garbage_or_mutation(_bag_bytes())))
    outcome(lambda: read_rosbag(path), check_bag)


# --- configs (cinav.config) and sweep specs (cinav.sweep.spec) ------------------------------


@functools.cache
def _config_texts() -> dict[str, str]:
    from cinav.tof.mount import Mount

    d = Mount().to_dict()
    import yaml

    return {".json": json.dumps(d, indent=1), ".yaml": yaml.safe_dump(d, sort_keys=False)}


def check_mount(cfg: Any) -> None:
    from cinav.tof.mount import Mount

    assert isinstance(cfg, Mount)
    d = cfg.to_dict()
    assert Mount.from_dict(d) == cfg
    assert all(math.isfinite(v) for v in _numbers(d)), d


def _numbers(obj: Any):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield float(obj)


YAML_BOMBS = [
    b"a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
    b"c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
    b"e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: [*e, *e, *e, *e, *e, *e, *e, *e, *e]\n",
    b"[" * 5000,
    b"a: !!python/object/apply:os.system ['true']\n",
    b"a: !!int 1e999999\n",
    b"a: 0x" + b"f" * 5000 + b"\n",
]


@fuzz(80)
@given(st.sampled_from([".json", ".yaml"]), st.data())
def test_load_config(suffix: str, data: st.DataObject) -> None:
    from cinav.config import load_config, read_mapping
    from cinav.tof.mount import Mount

    path = fresh_dir() / f"mount{suffix}"
    text = _config_texts()[suffix]
    path.write_bytes(data.draw(st.one_of(text_garbage(text), st.sampled_from(YAML_BOMBS))))
    outcome(lambda: read_mapping(path), check_mapping)
    outcome(lambda: load_config(path, Mount), check_mount)


def check_mapping(mapping: Any) -> None:
    assert isinstance(mapping, dict), mapping


def test_json_config_integer_of_5000_digits(tmp_path) -> None:
    from cinav.config import read_mapping

    path = tmp_path / "mount.json"
    path.write_text('{"height_mm": ' + "7" * 5000 + "}")
    with pytest.raises(CinavError):
        read_mapping(path)


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
@pytest.mark.parametrize("bomb", range(len(YAML_BOMBS)))
def test_config_bombs(suffix: str, bomb: int, tmp_path) -> None:
    """Every bomb, in both formats: refused with a ConfigError (or read as a valid mapping)."""
    from cinav.config import load_config, read_mapping
    from cinav.tof.mount import Mount

    path = tmp_path / f"bomb{suffix}"
    path.write_bytes(YAML_BOMBS[bomb])
    outcome(lambda: read_mapping(path), check_mapping)
    outcome(lambda: load_config(path, Mount), check_mount)


SPEC = """\
experiment: eiha-count
quick: true
grid:
  alpha: [1, 2.5, 3]
  seed: [0, 1]
fixed:
  n_samples: 50
"""


def check_spec(spec: Any) -> None:
    from cinav.sweep.experiments import EXPERIMENTS

    cells = spec.cells()
    assert spec.experiment in EXPERIMENTS and cells
    names = set(EXPERIMENTS[spec.experiment].param_names)
    for cell in cells:
        assert set(cell.params) == names and len(cell.key) == 16
        assert all(math.isfinite(v) for v in cell.params.values() if isinstance(v, float)), (
            cell.params
        )
    assert type(spec).from_dict(spec.to_dict()).cells() == cells


@fuzz(80)
@given(st.data())
def test_load_spec(data: st.DataObject) -> None:
    from cinav.sweep.spec import load_spec

    path = fresh_dir() / "spec.yaml"
    path.write_bytes(data.draw(st.one_of(text_garbage(SPEC), st.sampled_from(YAML_BOMBS))))
    outcome(lambda: load_spec(path), check_spec)


def _nest(kids: st.SearchStrategy) -> st.SearchStrategy:
    return st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=10), kids, max_size=4)


plain = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12),
    _nest,
    max_leaves=20,
)


@fuzz(80)
@given(
    st.fixed_dictionaries(
        {"experiment": st.sampled_from(["eiha-count", "laam-endmembers", "nope", 3])},
        optional={
            "quick": plain,
            "grid": st.dictionaries(st.sampled_from(["alpha", "seed", "n_samples", "x"]), plain),
            "fixed": plain,
            "defaults": plain,
            "cells": plain,
        },
    )
)
def test_parse_spec(data: dict) -> None:
    from cinav.sweep.spec import parse_spec

    outcome(lambda: parse_spec(data), check_spec)


# --- the radio (appendix C.4.3): bytes → commands -------------------------------------------


def _stream(draw, robots: list[int], check: bool) -> bytes:
    from cinav.hose.radio import COMMANDS, encode

    out = bytearray()
    for _ in range(draw(st.integers(1, 8))):
        rid = draw(st.sampled_from(robots))
        code = draw(st.sampled_from(sorted(COMMANDS)))
        spec = COMMANDS[code]
        values = [draw(st.integers(f.low, f.high)) for f in spec.fields]
        packet = encode(rid, draw(st.sampled_from("XY")), code, spec.format(*values), check=check)
        out += packet * draw(st.integers(1, 3))
    return bytes(out)


def addressed(stream: bytes, rid: int, command: tuple[str, str], check: bool) -> bool:
    """Whether ``stream`` holds a well-formed packet for robot ``rid`` carrying ``command``."""
    from cinav.hose.radio import encode

    return any(encode(rid, s, *command, check=check) in stream for s in "XY")


@fuzz(150)
@given(st.integers(1, 9), st.booleans(), st.data())
def test_radio_receiver(rid: int, check: bool, data: st.DataObject) -> None:
    """Any bytes: no exception, and every command run was sent, well formed, to this robot."""
    from cinav.hose.radio import Receiver

    clean = _stream(data.draw, list(range(1, 10)), check)
    stream = data.draw(st.one_of(mutated_bytes(clean), st.binary(max_size=300), st.just(clean)))
    receiver = Receiver(rid, check=check)
    cut = data.draw(st.integers(0, len(stream)))
    executed = receiver.feed(stream[:cut]) + receiver.feed(stream[cut:])
    for command in executed:
        assert addressed(stream, rid, command, check), (command, stream)
    assert receiver.stats["executed"] == len(executed)


@fuzz(150)
@given(st.integers(1, 9), st.data())
def test_radio_never_runs_another_robots_command(rid: int, data: st.DataObject) -> None:
    """With the CRC field, one corrupted byte in other robots' packets never runs a command.

    CRC-8 catches every single-byte error, so a flipped robot id cannot make a packet ours.
    """
    from cinav.hose.radio import Receiver

    others = [r for r in range(1, 10) if r != rid]
    stream = bytearray(_stream(data.draw, others, True))
    pos = data.draw(st.integers(0, len(stream) - 1))
    stream[pos] = data.draw(st.integers(0, 255).filter(lambda b: b != stream[pos]))
    assert Receiver(rid, check=True).feed(bytes(stream)) == []


# --- the seeds themselves -------------------------------------------------------------------


def test_seeds_are_accepted(tmp_path):
    """Every seed that the mutations start from reads back (else fuzzing tests nothing)."""
    from cinav.config import load_config
    from cinav.datasets.image_sequence import load_image
    from cinav.datasets.optical_walk import read_travel
    from cinav.datasets.sevenscenes import read_depth_png, read_sevenscenes
    from cinav.datasets.tof_walk import read_tof_walk
    from cinav.hose.radio import Receiver, encode
    from cinav.io.text import read_numeric_rows
    from cinav.io.trajectory import read_tum_trajectory
    from cinav.sweep.spec import load_spec
    from cinav.tof.mount import Mount

    (tmp_path / "t.txt").write_text(TABLE)
    check_rows(read_numeric_rows(tmp_path / "t.txt", 3, "3 numbers"))
    (tmp_path / "tum.txt").write_text(_tum_text())
    check_tum(read_tum_trajectory(tmp_path / "tum.txt"))
    text, bmp = _travel_seed()
    travel = tmp_path / "01"
    travel.mkdir()
    (travel / "posiciones.txt").write_text(text)
    for k in (1, 2, 3):
        (travel / f"imagen_{k:04d}.bmp").write_bytes(bmp)
    opened = read_travel(travel)
    check_travel(opened)
    check_frame(opened[2])
    for suffix, data in _image_seeds().items():
        (tmp_path / f"im{suffix}").write_bytes(data)
        check_image(load_image(tmp_path / f"im{suffix}"), False)
    (tmp_path / "d.png").write_bytes(_depth_png())
    depth = read_depth_png(tmp_path / "d.png")
    check_depth(depth)
    assert np.isnan(depth[0, :2]).all() and depth[0, 2] == np.float32(7.5)
    check_sevenscenes(read_sevenscenes(_sevenscenes_folder(tmp_path / "7s", POSE, INTRINSICS)))
    walk = read_tof_walk(_tof_seed())
    check_tof(walk)
    check_mat(walk.mat())
    for suffix, text in _config_texts().items():
        (tmp_path / f"m{suffix}").write_text(text)
        check_mount(load_config(tmp_path / f"m{suffix}", Mount))
    (tmp_path / "spec.yaml").write_text(SPEC)
    spec = load_spec(tmp_path / "spec.yaml")
    check_spec(spec)
    assert len(spec.cells()) == 6
    packet = encode(4, "X", "MOWHL", "+100-050", check=True)
    assert Receiver(4, check=True).feed(packet * 3) == [("MOWHL", "+100-050")]
