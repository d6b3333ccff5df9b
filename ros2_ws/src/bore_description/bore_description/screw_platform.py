"""Kinematics of a propulsion module's three lead screws: the screw platform (pure core, numpy only).

The paper's DPM (and the BPM, which mimics it) is "a three lead-screw-based system evenly distributed
around the perimeter". Screw i runs parallel to the module's axis x at radius r and angle
phi_i = phase + (i - 1) 2 pi / 3 in the module frame (REP 103: x forward, y left, z up; phi measured
from +y toward +z), so at (y_i, z_i) = r (cos phi_i, sin phi_i). Its nut carries the front plate
through a spherical joint on the screw's axis, so the nut's point is p_i = (l_i, y_i, z_i), l_i the
screw's extension (0 .. stroke). The three points fix the plate's plane

    x = e + a y + b z,    l_i = e + a y_i + b z_i                                   (1)

and since the y_i, z_i of three evenly spaced screws sum to zero and sum_i y_i^2 = sum_i z_i^2 =
3 r^2 / 2, sum_i y_i z_i = 0, (1) inverts in closed form:

    e = mean(l_i),   a = 2 / (3 r) sum_i l_i cos(phi_i),   b = 2 / (3 r) sum_i l_i sin(phi_i).  (2)

e is the plate's axial extension on the module's axis (the coupled joint's value); the plate's normal
is n = (1, -a, -b) / |(1, -a, -b)|. Its tilt is given as the pitch theta and yaw psi of the rotation
R = Rz(psi) Ry(theta) that takes x to n, R x = (cos psi cos theta, sin psi cos theta, -sin theta):

    a = -tan(psi),   b = tan(theta) / cos(psi)                                         (3)

(REP 103: theta > 0 pitches the plate's normal down, psi > 0 yaws it to the left). Equal lengths are
a pure extension; one screw longer by d tilts the plate about the line through the other two nuts,
at distance 3 r / 2 from the first, by atan(d / (3 r / 2)).

Forces (Jacobian transpose). With J = dl/d(e, theta, psi) from (1) and (3), the screws' axial forces f
and the plate's generalised forces w (the axial force and the moments conjugate to theta and psi: at
zero tilt, the axial force F and the moments M_y, M_z about the plate's centre) do the same work,
f . dl = w . dq, so w = J^T f and f = J^-T w. At zero tilt J = [1, z_i, -y_i] (row i): F = sum f_i,
M_y = sum z_i f_i, M_z = -sum y_i f_i.

Limits, each its own function: every screw within its stroke [0, stroke]; the tilt that the strokes
allow in a direction at an extension (:func:`stroke_tilt_limit`); the tilt that the tunnel's radial
clearance allows a hull of radius R and length L pivoting on its coaxial neighbour's face
(:func:`clearance_tilt_limit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from bore_description.params import RobotParams

SCREWS = 3
SPACING = 2.0 * math.pi / SCREWS  # rad between neighbouring screws


@dataclass(frozen=True)
class PlatePose:
    """The front plate relative to the rear one: axial extension (m) and tilt (rad)."""

    extension: float
    pitch: float
    yaw: float


@dataclass(frozen=True)
class ScrewPlatform:
    """Three lead screws at ``radius`` (m), the first at ``phase`` (rad), each of 0..``stroke`` (m)."""

    radius: float
    phase: float
    stroke: float

    def __post_init__(self) -> None:
        for name, value in (("radius", self.radius), ("stroke", self.stroke)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r}: out of range, valid range (0, inf) m")
        if not math.isfinite(self.phase):
            raise ValueError(f"phase = {self.phase!r}: must be a finite angle (rad)")

    @classmethod
    def from_params(cls, robot: RobotParams, module: str) -> ScrewPlatform:
        """The platform of PM ``module`` (dpm, bpm) of robot.yaml: its pitch radius, phase and stroke
        (the screws run over stroke_min..stroke_max; lengths here count from stroke_min)."""
        section = robot.propulsion(module)
        return cls(section.screw_pitch_radius, section.screw_phase, section.stroke_max - section.stroke_min)

    @property
    def angles(self) -> np.ndarray:
        """phi_i (rad) of the three screws."""
        return self.phase + SPACING * np.arange(SCREWS)

    @property
    def positions(self) -> np.ndarray:
        """(3, 2): the screws' (y_i, z_i) in the module frame (m)."""
        phi = self.angles
        return self.radius * np.column_stack((np.cos(phi), np.sin(phi)))

    # ------------------------------------------------------------------ kinematics
    def pose(self, lengths: np.ndarray | list[float]) -> PlatePose:
        """Screw extensions (l1, l2, l3) -> the plate's extension and tilt, (2) and (3)."""
        lengths = _three(lengths, "lengths")
        phi = self.angles
        scale = 2.0 / (SCREWS * self.radius)
        a = scale * float(np.dot(lengths, np.cos(phi)))
        b = scale * float(np.dot(lengths, np.sin(phi)))
        yaw = math.atan(-a)
        pitch = math.atan(b * math.cos(yaw))
        return PlatePose(float(np.mean(lengths)), pitch, yaw)

    def lengths(self, pose: PlatePose) -> np.ndarray:
        """The plate's extension and tilt -> screw extensions (l1, l2, l3), (1) and (3)."""
        a, b = _slopes(pose.pitch, pose.yaw)
        yz = self.positions
        return pose.extension + a * yz[:, 0] + b * yz[:, 1]

    def jacobian(self, pose: PlatePose) -> np.ndarray:
        """J = dl / d(extension, pitch, yaw), (3, 3)."""
        _check_tilt(pose)
        cos_p, cos_y = math.cos(pose.pitch), math.cos(pose.yaw)
        db_dpitch = 1.0 / (cos_p * cos_p * cos_y)
        db_dyaw = math.tan(pose.pitch) * math.sin(pose.yaw) / (cos_y * cos_y)
        da_dyaw = -1.0 / (cos_y * cos_y)
        yz = self.positions
        return np.column_stack(
            (np.ones(SCREWS), db_dpitch * yz[:, 1], da_dyaw * yz[:, 0] + db_dyaw * yz[:, 1])
        )

    def plate_wrench(self, pose: PlatePose, screw_forces: np.ndarray | list[float]) -> np.ndarray:
        """The screws' axial forces (N) -> the plate's (force N, pitch moment N m, yaw moment N m), J^T f."""
        return self.jacobian(pose).T @ _three(screw_forces, "screw_forces")

    def screw_forces(self, pose: PlatePose, wrench: np.ndarray | list[float]) -> np.ndarray:
        """The plate's (force, pitch moment, yaw moment) -> the screws' axial forces, J^-T w."""
        return np.linalg.solve(self.jacobian(pose).T, _three(wrench, "wrench"))

    # ------------------------------------------------------------------ limits
    def within_strokes(self, lengths: np.ndarray | list[float], tolerance: float = 0.0) -> bool:
        """Every screw within [0, stroke] (to ``tolerance`` m)."""
        lengths = _three(lengths, "lengths")
        return bool(np.all(lengths >= -tolerance) and np.all(lengths <= self.stroke + tolerance))

    def stroke_tilt_limit(self, direction: float, extension: float | None = None) -> float:
        """The largest tilt (rad) in ``direction`` d (rad, as :meth:`tilt_pose`: the plate rises
        toward (cos d, sin d) in (y, z); d = pi/2 is a positive pitch, d = pi a positive yaw) that
        keeps every screw in [0, stroke] at ``extension`` (m; default: the best one, mid-way between
        the screws' extremes). With the slope s, screw i is at e + r s cos(phi_i - d): the span
        r s (max - min of cos(phi_i - d)) must fit the stroke, and at a given e both ends must."""
        c = np.cos(self.angles - direction)
        hi, lo = float(c.max()), float(c.min())
        if extension is None:
            slope = self.stroke / (self.radius * (hi - lo))
        else:
            if not (math.isfinite(extension) and 0.0 <= extension <= self.stroke):
                raise ValueError(
                    f"extension = {extension!r}: out of range, valid range [0, {self.stroke:g}] m"
                )
            slope = min(
                (self.stroke - extension) / (self.radius * hi) if hi > 0 else math.inf,
                extension / (self.radius * -lo) if lo < 0 else math.inf,
            )
        return math.atan(slope)

    def worst_stroke_tilt_limit(self) -> float:
        """The stroke-limited tilt (rad) in the least favourable direction (30 deg off a screw, at
        right angles to another: span sqrt(3) of cos(phi_i - d) instead of 3/2 toward or away from a
        screw), at the best extension."""
        return math.atan(self.stroke / (self.radius * math.sqrt(3.0)))

    def tilt_pose(self, extension: float, tilt: float, direction: float) -> PlatePose:
        """The pose whose slope (a, b) has magnitude tan(tilt) along (cos d, sin d) in (y, z): the
        nut at angle d is the one furthest forward."""
        slope = math.tan(tilt)
        a, b = slope * math.cos(direction), slope * math.sin(direction)
        yaw = math.atan(-a)
        return PlatePose(float(extension), math.atan(b * math.cos(yaw)), yaw)


def clearance_tilt_limit(hull_radius: float, length: float, bore_radius: float) -> float:
    """The largest tilt (rad) of a rigid cylinder (radius R, length L) pivoting about the centre of
    its rear face on the axis of a straight bore of radius R_b: its front corner reaches radius
    R cos(t) + L sin(t) = sqrt(R^2 + L^2) cos(t - beta), beta = atan2(L, R), so
    t_max = beta - acos(R_b / sqrt(R^2 + L^2)) (0 if R >= R_b)."""
    for name, value in (("hull_radius", hull_radius), ("length", length), ("bore_radius", bore_radius)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} = {value!r}: out of range, valid range (0, inf) m")
    if hull_radius >= bore_radius:
        return 0.0
    diagonal = math.hypot(hull_radius, length)
    if diagonal <= bore_radius:
        return math.pi / 2  # the whole hull turns inside the bore
    return math.atan2(length, hull_radius) - math.acos(bore_radius / diagonal)


def _slopes(pitch: float, yaw: float) -> tuple[float, float]:
    """(a, b) of the plate's plane for a tilt, (3)."""
    _check_tilt(PlatePose(0.0, pitch, yaw))
    return -math.tan(yaw), math.tan(pitch) / math.cos(yaw)


def _check_tilt(pose: PlatePose) -> None:
    for name, value in (("pitch", pose.pitch), ("yaw", pose.yaw)):
        if not (math.isfinite(value) and abs(value) < math.pi / 2):
            raise ValueError(f"{name} = {value!r}: out of range, valid range (-pi/2, pi/2) rad")


def _three(values: np.ndarray | list[float], name: str) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (SCREWS,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} = {values!r}: expected three finite numbers (screws 1, 2, 3)")
    return array
