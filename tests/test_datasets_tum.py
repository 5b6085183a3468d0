"""Tests of the TUM RGB-D layout reader (cinav.datasets.tum)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from cinav.datasets.tum import associate, read_tum_rgbd
from cinav.errors import DatasetError


def _write(root, stamps=(1.00, 1.10, 1.20), gt_stamps=(0.995, 1.105, 1.5)):
    (root / "depth").mkdir(parents=True)
    lines = ["# depth maps", "# timestamp filename"]
    for k, t in enumerate(stamps):
        d = np.full((4, 5), 5000 * (k + 1), np.uint16)
        d[0, 0] = 0
        Image.fromarray(d).save(root / "depth" / f"{t:.6f}.png")
        lines.append(f"{t:.6f} depth/{t:.6f}.png")
    (root / "depth.txt").write_text("\n".join(lines) + "\n")
    gt = ["# ground truth"] + [f"{t} {k} 0 0 0 0 0 1" for k, t in enumerate(gt_stamps)]
    (root / "groundtruth.txt").write_text("\n".join(gt) + "\n")
    return root


def test_read_and_associate(tmp_path):
    seq = read_tum_rgbd(_write(tmp_path / "s"))
    assert len(seq) == 3
    f = seq[1]
    assert f.depth[1, 1] == pytest.approx(2.0) and np.isnan(f.depth[0, 0])
    assert f.timestamp == pytest.approx(1.1)
    np.testing.assert_allclose(seq.poses[0], [0, 0, 0, 0, 0, 0, 1])
    np.testing.assert_allclose(seq.poses[1], [1, 0, 0, 0, 0, 0, 1])
    assert np.all(np.isnan(seq.poses[2]))  # nearest gt 1.5 s is 0.3 s away
    assert len(seq.groundtruth) == 3


def test_associate_nearest():
    assert associate([0.0, 0.5, 1.0], [1.0, 0.0]).tolist() == [1, -1, 0]
    assert associate([0.4], [0.0, 0.5, 1.0], max_difference=0.2).tolist() == [1]
    assert associate([0.0], []).tolist() == [-1]


def test_errors(tmp_path):
    root = _write(tmp_path / "s")
    (root / "depth" / "1.100000.png").unlink()
    with pytest.raises(DatasetError, match=r"depth\.txt, line 4: depth file .* does not exist"):
        read_tum_rgbd(root)
    (root / "depth.txt").write_text("1.0\n")
    with pytest.raises(DatasetError, match=r"depth\.txt, line 1: expected 'timestamp filename'"):
        read_tum_rgbd(root)
    (root / "depth.txt").unlink()
    with pytest.raises(DatasetError, match=r"depth\.txt: no such file"):
        read_tum_rgbd(root)
    root2 = _write(tmp_path / "t")
    (root2 / "groundtruth.txt").write_text("1 2 3\n")
    with pytest.raises(
        DatasetError, match=r"groundtruth\.txt, line 1: TUM trajectory files must have 8"
    ):
        read_tum_rgbd(root2)


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("nan depth/1.000000.png", "bad timestamp 'nan'"),
        ("-inf depth/1.000000.png", "bad timestamp '-inf'"),
        ("1e300 depth/1.000000.png", "bad timestamp '1e300'"),
    ],
)
def test_non_finite_timestamps_are_refused(tmp_path, line, match):
    root = _write(tmp_path / "s")
    (root / "depth.txt").write_text(line + "\n")
    with pytest.raises(DatasetError, match=match):
        read_tum_rgbd(root)


def test_listing_not_utf8_and_odd_files(tmp_path):
    import os

    root = _write(tmp_path / "s")
    (root / "depth.txt").write_bytes(b"# caf\xe9\n1.0 depth/1.000000.png\n")
    with pytest.raises(DatasetError, match=r"depth\.txt: byte 0xe9 at offset 5 is not UTF-8"):
        read_tum_rgbd(root)
    root = _write(tmp_path / "t")
    (root / "groundtruth.txt").unlink()
    os.symlink(tmp_path / "nonexistent", root / "groundtruth.txt")
    with pytest.raises(DatasetError, match=r"groundtruth\.txt: a dangling link"):
        read_tum_rgbd(root)
    (root / "groundtruth.txt").unlink()
    (root / "depth" / "1.100000.png").unlink()
    (root / "depth" / "1.100000.png").mkdir()
    with pytest.raises(DatasetError, match=r"1\.100000\.png: a folder; expected the depth image"):
        read_tum_rgbd(root)


@pytest.mark.parametrize("bad", [float("nan"), -0.1, float("inf"), "0.1", True])
def test_max_difference_is_checked(tmp_path, bad):
    from cinav.errors import ConfigError

    with pytest.raises(ConfigError, match="max_difference: expected a finite number"):
        associate([0.0], [0.0], max_difference=bad)
    with pytest.raises(ConfigError, match="max_difference"):
        read_tum_rgbd(_write(tmp_path / "s"), max_difference=bad)


def test_huge_groundtruth_values_are_refused(tmp_path):
    root = _write(tmp_path / "s")
    (root / "groundtruth.txt").write_text("1.0 1e300 0 0 0 0 0 1\n")
    with pytest.raises(DatasetError, match=r"groundtruth\.txt, line 1: position \(m\) beyond"):
        read_tum_rgbd(root)


@pytest.mark.parametrize("name", ["/etc/passwd", "../outside.png", "depth/../../x.png"])
def test_listed_files_stay_inside_the_sequence(tmp_path, name):
    root = _write(tmp_path / "s")
    (root / "depth.txt").write_text(f"1.0 {name}\n")
    with pytest.raises(DatasetError, match="is outside the sequence folder"):
        read_tum_rgbd(root)
