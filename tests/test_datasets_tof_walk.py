"""Tests of the appendix-E ToF walk format (cinav.datasets.tof_walk)."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.datasets.tof_walk import TOF_SHAPE, TofFrame, read_tof_walk, write_tof_walk
from cinav.errors import DatasetError, InputError


def _walk(n=3, seed=0):
    rng = np.random.default_rng(seed)
    shape = (n, *TOF_SHAPE)
    return dict(
        amplitudes=rng.integers(0, 65536, shape, dtype=np.uint16),
        distances=rng.integers(0, 7500, shape, dtype=np.uint16),
        x=rng.integers(-32768, 32768, shape, dtype=np.int16),
        y=rng.integers(-3000, 3000, shape, dtype=np.int16),
        z=rng.integers(0, 7500, shape, dtype=np.int16),
        odometry=np.column_stack([np.arange(n) * 100.0, np.zeros(n), np.arange(n) * -1.5]),
    )


def test_round_trip(tmp_path):
    d = _walk()
    truth = d["odometry"] + 1.0
    clouds = [np.full((k + 1, 3), float(k)) for k in range(3)]
    out = write_tof_walk(tmp_path / "w", **d, true_poses=truth, clouds_camera=clouds)
    w = read_tof_walk(out)
    assert len(w) == 3
    for key in ("amplitudes", "distances", "x", "y", "z"):
        np.testing.assert_array_equal(getattr(w, key), d[key])
        assert getattr(w, key).shape == (3, 144, 176)
    assert w.amplitudes.dtype == np.uint16 and w.x.dtype == np.int16
    assert isinstance(w.distances, np.memmap)
    np.testing.assert_allclose(w.odometry, d["odometry"])
    np.testing.assert_allclose(w.true_poses, truth)
    f = w[-1]
    assert isinstance(f, TofFrame)
    np.testing.assert_array_equal(f.distance, d["distances"][2])
    np.testing.assert_array_equal(f.z, d["z"][2])
    m = w.mat()
    assert m["posiciones"].shape == (3, 3)
    np.testing.assert_array_equal(m["imagenesDist"][1, 0], d["distances"][1])
    np.testing.assert_array_equal(m["imagenesX"][2, 0], d["x"][2])
    np.testing.assert_allclose(m["secuenciaPuntos"][2, 0], clouds[2])
    for name in ("imagenesAmp", "imagenesY", "imagenesZ", "secuenciaPuntosRobot"):
        assert m[name].shape == (3, 1)


def test_byte_and_matrix_order(tmp_path):
    """Little-endian, row-major 144×176, frames consecutive (module docstring)."""
    d = _walk(n=2)
    d["distances"][:] = 0
    d["distances"][1, 0, 1] = 0x0102  # frame 1, row 0, column 1
    write_tof_walk(tmp_path / "w", **d)
    raw = (tmp_path / "w" / "distancias.dat").read_bytes()
    assert len(raw) == 144 * 176 * 2 * 2
    offset = (144 * 176 + 1) * 2
    assert raw[offset : offset + 2] == b"\x02\x01"
    assert sum(raw) == 3
    assert read_tof_walk(tmp_path / "w").odometry.shape == (2, 3)
    assert (tmp_path / "w" / "posiciones.txt").read_text().splitlines()[
        1
    ] == "100.000 0.000 -1.5000"


def test_no_true_poses_and_missing_mat(tmp_path):
    write_tof_walk(tmp_path / "w", **_walk(n=1))
    (tmp_path / "w" / "secuencia.mat").unlink()
    w = read_tof_walk(tmp_path / "w")
    assert w.true_poses is None
    with pytest.raises(DatasetError, match=r"secuencia\.mat"):
        w.mat()


def test_truncated_dat_names_file_and_sizes(tmp_path):
    write_tof_walk(tmp_path / "w", **_walk(n=2))
    p = tmp_path / "w" / "y.dat"
    p.write_bytes(p.read_bytes()[:-10])
    expected = 144 * 176 * 2 * 2
    with pytest.raises(DatasetError, match=rf"y\.dat: {expected - 10} bytes, expected {expected}"):
        read_tof_walk(tmp_path / "w")


def test_wrong_count_in_posiciones(tmp_path):
    write_tof_walk(tmp_path / "w", **_walk(n=2))
    with open(tmp_path / "w" / "posiciones.txt", "a") as fh:
        fh.write("1 2 3\n")
    with pytest.raises(DatasetError, match=r"amplitudes\.dat: .* expected .*·3"):
        read_tof_walk(tmp_path / "w")


@pytest.mark.parametrize(
    "name", ["amplitudes.dat", "distancias.dat", "x.dat", "z.dat", "posiciones.txt"]
)
def test_missing_file(tmp_path, name):
    write_tof_walk(tmp_path / "w", **_walk(n=1))
    (tmp_path / "w" / name).unlink()
    with pytest.raises(DatasetError, match=name.replace(".", r"\.")):
        read_tof_walk(tmp_path / "w")


def test_corrupted_pose_lines(tmp_path):
    write_tof_walk(tmp_path / "w", **_walk(n=2))
    (tmp_path / "w" / "posiciones.txt").write_text("0 0 0\n1 2\n")
    with pytest.raises(DatasetError, match=r"posiciones\.txt, line 2: expected 3 fields"):
        read_tof_walk(tmp_path / "w")
    (tmp_path / "w" / "posiciones.txt").write_text("0 0 0\n1 2 abc\n")
    with pytest.raises(DatasetError, match="line 2: not numbers"):
        read_tof_walk(tmp_path / "w")


def test_true_poses_count_mismatch(tmp_path):
    write_tof_walk(tmp_path / "w", **_walk(n=2), true_poses=np.zeros((2, 3)))
    (tmp_path / "w" / "poses_true.txt").write_text("0 0 0\n")
    with pytest.raises(DatasetError, match=r"poses_true\.txt: 1 poses"):
        read_tof_walk(tmp_path / "w")


def test_corrupted_mat(tmp_path):
    write_tof_walk(tmp_path / "w", **_walk(n=1))
    (tmp_path / "w" / "secuencia.mat").write_bytes(b"garbage" * 10)
    with pytest.raises(DatasetError, match=r"secuencia\.mat"):
        read_tof_walk(tmp_path / "w").mat()


def test_writer_validation_and_atomicity(tmp_path):
    d = _walk(n=2)
    bad = dict(d, x=d["x"][:1])
    with pytest.raises(InputError, match="equal frame counts"):
        write_tof_walk(tmp_path / "w", **bad)
    with pytest.raises(InputError, match=r"\(n, 144, 176\)"):
        write_tof_walk(tmp_path / "w", **dict(d, z=np.zeros((2, 176, 144), np.int16)))
    with pytest.raises(InputError, match="uint16"):
        write_tof_walk(tmp_path / "w", **dict(d, distances=d["distances"].astype(np.int32) - 1))
    with pytest.raises(InputError, match="odometry"):
        write_tof_walk(tmp_path / "w", **dict(d, odometry=np.zeros((3, 3))))
    assert list(tmp_path.iterdir()) == []
    write_tof_walk(tmp_path / "w", **d)
    with pytest.raises(DatasetError, match="already exists"):
        write_tof_walk(tmp_path / "w", **d)
    write_tof_walk(tmp_path / "w", **_walk(n=1), overwrite=True)
    assert len(read_tof_walk(tmp_path / "w")) == 1


def test_index_errors(tmp_path):
    w = read_tof_walk(write_tof_walk(tmp_path / "w", **_walk(n=2)))
    with pytest.raises(IndexError):
        w[2]
    with pytest.raises(TypeError):
        w["a"]
    assert len(list(w)) == 2
    with pytest.raises(ValueError):
        w.distances[0, 0, 0] = 1  # read-only memmap


def test_huge_and_non_utf8_poses_are_refused(tmp_path):
    write_tof_walk(tmp_path / "w", **_walk(n=2))
    pose_file = tmp_path / "w" / "posiciones.txt"
    pose_file.write_text("0 0 0\n1e300 2 3\n")
    with pytest.raises(DatasetError, match=r"posiciones\.txt, line 2: .* beyond ±1e7 mm"):
        read_tof_walk(tmp_path / "w")
    pose_file.write_bytes(b"0 0 0\n1 2 3 \xe9\n")
    with pytest.raises(DatasetError, match="byte 0xe9 at offset 12 is not UTF-8"):
        read_tof_walk(tmp_path / "w")


@pytest.mark.parametrize("kind", ["folder", "fifo", "dangling"])
def test_a_dat_that_is_not_a_file(tmp_path, kind):
    import os

    write_tof_walk(tmp_path / "w", **_walk(n=1))
    p = tmp_path / "w" / "x.dat"
    p.unlink()
    if kind == "folder":
        p.mkdir()
    elif kind == "fifo":
        os.mkfifo(p)
    else:
        os.symlink(tmp_path / "nonexistent", p)
    with pytest.raises(DatasetError, match=r"x\.dat: (a folder|a FIFO|a dangling link|no such)"):
        read_tof_walk(tmp_path / "w")


def _mat_elements(raw: bytes) -> tuple[bytes, list[int], bytes]:
    """Header, the data types of the top-level elements, and their decompressed bytes."""
    import zlib

    pos, types, body = 128, [], b""
    while pos < len(raw):
        mdtype, nbytes = np.frombuffer(raw[pos : pos + 8], "<u4")
        types.append(int(mdtype))
        chunk = raw[pos + 8 : pos + 8 + nbytes]
        body += zlib.decompress(chunk) if mdtype == 15 else raw[pos : pos + 8] + chunk
        pos += 8 + int(nbytes) + (-int(nbytes) % 8 if mdtype != 15 else 0)
    return raw[:128], types, body


@pytest.mark.parametrize("n", [0, 1, 3])
def test_secuencia_mat_is_scipys_layout(tmp_path, monkeypatch, n):
    """The one-pass writer lays out every variable as scipy.io.savemat does."""
    import io

    import scipy.io

    import cinav.datasets.tof_walk as tw

    monkeypatch.setattr(tw, "_DEFLATE_CHUNK", 20_000)  # several deflate pieces per element
    d = _walk(n=n, seed=4)
    cam = [np.arange(3 * (k + 2), dtype=float).reshape(-1, 3) for k in range(n)]
    out = write_tof_walk(tmp_path / "w", **d, clouds_camera=cam)
    header, types, body = _mat_elements((out / "secuencia.mat").read_bytes())
    assert types == [15] * 8  # one compressed element per variable, as before

    def cell(seq):
        c = np.empty((len(seq),), dtype=object)
        for k, item in enumerate(seq):
            c[k] = item
        return c.reshape(-1, 1)

    mdict = {
        "imagenesAmp": cell(list(d["amplitudes"])),
        "imagenesDist": cell(list(d["distances"])),
        "imagenesX": cell(list(d["x"])),
        "imagenesY": cell(list(d["y"])),
        "imagenesZ": cell(list(d["z"])),
        "posiciones": d["odometry"],
        "secuenciaPuntos": cell(cam),
        "secuenciaPuntosRobot": cell([np.zeros((0, 3)) for _ in range(n)]),
    }
    ref = io.BytesIO()
    scipy.io.savemat(ref, mdict, do_compression=False)
    assert body == ref.getvalue()[128:]
    assert header[116:] == ref.getvalue()[116:128]
    assert header[:116].startswith(b"MATLAB 5.0 MAT-file")
    if n:
        m = scipy.io.loadmat(out / "secuencia.mat")
        np.testing.assert_array_equal(m["imagenesZ"][n - 1, 0], d["z"][n - 1])
