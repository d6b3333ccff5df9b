"""The swept bore's cross-sections: the straight start is the x axis bit for bit, a curved path's wall
is measured from its own axis, frames carried without twist, the radius of an arc recovered."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bore_sim.dynamics.bore_path import BorePath, curvature_radius

pytestmark = pytest.mark.unit


def test_the_straight_start_is_the_tunnel_frame_bit_for_bit() -> None:
    bore = BorePath(-1.0, 0.605, 5e-4)
    assert bore.last[0] == 0.605 and bore.count == int((0.605 + 1.0) / 5e-4) + 1
    rng = np.random.default_rng(1)
    for p in rng.uniform((-0.9, -0.1, -0.1), (0.6, 0.1, 0.1), size=(200, 3)):
        k, y, z, axial = bore.locate(p)
        assert (y, z, axial) == (p[1], p[2], p[0])  # exactly the coordinates of the x-axis tunnel
        assert abs(p[0] - bore.sections[k, 0]) <= 0.5 * 5e-4 + 1e-12


def _arc(radius: float, length: float, spacing: float) -> BorePath:
    """A bore that turns down (toward -z) in the x-z plane with radius ``radius`` after the start."""
    bore = BorePath(-0.2, 0.0, spacing)
    for s in np.arange(spacing, length + spacing / 2, spacing):
        angle = s / radius
        centre = (radius * math.sin(angle), 0.0, -radius * (1.0 - math.cos(angle)))
        bore.append(centre, (math.cos(angle), 0.0, -math.sin(angle)))
    return bore


def test_a_curved_bore_is_measured_from_its_own_axis() -> None:
    radius, offset = 2.0, 0.03
    bore = _arc(radius, 0.4, 5e-4)
    for s in (0.05, 0.2, 0.35):
        angle = s / radius
        # A point `offset` from the axis along the section's normal (up) and one to the side (+y).
        up = (-math.sin(angle), 0.0, -math.cos(angle))  # the direction toward the arc's centre is -up
        on_axis = np.array((radius * math.sin(angle), 0.0, -radius * (1.0 - math.cos(angle))))
        _, y, z, axial = bore.locate(on_axis - offset * np.array(up))
        assert math.hypot(y, z) == pytest.approx(offset, abs=1e-6)
        _, y, z, axial = bore.locate(on_axis + (0.0, offset, 0.0))
        assert (y, z) == pytest.approx((offset, 0.0), abs=1e-6)  # the frame did not twist about t
        assert axial == pytest.approx(s, abs=1e-5)  # the axial coordinate runs along the path


def test_frames_stay_orthonormal_and_the_axial_coordinate_continuous() -> None:
    bore = _arc(1.0, 0.3, 5e-4)
    sec = bore.sections[: bore.count]
    t, u, w = sec[:, 3:6], sec[:, 6:9], sec[:, 9:12]
    for a, b in ((t, u), (t, w), (u, w)):
        assert np.abs((a * b).sum(axis=1)).max() < 1e-12
    assert np.abs(np.linalg.norm(u, axis=1) - 1.0).max() < 1e-12
    assert np.all(np.diff(sec[:, 12]) > 0.0)


def test_the_radius_of_an_arc() -> None:
    bore = _arc(9.0, 0.18, 5e-4)
    assert curvature_radius(bore.cut()) == pytest.approx(9.0, rel=1e-6)
    assert curvature_radius(BorePath(-1.0, 0.6, 5e-4).centres()) == math.inf


def test_bad_geometry_is_refused() -> None:
    with pytest.raises(ValueError, match="spacing"):
        BorePath(-1.0, 0.6, 0.0)
    with pytest.raises(ValueError, match="face"):
        BorePath(0.6, -1.0, 5e-4)


def test_a_side_cut_widens_the_section_toward_the_pressed_wall() -> None:
    """A cut c toward n: the overcut grows by c / 2, the centre moves c / 2 across the axis, so a point
    pressed on that wall loses c of its depth, the opposite wall stays where it was, the axial coordinate
    does not move; the sections outside the span are untouched."""
    from bore_sim.dynamics.bore_path import B_OVERCUT, gauge_cut

    bore = _arc(2.0, 0.1, 5e-4)
    k = bore.count - 40
    before = bore.sections.copy()
    t = bore.sections[k, 3:6]
    down = -bore.sections[k, 9:12]  # the wall below the axis (w is "up" across the section)
    rim = bore.sections[k, 0:3] + 0.003 * down  # a point 3 mm off the axis toward that wall
    wall_below = bore.sections[k, 0:3] + 0.095 * down
    wall_above = bore.sections[k, 0:3] - 0.095 * down
    _, y0, z0, axial0 = bore.locate(rim, k)
    tilted = down + 0.01 * t  # a normal not quite across the axis: only its part across it counts
    gauge_cut(bore.sections, bore.count, k, 10, *tilted / np.linalg.norm(tilted), 0.002)
    assert bore.sections[k, B_OVERCUT] == 0.001
    assert np.array_equal(bore.sections[:k], before[:k])
    assert np.array_equal(bore.sections[k + 11 : bore.count], before[k + 11 : bore.count])
    assert np.all(bore.sections[k : k + 11, B_OVERCUT] > 0.0)
    _, y1, z1, axial1 = bore.locate(rim, k)
    e = bore.sections[k, B_OVERCUT]
    # (the centre moves by the normal's part across the axis, 0.99995 of it: 0.05 um less)
    assert math.hypot(y1, z1) - e == pytest.approx(math.hypot(y0, z0) - 2.0 * e, abs=1e-7)
    assert axial1 == pytest.approx(axial0, abs=1e-15)
    for wall, depth in ((wall_below, -2.0 * e), (wall_above, 0.0)):
        j, y, z, _ = bore.locate(wall, k)  # (the wall above: nearest to the uncut section before, alike)
        assert math.hypot(y, z) - (0.095 + bore.sections[j, B_OVERCUT]) == pytest.approx(depth, abs=1e-7)


def test_the_gauge_cuts_at_the_sandvik_feed_of_its_rim_force_and_only_while_turning() -> None:
    """substep_gauge_cut: a rim point pressed with F cuts at drillability x F / force_per_feed mm/rev; a
    bit that stands or turns backwards does not cut; an unloaded point does not."""
    from bore_sim.dynamics.bore_path import B_OVERCUT
    from bore_sim.dynamics.substep import F_NX, F_WIDTH, S_FN, S_WIDTH, substep_gauge_cut

    bore = BorePath(-0.2, 0.1, 5e-4)
    ps = np.zeros((2, S_WIDTH))
    frame = np.zeros((2, F_WIDTH))
    frame[:, F_NX + 2] = -1.0  # both rim points on the floor
    hint = np.array([bore.count - 100, bore.count - 1], dtype=np.int64)
    spans = np.array([60, -60], dtype=np.int64)
    ps[0, S_FN] = 100.0  # the rear point only
    for speed in (0.0, -6.0):
        substep_gauge_cut(bore.sections, bore.count, hint, frame, ps, 0, spans, 500.0, 0.5, speed, 1e-3)
        assert not bore.sections[: bore.count, B_OVERCUT].any()
    speed = 2.0 * math.pi  # one revolution per second: the feed per revolution is the rate in mm/s
    substep_gauge_cut(bore.sections, bore.count, hint, frame, ps, 0, spans, 500.0, 0.5, speed, 1e-3)
    cut = 0.5 * 100.0 / 500.0 * 1e-3 * 1e-3  # drillability x f_n (mm/rev) in m/s, over 1 ms
    overcut = bore.sections[: bore.count, B_OVERCUT]
    assert overcut[hint[0] : hint[0] + 61] == pytest.approx(np.full(61, 0.5 * cut), rel=1e-12)
    assert np.count_nonzero(overcut) == 61  # the front point carries no force: nothing cut there
    assert bore.sections[hint[0], 2] == pytest.approx(-0.5 * cut, rel=1e-12)  # moved toward the floor
