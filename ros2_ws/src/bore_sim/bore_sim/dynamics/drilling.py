"""Drilling load on the excavation head: the Sandvik formulas the paper uses.

    F_f   = 0.25 D f_n sin(kappa_r) k_c              (N)
    M_exc = f_n D^2 k_c / 8000                       (N m)
    f_n   = v_f / n                                  (mm/rev)

with D in mm, f_n in mm/rev, k_c in N/mm^2, v_f the feed (penetration) rate and n the spindle
speed. k_c is a property of the soil: solved once from F_f = feed_force at the soil's reference
feed rate (``drilling.reference_feed_rate``; the module simulation of the EHM uses the paper's
``paper_feed_rate``) and the drilling speed. Eliminating f_n, the moment at a face force F is
M_0 = F D / (2000 sin kappa_r) = 14.25 N m for 150 N and 190 mm, independent of the speed and of
k_c. The load acts only while the bit turns forward (relative to the soil) and advances; a bit
turning backwards does not cut. Public methods take SI units (feed rate m/s, speed rad/s).

In the simulator (:func:`cutting_load_point`) the moment is M_0 times clip(w / w_reg, 0, 1) of the
bit's speed w relative to the soil: like regularised Coulomb friction it is continuous through zero
speed and its power -M w is never positive. It is evaluated implicitly (backward Euler of the bit's
spin over the substep), so the stiff slope M_0 / w_reg of a stalled bit cannot overshoot zero speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bore_description.params import RobotParams
from numba import njit

from ..plant import PlantParams, load_plant_params
from .contact import _check

# Below this spindle speed (rad/s) the bit counts as not turning: f_n = v_f / n would diverge.
MIN_CUTTING_SPEED = 1e-6


@dataclass(frozen=True)
class DrillingModel:
    diameter: float  # m, drill diameter D
    entering_angle: float  # rad, kappa_r
    specific_cutting_force: float  # k_c, N/mm^2

    def __post_init__(self) -> None:
        _check("diameter", self.diameter, self.diameter > 0, "(0, inf)")
        _check("entering_angle", self.entering_angle, 0 < self.entering_angle <= math.pi / 2, "(0, pi/2]")
        _check(
            "specific_cutting_force", self.specific_cutting_force, self.specific_cutting_force > 0, "(0, inf)"
        )

    @classmethod
    def from_params(
        cls, params: RobotParams, feed_rate: float | None = None, plant: PlantParams | None = None
    ) -> DrillingModel:
        """k_c solved from F_f = drilling.feed_force at (feed_rate or paper_feed_rate, drilling_speed).

        The paper's EHM simulation uses the paper's feed; the simulated soil is
        :meth:`for_soil`'s. The drill's speed and entering angle are the robot's, the feed force
        the plant file's (``plant``, default :func:`~bore_sim.plant.load_plant_params`)."""
        drill = params.drilling
        cutting = (plant if plant is not None else load_plant_params(robot=params)).drilling
        reference_feed = cutting.paper_feed_rate if feed_rate is None else float(feed_rate)
        _check("feed_rate", reference_feed, reference_feed > 0, "(0, inf) m/s")
        diameter_mm = params.geometry.drill_diameter * 1e3
        feed_per_rev = _feed_per_revolution(reference_feed, drill.drilling_speed)
        k_c = cutting.feed_force / (0.25 * diameter_mm * feed_per_rev * math.sin(drill.entering_angle))
        return cls(params.geometry.drill_diameter, drill.entering_angle, k_c)

    @classmethod
    def for_soil(cls, params: RobotParams, plant: PlantParams | None = None) -> DrillingModel:
        """The soil's model: k_c from F_f = drilling.feed_force at drilling.reference_feed_rate."""
        plant = plant if plant is not None else load_plant_params(robot=params)
        return cls.from_params(params, plant.drilling.reference_feed_rate, plant)

    @property
    def moment_per_force(self) -> float:
        """M_0 / F (m): D / (2000 sin kappa_r) with D in mm, the moment per newton of face force."""
        return self.diameter * 1e3 / (2000.0 * math.sin(self.entering_angle))

    @property
    def force_per_feed(self) -> float:
        """F_f per f_n (N per mm/rev): 0.25 D sin(kappa_r) k_c with D in mm."""
        return 0.25 * self.diameter * 1e3 * math.sin(self.entering_angle) * self.specific_cutting_force

    @property
    def diameter_mm_squared(self) -> float:
        return (self.diameter * 1e3) ** 2

    def feed_per_revolution(self, feed_rate: float, speed: float) -> float:
        """f_n in mm/rev for a feed rate (m/s) and spindle speed (rad/s); 0 when not cutting."""
        return feed_per_revolution_point(float(feed_rate), float(speed))

    def feed_force(self, feed_rate: float, speed: float) -> float:
        """F_f (N) the face exerts against the feed; 0 unless the bit turns and advances."""
        f_n = self.feed_per_revolution(feed_rate, speed)
        return 0.25 * self.diameter * 1e3 * f_n * math.sin(self.entering_angle) * self.specific_cutting_force

    def cutting_moment(self, feed_rate: float, speed: float) -> float:
        """M_exc (N m, magnitude) resisting the bit's rotation; 0 unless it turns and advances."""
        return cutting_moment_point(
            self.diameter_mm_squared, self.specific_cutting_force, float(feed_rate), float(speed)
        )

    def feed_rate_for_force(self, feed_force: float, speed: float) -> float:
        """The feed rate (m/s) at which the face pushes back with ``feed_force``; 0 when not turning."""
        return feed_rate_for_force_point(self.force_per_feed, float(feed_force), float(speed))


# The laws as compiled point functions (numba, no fastmath): the methods above and BoreWorld's
# substep kernel call these, so the Sandvik formulas exist once.


@njit(cache=True)
def _feed_per_revolution(feed_rate: float, speed: float) -> float:
    revolutions_per_second = speed / (2.0 * math.pi)
    return feed_rate * 1e3 / revolutions_per_second


@njit(cache=True)
def feed_per_revolution_point(feed_rate: float, speed: float) -> float:
    """f_n (mm/rev) at a feed rate (m/s) and speed (rad/s); 0 unless the bit turns and advances."""
    if abs(speed) < MIN_CUTTING_SPEED or feed_rate <= 0.0:
        return 0.0
    return _feed_per_revolution(feed_rate, abs(speed))


@njit(cache=True)
def cutting_moment_point(diameter_mm_squared: float, k_c: float, feed_rate: float, speed: float) -> float:
    """M_exc (N m) = f_n D^2 k_c / 8000 (D in mm, k_c in N/mm^2)."""
    return feed_per_revolution_point(feed_rate, speed) * diameter_mm_squared * k_c / 8000.0


@njit(cache=True)
def feed_rate_for_force_point(force_per_feed: float, feed_force: float, speed: float) -> float:
    """The feed rate (m/s) at which the face pushes back with ``feed_force``; 0 when not turning."""
    if abs(speed) < MIN_CUTTING_SPEED or feed_force <= 0.0:
        return 0.0
    f_n = feed_force / force_per_feed
    return f_n * 1e-3 * abs(speed) / (2.0 * math.pi)


@njit(cache=True)
def cutting_load_point(
    force_per_feed: float,
    moment_per_force: float,
    regularisation_speed: float,
    inertia: float,
    dt: float,
    face_force: float,
    bit_speed: float,
    drive_torque: float,
) -> tuple[float, float, float]:
    """(cut rate m/s, cutting moment N m >= 0 against forward rotation, engagement 0..1) of one substep.

    ``bit_speed``: the bit's spin relative to the soil (rad/s, forward > 0); ``drive_torque``: the
    torque that drives it during the substep (the drill motor's, N m); ``inertia``: the bit's about
    its axis (kg m^2). The moment M = M_0 clip(w'/w_reg, 0, 1) is taken at the speed w' at the end of
    the substep, I (w' - w) = dt (drive_torque - M) (backward Euler; the law is monotone in w', so
    this has one solution). A stalled bit (drive below M_0) settles at w' = drive w_reg / M_0 instead
    of chattering about zero. No cut and no moment in reverse.
    """
    if face_force <= 0.0:
        return 0.0, 0.0, 0.0
    full = moment_per_force * face_force
    free = bit_speed + dt * drive_torque / inertia
    if free - dt * full / inertia >= regularisation_speed:
        moment = full
    else:
        slope = full / regularisation_speed
        end_speed = free / (1.0 + slope * dt / inertia)
        moment = slope * end_speed if end_speed > 0.0 else 0.0
    cut = feed_rate_for_force_point(force_per_feed, face_force, bit_speed) if bit_speed > 0.0 else 0.0
    return cut, moment, moment / full
