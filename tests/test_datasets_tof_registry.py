"""The ToF-related formats are in the registry and cinav.datasets.open recognises them."""

from __future__ import annotations

import numpy as np
from PIL import Image

import cinav.datasets as ds
from cinav.datasets.sevenscenes import SevenScenesSequence
from cinav.datasets.tof_walk import TOF_SHAPE, TofWalk, write_tof_walk
from cinav.datasets.tum import TumRgbdSequence


def test_formats_registered():
    for name in ("tof-walk", "7scenes", "tum-rgbd"):
        assert name in ds.FORMATS


def test_open_tof_walk(tmp_path):
    z = np.zeros((1, *TOF_SHAPE), np.uint16)
    zi = z.astype(np.int16)
    write_tof_walk(
        tmp_path / "w", amplitudes=z, distances=z, x=zi, y=zi, z=zi, odometry=np.zeros((1, 3))
    )
    assert ds.detect_format(tmp_path / "w") == "tof-walk"
    assert isinstance(ds.open(tmp_path / "w"), TofWalk)


def test_open_sevenscenes(tmp_path):
    (tmp_path / "s" / "depth").mkdir(parents=True)
    (tmp_path / "s" / "pose").mkdir()
    Image.fromarray(np.full((4, 4), 1000, np.uint16)).save(
        tmp_path / "s/depth/frame-000000.depth.png"
    )
    np.savetxt(tmp_path / "s/pose/frame-000000.pose.txt", np.eye(4))
    assert ds.detect_format(tmp_path / "s") == "7scenes"
    assert isinstance(ds.open(tmp_path / "s"), SevenScenesSequence)


def test_open_tum(tmp_path):
    (tmp_path / "t" / "depth").mkdir(parents=True)
    Image.fromarray(np.full((4, 4), 5000, np.uint16)).save(tmp_path / "t/depth/1.0.png")
    (tmp_path / "t" / "depth.txt").write_text("1.0 depth/1.0.png\n")
    assert ds.detect_format(tmp_path / "t") == "tum-rgbd"
    seq = ds.open(tmp_path / "t")
    assert isinstance(seq, TumRgbdSequence) and seq.groundtruth is None


def test_real_sevenscenes_detected(sevenscenes_seq):
    assert ds.detect_format(sevenscenes_seq) == "7scenes"


def test_tum_with_rgb_folder_not_taken_for_frame_aligned(tmp_path):
    root = tmp_path / "t"
    for sub in ("depth", "rgb"):
        (root / sub).mkdir(parents=True)
        Image.fromarray(np.full((4, 4), 5000, np.uint16)).save(root / sub / "1.0.png")
    (root / "depth.txt").write_text("1.0 depth/1.0.png\n")
    assert ds.detect_format(root) == "tum-rgbd"
