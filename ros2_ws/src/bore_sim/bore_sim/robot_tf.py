"""Transforms of the robot's links from its joint positions and base pose (pure: no rclpy, no PyBullet).

The tf tree the simulator publishes (REP 105 roles, REP 103 axes):

    tunnel                      fixed world frame (x along the tunnel axis toward the face, z up)
      bam_link                  free-floating base link of the URDF: its pose is the base pose (/tf)
        base_link               REP 105 name of the robot base, coincident with bam_link (/tf_static)
        <child links>           one transform per URDF joint, parent -> child: fixed joints once on
                                /tf_static, moving joints (prismatic, revolute, continuous) on /tf

:class:`RobotTf` parses the URDF once; :meth:`RobotTf.moving` then costs a few multiplications per
joint (no matrices), which keeps it far below the tick's physics. Rotations are quaternions
(x, y, z, w) as in geometry_msgs.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

TUNNEL_FRAME = "tunnel"
BASE_FRAME = "base_link"

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Transform = tuple[str, str, Vec3, Quat]  # parent, child, translation, rotation
IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> Quat:
    """URDF fixed-axis roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) as a quaternion."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def quat_mul(a: Quat, b: Quat) -> Quat:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_rotate(q: Quat, v: Vec3) -> Vec3:
    """``v`` rotated by the unit quaternion ``q``."""
    x, y, z, w = q
    # v + 2 w (u x v) + 2 u x (u x v), u the vector part
    tx = 2.0 * (y * v[2] - z * v[1])
    ty = 2.0 * (z * v[0] - x * v[2])
    tz = 2.0 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + (y * tz - z * ty),
        v[1] + w * ty + (z * tx - x * tz),
        v[2] + w * tz + (x * ty - y * tx),
    )


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str  # fixed, prismatic, revolute, continuous
    parent: str
    child: str
    xyz: Vec3
    rotation: Quat  # of the joint origin
    axis: Vec3


def _floats(text: str | None, default: Vec3) -> Vec3:
    if not text:
        return default
    v = [float(t) for t in text.split()]
    return (v[0], v[1], v[2])


def parse_joints(urdf: str) -> list[UrdfJoint]:
    """The joints of a URDF, in file order."""
    joints = []
    for j in ET.fromstring(urdf).iter("joint"):
        origin = j.find("origin")
        axis = j.find("axis")
        joints.append(
            UrdfJoint(
                name=j.attrib["name"],
                kind=j.attrib["type"],
                parent=j.find("parent").attrib["link"],  # type: ignore[union-attr]
                child=j.find("child").attrib["link"],  # type: ignore[union-attr]
                xyz=_floats(origin.get("xyz") if origin is not None else None, (0.0, 0.0, 0.0)),
                rotation=quat_from_rpy(
                    *_floats(origin.get("rpy") if origin is not None else None, (0.0, 0.0, 0.0))
                ),
                axis=_floats(axis.get("xyz") if axis is not None else None, (1.0, 0.0, 0.0)),
            )
        )
    return joints


def root_link(urdf: str) -> str:
    """The link that is no joint's child (the URDF's base link)."""
    root = ET.fromstring(urdf)
    children = {j.find("child").attrib["link"] for j in root.iter("joint")}  # type: ignore[union-attr]
    roots = [link.attrib["name"] for link in root.iter("link") if link.attrib["name"] not in children]
    if len(roots) != 1:
        raise ValueError(f"URDF has {len(roots)} root links {roots}, expected one")
    return roots[0]


def link_names(urdf: str) -> list[str]:
    return [link.attrib["name"] for link in ET.fromstring(urdf).iter("link")]


class RobotTf:
    """The transforms of a URDF's links: static ones once, moving ones per call."""

    def __init__(self, urdf: str) -> None:
        self.base = root_link(urdf)
        self.links = link_names(urdf)
        joints = parse_joints(urdf)
        self.fixed = [j for j in joints if j.kind == "fixed"]
        self.movable = [j for j in joints if j.kind != "fixed"]
        unsupported = [j.name for j in self.movable if j.kind not in ("prismatic", "revolute", "continuous")]
        if unsupported:
            raise ValueError(f"joints {unsupported}: type not supported (prismatic, revolute, continuous)")
        self.joint_names = [j.name for j in self.movable]
        # Precomputed per joint: origin, origin rotation, the axis in the parent frame (prismatic).
        self._plan = [
            (j.kind == "prismatic", j.xyz, j.rotation, quat_rotate(j.rotation, j.axis), j.axis)
            for j in self.movable
        ]

    def static(self) -> list[Transform]:
        """/tf_static: the base_link alias of the base link, then every fixed joint."""
        out: list[Transform] = [(self.base, BASE_FRAME, (0.0, 0.0, 0.0), IDENTITY)]
        out += [(j.parent, j.child, j.xyz, j.rotation) for j in self.fixed]
        return out

    def frames(self) -> list[tuple[str, str]]:
        """(parent, child) of every /tf transform, in the order :meth:`moving` returns them."""
        return [(TUNNEL_FRAME, self.base)] + [(j.parent, j.child) for j in self.movable]

    def moving(
        self, positions: Sequence[float], base_position: Vec3, base_orientation: Quat
    ) -> list[tuple[Vec3, Quat]]:
        """Translation and rotation of every /tf transform (:meth:`frames` order).

        ``positions`` are the joint positions in :attr:`joint_names` order.
        """
        out: list[tuple[Vec3, Quat]] = [(tuple(base_position), tuple(base_orientation))]  # type: ignore[list-item]
        for (prismatic, xyz, rot, axis_parent, axis), q in zip(self._plan, positions, strict=True):
            if prismatic:
                # child origin = origin + R_origin axis q; orientation unchanged
                out.append(
                    (
                        (
                            xyz[0] + axis_parent[0] * q,
                            xyz[1] + axis_parent[1] * q,
                            xyz[2] + axis_parent[2] * q,
                        ),
                        rot,
                    )
                )
            else:
                s = math.sin(0.5 * q)
                out.append((xyz, quat_mul(rot, (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(0.5 * q)))))
        return out

    def positions_in_order(self, names: Sequence[str], values: Sequence[float]) -> list[float]:
        """The positions of :attr:`joint_names` from a joint-state's names and values."""
        index: Mapping[str, float] = dict(zip(names, values, strict=False))
        return [index[n] for n in self.joint_names]


def world_poses(
    tf: RobotTf, positions: Sequence[float], base_position: Vec3, base_orientation: Quat
) -> dict[str, tuple[Vec3, Quat]]:
    """Every link's pose in the tunnel frame (chains the static and moving transforms)."""
    edges: dict[str, tuple[str, Vec3, Quat]] = {}
    for parent, child, t, r in tf.static():
        edges[child] = (parent, t, r)
    for (parent, child), (t, r) in zip(
        tf.frames(), tf.moving(positions, base_position, base_orientation), strict=True
    ):
        edges[child] = (parent, t, r)
    poses: dict[str, tuple[Vec3, Quat]] = {TUNNEL_FRAME: ((0.0, 0.0, 0.0), IDENTITY)}

    def pose(frame: str) -> tuple[Vec3, Quat]:
        if frame not in poses:
            parent, t, r = edges[frame]
            pt, pr = pose(parent)
            d = quat_rotate(pr, t)
            poses[frame] = ((pt[0] + d[0], pt[1] + d[1], pt[2] + d[2]), quat_mul(pr, r))
        return poses[frame]

    for frame in edges:
        pose(frame)
    return poses
