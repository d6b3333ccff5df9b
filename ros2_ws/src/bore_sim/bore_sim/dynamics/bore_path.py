"""The swept bore: the tunnel as the path the drill bit has cut (pure core, numpy + numba).

The bore is a chain of cross-sections, each the disc of the bore radius the bit cut: its centre c_k,
its axis t_k (unit), a frame (u_k, w_k) across it and an axial coordinate s_k. The start of the
bore is the tunnel the robot stands in, straight along the tunnel frame's x axis (sections every
``spacing`` from ``start`` to the initial face); the world appends a section each time the face has
advanced by ``spacing``, at the bit's tip (its axis at the face) and along the bit's axis.

Every wall contact is measured against the nearest section (by centre distance; a point ahead of the
last section or behind the first is on the extension of that section's axis): with p - c_k in the
section's frame, (y, z) = ((p - c_k) . u_k, (p - c_k) . w_k), the radial distance is hypot(y, z) and
the wall normal (y u_k + z w_k) / r; the axial coordinate on the wall (the bristle friction's) is
p . t_k + o_k, o_k = s_k - c_k . t_k, continuous from section to section. The frames are carried
along the path without twist (each rotated by the smallest rotation that takes t_{k-1} to t_k), so
the circumferential coordinate is continuous too. On the straight start every t_k = e_x, u_k = e_y,
w_k = e_z, c_k = (s_k, 0, 0) and o_k = 0: each of these products is then the tunnel-frame coordinate
itself, bit for bit (x 1 + y 0 + z 0 = x in IEEE arithmetic), so a straight bore gives the figures of
the former x-axis tunnel exactly.

Appended sections take s_k = s_{k-1} + (c_k - c_{k-1}) . t_{k-1}: the face plane (normal t_last,
through the point at s = face position on the last axis) does not jump when a section is appended.

The gauge's side cut (plant.yaml ``tunnel.gauge_drillability``, :func:`gauge_cut`): a turning bit whose
rim is pressed into the wall cuts it, so a section also has an overcut e_k, its radius beyond the bit's.
A cut of depth c toward the wall's outward normal n widens the section to the circle through the untouched
opposite wall and the cut one: radius R + e_k + c / 2, centre moved by c / 2 along n (across t_k, so o_k
and the axial coordinates stay). Every penetration is measured against R + e_k; e_k = 0 (no cut) leaves
each depth the bit-identical figure of the uncut bore (x - 0 = x).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Columns of the section array: centre (3), axis (3), u (3), w (3), axial coordinate s, offset o, overcut e.
(B_CX, B_CY, B_CZ, B_TX, B_TY, B_TZ, B_UX, B_UY, B_UZ,
 B_WX, B_WY, B_WZ, B_S, B_OFFSET, B_OVERCUT) = range(15)  # fmt: skip
B_WIDTH = 15


@njit(cache=True)
def nearest_section(sections: np.ndarray, count: int, px: float, py: float, pz: float, hint: int) -> int:
    """The section whose centre is nearest to p, walking from ``hint`` (the point's last one): the
    robot moves a fraction of a section per substep, so the walk is a step or none."""
    k = min(max(hint, 0), count - 1)

    def dist2(j: int) -> float:
        dx = px - sections[j, B_CX]
        dy = py - sections[j, B_CY]
        dz = pz - sections[j, B_CZ]
        return dx * dx + dy * dy + dz * dz

    here = dist2(k)
    while k + 1 < count:
        ahead = dist2(k + 1)
        if ahead >= here:
            break
        k += 1
        here = ahead
    while k > 0:
        behind = dist2(k - 1)
        if behind >= here:
            break
        k -= 1
        here = behind
    return k


@njit(cache=True)
def section_coordinates(
    sections: np.ndarray, k: int, px: float, py: float, pz: float
) -> tuple[float, float, float]:
    """(y, z, axial) of point p at section k: across it in its frame (u, w), and p . t + o along the
    wall (on the straight start py, pz, px bit for bit)."""
    dx, dy, dz = px - sections[k, B_CX], py - sections[k, B_CY], pz - sections[k, B_CZ]
    y = (dx * sections[k, B_UX] + dy * sections[k, B_UY]) + dz * sections[k, B_UZ]
    z = (dx * sections[k, B_WX] + dy * sections[k, B_WY]) + dz * sections[k, B_WZ]
    along = (px * sections[k, B_TX] + py * sections[k, B_TY]) + pz * sections[k, B_TZ]
    axial = along + sections[k, B_OFFSET]
    return y, z, axial


@njit(cache=True)
def gauge_cut(
    sections: np.ndarray,
    count: int,
    k: int,
    span: int,
    nx: float,
    ny: float,
    nz: float,
    depth: float,
) -> None:
    """Widen sections k .. k + span (span < 0: k + span .. k; within the bore) by a cut of ``depth`` (m)
    toward the unit wall normal n (outward, world): each section's centre moves depth / 2 along n
    projected across its axis, its overcut grows by depth / 2 (the module doc)."""
    lo, hi = (k, k + span) if span >= 0 else (k + span, k)
    lo = max(lo, 0)
    hi = min(hi, count - 1)
    half = 0.5 * depth
    for j in range(lo, hi + 1):
        along = (nx * sections[j, B_TX] + ny * sections[j, B_TY]) + nz * sections[j, B_TZ]
        sections[j, B_CX] += half * (nx - along * sections[j, B_TX])
        sections[j, B_CY] += half * (ny - along * sections[j, B_TY])
        sections[j, B_CZ] += half * (nz - along * sections[j, B_TZ])
        sections[j, B_OVERCUT] += half


class BorePath:
    """The cut sections of the bore (see the module doc); ``sections[:count]`` are valid."""

    def __init__(self, start: float, face: float, spacing: float, capacity: int = 4096) -> None:
        for name, value in (("start", start), ("face", face), ("spacing", spacing)):
            if not math.isfinite(value):
                raise ValueError(f"{name} = {value!r}: must be finite (m)")
        if not spacing > 0.0:
            raise ValueError(f"spacing = {spacing!r}: out of range, valid range (0, inf) m")
        if not face > start:
            raise ValueError(f"face = {face!r}: must lie ahead of the bore's start {start!r}")
        self.spacing = float(spacing)
        n = int(math.floor((face - start) / spacing)) + 1
        xs = face - spacing * np.arange(n)[::-1]  # the last section exactly at the face
        self.sections = np.zeros((max(capacity, 2 * n), B_WIDTH))
        s = self.sections
        s[:n, B_CX] = xs
        s[:n, B_TX] = 1.0
        s[:n, B_UY] = 1.0
        s[:n, B_WZ] = 1.0
        s[:n, B_S] = xs
        self.count = n
        self.straight_count = n  # the tunnel the robot stood in

    @property
    def last(self) -> np.ndarray:
        return self.sections[self.count - 1]

    def due(self, face_position: float) -> bool:
        """Whether the face (axial coordinate, m) has advanced a section past the last one."""
        return face_position - self.sections[self.count - 1, B_S] >= self.spacing

    def append(self, centre: np.ndarray | tuple, axis: np.ndarray | tuple) -> None:
        """A section cut at ``centre`` along ``axis`` (normalised here); its frame is the last one's
        turned by the smallest rotation from the last axis to this one (Rodrigues)."""
        if self.count == self.sections.shape[0]:
            grown = np.zeros((2 * self.sections.shape[0], B_WIDTH))
            grown[: self.count] = self.sections[: self.count]
            self.sections = grown
        prev = self.sections[self.count - 1]
        c = np.asarray(centre, dtype=float)
        t = np.asarray(axis, dtype=float)
        t = t / math.sqrt(float(t @ t))
        t0 = prev[B_TX : B_TZ + 1]
        u, w = _transport(t0, t, prev[B_UX : B_UZ + 1], prev[B_WX : B_WZ + 1])
        row = self.sections[self.count]
        row[B_CX : B_CZ + 1] = c
        row[B_TX : B_TZ + 1] = t
        row[B_UX : B_UZ + 1] = u
        row[B_WX : B_WZ + 1] = w
        row[B_S] = prev[B_S] + float((c - prev[B_CX : B_CZ + 1]) @ t0)
        row[B_OFFSET] = row[B_S] - float(c @ t)
        self.count += 1

    def locate(self, point: np.ndarray | tuple, hint: int | None = None) -> tuple[int, float, float, float]:
        """(section, y, z, axial) of a point, as the contact kernels see it; hypot(y, z) is its
        distance from the bore's axis."""
        px, py, pz = (float(v) for v in point)
        k = nearest_section(self.sections, self.count, px, py, pz, self.count - 1 if hint is None else hint)
        return (k, *section_coordinates(self.sections, k, px, py, pz))

    def centres(self) -> np.ndarray:
        """(count, 3): the bored axis, start to face (m, tunnel frame)."""
        return self.sections[: self.count, B_CX : B_CZ + 1].copy()

    def axes(self) -> np.ndarray:
        return self.sections[: self.count, B_TX : B_TZ + 1].copy()

    def overcut(self) -> np.ndarray:
        """(count,): each section's radius beyond the bit's (m; the gauge's side cut)."""
        return self.sections[: self.count, B_OVERCUT].copy()

    def cut(self) -> np.ndarray:
        """(n, 3): the sections the bit cut (the straight start's last one first)."""
        return self.sections[self.straight_count - 1 : self.count, B_CX : B_CZ + 1].copy()


def _transport(t0: np.ndarray, t1: np.ndarray, u: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(u, w) turned by the rotation that takes unit t0 to unit t1 about t0 x t1 (none if parallel),
    then made orthonormal to t1 again."""
    k = np.cross(t0, t1)
    sin = math.sqrt(float(k @ k))
    cos = float(t0 @ t1)
    if sin < 1e-15:
        return u.copy(), w.copy()
    k = k / sin

    def rotate(v: np.ndarray) -> np.ndarray:
        return v * cos + np.cross(k, v) * sin + k * float(k @ v) * (1.0 - cos)

    u1 = rotate(u)
    u1 = u1 - t1 * float(u1 @ t1)
    u1 = u1 / math.sqrt(float(u1 @ u1))
    return u1, np.cross(t1, u1)


def curvature_radius(points: np.ndarray) -> float:
    """Radius (m) of the circle fitted to a bored axis's points by least squares in their best plane
    (an arc bends in one plane: its normal is the points' direction of least spread); inf for a
    straight line (the fit's curvature below 1e-6 1/m)."""
    p = np.asarray(points, dtype=float)
    if p.shape[0] < 3:
        return math.inf
    centred = p - p.mean(axis=0)
    _, spread, vt = np.linalg.svd(centred, full_matrices=False)
    if spread[1] <= 1e-12 * spread[0]:
        return math.inf  # the points lie on a line
    xy = centred @ vt[:2].T  # coordinates in the plane of the two largest spreads
    # Kasa fit: x^2 + y^2 = 2 a x + 2 b y + c, least squares, radius sqrt(c + a^2 + b^2).
    a_mat = np.column_stack((2.0 * xy[:, 0], 2.0 * xy[:, 1], np.ones(len(xy))))
    rhs = (xy**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(a_mat, rhs, rcond=None)
    r2 = sol[2] + sol[0] ** 2 + sol[1] ** 2
    if not (np.isfinite(r2) and r2 > 0.0):
        return math.inf
    radius = math.sqrt(r2)
    return math.inf if radius > 1e6 else radius
