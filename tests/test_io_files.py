"""cinav.io.files: the one validation layer for files read and written (odd files, bombs)."""

from __future__ import annotations

import os
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cinav.datasets.image_sequence import load_image
from cinav.errors import ConfigError, DatasetError
from cinav.io.files import check_output, check_regular_file, open_image, read_bytes, read_text
from cinav.io.text import read_numeric_rows


def bmp_header(width: int, height: int, bits: int = 8) -> bytes:
    """A BMP file header + BITMAPINFOHEADER declaring width × height, with no pixels."""
    info = struct.pack("<IiiHHIIiiII", 40, width, height, 1, bits, 0, 0, 2835, 2835, 0, 0)
    return b"BM" + struct.pack("<IHHI", 14 + len(info), 0, 0, 14 + len(info)) + info


@pytest.fixture
def odd_files(tmp_path):
    loop = tmp_path / "loop.bmp"
    os.symlink(loop, loop)
    dangling = tmp_path / "dangling.txt"
    os.symlink(tmp_path / "nonexistent", dangling)
    fifo = tmp_path / "fifo.txt"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.txt"
    folder.mkdir()
    return {"loop": loop, "dangling": dangling, "fifo": fifo, "folder": folder}


@pytest.mark.parametrize(
    ("kind", "why"),
    [
        ("loop", "cannot be read"),
        ("dangling", "a dangling link"),
        ("fifo", "a FIFO"),
        ("folder", "a folder"),
    ],
)
def test_odd_files_are_named_not_raw_oserrors(odd_files, kind, why):
    path = odd_files[kind]
    with pytest.raises(DatasetError, match=why) as info:
        read_text(path, what="a pose file")
    assert str(path) in str(info.value)
    with pytest.raises(DatasetError, match=why):
        read_numeric_rows(path, 8, "8 fields")
    with pytest.raises(DatasetError, match=why):
        load_image(path)


def test_a_name_over_255_bytes(tmp_path):
    with pytest.raises(DatasetError, match="cannot be read"):
        check_regular_file(tmp_path / ("x" * 300), what="an image")


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads a file of mode 000")
def test_unreadable_file(tmp_path):
    p = tmp_path / "secret.dat"
    p.write_bytes(b"1 2 3")
    p.chmod(0)
    with pytest.raises(DatasetError, match="Permission denied"):
        read_bytes(p, what="a .dat file", max_bytes=100)


def test_size_bound_and_utf8(tmp_path):
    p = tmp_path / "t.txt"
    p.write_bytes(b"0 1 2\n" * 10)
    with pytest.raises(DatasetError, match="60 bytes, more than the 59"):
        read_bytes(p, what="a table", max_bytes=59)
    p.write_bytes(b"1 2 caf\xe9\n")
    with pytest.raises(DatasetError, match="byte 0xe9 at offset 7 is not UTF-8"):
        read_text(p, what="a table")
    p.write_bytes(b"\xef\xbb\xbf1 2\n")
    assert read_text(p, what="a table") == "1 2\n"


def test_image_bomb_header_is_refused_before_decoding(tmp_path):
    p = tmp_path / "imagen_0003.bmp"
    p.write_bytes(bmp_header(60000, 60000))
    with pytest.raises(DatasetError, match=r"imagen_0003\.bmp: .*(decompression bomb|more than)"):
        load_image(p)
    p.write_bytes(bmp_header(9000, 9000))  # under Pillow's own limit, over cinav's
    with pytest.raises(DatasetError, match="9000×9000 pixels, more than the 67108864"):
        load_image(p)
    with pytest.raises(DatasetError, match="declares 200×100 pixels, more than the 10000"):
        p.write_bytes(bmp_header(200, 100))
        with open_image(p, what="a small image", max_pixels=10_000):
            pass


def test_check_output(tmp_path):
    inp = tmp_path / "walk" / "posiciones.txt"
    inp.parent.mkdir()
    inp.write_text("0 0 0 0\n")
    assert check_output(tmp_path / "o.tum") == tmp_path / "o.tum"
    with pytest.raises(ConfigError, match=r"--out .*nosuch.*: the folder .*nosuch does not exist"):
        check_output(tmp_path / "nosuch" / "o.tum")
    with pytest.raises(ConfigError, match="is a folder"):
        check_output(tmp_path)
    with pytest.raises(ConfigError, match="is one of the inputs"):
        check_output(inp, inputs=[inp.parent / "." / "posiciones.txt"])
    with pytest.raises(ConfigError, match=r"--reference-out .* is one of the inputs"):
        check_output(inp.parent, option="--reference-out", inputs=[inp], folder=True)
    with pytest.raises(ConfigError, match="exists and is not a folder"):
        check_output(inp, folder=True)
    assert check_output(tmp_path / "new_folder", folder=True)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.binary(max_size=400))
def test_fuzz_text_table_raises_only_dataset_error(tmp_path, data):
    p = tmp_path / "fuzz.txt"
    p.write_bytes(data)
    try:
        rows, lines = read_numeric_rows(p, 3, "3 numbers")
    except DatasetError:
        return
    assert np.isfinite(rows).all() and rows.shape[1] == 3 and len(lines) == len(rows)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.binary(max_size=300), prefix=st.sampled_from([b"", b"BM", b"\x89PNG\r\n\x1a\n"]))
def test_fuzz_image_reader_raises_only_dataset_error(tmp_path, data, prefix):
    p = tmp_path / "fuzz.png"
    p.write_bytes(prefix + data)
    try:
        image = load_image(p)
    except DatasetError:
        return
    assert image.dtype == np.uint8 and image.ndim == 2
