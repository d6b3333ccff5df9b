"""The bore as drawn and published: its bored axis, the sections worth drawing, a tube of triangles
(pure: numpy, no rclpy, no PyBullet).

The simulator's /bore/path, /sim/markers and the figures (bore_path.png, robot_view, the video) draw
the bore from :class:`~bore_sim.dynamics.bore_path.BorePath`'s sections through these functions, so
every view shows the same bore.
"""

from __future__ import annotations

import math

import numpy as np

from bore_sim.dynamics.bore_path import B_CX, B_TX, B_TZ, B_WZ, BorePath

#: rad: a section whose axis turned more than this from the last one drawn is drawn (the tube's rings).
DRAW_TURN = math.radians(0.25)
#: m: a section whose centre lies further than this off the line of the last one drawn is drawn.
DRAW_OFFSET = 2.0e-4
#: m: and at least one ring per this length of bore, so the tube has no long straight faces to sort.
DRAW_SPACING = 0.1
#: sides of the tube's cross-section polygon
TUBE_SIDES = 16


def bored_axis(bore: BorePath, face_position: float, swept: bool) -> tuple[np.ndarray, np.ndarray]:
    """The axis the bit has bored since the start, from the start's face: (n, 3) points and (n, 3) unit
    axes, m, tunnel frame.

    Swept: the cut sections (``BorePath.cut``, what summary.json's ``bore_path`` holds). Straight (no
    section is appended): the tunnel frame's x axis from the start's face to the face now."""
    first = bore.straight_count - 1
    points = bore.cut()
    axes = bore.sections[first : bore.count, B_TX : B_TZ + 1].copy()
    if swept or face_position <= points[-1, 0]:
        return points, axes
    return np.vstack([points, [[face_position, 0.0, 0.0]]]), np.vstack([axes, [[1.0, 0.0, 0.0]]])


def drawn_sections(bore: BorePath, face_position: float, swept: bool) -> np.ndarray:
    """(m, 12): centre, axis, u, w of the sections that draw the whole bore (the tunnel the robot stood
    in and the cut), start to face: the first, each one whose axis turned by more than DRAW_TURN or
    whose centre left the last drawn one's axis by more than DRAW_OFFSET or lies DRAW_SPACING ahead
    of it, and the last. A straight bore is a few rings; a cut bore keeps every bend."""
    rows = bore.sections[: bore.count, B_CX : B_WZ + 1]
    if not swept and face_position > rows[-1, 0]:
        # the straight model appends nothing: its tunnel runs on along x to the face
        end = rows[-1].copy()
        end[0] = face_position
        rows = np.vstack([rows, end])
    keep = [0]
    last = rows[0]
    cos_turn = math.cos(DRAW_TURN)
    for k in range(1, len(rows) - 1):
        c, t = rows[k, 0:3], rows[k, 3:6]
        d = c - last[0:3]
        along = float(d @ last[3:6])
        off = math.sqrt(max(0.0, float(d @ d) - along * along))
        if float(t @ last[3:6]) < cos_turn or off > DRAW_OFFSET or along > DRAW_SPACING:
            keep.append(k)
            last = rows[k]
    keep.append(len(rows) - 1)
    return rows[keep]


def tube_triangles(sections: np.ndarray, radius: float, sides: int = TUBE_SIDES) -> np.ndarray:
    """(6 (m - 1) sides, 3) m: the bore wall between consecutive rings of ``sections`` (rows of
    :func:`drawn_sections`) as a triangle list (two triangles per side and segment), for a
    visualization_msgs TRIANGLE_LIST marker."""
    phi = 2.0 * math.pi * np.arange(sides) / sides
    cos, sin = np.cos(phi), np.sin(phi)
    c = sections[:, None, 0:3]
    u, w = sections[:, None, 6:9], sections[:, None, 9:12]
    rings = c + radius * (cos[None, :, None] * u + sin[None, :, None] * w)  # (m, sides, 3)
    a, b = rings[:-1], rings[1:]
    a2, b2 = np.roll(a, -1, axis=1), np.roll(b, -1, axis=1)
    quads = np.stack([a, b, b2, a, b2, a2], axis=2)  # (m - 1, sides, 6, 3)
    return quads.reshape(-1, 3)


def quaternion_x_to(axis: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the smallest rotation taking the x axis to the unit vector ``axis``."""
    ax, ay, az = (float(v) for v in axis)
    # half-way vector between x and axis: q = (x cross h, x . h) normalised
    w = 1.0 + ax
    if w < 1e-12:
        return (0.0, 0.0, 1.0, 0.0)  # opposite: half a turn about z
    q = (0.0, -az, ay, w)
    n = math.sqrt(sum(v * v for v in q))
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def quaternion_z_to(axis: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the smallest rotation taking the z axis to the unit vector ``axis`` (a marker
    cylinder runs along its z)."""
    ax, ay, az = (float(v) for v in axis)
    w = 1.0 + az
    if w < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    q = (-ay, ax, 0.0, w)
    n = math.sqrt(sum(v * v for v in q))
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
