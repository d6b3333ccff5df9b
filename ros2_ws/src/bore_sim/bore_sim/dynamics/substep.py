"""The plant's laws of one physics substep of :class:`~bore_sim.world.BoreWorld`, as numba kernels over
plain arrays: where every contact point is and how fast it moves, the soil face and the cutting law
with its rotating disturbance, and the wall contacts (normal force, bristle friction) of the pads,
the module bodies and the bit's rim. The point laws are :mod:`~bore_sim.dynamics.contact_kernels`'
and :func:`~bore_sim.dynamics.drilling.cutting_load_point`, the ones ``TunnelWallContacts`` uses;
the world only reads the link states out of PyBullet, calls these and applies the forces they return
(see the world's module doc for what is modelled).

The column constants name the columns of the kernels' arrays; they are the arrays' layout, shared
with the world that fills them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from bore_sim.dynamics.bore_path import (
    B_OVERCUT,
    B_TX,
    B_TY,
    B_TZ,
    B_UX,
    B_UY,
    B_UZ,
    B_WX,
    B_WY,
    B_WZ,
    gauge_cut,
    nearest_section,
    section_coordinates,
)
from bore_sim.dynamics.contact_kernels import (
    _max,
    _min,
    friction_point,
    impact_point,
    normal_force_point,
)
from bore_sim.dynamics.drilling import cutting_load_point, feed_rate_for_force_point

# Columns of the substep kernel's arrays (plain float arrays: one argument each, no per-field
# dispatch). Link-state rows: position, xyzw quaternion, linear and angular velocity (world).
ROW_WIDTH = 13
# Per contact point, constant: link-frame offset (x, y), the radial distance from the point to the
# touching surface, that minus the bore radius, Pereira stiffness K for the point's length, the
# pad's nominal outward (y, z) direction (pads only).
G_OX, G_OY, G_EXTRA, G_EXTRA_IN, G_STIFFNESS, G_N0Y, G_N0Z = range(7)
# Per contact point, state: impact memory (in contact, impact velocity), touching at the last
# substep, normal force, friction (axial, circumferential), its world z part, slipping, bristle
# anchor (2), has an anchor.
(S_IMPACT_IN, S_IMPACT_V, S_TOUCH, S_FN, S_FT0, S_FT1, S_FZ, S_SLIP, S_ANCHOR,
 S_ANCHOR1, S_HAS_ANCHOR) = range(11)  # fmt: skip
S_WIDTH = 11
# Constant parameters.
(P_EXPONENT, P_DAMPING_FACTOR, P_IMPACT_FLOOR, P_DAMPING_LIMIT, P_FRICTION_K, P_FRICTION_C,
 P_FRICTION_MU, P_FRICTION_V_SCALE, P_BORE_RADIUS, P_DT, P_FACE_STIFFNESS, P_BIT_HALF,
 P_DISTURBANCE, P_FORCE_PER_FEED, P_MOMENT_PER_FORCE, P_REGULARISATION_SPEED, P_BIT_INERTIA,
 P_BODY_MU, P_FACE_MASS, P_FACE_SLIDING_FORCE, P_FACE_ELASTIC_LIMIT,
 P_FACE_YIELD_FRACTION) = range(22)  # fmt: skip
P_WIDTH = 22
# World scalars: face position, feed force, cut rate, cutting moment, lateral offset, any point
# touched at the last substep, a body touched during this tick, the bit's speed over the soil, the
# face's own speed (sliding-mass face only).
W_FACE, W_FEED, W_CUT, W_MOMENT, W_LATERAL, W_ANY, W_BODY, W_BIT_SPEED, W_FACE_SPEED = range(9)
W_WIDTH = 9
# Per contact point, from the kinematics to the forces: the nearest section's axis t and the wall
# normal n (world), the point's axial coordinate on the wall, its local (y, z) across the section.
F_TX, F_TY, F_TZ, F_NX, F_NY, F_NZ, F_AXIAL, F_Y, F_Z = range(9)
F_WIDTH = 9


@njit(cache=True)
def substep_kinematics(
    a: np.ndarray,
    link: np.ndarray,
    geo: np.ndarray,
    ws: np.ndarray,
    n_pad: int,
    n_body: int,
    last: bool,
    kin: np.ndarray,
    depth: np.ndarray,
    arc_y: np.ndarray,
    arc_x: np.ndarray,
    bore: np.ndarray,
    bore_count: int,
    hint: np.ndarray,
    frame: np.ndarray,
) -> bool:
    """Every contact point on its link from the link states ``a``: position p, velocity
    v + w x (p - c), radial distance r from the nearest section's axis of the swept bore ``bore``
    (:mod:`~bore_sim.dynamics.bore_path`; ``hint`` each point's last section, updated) (``kin``
    columns px py pz vx vy vz r), penetration ``depth``, the section's axis, the wall normal and the
    point's coordinates (``frame``) and the arc-tangent arguments of the pads and bodies. Returns
    whether the wall contacts are due (a point touches now or did at the last substep)."""
    n = link.shape[0]
    rows = a.shape[0]
    rot = np.empty((rows, 6))  # rotation columns R00 R10 R20 R01 R11 R21 of every link
    for j in range(rows):
        x, y, z, w = a[j, 3], a[j, 4], a[j, 5], a[j, 6]
        rot[j, 0] = ((y * y) * -2.0 + (z * z) * -2.0) + 1.0
        rot[j, 1] = ((x * y) * 2.0 + (z * w) * 2.0) + 0.0
        rot[j, 2] = ((x * z) * 2.0 + (y * w) * -2.0) + 0.0
        rot[j, 3] = ((x * y) * 2.0 + (z * w) * -2.0) + 0.0
        rot[j, 4] = ((x * x) * -2.0 + (z * z) * -2.0) + 1.0
        rot[j, 5] = ((y * z) * 2.0 + (x * w) * 2.0) + 0.0
    any_hit = False
    lateral = -np.inf
    for i in range(n):
        g = link[i]
        ox, oy = geo[i, G_OX], geo[i, G_OY]
        rox = rot[g, 0] * ox + rot[g, 3] * oy
        roy = rot[g, 1] * ox + rot[g, 4] * oy
        roz = rot[g, 2] * ox + rot[g, 5] * oy
        wx, wy, wz = a[g, 10], a[g, 11], a[g, 12]
        px = a[g, 0] + rox
        py = a[g, 1] + roy
        pz = a[g, 2] + roz
        kin[i, 0] = px
        kin[i, 1] = py
        kin[i, 2] = pz
        kin[i, 3] = a[g, 7] + (wy * roz - wz * roy)
        kin[i, 4] = a[g, 8] + (wz * rox - wx * roz)
        kin[i, 5] = a[g, 9] + (wx * roy - wy * rox)
        # Across the nearest section (on the straight start these are py, pz and px, bit for bit).
        k = nearest_section(bore, bore_count, px, py, pz, hint[i])
        hint[i] = k
        yl, zl, axial = section_coordinates(bore, k, px, py, pz)
        r = math.hypot(yl, zl)
        kin[i, 6] = r
        rr = _max(r, 1e-12)
        ny, nz = yl / rr, zl / rr
        frame[i, F_TX], frame[i, F_TY], frame[i, F_TZ] = bore[k, B_TX], bore[k, B_TY], bore[k, B_TZ]
        frame[i, F_NX] = ny * bore[k, B_UX] + nz * bore[k, B_WX]
        frame[i, F_NY] = ny * bore[k, B_UY] + nz * bore[k, B_WY]
        frame[i, F_NZ] = ny * bore[k, B_UZ] + nz * bore[k, B_WZ]
        frame[i, F_AXIAL] = axial
        frame[i, F_Y], frame[i, F_Z] = yl, zl
        d = (r + geo[i, G_EXTRA_IN]) - bore[k, B_OVERCUT]  # the section's radius: the bit's + its overcut
        depth[i] = d
        if d > 0.0:
            any_hit = True
        if i >= n_pad:
            lateral = _max(lateral, r)
        if i < n_pad + n_body:
            n0y, n0z = geo[i, G_N0Y], geo[i, G_N0Z]
            arc_y[i] = n0y * zl - n0z * yl
            arc_x[i] = n0y * yl + n0z * zl
    if last:
        ws[W_LATERAL] = lateral
    return any_hit or ws[W_ANY] != 0.0


@njit(cache=True)
def substep_forces(
    a: np.ndarray,
    kin: np.ndarray,
    depth: np.ndarray,
    arc_y: np.ndarray,
    arc_x: np.ndarray,
    contacts: bool,
    link: np.ndarray,
    geo: np.ndarray,
    prm: np.ndarray,
    ps: np.ndarray,
    ws: np.ndarray,
    n_pad: int,
    n_body: int,
    drill_row: int,
    drive_torque: float,
    point_link: np.ndarray,
    out_force: np.ndarray,
    out_point: np.ndarray,
    out_link: np.ndarray,
    face_normal: np.ndarray,
    frame: np.ndarray,
) -> tuple[int, int, int]:
    """Soil face and (if ``contacts``) wall contacts of one substep (see the module doc).

    ``kin``, ``depth``, ``frame`` and the arc-tangent arguments from :func:`substep_kinematics`;
    ``face_normal``: the face's normal (the last cut section's axis) and its offset o (4 values): the
    bit's indentation is tip . n + o - face position (on the straight start tip_x - face). The powers
    max(depth, 0)^n and the arc tangents are libm's ``pow`` and ``atan2`` here, not numpy's (whose
    SIMD builds differ by CPU in the last bit, which a contact trajectory amplifies).
    ``drive_torque``: the drill motor's torque of the last substep.
    Updates the contact states ``ps`` and world scalars ``ws`` in place. Writes the forces to
    apply (world frame): row 0 the face force at the bit tip, row 1 the cutting torque, rows 2..
    the wall forces at their points on ``out_link`` (PyBullet link indices from ``point_link``).
    Returns (face force?, torque?, wall count). The arithmetic is the former numpy pass's,
    operation by operation.
    """
    n = link.shape[0]
    dt = prm[P_DT]
    # ---- soil face and drilling (on the bit, every substep)
    dx_, dy_, dz_, dw_ = a[drill_row, 3], a[drill_row, 4], a[drill_row, 5], a[drill_row, 6]
    ax0 = 1.0 - 2.0 * (dy_ * dy_ + dz_ * dz_)
    ax1 = 2.0 * (dx_ * dy_ + dz_ * dw_)
    ax2 = 2.0 * (dx_ * dz_ - dy_ * dw_)
    h = prm[P_BIT_HALF]
    tip0 = a[drill_row, 0] + h * ax0
    tip1 = a[drill_row, 1] + h * ax1
    tip2 = a[drill_row, 2] + h * ax2
    along = ((tip0 * face_normal[0] + tip1 * face_normal[1]) + tip2 * face_normal[2]) + face_normal[3]
    indent = along - ws[W_FACE]
    force = prm[P_FACE_STIFFNESS] * indent if indent > 0.0 else 0.0
    # The bit's spin relative to the soil (the tunnel frame): its angular velocity about its axis.
    bit_speed = a[drill_row, 10] * ax0 + a[drill_row, 11] * ax1 + a[drill_row, 12] * ax2
    cut, moment, engaged = cutting_load_point(
        prm[P_FORCE_PER_FEED],
        prm[P_MOMENT_PER_FORCE],
        prm[P_REGULARISATION_SPEED],
        prm[P_BIT_INERTIA],
        dt,
        force,
        bit_speed,
        drive_torque,
    )
    mass = prm[P_FACE_MASS]
    if mass > 0.0:
        # The paper's Unity scene: the bit pushes a heavy block that slides on the tunnel floor
        # (Coulomb, only forward: the bit cannot pull it) and cuts nothing.
        cut = 0.0
        moment = 0.0
        v = ws[W_FACE_SPEED]
        drive = force - prm[P_FACE_SLIDING_FORCE]
        v = v + dt * drive / mass if (v > 0.0 or drive > 0.0) else 0.0
        v = max(v, 0.0)
        ws[W_FACE_SPEED] = v
        ws[W_FACE] += v * dt
    else:
        # Elastoplastic face (plant.yaml face:): of the indentation beyond the elastic limit, the
        # fraction 1 - exp(-dt/tau) gives way permanently this substep, scaled by how far the bit
        # stands (1 - engagement): under a turning bit the cut is the face's failure. 0 = elastic.
        creep = prm[P_FACE_YIELD_FRACTION]
        excess = indent - prm[P_FACE_ELASTIC_LIMIT]
        if creep > 0.0 and excess > 0.0 and engaged < 1.0:
            ws[W_FACE] += creep * (1.0 - engaged) * excess
    ws[W_FEED] = force
    ws[W_CUT] = cut
    ws[W_MOMENT] = moment
    ws[W_BIT_SPEED] = bit_speed
    ws[W_FACE] += cut * dt
    face = 0
    torque = 0
    if force > 0.0:
        fx, fy, fz = -force * ax0, -force * ax1, -force * ax2
        lat = prm[P_DISTURBANCE] * force * engaged
        if lat > 0.0:
            # Lateral load of the cutting bit, rotating with it: along the bit's own y axis.
            ux = 2.0 * (dx_ * dy_ - dz_ * dw_)
            uy = 1.0 - 2.0 * (dx_ * dx_ + dz_ * dz_)
            uz = 2.0 * (dy_ * dz_ + dx_ * dw_)
            fx, fy, fz = fx + lat * ux, fy + lat * uy, fz + lat * uz
        out_force[0, 0], out_force[0, 1], out_force[0, 2] = fx, fy, fz
        out_point[0, 0], out_point[0, 1], out_point[0, 2] = tip0, tip1, tip2
        face = 1
        if moment > 0.0:
            out_force[1, 0], out_force[1, 1], out_force[1, 2] = -moment * ax0, -moment * ax1, -moment * ax2
            torque = 1
    # ---- wall contacts: points touching now or at the last substep (the untouched ones come out
    # with zero force and unchanged state)
    if not contacts:
        return face, torque, 0
    any_hit = False
    limit_c = prm[P_DAMPING_LIMIT]
    nrm = np.empty((n, 3))  # the circumferential direction t x n (pads, bodies), filled below
    n_rub = n_pad + n_body  # points with wall friction: pads and bodies (the bit's rim has none)
    any_rub = False
    for i in range(n):
        nx, ny, nz = frame[i, F_NX], frame[i, F_NY], frame[i, F_NZ]
        rate = (kin[i, 3] * nx + kin[i, 4] * ny) + kin[i, 5] * nz
        touching, impact = impact_point(ps[i, S_IMPACT_IN] != 0.0, ps[i, S_IMPACT_V], depth[i], rate)
        any_hit |= touching
        ps[i, S_IMPACT_IN] = 1.0 if touching else 0.0
        ps[i, S_IMPACT_V] = impact
        elastic, damping = normal_force_point(
            geo[i, G_STIFFNESS],
            _max(depth[i], 0.0) ** prm[P_EXPONENT],
            prm[P_DAMPING_FACTOR],
            prm[P_IMPACT_FLOOR],
            rate,
            impact,
        )
        damping = damping - elastic
        limit = limit_c * abs(rate)
        ps[i, S_FN] = _max(elastic + _min(_max(damping, -limit), limit), 0.0)
        nrm[i, 2] = 0.0
        if i < n_rub and (touching or ps[i, S_TOUCH] != 0.0):
            any_rub = True
    if any_rub:
        # Pads and bodies: friction on the wall, tangent t = e_x x n, arc from the point's nominal
        # direction (a body's points down: the angle wraps at the top, where a hull never rests).
        bore = prm[P_BORE_RADIUS]
        scale = prm[P_FRICTION_V_SCALE]
        for i in range(n_rub):
            touching = depth[i] > 0.0
            before = ps[i, S_TOUCH] != 0.0
            if touching and not before:
                # A point that touches again starts a fresh bristle at its new position: the
                # anchor left where it last lost contact would otherwise kick the pad back.
                ps[i, S_HAS_ANCHOR] = 0.0
            arc = bore * math.atan2(arc_y[i], arc_x[i])
            tx, ty, tz = frame[i, F_TX], frame[i, F_TY], frame[i, F_TZ]
            nx, ny, nz = frame[i, F_NX], frame[i, F_NY], frame[i, F_NZ]
            cx, cy, cz = ty * nz - tz * ny, tz * nx - tx * nz, tx * ny - ty * nx  # t x n
            nrm[i, 0], nrm[i, 1], nrm[i, 2] = cx, cy, cz
            v_t0 = ((kin[i, 3] * tx + kin[i, 4] * ty) + kin[i, 5] * tz) * scale
            v_t1 = ((kin[i, 3] * cx + kin[i, 4] * cy) + kin[i, 5] * cz) * scale
            f0, f1, slip, has = friction_point(
                prm[P_FRICTION_K],
                prm[P_FRICTION_C],
                prm[P_FRICTION_MU] if i < n_pad else prm[P_BODY_MU],
                frame[i, F_AXIAL],
                arc * (1.0 if touching else 0.0),
                v_t0,
                v_t1,
                ps[i, S_FN],
                ps[i, S_ANCHOR : S_ANCHOR + 2],
                ps[i, S_HAS_ANCHOR] != 0.0,
                touching or before,
            )
            ps[i, S_HAS_ANCHOR] = 1.0 if has else 0.0
            ps[i, S_FT0] = f0
            ps[i, S_FT1] = f1
            ps[i, S_FZ] = f1 * cz
            ps[i, S_SLIP] = 1.0 if (slip and touching) else 0.0
    m = 2
    for i in range(n):
        touching = depth[i] > 0.0
        ps[i, S_TOUCH] = 1.0 if touching else 0.0
        if not touching:
            continue
        if n_pad <= i < n_pad + n_body:
            ws[W_BODY] = 1.0
        fn = ps[i, S_FN]
        nx, ny, nz = frame[i, F_NX], frame[i, F_NY], frame[i, F_NZ]
        fx = nx * -fn
        fy = ny * -fn
        fz = nz * -fn
        if i < n_rub:
            # wall friction: axial along the section's axis t, circumferential along t x n
            f0, f1 = ps[i, S_FT0], ps[i, S_FT1]
            fx = (fx + f0 * frame[i, F_TX]) + f1 * nrm[i, 0]
            fy = (fy + f0 * frame[i, F_TY]) + f1 * nrm[i, 1]
            fz = (fz + f0 * frame[i, F_TZ]) + f1 * nrm[i, 2]
        out_force[m, 0] = fx
        out_force[m, 1] = fy
        out_force[m, 2] = fz
        e = geo[i, G_EXTRA]
        out_point[m, 0] = kin[i, 0] + e * nx  # on the surface that touches the wall
        out_point[m, 1] = kin[i, 1] + e * ny
        out_point[m, 2] = kin[i, 2] + e * nz
        out_link[m] = point_link[i]
        m += 1
    ws[W_ANY] = 1.0 if any_hit else 0.0
    return face, torque, m - 2


@njit(cache=True)
def substep_gauge_cut(
    bore: np.ndarray,
    bore_count: int,
    hint: np.ndarray,
    frame: np.ndarray,
    ps: np.ndarray,
    first: int,
    spans: np.ndarray,
    force_per_feed: float,
    drillability: float,
    bit_speed: float,
    dt: float,
) -> None:
    """The gauge's side cut of one substep (plant.yaml ``tunnel.gauge_drillability``): each bit rim point
    ``first + j`` pressed on the wall with F_n cuts it at ``drillability`` times the Sandvik feed of F_n,
    F_n / ``force_per_feed`` (mm/rev, k_c times the gauge length the point stands for) at the bit's spin
    over the soil (forward only, as the face), over the sections from its own toward the bit's middle
    (``spans[j]`` sections; :func:`~bore_sim.dynamics.bore_path.gauge_cut`)."""
    if bit_speed <= 0.0:
        return
    for j in range(spans.shape[0]):
        i = first + j
        force = ps[i, S_FN]
        if force <= 0.0:
            continue
        rate = drillability * feed_rate_for_force_point(force_per_feed, force, bit_speed)
        if rate > 0.0:
            gauge_cut(
                bore, bore_count, hint[i], spans[j], frame[i, F_NX], frame[i, F_NY], frame[i, F_NZ], rate * dt
            )
