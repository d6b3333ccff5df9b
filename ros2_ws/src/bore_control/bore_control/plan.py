"""The bore plan: a YAML file of a start pose and segments, checked at load time and sampled along
its arc length s into poses (position, tangent, frame) and curvature.

A pure core (numpy, scipy, PyYAML; no rclpy) in bore_control because the steering controller reads it
and the tools (bore_bringup, bore_tools, which may import bore_control) measure tracking against it;
the simulator never needs it. :mod:`bore_control.plan_path` turns it into a nav_msgs/Path.

The file (docs/steering.md has the whole format)::

    units: {length: m, angle: deg}        # length m | mm, angle deg | rad
    start:
      position: [0.0, 0.0, 0.0]           # tunnel frame (REP 103: x toward the face, z up)
      azimuth: 0.0                        # about +z from +x, positive to the left
      elevation: 0.0                      # above the horizontal, positive up
    segments:
      - straight: {length: 0.5}
      - arc: {radius: 2.0, angle: 30.0, axis: [0, 0, 1]}
      - waypoints: {points: [[0.3, 0.02, 0.0], [0.6, 0.05, 0.0]]}

Each segment starts where the previous one ends, with its tangent (the path is C1). An arc's axis and
the waypoints are in the *local frame* at the segment's start (x the tangent, z the frame's up, y
left), so ``axis: [0, 0, 1]`` turns left and ``axis: [0, -1, 0]`` climbs whatever came before; the
axis must be perpendicular to the tangent (x component 0), else the "arc" would be a helix. The frame
is carried along without twist (a rotation-minimising frame): rotated about the arc's axis on an arc,
by the smallest rotation between successive tangents along a waypoint curve.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

#: The smallest plan radius accepted by default, m. PROVISIONAL: steering part 1 has not yet measured
#: the smallest radius the robot can bore and follow. Reason for 1 m: a rigid piece of about 0.3 m (the
#: EHM's 0.18 m and the DPM's 0.1 m of robot.yaml) in a bore that leaves 15 mm of radial clearance
#: (190 mm bit, 160 mm hull) touches the wall at a sagitta L^2 / (8 R) = 2 x 15 mm, i.e. R = 0.375 m;
#: 1 m keeps a factor of about 2.7 on that, for the screw strokes and the tilt limits that this
#: estimate ignores. Replace with part 1's measured radius.
PROVISIONAL_MIN_RADIUS_M = 1.0

LENGTH_UNITS = {"m": 1.0, "mm": 1e-3}
ANGLE_UNITS = {"deg": math.pi / 180.0, "rad": 1.0}
SEGMENT_KINDS = ("straight", "arc", "waypoints")
#: sampling step inside a waypoint curve for its arc length and curvature, m
_CURVE_STEP = 1e-3


class PlanError(ValueError):
    """A plan file is invalid; the message names every problem (segment, parameter, value, valid range)."""

    def __init__(self, problems: list[str], source: str = "") -> None:
        self.problems = list(problems)
        where = f" {source}" if source else ""
        super().__init__(f"invalid plan{where}:\n  " + "\n  ".join(self.problems))


@dataclass(frozen=True)
class PlanSamples:
    """The plan sampled at arc lengths ``s`` (m): positions (N, 3), unit tangents (N, 3), frames
    (N, 3, 3; columns x = tangent, y, z in the tunnel frame) and curvature (N,) in 1/m."""

    s: np.ndarray
    position: np.ndarray
    tangent: np.ndarray
    frame: np.ndarray
    curvature: np.ndarray

    def quaternions(self) -> np.ndarray:
        """The frames as unit quaternions (N, 4), ``x, y, z, w`` (ROS order)."""
        return Rotation.from_matrix(self.frame).as_quat()


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@dataclass(frozen=True)
class Straight:
    length: float

    def sample(self, p0: np.ndarray, r0: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, ...]:
        pos = p0 + np.outer(s, r0[:, 0])
        frames = np.repeat(r0[None], len(s), axis=0)
        return pos, frames, np.zeros(len(s))


@dataclass(frozen=True)
class Arc:
    radius: float
    angle: float  # rad, > 0
    axis_local: tuple[float, float, float]  # unit, perpendicular to the local x

    @property
    def length(self) -> float:
        return self.radius * self.angle

    def sample(self, p0: np.ndarray, r0: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, ...]:
        axis = r0 @ np.asarray(self.axis_local)  # in the tunnel frame
        t0 = r0[:, 0]
        n0 = np.cross(axis, t0)  # toward the centre of the circle
        phi = s / self.radius
        pos = p0 + self.radius * (np.outer(np.sin(phi), t0) + np.outer(1.0 - np.cos(phi), n0))
        frames = Rotation.from_rotvec(np.outer(phi, axis)).as_matrix() @ r0
        return pos, frames, np.full(len(s), 1.0 / self.radius)


@dataclass(frozen=True)
class Waypoints:
    """A C2 cubic spline through the segment's start and its points (chord-length parameter), its
    start tangent clamped to the incoming one, the end free (natural)."""

    points_local: tuple[tuple[float, float, float], ...]

    def _spline(self) -> tuple[CubicSpline, float]:
        pts = np.vstack([np.zeros(3), np.asarray(self.points_local)])
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        u = np.concatenate([[0.0], np.cumsum(chords)])
        spline = CubicSpline(u, pts, bc_type=((1, np.array([1.0, 0.0, 0.0])), (2, np.zeros(3))))
        return spline, float(u[-1])

    @cached_property
    def _grid(self) -> tuple[np.ndarray, np.ndarray, CubicSpline, np.ndarray]:
        """Spline parameter, arc length (trapezoidal) and transported frames on a fine grid, once."""
        spline, u_end = self._spline()
        u = np.linspace(0.0, u_end, max(int(u_end / _CURVE_STEP), 2) + 1)
        d1 = spline(u, 1)
        speed = np.linalg.norm(d1, axis=1)
        s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))])
        return u, s, spline, _transported_frames(d1 / speed[:, None])

    @property
    def length(self) -> float:
        return float(self._grid[1][-1])

    def max_curvature(self) -> float:
        u, _, spline, _ = self._grid
        return float(np.max(_spline_curvature(spline, u)))

    def local_samples(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, unit tangents and curvature in the segment's local frame at arc lengths s."""
        u_tab, s_tab, spline, _ = self._grid
        u = np.interp(s, s_tab, u_tab)
        d1 = spline(u, 1)
        tangent = d1 / np.linalg.norm(d1, axis=1)[:, None]
        return spline(u), tangent, _spline_curvature(spline, u)

    def sample(self, p0: np.ndarray, r0: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, ...]:
        pos_l, tan_l, kappa = self.local_samples(s)
        # The frame is transported on the fixed fine grid, so it does not depend on which s are asked
        # for; each sample turns the grid frame below it by the small rest of the way.
        _, s_tab, _, grid_frames = self._grid
        below = np.clip(np.searchsorted(s_tab, s, side="right") - 1, 0, len(s_tab) - 1)
        frames_l = _min_rotations(grid_frames[below][:, :, 0], tan_l) @ grid_frames[below]
        return p0 + pos_l @ r0.T, r0 @ frames_l, kappa


def _spline_curvature(spline: CubicSpline, u: np.ndarray) -> np.ndarray:
    d1, d2 = spline(u, 1), spline(u, 2)
    return np.linalg.norm(np.cross(d1, d2), axis=1) / np.linalg.norm(d1, axis=1) ** 3


def _transported_frames(tangents: np.ndarray) -> np.ndarray:
    """Frames whose x follows ``tangents`` (local, the first +x), each rotated from the previous by
    the smallest rotation that carries one tangent onto the next (no twist)."""
    steps = _min_rotations(tangents[:-1], tangents[1:])
    frames = np.empty((len(tangents), 3, 3))
    frames[0] = _min_rotations(np.array([[1.0, 0.0, 0.0]]), tangents[:1])[0]
    for i, step in enumerate(steps):
        frames[i + 1] = step @ frames[i]
    return frames


def _min_rotations(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per row, the rotation matrix by the smallest angle that carries unit vector a onto unit vector b."""
    axis = np.cross(a, b)
    sin = np.linalg.norm(axis, axis=1)
    cos = np.sum(a * b, axis=1)
    safe = np.where(sin > 1e-15, sin, 1.0)
    rotvec = axis / safe[:, None] * np.where(sin > 1e-15, np.arctan2(sin, cos), 0.0)[:, None]
    return Rotation.from_rotvec(rotvec).as_matrix()


Segment = Straight | Arc | Waypoints


@dataclass(frozen=True)
class BorePlan:
    """A validated plan: start position (m), start frame (3x3), segments; sampled by :meth:`sample`."""

    start_position: np.ndarray
    start_frame: np.ndarray
    segments: tuple[Segment, ...]
    source: str = ""

    @property
    def lengths(self) -> tuple[float, ...]:
        return tuple(seg.length for seg in self.segments)

    @property
    def length(self) -> float:
        return float(sum(self.lengths))

    def sample(self, step: float = 0.01, s: Sequence[float] | np.ndarray | None = None) -> PlanSamples:
        """Poses at arc lengths ``s`` (m, within [0, length]), or every ``step`` m including the end.

        At a joint between segments the later segment's sample is taken (positions and tangents agree
        there; the curvature jumps).
        """
        if s is None:
            n = max(math.ceil(self.length / step), 1)
            s_all = np.linspace(0.0, self.length, n + 1)
        else:
            s_all = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        pos = np.empty((len(s_all), 3))
        frames = np.empty((len(s_all), 3, 3))
        kappa = np.empty(len(s_all))
        p0, r0, s0 = self.start_position, self.start_frame, 0.0
        for k, seg in enumerate(self.segments):
            s1 = s0 + seg.length
            last = k == len(self.segments) - 1
            mask = (s_all >= s0) & ((s_all <= s1) if last else (s_all < s1))
            if mask.any():
                pos[mask], frames[mask], kappa[mask] = seg.sample(p0, r0, s_all[mask] - s0)
            end_p, end_r, _ = seg.sample(p0, r0, np.array([seg.length]))
            p0, r0, s0 = end_p[0], end_r[0], s1
        return PlanSamples(s_all, pos, frames[:, :, 0].copy(), frames, kappa)

    def end_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and frame at the plan's end."""
        end = self.sample(s=[self.length])
        return end.position[0], end.frame[0]

    def nearest(self, point: Sequence[float], step: float = 0.005) -> float:
        """The arc length of the plan's point nearest to ``point`` (m; sampled every ``step``, then
        refined on the segment between the neighbours)."""
        samples = self.sample(step)
        d = np.linalg.norm(samples.position - np.asarray(point, dtype=float), axis=1)
        i = int(np.argmin(d))
        lo, hi = samples.s[max(i - 1, 0)], samples.s[min(i + 1, len(samples.s) - 1)]
        fine = self.sample(s=np.linspace(lo, hi, 41))
        j = int(np.argmin(np.linalg.norm(fine.position - np.asarray(point, dtype=float), axis=1)))
        return float(fine.s[j])


# --------------------------------------------------------------------------- loading and checks


def _number(value: Any, where: str, problems: list[str]) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        problems.append(f"{where} = {value!r}: expected a finite number")
        return None
    return float(value)


def _vector(value: Any, where: str, problems: list[str]) -> np.ndarray | None:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        problems.append(f"{where} = {value!r}: expected a list of 3 numbers [x, y, z]")
        return None
    parts = [_number(v, f"{where}[{i}]", problems) for i, v in enumerate(value)]
    return None if any(p is None for p in parts) else np.array(parts)


def _keys(data: Mapping[str, Any], allowed: tuple[str, ...], where: str, problems: list[str]) -> bool:
    unknown = sorted(set(data) - set(allowed))
    missing = [k for k in allowed if k not in data]
    for key in unknown:
        problems.append(f"{where}.{key}: unknown key, valid keys {', '.join(allowed)}")
    for key in missing:
        problems.append(f"{where}.{key}: missing")
    return not unknown and not missing


def _start_frame(azimuth: float, elevation: float) -> np.ndarray:
    """x along the heading, y left and horizontal, z the frame's up (REP 103 yaw, then pitch up)."""
    return Rotation.from_euler("ZY", [azimuth, -elevation]).as_matrix()


def _segment(
    index: int, entry: Any, length_unit: float, angle_unit: float, min_radius: float, problems: list[str]
) -> Segment | None:
    where = f"segment {index}"
    if not isinstance(entry, Mapping) or len(entry) != 1:
        problems.append(
            f"{where} = {entry!r}: expected one of {', '.join(SEGMENT_KINDS)} with its parameters"
        )
        return None
    ((kind, params),) = entry.items()
    where = f"segment {index} ({kind})"
    if kind not in SEGMENT_KINDS:
        problems.append(f"{where}: unknown segment kind, valid kinds {', '.join(SEGMENT_KINDS)}")
        return None
    if not isinstance(params, Mapping):
        problems.append(f"{where} = {params!r}: expected a mapping of its parameters")
        return None
    n_before = len(problems)
    if kind == "straight":
        if not _keys(params, ("length",), where, problems):
            return None
        length = _number(params["length"], f"{where}.length", problems)
        if length is not None and length <= 0:
            problems.append(f"{where}.length = {length:g}: out of range, valid range (0, inf)")
        return Straight(length * length_unit) if len(problems) == n_before else None
    if kind == "arc":
        if not _keys(params, ("radius", "angle", "axis"), where, problems):
            return None
        radius = _number(params["radius"], f"{where}.radius", problems)
        angle = _number(params["angle"], f"{where}.angle", problems)
        axis = _vector(params["axis"], f"{where}.axis", problems)
        if radius is not None and radius * length_unit < min_radius:
            problems.append(
                f"{where}.radius = {radius:g}: out of range, valid range [{min_radius / length_unit:g}, inf)"
                f" (the smallest radius {min_radius:g} m)"
            )
        if angle is not None and not 0 < angle * angle_unit <= 2 * math.pi:
            problems.append(
                f"{where}.angle = {angle:g}: out of range, valid range (0, {2 * math.pi / angle_unit:g}]"
                " (turn the other way with the opposite axis)"
            )
        if axis is not None:
            norm = float(np.linalg.norm(axis))
            if norm < 1e-9:
                problems.append(f"{where}.axis = {axis.tolist()}: a zero vector, expected a direction")
            elif abs(axis[0]) > 1e-9 * norm:
                problems.append(
                    f"{where}.axis = {axis.tolist()}: x component {axis[0]:g} must be 0 (the axis is in the"
                    " local frame and must be perpendicular to the tangent, local x)"
                )
        if len(problems) != n_before:
            return None
        unit_axis = axis / np.linalg.norm(axis)
        return Arc(radius * length_unit, angle * angle_unit, (0.0, float(unit_axis[1]), float(unit_axis[2])))
    # waypoints
    if not _keys(params, ("points",), where, problems):
        return None
    points = params["points"]
    if not isinstance(points, list) or not points:
        problems.append(f"{where}.points = {points!r}: expected a non-empty list of [x, y, z] points")
        return None
    vectors = [_vector(p, f"{where}.points[{i}]", problems) for i, p in enumerate(points)]
    if len(problems) != n_before:
        return None
    pts = np.vstack([np.zeros(3), *vectors]) * length_unit
    for i, chord in enumerate(np.linalg.norm(np.diff(pts, axis=0), axis=1)):
        if chord < 1e-6:
            problems.append(
                f"{where}.points[{i}] = {vectors[i].tolist()}: coincides with the point before it"
                " (the segment's start for points[0]); valid: distinct points"
            )
    if len(problems) != n_before:
        return None
    curve = Waypoints(tuple(tuple(float(c) for c in p) for p in pts[1:]))
    kappa = curve.max_curvature()
    if kappa * min_radius > 1.0:
        problems.append(
            f"{where}.points: the curve's smallest radius {1.0 / kappa:.4g} m is out of range, valid range"
            f" [{min_radius:g} m, inf) (spread the points or add a straight before them)"
        )
        return None
    return curve


PLAN_KEYS = ("units", "start", "segments")


def plan_from_dict(data: Any, source: str = "", min_radius: float = PROVISIONAL_MIN_RADIUS_M) -> BorePlan:
    """Validate ``data`` (a plan file's content) and return the plan; raises :class:`PlanError`
    naming every problem (segment, parameter, value and the valid range)."""
    problems: list[str] = []
    if not isinstance(data, Mapping):
        raise PlanError([f"expected a mapping with keys {', '.join(PLAN_KEYS)}, got {data!r}"], source)
    if not _keys(data, PLAN_KEYS, "plan", problems):
        raise PlanError(problems, source)
    units = data["units"]
    length_unit, angle_unit = 1.0, 1.0
    if not isinstance(units, Mapping) or not _keys(units, ("length", "angle"), "units", problems):
        if not isinstance(units, Mapping):
            problems.append(f"units = {units!r}: expected {{length: m|mm, angle: deg|rad}}")
    else:
        for key, table in (("length", LENGTH_UNITS), ("angle", ANGLE_UNITS)):
            if units[key] not in table:
                problems.append(f"units.{key} = {units[key]!r}: unknown, valid values {', '.join(table)}")
        length_unit = LENGTH_UNITS.get(units["length"], 1.0)
        angle_unit = ANGLE_UNITS.get(units["angle"], 1.0)
    start = data["start"]
    position, frame = np.zeros(3), np.eye(3)
    if not isinstance(start, Mapping):
        problems.append(f"start = {start!r}: expected a mapping with position, azimuth, elevation")
    elif _keys(start, ("position", "azimuth", "elevation"), "start", problems):
        vec = _vector(start["position"], "start.position", problems)
        azimuth = _number(start["azimuth"], "start.azimuth", problems)
        elevation = _number(start["elevation"], "start.elevation", problems)
        if elevation is not None and abs(elevation * angle_unit) >= math.pi / 2:
            problems.append(
                f"start.elevation = {elevation:g}: out of range, valid range"
                f" ({-math.pi / 2 / angle_unit:g}, {math.pi / 2 / angle_unit:g})"
            )
        if vec is not None:
            position = vec * length_unit
        if azimuth is not None and elevation is not None:
            frame = _start_frame(azimuth * angle_unit, elevation * angle_unit)
    entries = data["segments"]
    segments: list[Segment] = []
    if not isinstance(entries, list) or not entries:
        problems.append(f"segments = {entries!r}: expected a non-empty list of segments")
    else:
        for i, entry in enumerate(entries):
            seg = _segment(i, entry, length_unit, angle_unit, min_radius, problems)
            if seg is not None:
                segments.append(seg)
    if problems:
        raise PlanError(problems, source)
    return BorePlan(position, frame, tuple(segments), source)


def load_plan(path: str | Path, min_radius: float = PROVISIONAL_MIN_RADIUS_M) -> BorePlan:
    """Read and validate a plan file (see the module docstring for the format)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise PlanError([f"cannot read the file: {exc.strerror}"], str(path)) from exc
    except yaml.YAMLError as exc:
        raise PlanError([f"not valid YAML: {str(exc).splitlines()[0]}"], str(path)) from exc
    return plan_from_dict(data, str(path), min_radius)
