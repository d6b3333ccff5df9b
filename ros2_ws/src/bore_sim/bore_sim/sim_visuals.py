"""The simulator's picture of the robot and its bore: /robot_description, /tf_static, /tf,
/sim/markers and /bore/path (:class:`SimVisuals`, a collaborator of the simulator node, as
:mod:`bore_sim.simulation_services` is for its services and :mod:`bore_sim.lockstep_barrier` for its
lockstep).

- /robot_description (the URDF the world loaded) and /tf_static (``bam_link -> base_link`` and the
  fixed joints) latched; /tf (``tunnel -> bam_link`` and the moving joints, :class:`RobotTf`) every
  ``control_rate / tf_rate``-th tick from tick 0.
- /sim/markers (latched): the bore's wall and the soil face, redrawn per ``REDRAW_FACE`` of face
  advance on a /tf tick: the straight tunnel a cylinder along x, the swept bore a tube of triangles
  through its sections (:mod:`bore_sim.bore_drawing`) with the face across the last one's axis.
- /bore/path (nav_msgs/Path, latched, frame ``tunnel``): the bored axis from the start's face, one
  pose per cut section (orientation: x along the bore's axis). Published at tick 0 and then only when
  the bit has cut a new section, at most once per ``bore_path_period`` s of sim time: the path grows
  by a section per 0.5 mm of face (about 2 a second at the mission's feed), so a message per tick
  would write the whole growing path into the bag at 100 Hz (quadratic in the run's length) for no
  new information; sim time, not wall time, keeps the bag of a lockstep run deterministic.

The node calls :meth:`SimVisuals.publish` once per published tick and :meth:`SimVisuals.reset` on a
reset; everything here reads the world and never changes it.
"""

from __future__ import annotations

import math
import time
from typing import Any

from bore_common.node_common import no_pub_events
from bore_common.qos import LATCHED_QOS, STATE_QOS
from geometry_msgs.msg import Point, PoseStamped, TransformStamped
from nav_msgs.msg import Path
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from bore_sim.bore_drawing import bored_axis, drawn_sections, quaternion_x_to, quaternion_z_to, tube_triangles
from bore_sim.robot_tf import TUNNEL_FRAME, RobotTf

#: m of face advance after which /sim/markers is redrawn (checked on /tf ticks)
REDRAW_FACE = 0.5e-3
WALL_RGBA = (0.55, 0.45, 0.35, 0.25)
FACE_RGBA = (0.45, 0.32, 0.20, 0.9)


class SimVisuals:
    """The simulator's robot-model and bore topics (see the module doc), for ``node`` and its ``world``."""

    def __init__(
        self, node: Any, world: Any, tf_rate: float, control_rate: float, bore_path_period: float
    ) -> None:
        self.world = world
        self.swept = world.plant.tunnel.model == "swept"
        self.robot_tf = RobotTf(world.urdf)
        self.tf_every = max(1, round(control_rate / tf_rate)) if tf_rate > 0.0 else 0
        self.bore_path_period = float(bore_path_period)
        pub_description = node.create_publisher(
            String, "/robot_description", LATCHED_QOS, event_callbacks=no_pub_events()
        )
        pub_description.publish(String(data=world.urdf))
        self.pub_tf_static = node.create_publisher(
            TFMessage, "/tf_static", LATCHED_QOS, event_callbacks=no_pub_events()
        )
        self.pub_tf = node.create_publisher(TFMessage, "/tf", STATE_QOS, event_callbacks=no_pub_events())
        self.pub_markers = node.create_publisher(
            MarkerArray, "/sim/markers", LATCHED_QOS, event_callbacks=no_pub_events()
        )
        self.pub_path = node.create_publisher(
            Path, "/bore/path", LATCHED_QOS, event_callbacks=no_pub_events()
        )
        # /tf: one prebuilt message, refilled in place (the hot path); joint indices resolved once.
        names = list(world.joint_states().name)
        self._tf_joint_rows = [names.index(n) for n in self.robot_tf.joint_names]
        self.msg_tf = TFMessage()
        for parent, child in self.robot_tf.frames():
            t = TransformStamped()
            t.header.frame_id, t.child_frame_id = parent, child
            self.msg_tf.transforms.append(t)
        self.tf_seconds = 0.0  # wall time spent on /tf, /sim/markers and /bore/path (the README's cost)
        self.tf_published = 0
        self.reset()

    def reset(self) -> None:
        """Back to tick 0: the markers and the path are drawn again on the next tick."""
        self._marker_face = math.nan
        self._path_key = -1
        self._path_time = -math.inf

    def publish(self, tick: int, sim_time: float, sec: int, nsec: int, joint_positions: list[float]) -> None:
        """What tick ``tick`` (at ``sim_time`` s, stamp ``sec``, ``nsec``) adds to the picture."""
        if tick == 0:
            self._publish_static_tf(sec, nsec)
        if self.tf_every and tick % self.tf_every == 0:
            self._publish_tf(sec, nsec, joint_positions)
        key = self._cut_key()
        if key != self._path_key and (
            tick == 0 or sim_time - self._path_time >= self.bore_path_period - 1e-12
        ):
            t0 = time.perf_counter()
            self._path_key, self._path_time = key, sim_time
            self.pub_path.publish(self.bore_path(sec, nsec))
            self.tf_seconds += time.perf_counter() - t0

    # ------------------------------------------------------------------ /tf

    def _publish_static_tf(self, sec: int, nsec: int) -> None:
        msg = TFMessage()
        for parent, child, xyz, rot in self.robot_tf.static():
            t = TransformStamped()
            t.header.stamp.sec, t.header.stamp.nanosec = sec, nsec
            t.header.frame_id, t.child_frame_id = parent, child
            tr, q = t.transform.translation, t.transform.rotation
            tr.x, tr.y, tr.z = xyz
            q.x, q.y, q.z, q.w = rot
            msg.transforms.append(t)
        self.pub_tf_static.publish(msg)

    def _publish_tf(self, sec: int, nsec: int, position: list[float]) -> None:
        t0 = time.perf_counter()
        base_position, base_orientation = self.world.base_pose()
        q = [position[i] for i in self._tf_joint_rows]
        for t, (xyz, rot) in zip(
            self.msg_tf.transforms, self.robot_tf.moving(q, base_position, base_orientation), strict=True
        ):
            t.header.stamp.sec, t.header.stamp.nanosec = sec, nsec
            tr, r = t.transform.translation, t.transform.rotation
            tr.x, tr.y, tr.z = xyz
            r.x, r.y, r.z, r.w = rot
        self.pub_tf.publish(self.msg_tf)
        face = self.world.face_position
        if not abs(face - self._marker_face) < REDRAW_FACE:  # the face receded (or first time): redraw
            self._marker_face = face
            self.pub_markers.publish(self.markers(sec, nsec, face))
        self.tf_seconds += time.perf_counter() - t0
        self.tf_published += 1

    # ------------------------------------------------------------------ the bore

    def _cut_key(self) -> int:
        """Changes when the bit has cut a new section (straight model: when the face passed one more
        section spacing, the straight axis's growth)."""
        bore = self.world.bore
        if self.swept:
            return bore.count
        return int(math.floor((self.world.face_position - bore.cut()[-1, 0]) / bore.spacing))

    def bore_path(self, sec: int, nsec: int) -> Path:
        """/bore/path: the bored axis (:func:`bore_sim.bore_drawing.bored_axis`) as poses."""
        points, axes = bored_axis(self.world.bore, self.world.face_position, self.swept)
        path = Path()
        path.header.frame_id = TUNNEL_FRAME
        path.header.stamp.sec, path.header.stamp.nanosec = sec, nsec
        poses = []
        for p, a in zip(points.tolist(), axes, strict=True):
            pose = PoseStamped()
            pose.header = path.header
            pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p
            o = pose.pose.orientation
            o.x, o.y, o.z, o.w = quaternion_x_to(a)
            poses.append(pose)
        path.poses = poses
        return path

    def markers(self, sec: int, nsec: int, face: float) -> MarkerArray:
        """The bore's wall (translucent, from behind the robot to the face) and the soil face."""
        lay = self.world.layout
        wall, soil = Marker(), Marker()
        for m, mid, ns, rgba in ((wall, 0, "tunnel_wall", WALL_RGBA), (soil, 1, "soil_face", FACE_RGBA)):
            m.header.frame_id = TUNNEL_FRAME
            m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
            m.ns, m.id, m.action = ns, mid, Marker.ADD
            m.color.r, m.color.g, m.color.b, m.color.a = rgba
        soil.type = Marker.CYLINDER
        soil.scale.x = soil.scale.y = 2.0 * (lay.bore_radius + 0.05)
        soil.scale.z = 0.02
        if not self.swept:
            # a cylinder runs along its z: turned onto the tunnel's x axis
            back = -2.0 * lay.half_lengths["bam_link"] - 0.5  # half a metre of tunnel behind the robot
            wall.type = Marker.CYLINDER
            wall.pose.position.x = 0.5 * (back + face)
            wall.pose.orientation.y = wall.pose.orientation.w = math.sqrt(0.5)
            wall.scale.x = wall.scale.y = 2.0 * lay.bore_radius
            wall.scale.z = face - back
            soil.pose.position.x = face + 0.01
            soil.pose.orientation.y = soil.pose.orientation.w = math.sqrt(0.5)
            return MarkerArray(markers=[wall, soil])
        sections = drawn_sections(self.world.bore, face, True)
        wall.type = Marker.TRIANGLE_LIST
        wall.pose.orientation.w = 1.0
        wall.scale.x = wall.scale.y = wall.scale.z = 1.0
        wall.points = [Point(x=x, y=y, z=z) for x, y, z in tube_triangles(sections, lay.bore_radius).tolist()]
        last = sections[-1]
        centre = last[0:3] + 0.01 * last[3:6]  # the face's slab just ahead of the last section
        soil.pose.position.x, soil.pose.position.y, soil.pose.position.z = centre.tolist()
        o = soil.pose.orientation
        o.x, o.y, o.z, o.w = quaternion_z_to(last[3:6])
        return MarkerArray(markers=[wall, soil])
