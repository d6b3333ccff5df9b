"""``python -m bore_sim.mission.robot_view BAG OUT.png``: the robot in its tunnel, drawn from a bag.

What Foxglove's 3D panel shows of the bag, without a display: the links of /robot_description
placed by chaining /tf_static and /tf (no simulator code), the tunnel wall and the soil face of
/sim/markers, seen from above (x along the tunnel, y across: the pads move along y), at a few
instants of the mission. Reads the bag with rosbags only.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
from bore_common.stamps import stamp_seconds

from bore_sim.dynamics.spatial import quat_to_rotation


def _visuals(urdf: str) -> dict[str, tuple[float, float]]:
    """Each link's visual extent (along x, across y) in its own frame, from the URDF."""
    out = {}
    for link in ET.fromstring(urdf).iter("link"):
        geometry = link.find("visual/geometry")
        if geometry is None:
            continue
        cyl, box = geometry.find("cylinder"), geometry.find("box")
        if cyl is not None:  # turned onto x by the visual origin
            out[link.attrib["name"]] = (float(cyl.attrib["length"]), 2.0 * float(cyl.attrib["radius"]))
        elif box is not None:
            sx, sy, _sz = (float(v) for v in box.attrib["size"].split())
            out[link.attrib["name"]] = (sx, sy)
    return out


def _xyzw(q: Any) -> tuple[float, float, float, float]:
    return q.x, q.y, q.z, q.w


def link_positions(static: list[Any], dynamic: list[Any]) -> dict[str, np.ndarray]:
    """Origin of every frame in the tunnel frame, chaining the transforms (parent before child)."""
    edges = {t.child_frame_id: t for t in [*static, *dynamic]}
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {"tunnel": (np.eye(3), np.zeros(3))}

    def pose(frame: str) -> tuple[np.ndarray, np.ndarray]:
        if frame not in poses:
            t = edges[frame]
            r, p = pose(t.header.frame_id)
            tr = t.transform.translation
            poses[frame] = (
                r @ quat_to_rotation(_xyzw(t.transform.rotation)),
                p + r @ np.array([tr.x, tr.y, tr.z]),
            )
        return poses[frame]

    return {f: pose(f)[1] for f in edges}


def render(bag: Path, out: Path, instants: int = 3) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle
    from rosbags.rosbag2 import Reader

    from bore_sim.mission.bagio import make_typestore

    store = make_typestore()
    topics = ("/robot_description", "/tf_static", "/tf", "/sim/markers")
    msgs: dict[str, list[Any]] = {t: [] for t in topics}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            msgs[conn.topic].append(store.deserialize_cdr(raw, conn.msgtype))
    visuals = _visuals(msgs["/robot_description"][0].data)
    static = msgs["/tf_static"][0].transforms
    tf = msgs["/tf"]
    picks = [tf[round(i * (len(tf) - 1) / max(1, instants - 1))] for i in range(instants)]
    markers = msgs["/sim/markers"]
    fig, axes = plt.subplots(instants, 1, figsize=(11, 2.1 * instants), sharex=True)
    for ax, m in zip(np.atleast_1d(axes), picks, strict=True):
        stamp = m.transforms[0].header.stamp
        t = stamp_seconds(stamp)
        # the markers as they stood at this instant
        current = [a for a in markers if stamp_seconds(a.markers[0].header.stamp) <= t]
        for mk in (current[-1] if current else markers[0]).markers:
            x0 = mk.pose.position.x - 0.5 * mk.scale.z
            c = (mk.color.r, mk.color.g, mk.color.b)
            if mk.ns == "tunnel_wall":
                ax.add_patch(Rectangle((x0, -0.5 * mk.scale.x), mk.scale.z, mk.scale.x, color=c, alpha=0.25))
            else:
                ax.add_patch(
                    Rectangle((x0, -0.5 * mk.scale.x), mk.scale.z + 0.05, mk.scale.x, color=c, alpha=0.9)
                )
        pos = link_positions(static, m.transforms)
        for link, (lx, ly) in visuals.items():
            p = pos[link]
            color = "0.15" if "pad" in link else ("#cc8c33" if link == "drill_link" else "#b5b8c4")
            ax.add_patch(
                Rectangle((p[0] - lx / 2, p[1] - ly / 2), lx, ly, facecolor=color, edgecolor="k", lw=0.5)
            )
        ax.set_ylim(-0.13, 0.13)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)")
        ax.set_title(f"t = {t:.1f} s (tunnel frame, from above)", fontsize=9, loc="left")
    ax.set_xlim(-0.15, 0.8)
    ax.set_xlabel("x along the tunnel (m)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description="Draw the robot in its tunnel from a bag's /tf and /robot_description."
    )
    p.add_argument("bag", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--instants", type=int, default=3)
    args = p.parse_args(argv)
    print(render(args.bag, args.out, args.instants))
    return 0


if __name__ == "__main__":
    sys.exit(main())
