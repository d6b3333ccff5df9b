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
