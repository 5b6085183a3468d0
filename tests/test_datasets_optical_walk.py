"""The thesis's optical walk format (appendix D): write → read round trips and every check."""

from __future__ import annotations

import hashlib
import io
import struct
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from cinav.datasets import FRAME_SHAPE, OpticalTravel, read_travel, read_walk, write_travel
from cinav.errors import CinavError, DatasetError, InputError

H, W = FRAME_SHAPE


def frames_of(n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, FRAME_SHAPE, dtype=np.uint8) for _ in range(n)]


def odometry_of(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed + 100)
    return np.column_stack(
        [np.cumsum(rng.uniform(50, 60, n)), rng.normal(0, 30, n), rng.normal(0, 200, n)]
    )


def folder_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(folder.iterdir()):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def save_image(path: Path, image: Image.Image) -> None:
    image.save(path, format="BMP")


def bmp_16bit(width: int, height: int) -> bytes:
    """A 16 bits-per-pixel (5-5-5) BMP, which Pillow cannot write itself."""
    row = width * 2 + (-width * 2) % 4
    size = row * height
    header = struct.pack("<2sIHHI", b"BM", 54 + size, 0, 0, 54)
    info = struct.pack("<IiiHHIIiiII", 40, width, height, 1, 16, 0, size, 2835, 2835, 0, 0)
    return header + info + bytes(size)


def bmp_4bit_gray(width: int, height: int) -> bytes:
    """A 4 bits-per-pixel BMP with the gray palette 0…15, which Pillow reads as mode "L"."""
    row = (width + 1) // 2 + (-((width + 1) // 2)) % 4
    size = row * height
    offset = 54 + 16 * 4
    header = struct.pack("<2sIHHI", b"BM", offset + size, 0, 0, offset)
    info = struct.pack("<IiiHHIIiiII", 40, width, height, 1, 4, 0, size, 2835, 2835, 16, 0)
    palette = b"".join(bytes((i, i, i, 0)) for i in range(16))
    return header + info + palette + bytes(size)


@pytest.fixture
def travel_dir(tmp_path) -> Path:
    """A valid travel of 4 frames with true poses."""
    return write_travel(
        tmp_path / "01", frames_of(4), odometry_of(4), true_poses=odometry_of(4, seed=1)
    )


# --- writing and reading back --------------------------------------------------------------


def test_round_trip_frames_bit_identical_and_poses_to_the_written_precision(tmp_path):
    frames = frames_of(5)
    odometry = odometry_of(5)
    odometry[0] = [0.0, 0.0, 0.0]
    odometry[1] = [1234.56789, -0.0001, -90.123456]
    true = odometry_of(5, seed=7)
    folder = write_travel(tmp_path / "out" / "01", iter(frames), odometry, true_poses=true)

    travel = read_travel(folder)
    assert isinstance(travel, OpticalTravel)
    assert len(travel) == 5
    assert travel.folder == folder and travel.name == "01"
    assert [p.name for p in travel.image_paths] == [f"imagen_{k:04d}.bmp" for k in range(1, 6)]
    for k in range(5):
        got = travel[k]
        assert got.dtype == np.uint8 and got.shape == (242, 628)
        np.testing.assert_array_equal(got, frames[k])
    rounded = np.array([[round(x, 3), round(y, 3), round(t, 4)] for x, y, t in odometry])
    np.testing.assert_array_equal(travel.odometry, rounded)
    assert travel.odometry.dtype == np.float64 and travel.odometry.shape == (5, 3)
    assert np.abs(travel.odometry - odometry).max() <= 5e-4
    np.testing.assert_allclose(travel.true_poses, true, atol=5e-4)
    np.testing.assert_array_equal(travel.numbers, [1, 2, 3, 4, 5])


def test_written_files_have_the_thesis_layout(tmp_path):
    odometry = [[0, 0, 0], [12.3456, -3, 90.12345], [-0.0004, 1e4, -0.00004]]
    folder = write_travel(tmp_path / "01", frames_of(3), odometry)
    assert sorted(p.name for p in folder.iterdir()) == [
        "imagen_0001.bmp",
        "imagen_0002.bmp",
        "imagen_0003.bmp",
        "posiciones.txt",
    ]
    assert (folder / "posiciones.txt").read_bytes() == (
        b"1 0.000 0.000 0.0000\n2 12.346 -3.000 90.1235\n3 0.000 10000.000 0.0000\n"
    )
    with Image.open(folder / "imagen_0002.bmp") as image:
        assert (image.format, image.mode, image.size) == ("BMP", "L", (628, 242))
    assert (folder / "imagen_0002.bmp").read_bytes()[28] == 8  # bits per pixel


def test_same_input_gives_the_same_bytes(tmp_path):
    a = write_travel(tmp_path / "a", frames_of(3), odometry_of(3), true_poses=odometry_of(3, 1))
    b = write_travel(tmp_path / "b", frames_of(3), odometry_of(3), true_poses=odometry_of(3, 1))
    c = write_travel(tmp_path / "c", frames_of(3), odometry_of(3) + np.array([0, 0, 1e-4]))
    assert folder_digest(a) == folder_digest(b)
    assert folder_digest(a) != folder_digest(c)


def test_frames_are_streamed_one_at_a_time(tmp_path):
    seen = []

    def generator():
        for frame in frames_of(3):
            # The previous frame is already on disk when the next one is asked for.
            seen.append(sorted(p.name for p in tmp_path.glob(".01.*.tmp/imagen_*.bmp")))
            yield frame

    write_travel(tmp_path / "01", generator(), odometry_of(3))
    assert seen == [[], ["imagen_0001.bmp"], ["imagen_0001.bmp", "imagen_0002.bmp"]]


def test_a_generator_that_raises_midway_leaves_nothing_behind(tmp_path):
    def generator():
        yield from frames_of(2)
        raise RuntimeError("simulator crashed")

    with pytest.raises(RuntimeError, match="simulator crashed"):
        write_travel(tmp_path / "walk" / "01", generator(), odometry_of(5))
    assert list((tmp_path / "walk").iterdir()) == []


def test_a_failed_overwrite_keeps_the_old_travel(travel_dir):
    before = folder_digest(travel_dir)

    def generator():
        yield frames_of(1)[0]
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_travel(travel_dir, generator(), odometry_of(2), overwrite=True)
    assert folder_digest(travel_dir) == before
    assert sorted(p.name for p in travel_dir.parent.iterdir()) == ["01"]


def test_overwrite_replaces_an_existing_travel(travel_dir):
    with pytest.raises(DatasetError, match=r"01: already exists; pass overwrite=True"):
        write_travel(travel_dir, frames_of(2), odometry_of(2))
    assert len(read_travel(travel_dir)) == 4
    write_travel(travel_dir, frames_of(2, seed=5), odometry_of(2), overwrite=True)
    travel = read_travel(travel_dir)
    assert len(travel) == 2 and travel.true_poses is None
    np.testing.assert_array_equal(travel[1], frames_of(2, seed=5)[1])
    assert sorted(p.name for p in travel_dir.parent.iterdir()) == ["01"]


def test_overwrite_refuses_a_folder_that_is_not_a_travel(tmp_path):
    other = tmp_path / "thesis"
    other.mkdir()
    (other / "chapter1.tex").write_text("keep me")
    with pytest.raises(DatasetError, match="does not look like a dataset"):
        write_travel(other, frames_of(1), odometry_of(1), overwrite=True)
    assert (other / "chapter1.tex").read_text() == "keep me"
    (tmp_path / "file").write_text("x")
    with pytest.raises(DatasetError, match="not a folder"):
        write_travel(tmp_path / "file", frames_of(1), odometry_of(1), overwrite=True)


@pytest.mark.parametrize(
    ("frames", "odometry", "kwargs", "pattern"),
    [
        (frames_of(2), np.zeros((2, 2)), {}, r"odometry must have shape \(n, 3\)"),
        (frames_of(2), np.zeros((0, 3)), {}, r"odometry must have shape \(n, 3\)"),
        (frames_of(2), [[0, 0, 0], [0, np.nan, 0]], {}, r"odometry row 1 is not finite"),
        (frames_of(2), [["a", 0, 0], [0, 0, 0]], {}, r"odometry must be an array of shape"),
        (frames_of(2), np.zeros((2, 3)), {"true_poses": np.zeros((3, 3))}, r"true_poses.*\(2, 3\)"),
        (frames_of(3), np.zeros((2, 3)), {}, r"frames: more than 2 frames"),
        (frames_of(1), np.zeros((2, 3)), {}, r"frames: 1 frames, but odometry has 2"),
        (
            [frames_of(1)[0], np.zeros((242, 627), np.uint8)],
            np.zeros((2, 3)),
            {},
            r"frames\[1\] must be a \(242, 628\) uint8 array.*\(242, 627\)",
        ),
        (
            [np.zeros((242, 628), np.float64)],
            np.zeros((1, 3)),
            {},
            r"frames\[0\] must be a \(242, 628\) uint8 array.*float64",
        ),
        (5, np.zeros((1, 3)), {}, r"frames must be an iterable"),
    ],
)
def test_write_validates_its_arguments(tmp_path, frames, odometry, kwargs, pattern):
    with pytest.raises(InputError, match=pattern) as info:
        write_travel(tmp_path / "01", frames, odometry, **kwargs)
    assert isinstance(info.value, CinavError)
    assert list(tmp_path.iterdir()) == []


# --- reading: accepted variants ----------------------------------------------------------------


def write_images(folder: Path, numbers, frames=None) -> list[np.ndarray]:
    folder.mkdir(parents=True, exist_ok=True)
    frames = frames or frames_of(len(numbers), seed=3)
    for number, frame in zip(numbers, frames, strict=True):
        save_image(folder / f"imagen_{number:04d}.bmp", Image.fromarray(frame))
    return frames


def test_reader_accepts_the_tolerated_syntax(tmp_path):
    folder = tmp_path / "03"
    frames = write_images(folder, [0, 1, 2])
    text = (
        "\ufeff% recorded 2005, Pioneer 2\r\n"
        "\r\n"
        "#0 0 0 0\r\n"
        "// a comment\r\n"
        "#1\t55.5   -2.25 -1.5e1\r\n"
        "  2 111 -4.5 -30  "
    )
    (folder / "posiciones.txt").write_bytes(text.encode("utf-8"))
    travel = read_travel(folder)
    np.testing.assert_array_equal(travel.numbers, [0, 1, 2])
    np.testing.assert_array_equal(
        travel.odometry, [[0, 0, 0], [55.5, -2.25, -15.0], [111, -4.5, -30]]
    )
    np.testing.assert_array_equal(travel[2], frames[2])
    assert travel.true_poses is None


def test_reader_matches_image_names_by_number_and_any_case(tmp_path):
    folder = tmp_path / "01"
    folder.mkdir()
    frames = frames_of(2)
    save_image(folder / "IMAGEN_1.BMP", Image.fromarray(frames[0]))
    save_image(folder / "imagen_0002.bmp", Image.fromarray(frames[1]))
    (folder / "posiciones.txt").write_text("1 0 0 0\n2 1 0 0\n")
    (folder / "Thumbs.db").write_bytes(b"ignored")
    travel = read_travel(folder)
    assert [p.name for p in travel.image_paths] == ["IMAGEN_1.BMP", "imagen_0002.bmp"]
    np.testing.assert_array_equal(travel[0], frames[0])


def test_gray_palette_bmp_is_mapped_through_its_palette(tmp_path):
    folder = tmp_path / "01"
    folder.mkdir()
    indices = np.tile(np.arange(628) % 256, (242, 1)).astype(np.uint8)
    image = Image.fromarray(indices).convert("P")
    image.putpalette([v for i in range(256) for v in (255 - i,) * 3])  # inverted gray ramp
    save_image(folder / "imagen_0001.bmp", image)
    (folder / "posiciones.txt").write_text("1 0 0 0\n")
    with Image.open(folder / "imagen_0001.bmp") as check:
        assert check.mode == "P"  # Pillow keeps a non-identity gray palette as "P"
    np.testing.assert_array_equal(read_travel(folder)[0], 255 - indices)


def test_indexing_iteration_and_slices(travel_dir):
    travel = read_travel(travel_dir)
    frames = frames_of(4)
    np.testing.assert_array_equal(travel[-1], frames[3])
    np.testing.assert_array_equal(travel[np.int64(2)], frames[2])
    assert [f.sum() for f in travel] == [f.sum() for f in frames]
    with pytest.raises(IndexError, match="frame 4 out of range"):
        travel[4]
    with pytest.raises(IndexError):
        travel[-5]
    with pytest.raises(TypeError, match="integers or slices"):
        travel["1"]
    every_other = travel[::2]
    assert isinstance(every_other, OpticalTravel) and len(every_other) == 2
    np.testing.assert_array_equal(every_other.odometry, travel.odometry[::2])
    np.testing.assert_array_equal(every_other.true_poses, travel.true_poses[::2])
    np.testing.assert_array_equal(every_other[1], frames[2])
    np.testing.assert_array_equal(travel.to_array(), np.stack(frames))
    with pytest.raises(ValueError, match="read-only"):
        travel.odometry[0, 0] = 1.0


def test_frames_are_read_lazily(travel_dir):
    travel = read_travel(travel_dir)
    (travel_dir / "imagen_0003.bmp").unlink()
    (travel_dir / "imagen_0004.bmp").write_bytes(b"garbage")
    np.testing.assert_array_equal(travel[1], frames_of(4)[1])
    with pytest.raises(DatasetError, match=r"imagen_0003\.bmp: image file missing"):
        travel[2]
    with pytest.raises(DatasetError, match=r"imagen_0004\.bmp: not a BMP"):
        travel[3]


# --- reading: every error names the file -------------------------------------------------------


def replace_line(path: Path, lineno: int, text: str) -> None:
    lines = path.read_text().splitlines()
    lines[lineno - 1] = text
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("corrupt", "pattern"),
    [
        (lambda d: (d / "posiciones.txt").unlink(), r"posiciones\.txt: missing"),
        (
            lambda d: replace_line(d / "posiciones.txt", 3, "3 1.0 2.0"),
            r"posiciones\.txt, line 3: expected 4 fields.*found 3: '3 1\.0 2\.0'",
        ),
        (
            lambda d: replace_line(d / "posiciones.txt", 2, "2 1.0 abc 0"),
            r"posiciones\.txt, line 2: y must be a finite number, got 'abc'",
        ),
        (
            lambda d: replace_line(d / "posiciones.txt", 2, "2 1.0 2,5 0"),
            r"posiciones\.txt, line 2: y must be a finite number, got '2,5'",
        ),
        (
            lambda d: replace_line(d / "posiciones.txt", 4, "4 1.0 2 nan"),
            r"posiciones\.txt, line 4: θ must be a finite number, got 'nan'",
        ),
        (
            lambda d: replace_line(d / "posiciones.txt", 1, "1.0 0 0 0"),
            r"posiciones\.txt, line 1: the image number must be an integer.*'1\.0'",
        ),
        (
            lambda d: replace_line(d / "posiciones.txt", 3, "4 0 0 0"),
            r"posiciones\.txt, line 3: image number 4 where 3 was expected",
        ),
        (
            lambda d: (d / "posiciones.txt").write_text("2 0 0 0\n3 0 0 0\n4 0 0 0\n5 0 0 0\n"),
            r"posiciones\.txt, line 1: image numbering must start at 0 or 1, starts at 2",
        ),
        (
            lambda d: (d / "posiciones.txt").write_text("% nothing\n\n"),
            r"posiciones\.txt: no poses",
        ),
        (
            lambda d: (d / "imagen_0002.bmp").unlink(),
            r"imagen_0002\.bmp: missing \(posiciones\.txt lists images 1–4\)",
        ),
        (
            lambda d: write_images(d, [9]),
            r"imagen_0009\.bmp: image 9 has no line in posiciones\.txt",
        ),
        (
            lambda d: write_images(d, [5, 6]),
            r"imagen_0005\.bmp: image 5 has no line.*2 unlisted image files",
        ),
        (
            lambda d: (d / "imagen_2.bmp").write_bytes((d / "imagen_0002.bmp").read_bytes()),
            r"two files for image 2: imagen_0002\.bmp and imagen_2\.bmp",
        ),
        (
            lambda d: replace_line(d / "poses_true.txt", 4, ""),
            r"poses_true\.txt: 3 poses, but posiciones\.txt has 4",
        ),
        (
            lambda d: replace_line(d / "poses_true.txt", 2, "2 0 zero 0"),
            r"poses_true\.txt, line 2: y must be a finite number",
        ),
    ],
)
def test_read_rejects_a_bad_travel_naming_the_file(travel_dir, corrupt, pattern):
    corrupt(travel_dir)
    with pytest.raises(DatasetError, match=pattern):
        read_travel(travel_dir)


def test_read_rejects_a_missing_folder(tmp_path):
    with pytest.raises(DatasetError, match=r"nope: no such folder"):
        read_travel(tmp_path / "nope")


def test_true_poses_numbering_must_match(travel_dir):
    text = (travel_dir / "poses_true.txt").read_text().splitlines()
    renumbered = [f"{k} " + line.split(" ", 1)[1] for k, line in enumerate(text)]
    (travel_dir / "poses_true.txt").write_text("\n".join(renumbered))
    with pytest.raises(DatasetError, match=r"poses_true\.txt: numbering starts at 0"):
        read_travel(travel_dir)


@pytest.mark.parametrize(
    ("make", "pattern"),
    [
        (
            lambda p: save_image(p, Image.new("L", (320, 121))),
            r"imagen_0002\.bmp: 320×121 pixels, 8-bit, Pillow mode 'L'; expected an 8-bit "
            r"grayscale BMP of 628×242",
        ),
        (
            lambda p: save_image(p, Image.new("RGB", (W, H), (7, 7, 7))),
            r"imagen_0002\.bmp: 628×242 pixels, 24-bit, Pillow mode 'RGB'; expected an 8-bit",
        ),
        (
            lambda p: p.write_bytes(bmp_16bit(W, H)),
            r"imagen_0002\.bmp: 628×242 pixels, 16-bit, .*expected an 8-bit grayscale",
        ),
        (
            lambda p: p.write_bytes(bmp_4bit_gray(W, H)),
            r"imagen_0002\.bmp: 628×242 pixels, 4-bit, Pillow mode 'L'",
        ),
        (
            lambda p: save_image(p, Image.new("1", (W, H))),
            r"imagen_0002\.bmp: 628×242 pixels, 1-bit, Pillow mode '1'",
        ),
        (
            lambda p: save_image(p, Image.new("RGB", (W, H), (200, 10, 10)).quantize(colors=4)),
            r"imagen_0002\.bmp: 8-bit BMP with a colour palette",
        ),
        (
            lambda p: Image.new("L", (W, H)).save(p, format="PNG"),
            r"imagen_0002\.bmp: not a BMP file",
        ),
        (
            lambda p: p.write_bytes(p.read_bytes()[:1000]),
            r"imagen_0002\.bmp: unreadable BMP",
        ),
    ],
)
def test_a_bad_image_is_reported_on_access(travel_dir, make, pattern):
    make(travel_dir / "imagen_0002.bmp")
    travel = read_travel(travel_dir)  # cheap checks pass: images are not opened yet
    travel[0]
    with pytest.raises(DatasetError, match=pattern):
        travel[1]


# --- walks -------------------------------------------------------------------------------------


def test_read_walk_sorts_two_digit_travels_and_ignores_the_rest(tmp_path):
    walk_dir = tmp_path / "walk01"
    for name, n in [("03", 1), ("01", 2), ("02", 3)]:
        write_travel(walk_dir / name, frames_of(n, seed=n), odometry_of(n))
    (walk_dir / "plan.pdf").write_bytes(b"%PDF")
    (walk_dir / "notes").mkdir()
    walk = read_walk(walk_dir)
    assert len(walk) == 3 and walk.folder == walk_dir
    assert walk.names == ("01", "02", "03")
    assert [len(t) for t in walk] == [2, 3, 1]
    assert walk[1].name == "02" and walk[-1] is walk.travels[2] and walk["03"] is walk[2]
    np.testing.assert_array_equal(walk["02"][2], frames_of(3, seed=3)[2])
    with pytest.raises(KeyError, match="no travel '04'"):
        walk["04"]


def test_read_walk_without_travels_lists_what_is_there(tmp_path):
    (tmp_path / "images").mkdir()
    (tmp_path / "readme.txt").write_text("")
    with pytest.raises(DatasetError, match=r"no travel folders 01, 02.*holds images, readme\.txt"):
        read_walk(tmp_path)
    with pytest.raises(DatasetError, match="holds nothing"):
        read_walk(tmp_path / "images")


def test_read_walk_reports_a_bad_travel(tmp_path):
    write_travel(tmp_path / "01", frames_of(1), odometry_of(1))
    (tmp_path / "02").mkdir()
    with pytest.raises(DatasetError, match=r"02/posiciones\.txt: missing"):
        read_walk(tmp_path)


def test_error_messages_are_single_lines(travel_dir):
    replace_line(travel_dir / "posiciones.txt", 2, "2 1 2")
    with pytest.raises(DatasetError) as info:
        read_travel(travel_dir)
    assert "\n" not in str(info.value)


def test_hand_made_bmps_are_what_the_tests_above_need():
    # Guard for the test above: Pillow reads the hand-made file as a 16-bit BMP.
    with Image.open(io.BytesIO(bmp_16bit(W, H))) as image:
        assert image.size == (W, H) and image.mode == "RGB"
    assert bmp_16bit(W, H)[28] == 16
    with Image.open(io.BytesIO(bmp_4bit_gray(W, H))) as image:
        assert image.size == (W, H) and image.mode == "L"  # only the header tells it is 4-bit
