"""ROS 2 bags written by the test itself with rosbags' writer (skipped without rosbags)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rosbags")

from cinav import DatasetError
from cinav.datasets import open as open_dataset
from cinav.datasets.rosbag import looks_like_rosbag, read_rosbag


def write_bag(path, depth_frames, poses, *, cloud=False):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    with Writer(path, version=8) as w:
        if cloud:
            PC2, Field = T["sensor_msgs/msg/PointCloud2"], T["sensor_msgs/msg/PointField"]
            dconn = w.add_connection("/points", PC2.__msgtype__, typestore=ts)
        else:
            Image = T["sensor_msgs/msg/Image"]
            dconn = w.add_connection("/depth", Image.__msgtype__, typestore=ts)
        Odom = T["nav_msgs/msg/Odometry"]
        oconn = w.add_connection("/odom", Odom.__msgtype__, typestore=ts)
        for i, (d, (x, y, th)) in enumerate(zip(depth_frames, poses, strict=True)):
            t = 1_000_000_000 * (i + 1)
            hdr = Header(stamp=Time(sec=i + 1, nanosec=0), frame_id="cam")
            if cloud:
                data = np.asarray(d, dtype="<f4")
                fields = [Field(name=n, offset=4 * k, datatype=7, count=1) for k, n in
                          enumerate("xyz")]  # fmt: skip
                msg = PC2(header=hdr, height=1, width=len(data), fields=fields,
                          is_bigendian=False, point_step=12, row_step=12 * len(data),
                          data=data.tobytes() and np.frombuffer(data.tobytes(), np.uint8),
                          is_dense=True)  # fmt: skip
            else:
                mm = np.asarray(d, dtype="<u2")
                msg = Image(header=hdr, height=mm.shape[0], width=mm.shape[1],
                            encoding="16UC1", is_bigendian=0, step=2 * mm.shape[1],
                            data=np.frombuffer(mm.tobytes(), np.uint8))  # fmt: skip
            w.write(dconn, t, ts.serialize_cdr(msg, dconn.msgtype))
            P = T["geometry_msgs/msg/Pose"]
            pose = P(
                position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](
                    x=0.0, y=0.0, z=float(np.sin(th / 2)), w=float(np.cos(th / 2))
                ),
            )
            odom = Odom(
                header=hdr,
                child_frame_id="base",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](
                        linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    ),
                    covariance=np.zeros(36),
                ),
            )
            w.write(oconn, t + 1000, ts.serialize_cdr(odom, oconn.msgtype))


def test_depth_images_and_odometry_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 5000, size=(6, 8)).astype(np.uint16) for _ in range(3)]
    poses = [(0.0, 0.0, 0.0), (0.5, 0.1, 0.2), (1.0, 0.3, 0.5)]
    write_bag(tmp_path / "bag", frames, poses)
    assert looks_like_rosbag(tmp_path / "bag")
    seq = read_rosbag(tmp_path / "bag")
    assert len(seq) == 3 and seq.kind == "image" and seq.topic == "/depth"
    for got, want in zip(seq.depth, frames, strict=True):
        w = want.astype(float) / 1000.0
        w[want == 0] = np.nan
        np.testing.assert_array_equal(got, w)
    np.testing.assert_allclose(seq.odometry[:, :2], np.array(poses)[:, :2] * 1000.0)
    np.testing.assert_allclose(seq.odometry[:, 2], np.degrees(np.array(poses)[:, 2]), atol=1e-9)
    assert type(open_dataset(tmp_path / "bag")).__name__ == "RosbagDepthSequence"


def test_point_clouds(tmp_path):
    clouds = [np.array([[1.0, 2.0, 3.0], [0.5, -1.0, 2.0]]), np.array([[0.0, 0.0, 1.5]])]
    write_bag(tmp_path / "bag", clouds, [(0.0, 0.0, 0.0)] * 2, cloud=True)
    seq = read_rosbag(tmp_path / "bag")
    assert seq.kind == "cloud"
    np.testing.assert_allclose(seq.depth[0], clouds[0], rtol=1e-6)


def test_bad_bags(tmp_path):
    with pytest.raises(DatasetError, match="no such bag"):
        read_rosbag(tmp_path / "missing.bag")
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n garbage")
    with pytest.raises(DatasetError, match=r"bad\.bag"):
        read_rosbag(bad)
