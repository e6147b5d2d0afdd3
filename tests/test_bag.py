"""Reading a tracker's points from bags the tests write with rosbags' writers (tests/bags.py)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rosbags")

from ropeplan.bag import BagError, bag_topics, parse_transform, read_tracked, rigid_transform
from tests.bags import (
    CDCPD_TOPIC,
    TRACKDLO_TOPIC,
    marker_array,
    pointcloud2,
    typestore,
    write_bag,
)

RNG = np.random.default_rng(7)  # any points do: the reader must give back exactly the floats written
POINTS = RNG.uniform(-1.0, 1.0, size=(12, 3))
LAYOUTS = [(1, "bag", "sqlite3"), (2, "folder", "sqlite3"), (2, "folder", "mcap")]


def _bag(tmp_path, messages, *, ros, storage="sqlite3", topic=CDCPD_TOPIC):
    name = "rec.bag" if ros == 1 else f"rec_{storage}"
    return write_bag(tmp_path / name, topic, messages, ros=ros, storage=storage)


@pytest.mark.parametrize(("ros", "_", "storage"), LAYOUTS)
def test_pointcloud2_points_come_back_in_order_with_their_times(tmp_path, ros, _, storage):
    store = typestore(ros)
    pts = POINTS.copy()
    pts[4:6] = np.nan  # occluded
    msgs = [(1.5, pointcloud2(store, pts, stamp=1.25)), (2.5, pointcloud2(store, POINTS[::-1], stamp=2.25))]
    path = _bag(tmp_path, msgs, ros=ros, storage=storage, topic=TRACKDLO_TOPIC)
    assert bag_topics(path) == {TRACKDLO_TOPIC: "sensor_msgs/msg/PointCloud2"}
    got = list(read_tracked(path, TRACKDLO_TOPIC))
    assert [m.time for m in got] == [1.5, 2.5]
    assert [m.stamp for m in got] == pytest.approx([1.25, 2.25])
    assert got[0].frame_id == "world"
    np.testing.assert_allclose(got[0].points, pts.astype(np.float32), equal_nan=True)
    np.testing.assert_allclose(got[1].points, POINTS[::-1].astype(np.float32))


@pytest.mark.parametrize(
    "layout",
    [{"bigendian": True}, {"float64": True}, {"padding": 5}, {"rows": 3}, {"bigendian": True, "float64": True}],
)
def test_pointcloud2_layouts_are_read_as_declared(tmp_path, layout):
    path = _bag(tmp_path, [(1.0, pointcloud2(typestore(2), POINTS, **layout))], ros=2)
    (msg,) = read_tracked(path, CDCPD_TOPIC)
    exact = POINTS if layout.get("float64") else POINTS.astype(np.float32)
    np.testing.assert_array_equal(msg.points, exact)


@pytest.mark.parametrize("ros", [1, 2])
def test_marker_array_line_strip_points_are_in_the_markers_pose(tmp_path, ros):
    path = _bag(tmp_path, [(1.0, marker_array(typestore(ros), POINTS, offset=0.5))], ros=ros)
    (msg,) = read_tracked(path, CDCPD_TOPIC)
    np.testing.assert_allclose(msg.points, POINTS, atol=1e-12)


def test_marker_array_spheres_give_their_positions_in_id_order(tmp_path):
    path = _bag(tmp_path, [(1.0, marker_array(typestore(2), POINTS, kind="spheres"))], ros=2)
    (msg,) = read_tracked(path, CDCPD_TOPIC)
    np.testing.assert_allclose(msg.points, POINTS)


def test_the_transform_maps_the_tracker_frame_to_the_scene(tmp_path):
    path = _bag(tmp_path, [(1.0, pointcloud2(typestore(2), POINTS, float64=True))], ros=2)
    # a quarter turn about z, then 1 m along x: (x, y, z) -> (1 - y, x, z)
    matrix = parse_transform(f"1,0,0,{np.cos(np.pi / 4)},0,0,{np.sin(np.pi / 4)}")
    (msg,) = read_tracked(path, CDCPD_TOPIC, transform=matrix)
    np.testing.assert_allclose(msg.points, np.stack([1 - POINTS[:, 1], POINTS[:, 0], POINTS[:, 2]], axis=1))
    text = tmp_path / "camera.txt"
    np.savetxt(text, matrix)
    np.testing.assert_allclose(parse_transform(str(text)), matrix)
    np.testing.assert_allclose(rigid_transform([1, 0, 0], [2 * np.cos(np.pi / 4), 0, 0, 2 * np.sin(np.pi / 4)]), matrix)


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("1,2,3", "x,y,z,qw,qx,qy,qz"),
        ("0,0,0,0,0,0,0", "quaternion is zero"),
        ("0,0,0,1,0,0,x", "7 numbers"),
    ],
)
def test_a_bad_transform_is_refused_naming_it(text, says):
    with pytest.raises(BagError, match=says) as info:
        parse_transform(text)
    assert info.value.argument == "transform"


def test_a_transform_file_that_is_not_a_rotation_is_refused(tmp_path):
    path = tmp_path / "scaled.txt"
    np.savetxt(path, np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(BagError, match="not a rotation"):
        parse_transform(str(path))


def test_a_missing_topic_lists_the_topics_the_bag_has(tmp_path):
    path = _bag(tmp_path, [(1.0, pointcloud2(typestore(1), POINTS))], ros=1)
    with pytest.raises(BagError, match=r"no topic '/tracker'; its topics: /cdcpd/tracker_points \(sensor_msgs"):
        next(read_tracked(path, "/tracker"))


def test_an_unsupported_message_type_is_named_with_the_supported_ones(tmp_path):
    store = typestore(2)
    msg = store.types["std_msgs/msg/String"](data="hello")
    path = _bag(tmp_path, [(1.0, msg)], ros=2, topic="/chatter")
    with pytest.raises(BagError, match="std_msgs/msg/String, which is not supported; supported: sensor_msgs") as info:
        next(read_tracked(path, "/chatter"))
    assert info.value.argument == "topic"


def test_what_is_not_a_bag_is_refused(tmp_path):
    (tmp_path / "notes.txt").write_text("not a bag")
    (tmp_path / "empty").mkdir()
    (tmp_path / "broken.bag").write_bytes(b"#ROSBAG V2.0\n garbage")
    for path, says in [
        ("missing.bag", "no such file"),
        ("notes.txt", "ROS 1 .bag file or a ROS 2 bag folder"),
        ("empty", "has none"),
        ("broken.bag", "cannot be read as a bag"),
    ]:
        with pytest.raises(BagError, match=says):
            bag_topics(tmp_path / path)


def test_limits_on_what_is_read(tmp_path):
    store = typestore(2)
    path = _bag(tmp_path, [(t, pointcloud2(store, POINTS, stamp=t)) for t in (1.0, 2.0, 3.0)], ros=2)
    assert len(list(read_tracked(path, CDCPD_TOPIC, max_messages=2))) == 2
    with pytest.raises(BagError, match="12 points, more than 10"):
        next(read_tracked(path, CDCPD_TOPIC, max_points=10))
    with pytest.raises(ValueError, match="max_messages"):
        next(read_tracked(path, CDCPD_TOPIC, max_messages=0))
