"""The bore as the simulator publishes and draws it (bore_sim.bore_drawing): the bored axis, the rings
worth drawing, the tube, the marker orientations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bore_sim.bore_drawing import (
    DRAW_SPACING,
    bored_axis,
    drawn_sections,
    quaternion_x_to,
    quaternion_z_to,
    tube_triangles,
)
from bore_sim.dynamics.bore_path import BorePath
from bore_sim.robot_tf import quat_rotate

pytestmark = pytest.mark.unit


def _bent_bore(angle_deg: float = 2.0, cuts: int = 40) -> BorePath:
    """A bore whose cut turns down by ``angle_deg`` at once: a section per 0.5 mm along the new axis."""
    bore = BorePath(-1.0, 0.5, 5e-4)
    a = math.radians(angle_deg)
    axis = np.array([math.cos(a), 0.0, -math.sin(a)])
    for k in range(1, cuts + 1):
        bore.append(np.array([0.5, 0.0, 0.0]) + k * 5e-4 * axis, axis)
    return bore


def test_the_bored_axis_starts_at_the_start_face() -> None:
    straight = BorePath(-1.0, 0.5, 5e-4)
    points, axes = bored_axis(straight, 0.5123, swept=False)
    assert points.tolist() == [[0.5, 0.0, 0.0], [0.5123, 0.0, 0.0]] and axes.tolist() == [[1, 0, 0]] * 2
    assert bored_axis(straight, 0.5, swept=False)[0].tolist() == [[0.5, 0.0, 0.0]]  # nothing bored yet
    bent = _bent_bore()
    points, axes = bored_axis(bent, 0.52, swept=True)
    assert np.array_equal(points, bent.cut()) and len(points) == 41
    assert axes[-1] == pytest.approx([math.cos(math.radians(2)), 0.0, -math.sin(math.radians(2))])


def test_drawn_rings_keep_every_bend_and_few_straight_ones() -> None:
    straight = drawn_sections(BorePath(-1.0, 0.5, 5e-4), 0.6, swept=False)
    assert straight[0, 0] == -1.0 and straight[-1, 0] == 0.6  # the start and the face now
    assert len(straight) <= 1.6 / DRAW_SPACING + 2 and np.all(np.diff(straight[:, 0]) > 0)
    bent = drawn_sections(_bent_bore(), 0.52, swept=True)
    # the ring at the bend and the last one are kept, however short the cut
    assert bent[-1, 0:3] == pytest.approx(_bent_bore().centres()[-1])
    assert any(r[5] < 0 for r in bent), "a ring along the turned axis"


def test_tube_triangles_lie_on_the_wall() -> None:
    sections = drawn_sections(_bent_bore(), 0.52, swept=True)
    tri = tube_triangles(sections, 0.095, sides=12)
    assert tri.shape == (6 * 12 * (len(sections) - 1), 3)
    # each vertex is a ring point: at the bore's radius from its section's centre, across its axis
    rings = tri.reshape(len(sections) - 1, 12, 6, 3)[:, :, 0, :]
    for ring, row in zip(rings, sections[:-1], strict=True):
        d = ring - row[0:3]
        assert np.linalg.norm(d, axis=1) == pytest.approx(0.095)
        assert d @ row[3:6] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.6, 0.0, -0.8), (0.0, -1.0, 0.0)])
def test_marker_orientations_take_their_axis_to_the_bore_axis(axis: tuple) -> None:
    a = np.array(axis)
    assert quat_rotate(quaternion_x_to(a), (1.0, 0.0, 0.0)) == pytest.approx(axis, abs=1e-12)
    assert quat_rotate(quaternion_z_to(a), (0.0, 0.0, 1.0)) == pytest.approx(axis, abs=1e-12)


def test_redraws_reuse_what_was_cut_and_stay_exact() -> None:
    """SimVisuals keeps the cut sections' poses and the tube's segments between redraws: each redraw
    is still exactly the pure functions' drawing of the bore as it stands, also after the gauge's side
    cut moved sections already published."""
    from types import SimpleNamespace

    from bore_sim.dynamics.bore_path import gauge_cut
    from bore_sim.sim_visuals import SimVisuals

    bore = BorePath(-0.3, 0.1, 5e-4)
    world = SimpleNamespace(bore=bore, layout=SimpleNamespace(bore_radius=0.095), face_position=0.1)
    visuals = SimVisuals.__new__(SimVisuals)  # its drawing only: no node, no publishers
    visuals.world, visuals.swept = world, True
    visuals.reset()
    c = np.array([0.1, 0.0, 0.0])
    for k in range(120):
        a = math.radians(2.0) if k % 40 < 4 else 0.0  # a staircase: a short turn every 20 mm
        axis = np.array([math.cos(a), 0.0, -math.sin(a)])
        c = c + 5e-4 * axis
        bore.append(c, axis)
        if k % 30 == 29:  # the rim cuts the floor under the last 20 sections, some already published
            gauge_cut(bore.sections, bore.count, bore.count - 1, -20, 0.0, 0.0, -1.0, 2e-4)
        world.face_position = float(c[0])
        wall = visuals.markers(0, 0, world.face_position).markers[0]
        drawn = np.array([(p.x, p.y, p.z) for p in wall.points])
        assert np.array_equal(drawn, tube_triangles(drawn_sections(bore, world.face_position, True), 0.095))
        path = visuals.bore_path(0, k)
        poses = np.array([(q.pose.position.x, q.pose.position.y, q.pose.position.z) for q in path.poses])
        assert np.array_equal(poses, bored_axis(bore, world.face_position, True)[0])
    assert len(visuals._segments) == len(drawn_sections(bore, world.face_position, True)) - 1
