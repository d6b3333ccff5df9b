"""URDF of the bore propagator, generated from the robot parameter file (robot.yaml).

Frames follow REP 103 and docs/DESIGN.md: x along the tunnel axis toward the face, z up; the
free-floating base is ``bam_link``. Every link frame sits at its link's centre of mass with the
module's orientation, so PyBullet's link (inertial) frames and the URDF link frames coincide.

Layout along x, back to front, with the PMs retracted (joint value 0):

    BAM      | BPM rear | BPM front       | FAM      | DPM rear | DPM front       | EHM      | bit
    bam_link | bpm_link | bpm_slider_link | fam_link | dpm_link | dpm_slider_link | ehm_link | drill_link

Each PM is modelled as two 160 mm discs-with-screws of half its retracted length: the rear half
(``*_link``, the module's base, ``body_mass``) is fixed to the module behind it, the front half
(``*_slider_link``, ``slider_mass``) slides along x on the lead-screw joint and carries the module
in front. The pads of an anchor sit at the centre of its body; a pad's outer face is flush with the
160 mm hull at zero travel and touches the 190 mm bore at ``radial_clearance`` (15 mm) of travel.
Pad joints are prismatic along -y (right pad) and +y (left pad), both positive outward.

A PM whose ``screws`` are ``independent`` (robot.yaml) tilts its front half: its three lead screws fix
the front plate's extension and two tilts (:mod:`bore_description.screw_platform`), and the URDF holds
the serial equivalent of that platform, pivoting on the plate's centre (the nut plane, on the axis):

    *_link -[*_joint: prismatic x, the extension e]-> *_plate_link -[*_yaw_joint: revolute z]->
    *_yaw_link -[*_pitch_joint: revolute y]-> *_tilt_link -[fixed, half the slider]-> *_slider_link

so the slider's rotation is Rz(yaw) Ry(pitch), the platform's. The three links between are massless
in effect (``TILT_LINK_MASS``). With ``coupled`` screws (the default) the PM is the single prismatic
joint, as before, and the URDF is unchanged.

No collision geometry: every contact (pads, bodies, bit, face) is computed analytically by
:mod:`bore_sim.world`. Inertias: solid cylinders for bodies and PM halves, boxes for pads, and for
the bit ``m k^2`` about its axis (``drill_radius_of_gyration``) with a solid disc transversally.

Run ``python -m bore_description.urdf [output]`` to regenerate the installed copy
(``ros2_ws/src/bore_description/urdf/bore_propagator.urdf``); a test checks that copy matches.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from bore_description.params import RobotParams, load_robot_params

ROBOT_NAME = "bore_propagator"
# The committed copy in the source tree (what setup.py installs to share/bore_description/urdf).
PACKAGE_URDF = Path(__file__).resolve().parents[1] / "urdf" / f"{ROBOT_NAME}.urdf"


def installed_urdf_path() -> Path:
    """The URDF installed with bore_description (share/bore_description/urdf), found through the ament index.

    Falls back to the source-tree copy when bore_description is imported from its source folder.
    """
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return PACKAGE_URDF
    try:
        return Path(get_package_share_directory("bore_description")) / "urdf" / f"{ROBOT_NAME}.urdf"
    except PackageNotFoundError:
        return PACKAGE_URDF


#: The movable joints of the robot with coupled screws (the default), in URDF order.
JOINT_NAMES: tuple[str, ...] = (
    "drill_joint",
    "dpm_joint",
    "fam_pad_right_joint",
    "fam_pad_left_joint",
    "bpm_joint",
    "bam_pad_right_joint",
    "bam_pad_left_joint",
)


#: Mass (kg) and inertia (kg m^2) of each link of the serial tilt chain: negligible against the
#: 0.3 kg slider they carry (PyBullet needs a positive mass on every link of a multibody).
TILT_LINK_MASS = 1e-6
TILT_LINK_INERTIA = 1e-12
PROPULSION_MODULES: tuple[str, ...] = ("dpm", "bpm")


def screw_joint_names(module: str) -> tuple[str, str, str]:
    """The three lead screws of a PM with ``independent`` screws, as commanded and in /joint_states."""
    return (f"{module}_screw_1_joint", f"{module}_screw_2_joint", f"{module}_screw_3_joint")


def tilt_joint_names(module: str) -> tuple[str, str]:
    """(yaw, pitch) joints of the serial equivalent of a PM's screw platform."""
    return (f"{module}_yaw_joint", f"{module}_pitch_joint")


def independent_modules(p: RobotParams) -> tuple[str, ...]:
    """The PMs whose screws are driven each on its own (robot.yaml ``screws: independent``)."""
    return tuple(m for m in PROPULSION_MODULES if p.propulsion(m).screws == "independent")


def movable_joint_names(p: RobotParams) -> tuple[str, ...]:
    """The URDF's movable joints for ``p``: :data:`JOINT_NAMES` (its order) with each independent
    PM's ``*_joint`` followed by its yaw and pitch joints."""
    tilted = independent_modules(p)
    out: list[str] = []
    for name in JOINT_NAMES:
        out.append(name)
        module = name[: -len("_joint")]
        if module in tilted:
            out += tilt_joint_names(module)
    return tuple(out)


def tilt_limit(p: RobotParams, module: str) -> float:
    """The largest tilt (rad) the screws' strokes allow a PM's plate in any direction (toward or away
    from a screw, at mid-stroke): the revolute joints' limit; the screws' own limits are tighter."""
    from bore_description.screw_platform import ScrewPlatform

    platform = ScrewPlatform.from_params(p, module)
    return platform.stroke_tilt_limit(platform.phase)


@dataclass(frozen=True)
class LinkGeometry:
    """Where a link sits and what it looks like, in the robot's REP 103 module frame."""

    name: str
    mass: float
    inertia: tuple[float, float, float]  # ixx, iyy, izz about the CoM (principal, module axes)
    length: float  # visual extent along x (cylinders, pads)
    radius: float  # visual radius (cylinders); 0 for pads (boxes), -1 for the tilt chain's links (none)


def _cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    axial = 0.5 * mass * radius**2
    transverse = mass * (3.0 * radius**2 + length**2) / 12.0
    return (axial, transverse, transverse)


def _box_inertia(mass: float, lx: float, ly: float, lz: float) -> tuple[float, float, float]:
    return (
        mass * (ly**2 + lz**2) / 12.0,
        mass * (lx**2 + lz**2) / 12.0,
        mass * (lx**2 + ly**2) / 12.0,
    )


@dataclass(frozen=True)
class RobotLayout:
    """Geometry of the kinematic chain derived from the parameters (shared with the world)."""

    module_radius: float
    bore_radius: float
    pad_length: float
    pad_width: float
    pad_thickness: float
    pad_offset: float  # |y| of a pad's CoM at zero travel (outer face flush with the hull)
    half_lengths: dict[str, float]  # half of each body link's length along x
    # x offset of each fixed/moving joint origin from its parent link origin (at joint value 0)
    joint_x: dict[str, float]

    @classmethod
    def from_params(cls, p: RobotParams) -> RobotLayout:
        r = 0.5 * p.geometry.module_diameter
        half = {
            "bam_link": 0.5 * p.bam.body_length,
            "bpm_link": 0.25 * p.bpm.length,
            "bpm_slider_link": 0.25 * p.bpm.length,
            "fam_link": 0.5 * p.fam.body_length,
            "dpm_link": 0.25 * p.dpm.length,
            "dpm_slider_link": 0.25 * p.dpm.length,
            "ehm_link": 0.5 * p.ehm.body_length,
            "drill_link": 0.5 * p.ehm.drill_length,
        }
        joint_x = {
            "bpm_fixed_joint": half["bam_link"] + half["bpm_link"],
            "bpm_joint": half["bpm_link"] + half["bpm_slider_link"],
            "fam_fixed_joint": half["bpm_slider_link"] + half["fam_link"],
            "dpm_fixed_joint": half["fam_link"] + half["dpm_link"],
            "dpm_joint": half["dpm_link"] + half["dpm_slider_link"],
            "ehm_fixed_joint": half["dpm_slider_link"] + half["ehm_link"],
            "drill_joint": half["ehm_link"] + half["drill_link"],
        }
        return cls(
            module_radius=r,
            bore_radius=0.5 * p.geometry.drill_diameter,
            pad_length=p.geometry.pad_length,
            pad_width=p.geometry.pad_width,
            pad_thickness=p.geometry.pad_thickness,
            pad_offset=r - 0.5 * p.geometry.pad_thickness,
            half_lengths=half,
            joint_x=joint_x,
        )


def _links(p: RobotParams, lay: RobotLayout) -> list[LinkGeometry]:
    r = lay.module_radius
    h = lay.half_lengths

    def hull(name: str, mass: float) -> LinkGeometry:
        # A body link: a solid cylinder of the module's radius along x.
        length = 2 * h[name]
        return LinkGeometry(name, mass, _cylinder_inertia(mass, r, length), length, r)

    links = [
        hull("bam_link", p.bam.body_mass),
        hull("bpm_link", p.bpm.body_mass),
        hull("bpm_slider_link", p.bpm.slider_mass),
        hull("fam_link", p.fam.body_mass),
        hull("dpm_link", p.dpm.body_mass),
        hull("dpm_slider_link", p.dpm.slider_mass),
        hull("ehm_link", p.ehm.body_mass),
    ]
    bit_r = lay.bore_radius
    m_bit = p.ehm.drill_mass
    transverse = _cylinder_inertia(m_bit, bit_r, 2 * h["drill_link"])[1]
    links.append(
        LinkGeometry(
            "drill_link",
            m_bit,
            (m_bit * p.ehm.drill_radius_of_gyration**2, transverse, transverse),
            2 * h["drill_link"],
            bit_r,
        )
    )
    tiny = (TILT_LINK_INERTIA,) * 3
    for module in independent_modules(p):
        for part in ("plate", "yaw", "tilt"):
            links.append(LinkGeometry(f"{module}_{part}_link", TILT_LINK_MASS, tiny, 0.0, -1.0))
    for module in ("fam", "bam"):
        m = getattr(p, module).pad_mass
        inertia = _box_inertia(m, lay.pad_length, lay.pad_thickness, lay.pad_width)
        for side in ("right", "left"):
            links.append(LinkGeometry(f"{module}_pad_{side}_link", m, inertia, lay.pad_length, 0.0))
    return links


def tilt_torque(p: RobotParams) -> float:
    """The tilt moment (N m) the screws can hold in the least favourable direction, each screw at a
    third of ``propulsion_max_force``: sum_i |r cos(phi_i - d)| f = sqrt(3) r F / 3 at right angles
    to a screw (2 r F / 3 toward one). The tilt joints' servo torque limit."""
    import math

    worst = min(p.propulsion(m).screw_pitch_radius for m in PROPULSION_MODULES)
    return math.sqrt(3.0) * worst * p.transmission.propulsion_max_force / 3.0


def tilt_speed(p: RobotParams) -> float:
    """The fastest tilt (rad/s): one screw at top speed, the others still, atan'(0) v / (3 r / 2)."""
    t = p.transmission
    worst = min(p.propulsion(m).screw_pitch_radius for m in PROPULSION_MODULES)
    return t.propulsion_motor_max_speed * t.propulsion_ratio / (1.5 * worst)


def _f(x: float) -> str:
    return f"{x:.9g}"


def generate_urdf(params: RobotParams | None = None) -> str:
    """The URDF text for ``params`` (the packaged robot.yaml if None)."""
    p = params if params is not None else load_robot_params()
    lay = RobotLayout.from_params(p)
    out: list[str] = [
        '<?xml version="1.0"?>',
        "<!-- Generated by bore_description.urdf from robot.yaml: do not edit by hand. -->",
        f'<robot name="{ROBOT_NAME}">',
        '  <material name="hull"><color rgba="0.75 0.75 0.78 1"/></material>',
        '  <material name="slider"><color rgba="0.55 0.60 0.70 1"/></material>',
        '  <material name="pad"><color rgba="0.15 0.15 0.15 1"/></material>',
        '  <material name="bit"><color rgba="0.80 0.55 0.20 1"/></material>',
    ]
    for link in _links(p, lay):
        ixx, iyy, izz = link.inertia
        if link.radius < 0.0:
            visual = ""  # a link of the serial tilt chain: nothing to see
        elif link.radius > 0.0:
            material = {"drill_link": "bit"}.get(link.name, "slider" if "slider" in link.name else "hull")
            # URDF cylinders run along their local z: turn them onto x.
            visual = (
                f'    <visual><origin xyz="0 0 0" rpy="0 1.57079632679 0"/>'
                f'<geometry><cylinder radius="{_f(link.radius)}" length="{_f(link.length)}"/></geometry>'
                f'<material name="{material}"/></visual>'
            )
        else:
            visual = (
                f'    <visual><origin xyz="0 0 0" rpy="0 0 0"/>'
                f'<geometry><box size="{_f(lay.pad_length)} {_f(lay.pad_thickness)} {_f(lay.pad_width)}"/>'
                f'</geometry><material name="pad"/></visual>'
            )
        out += [
            f'  <link name="{link.name}">',
            (
                f'    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{_f(link.mass)}"/>'
                f'<inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>'
                "</inertial>"
            ),
            *([visual] if visual else []),
            "  </link>",
        ]

    def joint(
        name: str,
        kind: str,
        parent: str,
        child: str,
        xyz: tuple[float, float, float],
        axis: tuple[float, float, float] | None = None,
        lower: float = 0.0,
        upper: float = 0.0,
        effort: float = 0.0,
        velocity: float = 0.0,
    ) -> None:
        lines = [
            f'  <joint name="{name}" type="{kind}">',
            f'    <parent link="{parent}"/><child link="{child}"/>',
            f'    <origin xyz="{_f(xyz[0])} {_f(xyz[1])} {_f(xyz[2])}" rpy="0 0 0"/>',
        ]
        if axis is not None:
            lines.append(f'    <axis xyz="{_f(axis[0])} {_f(axis[1])} {_f(axis[2])}"/>')
            if kind == "prismatic":
                lines.append(
                    f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}" '
                    f'velocity="{_f(velocity)}"/>'
                )
            elif kind == "revolute":
                lines.append(
                    f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}" '
                    f'velocity="{_f(velocity)}"/>'
                )
            else:
                lines.append(f'    <limit effort="{_f(effort)}" velocity="{_f(velocity)}"/>')
            lines.append('    <dynamics damping="0" friction="0"/>')
        lines.append("  </joint>")
        out.extend(lines)

    t = p.transmission
    jx = lay.joint_x
    pm_speed = t.propulsion_motor_max_speed * t.propulsion_ratio
    pad_speed = t.anchor_motor_max_speed * t.anchor_ratio

    def pm_joint(module: str) -> None:
        # A propulsion module's slider: along x from its body, within its stroke; with independent
        # screws through the serial tilt chain pivoting on the plate (the nut plane, at e = 0 half
        # the rear link ahead of its centre).
        section = p.propulsion(module)
        slider = f"{module}_slider_link"
        independent = section.screws == "independent"
        joint(
            f"{module}_joint",
            "prismatic",
            f"{module}_link",
            f"{module}_plate_link" if independent else slider,
            (lay.half_lengths[f"{module}_link"] if independent else jx[f"{module}_joint"], 0.0, 0.0),
            (1.0, 0.0, 0.0),
            section.stroke_min,
            section.stroke_max,
            t.propulsion_max_force,
            pm_speed,
        )
        if not independent:
            return
        limit = tilt_limit(p, module)
        yaw, pitch = tilt_joint_names(module)
        for name, parent, child, axis in (
            (yaw, f"{module}_plate_link", f"{module}_yaw_link", (0.0, 0.0, 1.0)),
            (pitch, f"{module}_yaw_link", f"{module}_tilt_link", (0.0, 1.0, 0.0)),
        ):
            joint(
                name,
                "revolute",
                parent,
                child,
                (0.0, 0.0, 0.0),
                axis,
                -limit,
                limit,
                tilt_torque(p),
                tilt_speed(p),
            )
        joint(
            f"{module}_slider_fixed_joint",
            "fixed",
            f"{module}_tilt_link",
            slider,
            (lay.half_lengths[slider], 0.0, 0.0),
        )

    for module, parent in (("bam", "bam_link"), ("fam", "fam_link")):
        a = p.anchor(module)
        for side, sign in (("right", -1.0), ("left", 1.0)):
            joint(
                f"{module}_pad_{side}_joint",
                "prismatic",
                parent,
                f"{module}_pad_{side}_link",
                (0.0, sign * lay.pad_offset, 0.0),
                (0.0, sign, 0.0),
                a.stroke_min,
                a.stroke_max,
                t.anchor_max_force,
                pad_speed,
            )
    joint("bpm_fixed_joint", "fixed", "bam_link", "bpm_link", (jx["bpm_fixed_joint"], 0.0, 0.0))
    pm_joint("bpm")
    joint("fam_fixed_joint", "fixed", "bpm_slider_link", "fam_link", (jx["fam_fixed_joint"], 0.0, 0.0))
    joint("dpm_fixed_joint", "fixed", "fam_link", "dpm_link", (jx["dpm_fixed_joint"], 0.0, 0.0))
    pm_joint("dpm")
    joint("ehm_fixed_joint", "fixed", "dpm_slider_link", "ehm_link", (jx["ehm_fixed_joint"], 0.0, 0.0))
    joint(
        "drill_joint",
        "continuous",
        "ehm_link",
        "drill_link",
        (jx["drill_joint"], 0.0, 0.0),
        (1.0, 0.0, 0.0),
        effort=t.drill_max_torque,
        velocity=t.drill_motor_max_speed * t.drill_ratio,
    )
    out.append("</robot>")
    return "\n".join(out) + "\n"


def write_urdf(path: str | Path, params: RobotParams | None = None) -> Path:
    """Write the generated URDF to ``path`` and return it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(generate_urdf(params))
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Generate the bore propagator URDF from robot.yaml.")
    parser.add_argument(
        "output", nargs="?", default=str(PACKAGE_URDF), help="output file (default: the package copy)"
    )
    parser.add_argument(
        "--robot-file", default=None, help="robot parameter file (default: the packaged robot.yaml)"
    )
    args = parser.parse_args(argv)
    params = load_robot_params(args.robot_file) if args.robot_file else load_robot_params()
    print(write_urdf(args.output, params))
    return 0


if __name__ == "__main__":
    sys.exit(main())
