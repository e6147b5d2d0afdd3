"""Read real rope trackers' recordings with ropeplan.bag and report what they hold.

    python benchmarks/tracker_bags.py BAG [BAG ...] [--topic /cdcpd/tracker_points]

The bag is not shipped and nothing is downloaded: give its path. Tried on CDCPD's example recording
``rope_example_11_points_2020-02-26-10-26-45.bag`` (github.com/UM-ARM-Lab/cdcpd, commit c84994a, package licence
BSD per cdcpd/package.xml; the repository has no LICENSE file), a ROS 1 bag of PointCloud2 on
``/cdcpd/tracker_points``. Prints one JSON line per bag: the messages, points per message, occluded points, the
rope's length per message (the sum of the distances between neighbouring points), the frame, and the seconds to
read and rebuild every message's rope with ``rope_from_tracked``.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from ropeplan.bag import bag_topics, read_tracked
from ropeplan.topology.tracking import rope_from_tracked


def summary(path: str, topic: str | None) -> dict[str, object]:
    topics = bag_topics(path)
    chosen = topic or next((t for t, kind in topics.items() if kind.endswith(("PointCloud2", "MarkerArray"))), None)
    if chosen is None:
        return {"bag": path, "topics": topics, "error": "no PointCloud2 or MarkerArray topic"}
    t0 = time.perf_counter()
    messages = list(read_tracked(path, chosen))
    ropes = [rope_from_tracked(m.points) for m in messages if (~np.isnan(m.points[:, 0])).sum() >= 2]
    seconds = time.perf_counter() - t0
    lengths = [float(np.linalg.norm(np.diff(r, axis=0), axis=1).sum()) for r in ropes]
    return {
        "bag": path,
        "topic": chosen,
        "type": topics[chosen],
        "messages": len(messages),
        "span_s": round(messages[-1].time - messages[0].time, 3) if messages else 0.0,
        "points": sorted({len(m.points) for m in messages}),
        "occluded": int(sum(np.isnan(m.points[:, 0]).sum() for m in messages)),
        "frames": sorted({m.frame_id for m in messages}),
        "length_m": [round(min(lengths), 4), round(max(lengths), 4)] if lengths else None,
        "read_and_rebuild_s": round(seconds, 4),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bags", nargs="+")
    parser.add_argument("--topic", default=None, help="default: the first PointCloud2 or MarkerArray topic")
    args = parser.parse_args()
    for path in args.bags:
        print(json.dumps(summary(path, args.topic)))


if __name__ == "__main__":
    main()
