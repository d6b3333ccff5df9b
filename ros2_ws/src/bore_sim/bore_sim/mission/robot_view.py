"""``python -m bore_sim.mission.robot_view BAG OUT.png``: the robot in its tunnel, drawn from a bag.

What Foxglove's 3D panel shows of the bag, without a display: the links of /robot_description
placed by chaining /tf_static and /tf (no simulator code), the tunnel wall and the soil face of
/sim/markers (the swept bore's tube too) and the bored axis of /bore/path, seen from above (x along
the tunnel, y across: the pads move along y) and from the side (z up: a bore that dives or climbs, a
tilted head), at a few instants of the mission. Reads the bag with rosbags only.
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


def _visuals(urdf: str) -> dict[str, tuple[float, float, float]]:
    """Each link's visual extent (along x, across y, across z) in its own frame, from the URDF."""
    out = {}
    for link in ET.fromstring(urdf).iter("link"):
        geometry = link.find("visual/geometry")
        if geometry is None:
            continue
        cyl, box = geometry.find("cylinder"), geometry.find("box")
        if cyl is not None:  # turned onto x by the visual origin
            d = 2.0 * float(cyl.attrib["radius"])
            out[link.attrib["name"]] = (float(cyl.attrib["length"]), d, d)
        elif box is not None:
            sx, sy, sz = (float(v) for v in box.attrib["size"].split())
            out[link.attrib["name"]] = (sx, sy, sz)
    return out


def _xyzw(q: Any) -> tuple[float, float, float, float]:
    return q.x, q.y, q.z, q.w


def link_poses(static: list[Any], dynamic: list[Any]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Rotation and origin of every frame in the tunnel frame, chaining the transforms (parent
    before child)."""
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

    return {f: pose(f) for f in edges}


def link_positions(static: list[Any], dynamic: list[Any]) -> dict[str, np.ndarray]:
    """Origin of every frame in the tunnel frame."""
    return {f: p for f, (_r, p) in link_poses(static, dynamic).items()}


#: the two views of each instant: (title, index of the across axis in (x, y, z), its label)
VIEWS = (("from above", 1, "y (m, left +)"), ("from the side", 2, "z (m, up +)"))


def box_outline(
    rotation: np.ndarray, origin: np.ndarray, extent: tuple[float, ...], across: int
) -> np.ndarray:
    """(4, 2): a body's outline in the plane (x, ``across``): the rectangle of its extent along its own
    x and across axes, turned by its rotation (a tilted module shows tilted)."""
    corners = []
    for sx, sa in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        local = np.zeros(3)
        local[0], local[across] = 0.5 * sx * extent[0], 0.5 * sa * extent[across]
        p = origin + rotation @ local
        corners.append((p[0], p[across]))
    return np.array(corners)


def wall_outline(marker: Any, across: int) -> np.ndarray:
    """(n, 2): the bore wall marker's outline in the plane (x, ``across``): a cylinder (the straight
    tunnel) as its turned rectangle, a triangle list (the swept bore's tube, rings of
    :data:`bore_sim.bore_drawing.TUBE_SIDES`) as the rings' extreme points, top side then bottom."""
    from bore_sim.bore_drawing import TUBE_SIDES

    if marker.type != MARKER_TRIANGLE_LIST:
        return _cylinder_outline(marker, across)
    pts = np.array([(p.x, p.y, p.z) for p in marker.points]).reshape(-1, TUBE_SIDES, 6, 3)
    rings = np.concatenate([pts[:, :, 0, :], pts[-1:, :, 1, :]])  # each segment's start ring, the last end
    hi = rings[np.arange(len(rings)), rings[:, :, across].argmax(axis=1)]
    lo = rings[np.arange(len(rings)), rings[:, :, across].argmin(axis=1)]
    outline = np.concatenate([hi, lo[::-1]])
    return outline[:, [0, across]]


MARKER_CYLINDER, MARKER_TRIANGLE_LIST = 3, 11  # visualization_msgs/Marker types


def _cylinder_outline(marker: Any, across: int) -> np.ndarray:
    """A cylinder marker (along its z) as its rectangle in the plane (x, ``across``)."""
    q = marker.pose.orientation
    r = quat_to_rotation((q.x, q.y, q.z, q.w))
    # its axis is its z; the extent across is the diameter
    rotation = r @ np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # local x -> the axis
    p = marker.pose.position
    extent = (marker.scale.z, marker.scale.x, marker.scale.y)
    return box_outline(rotation, np.array([p.x, p.y, p.z]), extent, across)


def render(bag: Path, out: Path, instants: int = 3) -> Path:
    """``instants`` moments of the mission, each seen from above and from the side, into ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon
    from rosbags.rosbag2 import Reader

    from bore_sim.mission.bagio import make_typestore

    store = make_typestore()
    topics = ("/robot_description", "/tf_static", "/tf", "/sim/markers", "/bore/path")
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
    fig, axes = plt.subplots(2 * instants, 1, figsize=(11, 2.0 * 2 * instants), sharex=True)
    axes = np.atleast_1d(axes)
    for i, m in enumerate(picks):
        t = stamp_seconds(m.transforms[0].header.stamp)
        # the markers and the bored axis as they stood at this instant
        current = [a for a in markers if stamp_seconds(a.markers[0].header.stamp) <= t]
        drawn = (current[-1] if current else markers[0]).markers
        paths = [p for p in msgs["/bore/path"] if stamp_seconds(p.header.stamp) <= t]
        poses = link_poses(static, m.transforms)
        for ax, (view, across, label) in zip(axes[2 * i : 2 * i + 2], VIEWS, strict=True):
            for mk in drawn:
                c = (mk.color.r, mk.color.g, mk.color.b)
                outline = (
                    wall_outline(mk, across) if mk.ns == "tunnel_wall" else _cylinder_outline(mk, across)
                )
                alpha = 0.25 if mk.ns == "tunnel_wall" else 0.9
                ax.add_patch(Polygon(outline, closed=True, color=c, alpha=alpha, lw=0))
            if paths and paths[-1].poses:
                axis = np.array(
                    [(q.pose.position.x, q.pose.position.y, q.pose.position.z) for q in paths[-1].poses]
                )
                ax.plot(axis[:, 0], axis[:, across], color="tab:red", lw=0.8, label="bored axis (/bore/path)")
            for link, extent in visuals.items():
                rotation, origin = poses[link]
                color = "0.15" if "pad" in link else ("#cc8c33" if link == "drill_link" else "#b5b8c4")
                ax.add_patch(
                    Polygon(
                        box_outline(rotation, origin, extent, across), closed=True, fc=color, ec="k", lw=0.5
                    )
                )
            ax.set_ylim(-0.13, 0.13)
            ax.set_aspect("equal")
            ax.set_ylabel(label)
            ax.set_title(f"t = {t:.1f} s (tunnel frame, {view})", fontsize=9, loc="left")
    ax = axes[-1]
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
