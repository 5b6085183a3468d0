"""Frame-aligned traversals (image folders whose i-th frames show the same place)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import cinav.datasets
from cinav.datasets import (
    FrameAlignedTraversals,
    ImageSequence,
    read_image_sequence,
    read_traversals,
)
from cinav.datasets.image_sequence import load_image, natural_key
from cinav.errors import DatasetError, InputError


def gray(value: int, shape=(4, 6)) -> np.ndarray:
    return np.full(shape, value, dtype=np.uint8)


def make_traversal(folder: Path, n: int, *, offset: int = 0, ext: str = ".png") -> Path:
    """n frames ``Image000…``; frame k is gray level 10·k + offset (lossless PNG)."""
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        Image.fromarray(gray(10 * k + offset)).save(folder / f"Image{k:03d}{ext}")
    return folder


@pytest.fixture
def parent(tmp_path) -> Path:
    root = tmp_path / "route"
    make_traversal(root / "night", 5, offset=1)
    make_traversal(root / "day", 5, offset=2)
    make_traversal(root / "dusk", 5, offset=3, ext=".bmp")
    (root / "notes").mkdir()  # no images: not a traversal
    (root / "README.md").write_text("route")
    return root


def test_natural_order_case_insensitive_and_only_images(tmp_path):
    folder = tmp_path / "seq"
    folder.mkdir()
    for name, value in [("Image10.PNG", 10), ("image1.png", 1), ("Image2.Jpeg", 2)]:
        fmt = "JPEG" if name.lower().endswith("jpeg") else "PNG"
        Image.fromarray(gray(value, (8, 8))).save(folder / name, format=fmt)
    (folder / "notes.txt").write_text("not an image")
    (folder / "._image0.png").write_bytes(b"AppleDouble junk")
    (folder / "sub.png").mkdir()
    seq = read_image_sequence(folder)
    assert [p.name for p in seq.paths] == ["image1.png", "Image2.Jpeg", "Image10.PNG"]
    assert seq.name == "seq" and seq.folder == folder and len(seq) == 3
    assert seq[0][0, 0] == 1 and seq[-1][0, 0] == 10
    assert abs(int(seq[1][0, 0]) - 2) <= 1  # JPEG: lossy
    assert sorted(["a10", "a9", "A1", "b"], key=natural_key) == ["A1", "a9", "a10", "b"]


def test_frames_are_grayscale_uint8_by_default_and_rgb_on_request(tmp_path):
    folder = tmp_path / "seq"
    folder.mkdir()
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[0, 0] = (255, 0, 0)
    rgb[0, 1] = (0, 255, 0)
    rgb[0, 2] = (0, 0, 255)
    rgb[1, :] = (90, 90, 90)
    Image.fromarray(rgb).save(folder / "a.png")
    Image.fromarray(rgb).convert("RGBA").save(folder / "b.png")
    frame = read_image_sequence(folder)[0]
    assert frame.dtype == np.uint8 and frame.shape == (2, 3)
    # ITU-R 601-2 luma: 0.299·255 = 76.2, 0.587·255 = 149.7, 0.114·255 = 29.1; gray stays.
    np.testing.assert_array_equal(frame, [[76, 150, 29], [90, 90, 90]])
    np.testing.assert_array_equal(read_image_sequence(folder)[1], frame)  # alpha dropped
    color = read_image_sequence(folder, color=True)
    np.testing.assert_array_equal(color[0], rgb)
    assert color.frame_shape == (2, 3, 3) and read_image_sequence(folder).frame_shape == (2, 3)


def test_sixteen_bit_images_keep_their_high_byte(tmp_path):
    path = tmp_path / "depth.png"
    Image.fromarray(np.array([[0, 255, 256, 65535]], np.uint16)).save(path)
    np.testing.assert_array_equal(load_image(path), [[0, 0, 1, 255]])
    assert load_image(path, color=True).shape == (1, 4, 3)


def test_unreadable_images_fail_on_access_naming_the_file(tmp_path):
    folder = make_traversal(tmp_path / "seq", 3)
    (folder / "Image001.png").write_bytes(b"not a png")
    seq = read_image_sequence(folder)
    seq[0]
    with pytest.raises(DatasetError, match=r"Image001\.png: cannot read the image"):
        seq[1]
    (folder / "Image002.png").unlink()
    with pytest.raises(DatasetError, match=r"Image002\.png: image file missing"):
        seq[2]
    Image.fromarray(np.zeros((2, 2), np.float32)).save(folder / "float.tiff")
    with pytest.raises(DatasetError, match=r"float\.tiff: floating-point image"):
        load_image(folder / "float.tiff")


def test_read_traversals_from_a_parent_folder(parent):
    trav = read_traversals(parent)
    assert isinstance(trav, FrameAlignedTraversals)
    assert trav.names == ("day", "dusk", "night")
    assert len(trav) == 3 and trav.n_frames == 5 and trav.folder == parent
    assert isinstance(trav["night"], ImageSequence) and trav[0] is trav["day"]
    assert "dusk" in trav and "notes" not in trav
    assert [s.name for s in trav] == ["day", "dusk", "night"]
    # Frame k of every traversal is the same place: gray 10·k + offset.
    assert [int(trav[name][3][0, 0]) for name in trav.names] == [32, 33, 31]
    assert trav.positions is None
    with pytest.raises(KeyError, match="no traversal 'noon'"):
        trav["noon"]


def test_names_select_subfolders_or_label_folders(parent, tmp_path):
    picked = read_traversals(parent, names=["night", "day"])
    assert picked.names == ("night", "day") and int(picked[0][0][0, 0]) == 1
    with pytest.raises(DatasetError, match=r"no subfolder of images named 'notes'"):
        read_traversals(parent, names=["day", "notes"])
    labelled = read_traversals([parent / "day", parent / "night"], names=["map", "query"])
    assert labelled.names == ("map", "query") and labelled.folder is None
    assert labelled["query"].folder == parent / "night"
    with pytest.raises(InputError, match="names has 1 entries for 2 folders"):
        read_traversals([parent / "day", parent / "night"], names=["map"])
    with pytest.raises(InputError, match="names must be distinct"):
        read_traversals(parent, names=["day", "day"])
    other = make_traversal(tmp_path / "other" / "day", 5)
    with pytest.raises(InputError, match="pass names="):
        read_traversals([parent / "day", other])


def test_different_image_counts_name_each_folder_and_count(parent):
    (parent / "dusk" / "Image004.bmp").unlink()
    with pytest.raises(DatasetError, match="same number of images") as info:
        read_traversals(parent)
    message = str(info.value)
    for name, count in [("day", 5), ("dusk", 4), ("night", 5)]:
        assert f"{parent / name}: {count}" in message


def test_empty_and_missing_folders(parent, tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DatasetError, match=r"empty: no images"):
        read_traversals([parent / "day", empty])
    with pytest.raises(DatasetError, match=r"gone: no such folder"):
        read_traversals([parent / "day", tmp_path / "gone"])
    with pytest.raises(DatasetError, match=r"gone: no such folder"):
        read_traversals(tmp_path / "gone")
    with pytest.raises(InputError, match="at least 2 folders"):
        read_traversals([parent / "day"])
    lonely = tmp_path / "lonely"
    make_traversal(lonely / "only", 2)
    with pytest.raises(DatasetError, match=r"need at least 2 subfolders of images, found 1: only"):
        read_traversals(lonely)


def test_ground_truth_is_the_same_index_within_a_tolerance(parent):
    trav = read_traversals(parent)  # 5 frames each
    np.testing.assert_array_equal(trav.ground_truth(2), [2])
    np.testing.assert_array_equal(trav.ground_truth(2, tolerance=1), [1, 2, 3])
    np.testing.assert_array_equal(trav.ground_truth(0, tolerance=2), [0, 1, 2])
    np.testing.assert_array_equal(trav.ground_truth(4, tolerance=9), [0, 1, 2, 3, 4])
    assert trav.ground_truth(1, 3, tolerance=2) is True
    assert trav.ground_truth(1, 4, tolerance=2) is False
    assert trav.is_match(3, 3) and not trav.is_match(3, 2)
    assert trav.is_match(np.int64(3), 2, tolerance=1)
    np.testing.assert_array_equal(
        trav.ground_truth([0, 1, 4], [2, 2, 2], tolerance=1), [False, True, False]
    )
    band = trav.ground_truth_matrix(tolerance=1)
    assert band.shape == (5, 5) and band.sum() == 5 + 2 * 4
    np.testing.assert_array_equal(band, band.T)
    np.testing.assert_array_equal(trav.ground_truth_matrix(), np.eye(5, dtype=bool))
    for bad in [lambda: trav.ground_truth(5), lambda: trav.ground_truth(-1)]:
        with pytest.raises(InputError, match=r"query_index must lie in \[0, 5\)"):
            bad()
    with pytest.raises(InputError, match="map_index must lie"):
        trav.is_match(0, 5)
    with pytest.raises(InputError, match="tolerance must be ≥ 0"):
        trav.ground_truth(0, tolerance=-1)
    with pytest.raises(InputError, match="integer number of frames"):
        trav.ground_truth(0, tolerance=1.5)
    with pytest.raises(InputError, match="integer frame index"):
        trav.ground_truth(1.0)
    with pytest.raises(InputError, match="one integer"):
        trav.ground_truth([1, 2])
    with pytest.raises(InputError, match="two integers"):
        trav.is_match([1, 2], [1, 2])


def test_positions_file_of_the_parent(parent):
    (parent / "gp_pos.csv").write_text("".join(f"{k / 4},{1 - k / 4}\n" for k in range(5)))
    trav = read_traversals(parent)
    assert trav.positions.shape == (5, 2)
    np.testing.assert_allclose(trav.positions[:, 0], [0, 0.25, 0.5, 0.75, 1])
    (parent / "gp_pos.csv").write_text("0,1\n1,0\n")
    with pytest.raises(DatasetError, match=r"gp_pos\.csv: 2 rows, but the traversals have 5"):
        read_traversals(parent)
    (parent / "gp_pos.csv").write_text("x,y\n" + "0,1\n" * 5)
    with pytest.raises(DatasetError, match=r"gp_pos\.csv: expected one row of comma-separated"):
        read_traversals(parent)


def test_slices_are_lazy_sequences_and_to_array_stacks(parent):
    seq = read_traversals(parent)["day"]
    sub = seq[1::2]
    assert isinstance(sub, ImageSequence) and len(sub) == 2 and sub.name == "day"
    np.testing.assert_array_equal(sub.to_array()[:, 0, 0], [12, 32])
    with pytest.raises(IndexError, match="frame 5 out of range"):
        seq[5]
    Image.fromarray(gray(0, (3, 3))).save(parent / "day" / "Image002.png")
    with pytest.raises(DatasetError, match=r"Image002\.png: shape \(3, 3\)"):
        seq.to_array()


# --- the real data (skipped when absent) -------------------------------------------------------


def test_gardens_point_walking(gardens_point):
    trav = read_traversals(gardens_point)
    assert trav.names == ("day_left", "day_right", "night_right")
    assert len(trav) == 3 and trav.n_frames == 200
    assert all(len(s) == 200 for s in trav)
    assert [p.name for p in trav["night_right"].paths[:3]] == [
        "Image000.jpg",
        "Image001.jpg",
        "Image002.jpg",
    ]
    expected = {"day_left": (540, 960), "day_right": (540, 960), "night_right": (360, 640)}
    for name, shape in expected.items():
        for index in (0, 137, -1):
            frame = trav[name][index]
            assert frame.dtype == np.uint8 and frame.shape == shape
        assert 20 < trav[name][100].mean() < 235  # a real picture, not a blank
    assert trav.positions.shape == (200, 2)
    assert trav.positions.min() >= 0 and trav.positions.max() <= 1
    opened = cinav.datasets.open(gardens_point)
    assert isinstance(opened, FrameAlignedTraversals)
    assert opened.names == trav.names and opened.n_frames == 200
