"""Bags written for the tests with rosbags' own writers, in the layouts trackers record: a ROS 1 ``.bag`` file, a ROS 2
folder of ``metadata.yaml`` and a ``.db3`` (SQLite) or ``.mcap`` file."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

CDCPD_TOPIC = "/cdcpd/tracker_points"
TRACKDLO_TOPIC = "/trackdlo/results_pc"
POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"


def typestore(ros: int) -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)


def header(store: Any, stamp: float, frame_id: str) -> Any:
    types = store.types
    sec = int(stamp)
    time = types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((stamp - sec) * 1e9))
    cls = types["std_msgs/msg/Header"]
    if "seq" in cls.__dataclass_fields__:  # ROS 1
        return cls(seq=0, stamp=time, frame_id=frame_id)
    return cls(stamp=time, frame_id=frame_id)


def pointcloud2(
    store: Any,
    points: NDArray[np.float64],
    *,
    stamp: float = 1.0,
    frame_id: str = "world",
    bigendian: bool = False,
    float64: bool = False,
    padding: int = 0,
    rows: int = 1,
) -> Any:
    """A PointCloud2 of ``points`` (K, 3) laid out as a tracker might: an ``rgb`` field before ``x, y, z``, then
    ``padding`` bytes per point; ``rows`` rows of K / rows points, each row padded by 8 bytes."""
    types = store.types
    field_cls = types["sensor_msgs/msg/PointField"]
    size = 8 if float64 else 4
    order = ">" if bigendian else "<"
    names = ["rgb", "x", "y", "z"]
    fields = [
        field_cls(name=n, offset=4 + size * (i - 1) if i else 0, datatype=7, count=1) for i, n in enumerate(names)
    ]
    for f in fields[1:]:
        f.datatype = 8 if float64 else 7
    step = 4 + 3 * size + padding
    dtype = np.dtype(
        {
            "names": names,
            "formats": [f"{order}f4"] + [f"{order}f{size}"] * 3,
            "offsets": [f.offset for f in fields],
            "itemsize": step,
        }
    )
    width = len(points) // rows
    cloud = np.zeros(len(points), dtype=dtype)
    for i, n in enumerate("xyz"):
        cloud[n] = points[:, i]
    row_step = width * step + 8
    data = np.zeros(rows * row_step, dtype=np.uint8)
    raw = cloud.view(np.uint8).reshape(rows, width * step)
    for r in range(rows):
        data[r * row_step : r * row_step + width * step] = raw[r]
    return types[POINTCLOUD2](
        header=header(store, stamp, frame_id),
        height=rows,
        width=width,
        fields=fields,
        is_bigendian=bigendian,
        point_step=step,
        row_step=row_step,
        data=data,
        is_dense=False,
    )


def marker_array(
    store: Any, points: NDArray[np.float64], *, stamp: float = 1.0, kind: str = "line_strip", offset: float = 0.0
) -> Any:
    """A MarkerArray of ``points``: one LINE_STRIP marker posed ``offset`` along x (its points relative to that
    pose), or (``kind="spheres"``) one SPHERE marker per point with ids in reverse message order."""
    types = store.types
    point, pose_cls = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Pose"]
    quat, vec = types["geometry_msgs/msg/Quaternion"], types["geometry_msgs/msg/Vector3"]
    color = types["std_msgs/msg/ColorRGBA"](r=1.0, g=0.0, b=0.0, a=1.0)
    marker_cls = types["visualization_msgs/msg/Marker"]
    duration = types["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)

    def marker(mid: int, mtype: int, position: Sequence[float], pts: list[Any]) -> Any:
        fields = {
            "header": header(store, stamp, "world"),
            "ns": "rope",
            "id": mid,
            "type": mtype,
            "action": 0,
            "pose": pose_cls(
                position=point(x=position[0], y=position[1], z=position[2]),
                orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
            ),
            "scale": vec(x=0.01, y=0.01, z=0.01),
            "color": color,
            "lifetime": duration,
            "frame_locked": False,
            "points": pts,
            "colors": [],
            "text": "",
            "mesh_resource": "",
            "mesh_use_embedded_materials": False,
        }
        if "texture" in marker_cls.__dataclass_fields__:  # ROS 2 Humble's texture and mesh fields
            blank = np.zeros(0, np.uint8)
            fields["texture_resource"] = ""
            fields["texture"] = types["sensor_msgs/msg/CompressedImage"](
                header=header(store, 0.0, ""), format="", data=blank
            )
            fields["uv_coordinates"] = []
            fields["mesh_file"] = types["visualization_msgs/msg/MeshFile"](filename="", data=blank)
        return marker_cls(**fields)

    if kind == "line_strip":
        pts = [point(x=float(p[0]) - offset, y=float(p[1]), z=float(p[2])) for p in points]
        markers = [marker(0, 4, (offset, 0.0, 0.0), pts)]
    else:
        n = len(points)
        markers = [marker(n - 1 - k, 2, tuple(float(c) for c in points[n - 1 - k]), []) for k in range(n)]
    return types[MARKER_ARRAY](markers=markers)


def write_bag(
    path: Path, topic: str, messages: Sequence[tuple[float, Any]], *, ros: int, storage: str = "sqlite3"
) -> Path:
    """Write ``(time in s, message)`` pairs on ``topic`` to a ROS 1 bag file (``ros=1``) or a ROS 2 bag folder
    (``ros=2``, ``storage`` ``"sqlite3"`` or ``"mcap"``); returns the path to give ``--bag``."""
    store = typestore(ros)
    msgtype = messages[0][1].__msgtype__
    if ros == 1:
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(path) as writer:
            conn = writer.add_connection(topic, msgtype, typestore=store)
            for t, msg in messages:
                writer.write(conn, round(t * 1e9), store.serialize_ros1(msg, msgtype))
        return path
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer2(path, version=9, storage_plugin=plugin) as writer:
        conn = writer.add_connection(topic, msgtype, typestore=store)
        for t, msg in messages:
            writer.write(conn, round(t * 1e9), store.serialize_cdr(msg, msgtype))
    return path
