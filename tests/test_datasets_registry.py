"""The dataset registry: ``FORMATS`` and ``cinav.datasets.open``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import cinav.datasets as datasets
from cinav.datasets import (
    FORMATS,
    FRAME_SHAPE,
    FrameAlignedTraversals,
    OpticalTravel,
    OpticalWalk,
    detect_format,
    write_travel,
)
from cinav.errors import DatasetError


def write_small_travel(folder: Path, n: int = 2) -> Path:
    frames = (np.full(FRAME_SHAPE, k, np.uint8) for k in range(n))
    return write_travel(folder, frames, np.zeros((n, 3)))


def write_image_folders(parent: Path, counts: dict[str, int]) -> Path:
    for name, n in counts.items():
        (parent / name).mkdir(parents=True)
        for k in range(n):
            Image.fromarray(np.full((3, 4), k, np.uint8)).save(parent / name / f"{k}.png")
    return parent


def assert_lists_formats(message: str) -> None:
    assert "known formats:" in message and "\n" not in message
    for name, entry in FORMATS.items():
        assert f"{name} ({entry.description})" in message


def test_formats_is_a_plain_dict_of_detector_loader_description():
    assert type(FORMATS) is dict
    assert list(FORMATS) == [
        "nav-walk",
        "optical-walk",
        "tof-walk",
        "7scenes",
        "tum-rgbd",
        "rosbag",
        "optical-travel",
        "frame-aligned",
    ]
    for detect, load, description in FORMATS.values():
        assert callable(detect) and callable(load)
        assert isinstance(description, str) and description and "\n" not in description
    assert FORMATS["optical-travel"].load is datasets.read_travel
    assert set(datasets.__all__) <= set(dir(datasets)) and "open" in datasets.__all__


def test_open_recognises_a_travel(tmp_path):
    folder = write_small_travel(tmp_path / "01")
    assert detect_format(folder) == "optical-travel"
    travel = datasets.open(folder)
    assert isinstance(travel, OpticalTravel) and len(travel) == 2
    assert int(travel[1][0, 0]) == 1


def test_open_recognises_a_walk_before_frame_aligned(tmp_path):
    for name in ("01", "02"):
        write_small_travel(tmp_path / "walk" / name)
    walk_dir = tmp_path / "walk"
    # A walk also has two subfolders of images, so the detectors' order decides.
    assert FORMATS["frame-aligned"].detect(walk_dir)
    assert detect_format(walk_dir) == "optical-walk"
    walk = datasets.open(str(walk_dir))
    assert isinstance(walk, OpticalWalk) and len(walk) == 2 and walk[0].name == "01"


def test_open_recognises_frame_aligned_traversals(tmp_path):
    parent = write_image_folders(tmp_path / "route", {"summer": 3, "winter": 3})
    assert detect_format(parent) == "frame-aligned"
    trav = datasets.open(parent)
    assert isinstance(trav, FrameAlignedTraversals)
    assert trav.names == ("summer", "winter") and trav.n_frames == 3


def test_frame_aligned_with_unequal_counts_reports_the_counts(tmp_path):
    parent = write_image_folders(tmp_path / "route", {"summer": 3, "winter": 2})
    with pytest.raises(DatasetError, match=r"summer: 3; .*winter: 2"):
        datasets.open(parent)


@pytest.mark.parametrize(
    "make",
    [
        lambda root: root,  # empty folder
        lambda root: write_image_folders(root / "one", {"only": 2}) / "only",  # plain images
        lambda root: write_image_folders(root / "single", {"only": 2}),  # one traversal
        lambda root: (root / "notes.txt", (root / "notes.txt").write_text("hi"))[0],  # a file
    ],
)
def test_open_lists_the_known_formats_for_an_unknown_folder(tmp_path, make):
    path = make(tmp_path)
    assert detect_format(path) is None
    with pytest.raises(
        DatasetError, match=r"not a dataset (folder|file) of a known format"
    ) as info:
        datasets.open(path)
    assert str(path) in str(info.value)
    assert_lists_formats(str(info.value))


def test_open_a_missing_path(tmp_path):
    with pytest.raises(DatasetError, match=r"missing: no such file or folder") as info:
        datasets.open(tmp_path / "missing")
    assert_lists_formats(str(info.value))
    assert detect_format(tmp_path / "missing") is None


def test_open_with_a_named_format(tmp_path):
    folder = write_small_travel(tmp_path / "walk" / "01")
    assert isinstance(datasets.open(folder, format="optical-travel"), OpticalTravel)
    with pytest.raises(DatasetError, match=r"no travel folders 01, 02"):
        datasets.open(folder, format="optical-walk")
    with pytest.raises(DatasetError, match="unknown dataset format 'tum'") as info:
        datasets.open(folder, format="tum")
    assert_lists_formats(str(info.value))


def test_travel_errors_pass_through_open(tmp_path):
    folder = write_small_travel(tmp_path / "01")
    (folder / "imagen_0002.bmp").unlink()
    with pytest.raises(DatasetError, match=r"imagen_0002\.bmp: missing"):
        datasets.open(folder)
