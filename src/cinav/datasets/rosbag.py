"""ROS bags (ROS 1 ``.bag`` files and ROS 2 bag folders) as depth sequences with odometry.

Read with the pure-Python ``rosbags`` package (``pip install cinav[ros]``), no ROS install
needed. A depth topic (``sensor_msgs/Image`` with encoding ``16UC1`` in millimetres or
``32FC1`` in metres, or ``sensor_msgs/PointCloud2`` with float32 ``x y z`` fields) gives the
frames; a ``nav_msgs/Odometry`` topic, when present, gives a planar pose per frame (the
odometry message nearest in time, x mm, y mm, θ deg — the thesis's ``posiciones.txt``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cinav.errors import DatasetError

__all__ = ["RosbagDepthSequence", "looks_like_rosbag", "read_rosbag"]

_IMAGE = ("sensor_msgs/msg/Image", "sensor_msgs/Image")
_CLOUD = ("sensor_msgs/msg/PointCloud2", "sensor_msgs/PointCloud2")
_ODOM = ("nav_msgs/msg/Odometry", "nav_msgs/Odometry")


def _any_reader():
    try:
        from rosbags.highlevel import AnyReader
    except ImportError:  # pragma: no cover - depends on the extra
        raise DatasetError(
            "reading ROS bags needs the rosbags package: pip install 'cinav[ros]'"
        ) from None
    return AnyReader


def looks_like_rosbag(path: str | os.PathLike[str]) -> bool:
    """A ROS 1 ``.bag`` file, or a ROS 2 bag folder (``metadata.yaml`` + a db3/mcap file)."""
    p = Path(path)
    if p.is_file():
        return p.suffix == ".bag"
    return (p / "metadata.yaml").is_file() and any(
        f.suffix in (".db3", ".mcap") for f in p.iterdir()
    )


@dataclass
class RosbagDepthSequence:
    """Depth frames and planar odometry read from a bag.

    Attributes
    ----------
    path : Path
    topic : str
        The depth topic read.
    timestamps : ndarray, shape (n,)
        Seconds (the bag's receive time).
    depth : list of ndarray
        Images: (h, w) float metres (NaN invalid); clouds: (k, 3) float metres.
    kind : {"image", "cloud"}
    odometry : ndarray, shape (n, 3) or None
        x mm, y mm, θ deg of the odometry message nearest in time to each frame.
    """

    path: Path
    topic: str
    timestamps: np.ndarray
    depth: list[np.ndarray]
    kind: str
    odometry: np.ndarray | None

    def __len__(self) -> int:
        return len(self.depth)

    def __getitem__(self, i: int) -> np.ndarray:
        return self.depth[i]


def _image(msg, where: str) -> np.ndarray:
    enc = msg.encoding.lower()
    raw = np.asarray(msg.data, dtype=np.uint8)
    dt: np.dtype
    if enc in ("16uc1", "mono16"):
        dt = np.dtype(">u2" if msg.is_bigendian else "<u2")
        a = raw.view(dt).reshape(msg.height, -1)[:, : msg.width].astype(np.float64) / 1000.0
        a[a == 0] = np.nan
    elif enc == "32fc1":
        dt = np.dtype(">f4" if msg.is_bigendian else "<f4")
        a = raw.view(dt).reshape(msg.height, -1)[:, : msg.width].astype(np.float64)
        a[~np.isfinite(a) | (a <= 0)] = np.nan
    else:
        raise DatasetError(
            f"{where}: depth image encoding {msg.encoding!r}; expected 16UC1 or 32FC1"
        )
    return a


def _cloud(msg, where: str) -> np.ndarray:
    fields = {f.name: f for f in msg.fields}
    if not all(k in fields for k in "xyz") or any(fields[k].datatype != 7 for k in "xyz"):
        raise DatasetError(f"{where}: PointCloud2 needs float32 x, y, z fields")
    raw = np.asarray(msg.data, dtype=np.uint8).reshape(-1, msg.point_step)
    end = ">" if msg.is_bigendian else "<"
    cols = [raw[:, fields[k].offset : fields[k].offset + 4].copy().view(end + "f4")[:, 0]
            for k in "xyz"]  # fmt: skip
    pts = np.column_stack(cols).astype(np.float64)
    return pts[np.isfinite(pts).all(axis=1)]


def _yaw(q) -> float:
    return float(np.degrees(np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y**2 + q.z**2))))


def read_rosbag(path: str | os.PathLike[str], *, topic: str | None = None) -> RosbagDepthSequence:
    """Read the depth frames (and odometry) of a ROS 1 or ROS 2 bag.

    Parameters
    ----------
    path : str or path-like
        A ``.bag`` file or a ROS 2 bag folder.
    topic : str, optional
        The depth topic; default: the only Image/PointCloud2 topic (an error lists them if
        there are several).

    Returns
    -------
    RosbagDepthSequence
    """
    p = Path(path)
    if not p.exists():
        raise DatasetError(f"{p}: no such bag")
    AnyReader = _any_reader()
    try:
        with AnyReader([p]) as reader:
            depth_conns = [c for c in reader.connections if c.msgtype in _IMAGE + _CLOUD]
            if topic is not None:
                depth_conns = [c for c in depth_conns if c.topic == topic]
            topics = sorted({c.topic for c in depth_conns})
            if len(topics) != 1:
                raise DatasetError(
                    f"{p}: expected one depth topic (Image or PointCloud2), found "
                    f"{topics or 'none'}; choose one with topic=..."
                )
            odom_conns = [c for c in reader.connections if c.msgtype in _ODOM]
            frames, stamps, kind = [], [], "image"
            for conn, t, raw in reader.messages(connections=depth_conns):
                msg = reader.deserialize(raw, conn.msgtype)
                where = f"{p} {conn.topic} at {t}"
                if conn.msgtype in _IMAGE:
                    frames.append(_image(msg, where))
                else:
                    kind = "cloud"
                    frames.append(_cloud(msg, where))
                stamps.append(t * 1e-9)
            odo_t, odo = [], []
            for conn, t, raw in reader.messages(connections=odom_conns):
                msg = reader.deserialize(raw, conn.msgtype)
                pos, q = msg.pose.pose.position, msg.pose.pose.orientation
                odo_t.append(t * 1e-9)
                odo.append([1000.0 * pos.x, 1000.0 * pos.y, _yaw(q)])
    except DatasetError:
        raise
    except Exception as exc:  # rosbags raises its own reader errors on corrupt bags
        raise DatasetError(f"{p}: cannot read the bag ({type(exc).__name__}: {exc})") from None
    if not frames:
        raise DatasetError(f"{p}: the depth topic {topics[0]} has no messages")
    ts = np.asarray(stamps)
    odometry = None
    if odo:
        ot = np.asarray(odo_t)
        nearest = np.abs(ts[:, None] - ot[None, :]).argmin(axis=1)
        odometry = np.asarray(odo, dtype=np.float64)[nearest]
    return RosbagDepthSequence(p, topics[0], ts, frames, kind, odometry)
