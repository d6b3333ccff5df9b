"""The three module models of the paper, built from robot.yaml (paper Sec. II, module frame).

Geometry not printed in the paper is derived from robot.yaml, never typed in here:

- AM (paper Table "DH parameter ... Anchoring Modules"): reference O1 at the body's CoM, O0 and
  O4 at -/+ l_AM/2 on the axis. The pads' CoM frames O2 (right, +z) and O3 (left, rotated pi
  about x so its z points to -z) sit at r_AM + q with r_AM = module radius - pad thickness / 2,
  so a pad's outer face is flush with the module at q = 0 and touches the wall after
  dR = radial clearance. Contact points at r_p = [0, 0, thickness / 2] in the pad frames.
  q is the outward pad travel for both pads (DESIGN; the paper's q2 in [-25, 0] mm flipped).
- PM (paper Table "Positions ... PM"): reference O0 at the module's rear face (the paper's
  choice for the PM). Two halves of length l/2 (l = robot.yaml length, the retracted module):
  rear plate CoM at l/4, slider CoM at 3l/4 + q, front face O3 at l + q. The paper's l_PM is
  this half length.
- EHM (paper Table "DH parameter ... EHM"): reference O1 at the body's CoM (l_E/2 from O0),
  drill CoM O2 at (l_E + l_D)/2 from O1 turning about x by q_D, drill tip O3 at l_D/2 beyond it.

Bodies are uniform solid cylinders of the module diameter (the drill: its radius of gyration
about x, a disc of length l_D across), pads uniform boxes (pad length x width x thickness).
"""

from __future__ import annotations

import numpy as np
from bore_description.params import RobotParams

from .model import Frame, Joint, ModuleModel
from .spatial import box_inertia, cylinder_inertia, rot_x

E_X = np.array([1.0, 0.0, 0.0])
E_Z = np.array([0.0, 0.0, 1.0])
PAD_NAMES = ("right", "left")  # index 0 = right pad (paper +z), 1 = left pad (paper -z)


def _frame(name: str, body: int, translation, rotation=None) -> Frame:
    return Frame(name, body, np.eye(3) if rotation is None else rotation, np.asarray(translation, float))


def anchor_pad_offset(params: RobotParams) -> float:
    """r_AM: pad CoM distance from the axis at zero travel."""
    return 0.5 * params.geometry.module_diameter - 0.5 * params.geometry.pad_thickness


def build_anchor_model(params: RobotParams, module: str = "fam") -> ModuleModel:
    """AM: free-floating body + right and left pad (prismatic, outward travel), 6 + 2 dof."""
    sec = params.anchor(module)
    geo = params.geometry
    radius = 0.5 * geo.module_diameter
    pad_inertia = box_inertia(sec.pad_mass, geo.pad_length, geo.pad_width, geo.pad_thickness)
    offset = anchor_pad_offset(params)
    joints = []
    for name, sign, rotation in (("right", 1.0, np.eye(3)), ("left", -1.0, rot_x(np.pi))):
        joints.append(
            Joint(
                name=f"{module}_pad_{name}_joint",
                kind="prismatic",
                axis=E_Z,
                rotation=rotation,
                translation=np.array([0.0, 0.0, sign * offset]),
                mass=sec.pad_mass,
                com=np.zeros(3),
                inertia_com=pad_inertia,
                lower=sec.stroke_min,
                upper=sec.stroke_max,
            )
        )
    contact_offset = [0.0, 0.0, 0.5 * geo.pad_thickness]
    frames = [
        _frame("O0", 0, [-0.5 * sec.body_length, 0.0, 0.0]),
        _frame("O1", 0, [0.0, 0.0, 0.0]),
        _frame("O4", 0, [0.5 * sec.body_length, 0.0, 0.0]),
        _frame("right_contact", 1, contact_offset),
        _frame("left_contact", 2, contact_offset),
    ]
    return ModuleModel(
        module,
        sec.body_mass,
        np.zeros(3),
        cylinder_inertia(sec.body_mass, radius, sec.body_length),
        joints,
        frames,
        params.gravity,
    )


def build_propulsion_model(params: RobotParams, module: str = "bpm") -> ModuleModel:
    """PM: free-floating rear plate (reference O0) + slider on the lead screws, 6 + 1 dof."""
    sec = params.propulsion(module)
    radius = 0.5 * params.geometry.module_diameter
    half = 0.5 * sec.length
    joint = Joint(
        name=f"{module}_joint",
        kind="prismatic",
        axis=E_X,
        rotation=np.eye(3),
        translation=np.array([0.75 * sec.length, 0.0, 0.0]),
        mass=sec.slider_mass,
        com=np.zeros(3),
        inertia_com=cylinder_inertia(sec.slider_mass, radius, half),
        lower=sec.stroke_min,
        upper=sec.stroke_max,
    )
    frames = [
        _frame("O0", 0, [0.0, 0.0, 0.0]),
        _frame("O1", 0, [0.25 * sec.length, 0.0, 0.0]),
        _frame("O2", 1, [0.0, 0.0, 0.0]),
        _frame("O3", 1, [0.25 * sec.length, 0.0, 0.0]),
    ]
    return ModuleModel(
        module,
        sec.body_mass,
        np.array([0.25 * sec.length, 0.0, 0.0]),
        cylinder_inertia(sec.body_mass, radius, half),
        [joint],
        frames,
        params.gravity,
    )


def build_excavation_model(params: RobotParams) -> ModuleModel:
    """EHM: free-floating body (reference O1) + drill on a revolute joint about x, 6 + 1 dof."""
    ehm = params.ehm
    radius = 0.5 * params.geometry.module_diameter
    k = ehm.drill_radius_of_gyration
    drill_inertia = ehm.drill_mass * np.diag(
        [k**2, 0.5 * k**2 + ehm.drill_length**2 / 12, 0.5 * k**2 + ehm.drill_length**2 / 12]
    )
    joint = Joint(
        name="drill_joint",
        kind="revolute",
        axis=E_X,
        rotation=np.eye(3),
        translation=np.array([0.5 * (ehm.body_length + ehm.drill_length), 0.0, 0.0]),
        mass=ehm.drill_mass,
        com=np.zeros(3),
        inertia_com=drill_inertia,
        lower=-np.inf,
        upper=np.inf,
    )
    frames = [
        _frame("O0", 0, [-0.5 * ehm.body_length, 0.0, 0.0]),
        _frame("O1", 0, [0.0, 0.0, 0.0]),
        _frame("O2", 1, [0.0, 0.0, 0.0]),
        _frame("O3", 1, [0.5 * ehm.drill_length, 0.0, 0.0]),
    ]
    return ModuleModel(
        "ehm",
        ehm.body_mass,
        np.zeros(3),
        cylinder_inertia(ehm.body_mass, radius, ehm.body_length),
        [joint],
        frames,
        params.gravity,
    )


def build_model(params: RobotParams, module: str) -> ModuleModel:
    """The model of ``module`` (ehm, dpm, fam, bpm, bam, or am/pm for the front ones)."""
    if module in ("fam", "bam", "am"):
        return build_anchor_model(params, "fam" if module == "am" else module)
    if module in ("dpm", "bpm", "pm"):
        return build_propulsion_model(params, "bpm" if module == "pm" else module)
    if module == "ehm":
        return build_excavation_model(params)
    raise ValueError(f"module = {module!r}: valid are ehm, dpm, fam, bpm, bam, am, pm")
