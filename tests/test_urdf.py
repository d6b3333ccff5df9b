"""The URDF generated from robot.yaml: structure, limits, inertias, and the installed copy."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pybullet
import pytest
from bore_control.config import load_robot_params, with_overrides
from bore_description.urdf import JOINT_NAMES, generate_urdf, installed_urdf_path

pytestmark = pytest.mark.unit


def _tree(text: str) -> ET.Element:
    return ET.fromstring(text)


def test_installed_copy_matches_generator() -> None:
    # The copy rviz and other tools load (share/bore_description/urdf) is the generator's output.
    regenerate = "regenerate with: python -m bore_description.urdf"
    assert installed_urdf_path().read_text() == generate_urdf(), regenerate


def test_joints_links_and_limits() -> None:
    params = load_robot_params()
    root = _tree(generate_urdf(params))
    joints = {j.get("name"): j for j in root.findall("joint")}
    movable = [n for n, j in joints.items() if j.get("type") != "fixed"]
    assert sorted(movable) == sorted(JOINT_NAMES)
    assert joints["drill_joint"].get("type") == "continuous"
    assert joints["drill_joint"].find("axis").get("xyz") == "1 0 0"
    for name in ("dpm_joint", "bpm_joint"):
        lim = joints[name].find("limit")
        assert joints[name].get("type") == "prismatic"
        assert joints[name].find("axis").get("xyz") == "1 0 0"
        assert float(lim.get("lower")) == 0.0 and float(lim.get("upper")) == pytest.approx(0.020)
    for module in ("fam", "bam"):
        right = joints[f"{module}_pad_right_joint"]
        left = joints[f"{module}_pad_left_joint"]
        assert right.find("axis").get("xyz") == "0 -1 0"  # REP 103: right is -y
        assert left.find("axis").get("xyz") == "0 1 0"
        assert float(right.find("limit").get("upper")) == pytest.approx(0.025)
        assert float(right.find("limit").get("effort")) == params.transmission.anchor_max_force
    links = {link.get("name") for link in root.findall("link")}
    for name in (
        "bam_link",
        "bpm_link",
        "bpm_slider_link",
        "fam_link",
        "dpm_link",
        "dpm_slider_link",
        "ehm_link",
        "drill_link",
        "fam_pad_right_link",
        "bam_pad_left_link",
    ):
        assert name in links
    # bam_link is the root: never a child.
    assert "bam_link" not in {j.find("child").get("link") for j in joints.values()}


def test_masses_from_file_and_overrides() -> None:
    params = load_robot_params()
    root = _tree(generate_urdf(params))
    total = sum(float(link.find("inertial/mass").get("value")) for link in root.findall("link"))
    expected = (
        params.ehm.body_mass
        + params.ehm.drill_mass
        + params.dpm.body_mass
        + params.dpm.slider_mass
        + params.bpm.body_mass
        + params.bpm.slider_mass
        + params.fam.body_mass
        + params.bam.body_mass
        + 2 * params.fam.pad_mass
        + 2 * params.bam.pad_mass
    )
    assert total == pytest.approx(expected)
    heavier = with_overrides(params, fam__body_mass=2.0)
    fam = next(
        link for link in _tree(generate_urdf(heavier)).findall("link") if link.get("name") == "fam_link"
    )
    assert float(fam.find("inertial/mass").get("value")) == 2.0


def test_pybullet_loads_it_with_file_inertias(tmp_path) -> None:
    path = tmp_path / "robot.urdf"
    path.write_text(generate_urdf())
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(path), flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        names = [
            pybullet.getJointInfo(body, i, physicsClientId=client)[1].decode()
            for i in range(pybullet.getNumJoints(body, physicsClientId=client))
        ]
        assert set(JOINT_NAMES) <= set(names)
        params = load_robot_params()
        assert pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[0] == pytest.approx(
            params.bam.body_mass
        )
        drill = names.index("drill_joint")
        ixx = pybullet.getDynamicsInfo(body, drill, physicsClientId=client)[2][0]
        assert ixx == pytest.approx(params.ehm.drill_mass * params.ehm.drill_radius_of_gyration**2)
        # Total length at retracted PMs: every body from the BAM's rear to the bit's front.
        state = pybullet.getLinkState(body, drill, computeForwardKinematics=1, physicsClientId=client)
        front = state[0][0] + 0.5 * params.ehm.drill_length
        rear = -0.5 * params.bam.body_length
        length = (
            params.bam.body_length
            + params.bpm.length
            + params.fam.body_length
            + params.dpm.length
            + params.ehm.body_length
            + params.ehm.drill_length
        )
        assert front - rear == pytest.approx(length, abs=1e-6)
    finally:
        pybullet.disconnect(client)
