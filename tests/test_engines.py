"""The world's two multibody engines (bore_sim.engines) model the same robot: mass matrices, forward
kinematics and link velocities agree at random configurations, the golden script's trajectory agrees,
and plant.yaml's world.engine is checked at load time. Deterministic (seeded configurations)."""

from __future__ import annotations

import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest
from bore_control.config import load_gains, load_robot_params, with_overrides
from bore_description.params import ParameterError
from bore_description.urdf import generate_urdf, movable_joint_names, tilt_limit
from bore_sim.engines.mujoco_engine import compile_model
from bore_sim.plant import load_plant_params, plant_params_from_dict
from bore_sim.world import BoreWorld

pytestmark = pytest.mark.unit

ROBOT = load_robot_params()
GAINS = load_gains()
INDEPENDENT = replace(
    ROBOT,
    dpm=replace(ROBOT.dpm, screws="independent"),
    bpm=replace(ROBOT.bpm, screws="independent"),
)
CONFIGURATIONS = 12


def _random_state(robot, rng: np.random.Generator) -> tuple[dict, np.ndarray, np.ndarray, dict]:
    """Joint positions within their limits (the drill at any angle), a base pose anywhere near the
    tunnel, and velocities of every coordinate."""
    q = {}
    for name in movable_joint_names(robot):
        if name == "drill_joint":
            q[name] = rng.uniform(-np.pi, np.pi)
        elif name.endswith(("_yaw_joint", "_pitch_joint")):
            limit = tilt_limit(robot, name[:3])
            q[name] = rng.uniform(-limit, limit)
        elif "pad" in name:
            q[name] = rng.uniform(0.0, robot.fam.stroke_max)
        else:
            q[name] = rng.uniform(0.0, robot.dpm.stroke_max)
    position = rng.normal(size=3) * 0.1
    quaternion = rng.normal(size=4)
    quaternion /= np.linalg.norm(quaternion)  # x, y, z, w
    velocity = {name: rng.normal() for name in q}
    return q, position, quaternion, {"joints": velocity, "base": rng.normal(size=6)}


class _Pair:
    """The same URDF loaded in PyBullet and compiled by MuJoCo."""

    def __init__(self, robot) -> None:
        self.urdf = generate_urdf(robot)
        self.names = movable_joint_names(robot)
        self._dir = tempfile.TemporaryDirectory()
        path = Path(self._dir.name) / "robot.urdf"
        path.write_text(self.urdf)
        self.client = pb.connect(pb.DIRECT)
        self.body = pb.loadURDF(
            str(path), useFixedBase=False, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self.client
        )
        index = {}
        for i in range(pb.getNumJoints(self.body, physicsClientId=self.client)):
            info = pb.getJointInfo(self.body, i, physicsClientId=self.client)
            index[info[1].decode()] = i
            index[info[12].decode()] = i
        self.index = index
        self.names = sorted(self.names, key=index.__getitem__)  # PyBullet's order of the movable joints
        self.links = [n for n in index if n.endswith("_link")]
        import mujoco

        self.mj = mujoco
        self.model = compile_model(self.urdf, 1e-3, ROBOT.gravity)
        self.data = mujoco.MjData(self.model)

    def joint(self, name: str) -> tuple[int, int]:
        j = self.mj.mj_name2id(self.model, self.mj.mjtObj.mjOBJ_JOINT, name)
        return int(self.model.jnt_qposadr[j]), int(self.model.jnt_dofadr[j])

    def body_id(self, name: str) -> int:
        return self.mj.mj_name2id(self.model, self.mj.mjtObj.mjOBJ_BODY, name)

    def set(self, q: dict, position, quaternion, velocity: dict) -> None:
        c, b = self.client, self.body
        pb.resetBasePositionAndOrientation(b, position.tolist(), quaternion.tolist(), physicsClientId=c)
        base = velocity["base"]
        pb.resetBaseVelocity(b, base[:3].tolist(), base[3:].tolist(), physicsClientId=c)
        for name in self.names:
            pb.resetJointState(b, self.index[name], q[name], velocity["joints"][name], physicsClientId=c)
        d = self.data
        x, y, z, w = quaternion
        d.qpos[:3] = position
        d.qpos[3:7] = (w, x, y, z)
        rotation = np.array(pb.getMatrixFromQuaternion(quaternion.tolist())).reshape(3, 3)
        d.qvel[:3] = base[:3]
        d.qvel[3:6] = rotation.T @ base[3:]  # MuJoCo's free joint: angular velocity in the body frame
        for name in self.names:
            qa, da = self.joint(name)
            d.qpos[qa] = q[name]
            d.qvel[da] = velocity["joints"][name]
        self.mj.mj_forward(self.model, d)
        self.rotation = rotation

    def close(self) -> None:
        pb.disconnect(self.client)
        self._dir.cleanup()


@pytest.mark.parametrize("robot", [ROBOT, INDEPENDENT], ids=["coupled", "independent"])
def test_mass_matrix_kinematics_and_link_velocities_agree(robot) -> None:
    pair = _Pair(robot)
    rng = np.random.default_rng(31)
    nv = pair.model.nv
    dofs = [pair.joint(n)[1] for n in pair.names]
    worst = {"mass": 0.0, "position": 0.0, "rotation": 0.0, "velocity": 0.0}
    for _ in range(CONFIGURATIONS):
        q, position, quaternion, velocity = _random_state(robot, rng)
        pair.set(q, position, quaternion, velocity)
        mass_pb = np.array(
            pb.calculateMassMatrix(pair.body, [q[n] for n in pair.names], physicsClientId=pair.client)
        )
        mass_mj = np.zeros((nv, nv))
        pair.mj.mj_fullM(pair.model, pair.data, mass_mj)
        # PyBullet's base coordinates: angular then linear velocity, both in the base frame; MuJoCo's:
        # linear (world) then angular (base frame). J maps PyBullet's coordinates to MuJoCo's.
        jac = np.zeros((nv, nv))
        jac[0:3, 3:6] = pair.rotation
        jac[3:6, 0:3] = np.eye(3)
        for k, dof in enumerate(dofs):
            jac[dof, 6 + k] = 1.0
        worst["mass"] = max(worst["mass"], np.abs(jac.T @ mass_mj @ jac - mass_pb).max())
        states = pb.getLinkStates(
            pair.body,
            [pair.index[n] for n in pair.links],
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=pair.client,
        )
        for name, state in zip(pair.links, states, strict=True):
            b = pair.body_id(name)
            worst["position"] = max(worst["position"], np.abs(pair.data.xpos[b] - state[0]).max())
            r_pb = np.array(pb.getMatrixFromQuaternion(state[1])).reshape(3, 3)
            worst["rotation"] = max(worst["rotation"], np.abs(pair.data.xmat[b].reshape(3, 3) - r_pb).max())
            spatial = np.zeros(6)  # MuJoCo: [angular; linear] at the body's CoM, world frame
            pair.mj.mj_objectVelocity(pair.model, pair.data, pair.mj.mjtObj.mjOBJ_BODY, b, spatial, 0)
            moving = np.concatenate([state[7], state[6]])
            worst["velocity"] = max(worst["velocity"], np.abs(spatial - moving).max())
    pair.close()
    assert max(worst.values()) < 1e-9, worst


def test_mujoco_link_rows_match_pybullet_link_states() -> None:
    """The engines' link rows (what the contact kernels read): the same numbers from either."""
    from bore_sim.engines.base import CarriedState
    from bore_sim.engines.mujoco_engine import MujocoEngine
    from bore_sim.engines.pybullet_engine import PyBulletEngine
    from bore_sim.world import BODY_LINKS, PAD_LINKS

    links = [*PAD_LINKS, *BODY_LINKS[1:], "drill_link"]
    names = movable_joint_names(ROBOT)
    rng = np.random.default_rng(7)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "robot.urdf"
        path.write_text(generate_urdf(ROBOT))
        for _ in range(CONFIGURATIONS):
            q, position, quaternion, velocity = _random_state(ROBOT, rng)
            base = velocity["base"]
            state = CarriedState(
                tuple(position),
                tuple(quaternion),
                tuple(base[:3]),
                tuple(base[3:]),
                {n: (q[n], velocity["joints"][n]) for n in names},
            )
            rows = []
            for engine in (PyBulletEngine(1e-3, ROBOT.gravity), MujocoEngine(1e-3, ROBOT.gravity)):
                engine.reset()
                engine.load(path, names, links, carried=state)
                engine.configure_servos([], [], [], [])
                engine.set_drill("drill_joint", 0.0, 1.0)
                rows.append(engine.read_links()[0].copy())
                engine.close()
            # the quaternions' sign is free: compare them up to it
            sign = np.sign(np.sum(rows[0][:, 3:7] * rows[1][:, 3:7], axis=1))[:, None]
            rows[1][:, 3:7] *= sign
            assert np.abs(rows[0] - rows[1]).max() < 1e-9


def _golden_script(engine: str, fused: bool = True) -> np.ndarray:
    """tests/test_world.py's golden script (drilling, release, re-contact, propulsion, a pull)."""
    pad = ROBOT.transmission.anchor_motor_max_speed * ROBOT.transmission.anchor_ratio

    def command(k: int) -> dict:
        if k < 40:
            return {"ehm": [ROBOT.drilling.drilling_speed], "dpm": [GAINS.gait.mission_feed_rate]}
        if k < 70:
            return {"fam": [-pad, -pad], "bam": [-0.5 * pad, -0.5 * pad]}
        if k < 100:
            return {"bpm": [1e-3], "dpm": [-1e-3], "fam": [pad, pad]}
        return {"bam": [pad, pad]}

    plant = with_overrides(load_plant_params(), world__engine=engine)
    world = BoreWorld(ROBOT, plant, initial_pad_force=GAINS.gait.anchoring_force)
    if not fused:
        world.engine.fused_tick = False  # the world's own substep loop
    out = []
    for k in range(150):
        world.set_external_load("fam_link", (-150.0, 0.0, 0.0) if 100 <= k < 130 else None)
        world.step(command(k))
        p = world.module_states().positions
        out.append([p.ehm, p.dpm, p.fam, p.bpm, p.bam, p.face])
    world.close()
    return np.array(out)


def test_the_golden_script_agrees_between_engines() -> None:
    """1.5 s of pad contact, drilling, release and slip under a pull: the module positions at the
    golden ticks (29, 59, ..., 149) within 5 um between the engines (measured 2.1 um), every tick
    within 25 um (measured 18.4 um, in the tick the 150 N pull sets in: the servos' transient, where
    PyBullet's iterative solver and the exact one part most; 2.5 um at the pads' release)."""
    difference = np.abs(_golden_script("mujoco") - _golden_script("pybullet"))
    assert difference[29::30].max() < 5e-6, difference[29::30].max()
    assert difference.max() < 2.5e-5, difference.max()


def test_mujocos_fused_tick_is_the_substep_loop() -> None:
    """MuJoCo runs a tick in one compiled call: the same numbers, bit for bit, as the world's substep
    loop through the engine's methods."""
    assert np.array_equal(_golden_script("mujoco"), _golden_script("mujoco", fused=False))


def _steered_swept_script(fused: bool) -> tuple[np.ndarray, np.ndarray]:
    """Independent screws, the swept bore with the gauge's side cut (plant.yaml's
    tunnel.gauge_drillability, 1): the DPM's top screw 0.6 mm ahead (the plate tilts nose down), then 2 s
    of drilling at 4x the mission feed; the module positions per tick and the bore's sections at the end."""
    plant = with_overrides(
        load_plant_params(robot=INDEPENDENT),
        tunnel__model="swept",
        world__engine="mujoco",
        tunnel__gauge_drillability=1.0,
    )
    world = BoreWorld(INDEPENDENT, plant, initial_pad_force=GAINS.gait.anchoring_force)
    if not fused:
        world.engine.fused_tick = False
    for _ in range(30):
        world.step({"dpm": [2e-3, 0.0, 0.0]})
    feed = 4 * GAINS.gait.mission_feed_rate
    out = []
    for _ in range(200):
        world.step({"ehm": [ROBOT.drilling.drilling_speed], "dpm": [feed] * 3})
        p = world.module_states().positions
        out.append([p.ehm, p.dpm, p.fam, p.bpm, p.bam, p.face])
    assert world.tilt_chain_loaded
    sections = world.bore.sections[: world.bore.count].copy()
    world.close()
    return np.array(out), sections


def test_mujocos_fused_tick_cuts_the_gauge_as_the_substep_loop() -> None:
    """A steered tick in the swept bore with the gauge cutting the wall: the fused tick carries the side
    cut (bore_sim.dynamics.substep.substep_gauge_cut, in place on the sections) at the world loop's point
    of every substep, so positions and every section (centres, overcuts) are the loop's bit for bit."""
    from bore_sim.dynamics.bore_path import B_OVERCUT

    fused, fused_sections = _steered_swept_script(fused=True)
    loop, loop_sections = _steered_swept_script(fused=False)
    assert fused_sections[:, B_OVERCUT].max() > 1e-4  # the gauge did cut (measured 0.17 mm)
    assert np.array_equal(fused, loop)
    assert np.array_equal(fused_sections, loop_sections)


def test_engine_is_checked_at_load_time() -> None:
    from bore_description.params import read_yaml
    from bore_sim.plant import PLANT_FILE

    data = read_yaml(PLANT_FILE)
    data["world"]["engine"] = "bullet3"
    with pytest.raises(ParameterError, match=r"world\.engine.*bullet3.*pybullet, mujoco"):
        plant_params_from_dict(data, "plant.yaml", ROBOT)
    # --engine of bringup, inprocess and bench: the same check, named as the option
    from bore_bringup.config_files import option_problems

    assert option_problems(GAINS, load_plant_params(), engine="bullet3") == [
        "--engine 'bullet3': world.engine = 'bullet3': expected one of pybullet, mujoco"
    ]
    assert option_problems(GAINS, load_plant_params(), engine="mujoco") == []


def test_mujoco_engine_imports_no_gl() -> None:
    """Headless: the engine imports MuJoCo without its OpenGL context module (MUJOCO_GL=disable)."""
    import bore_sim.engines.mujoco_engine  # noqa: F401

    backends = ("mujoco.glfw", "mujoco.egl", "mujoco.osmesa", "mujoco.viewer")
    gl = [m for m in sys.modules if m.split(".")[0] in ("glfw", "OpenGL") or m.startswith(backends)]
    assert not gl, gl


def test_a_sweep_can_vary_the_engine(tmp_path: Path) -> None:
    """``world.engine`` is a sweep key like any plant.yaml entry: a grid over both engines gives one
    point per engine, each point's plant naming it; an unknown engine is refused with the choices."""
    from bore_tools.sweep.study import StudyError, load_study

    study = tmp_path / "engines.yaml"
    study.write_text("cycles: 1\ngrid:\n  world.engine: [pybullet, mujoco]\n")
    points = load_study(study).points
    assert [p.plant["world"]["engine"] for p in points] == ["pybullet", "mujoco"]
    study.write_text("cycles: 1\ngrid:\n  world.engine: [pybullet, bullet3]\n")
    with pytest.raises(StudyError, match="bullet3"):
        load_study(study)
