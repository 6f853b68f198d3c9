"""Spatial-algebra pieces shared by the compiled dynamics: joint kinematics, body inertias, RNEA.

Conventions follow Pinocchio: spatial vectors are (linear; angular) in the joint frame,
``liMi = jointPlacement * joint motion``, rotor inertia ``armature`` on its joint, gravity
``model.gravity``. The per-joint tables (``geo``, ``ints``) and the workspace ``w`` are built
by :class:`ptsmc_core.sim.compiled_plant.CompiledTree`; the articulated-body algorithm
(forward dynamics) is in :mod:`.compiled_plant`, the recursive Newton-Euler algorithm
(inverse dynamics, the computed-torque controllers' ``M0 acc + C0 dq + G0``) here.
"""
from __future__ import annotations

import math

from ..jit import njit

#: columns of the per-joint float table ``geo``
_AXIS, _ROT, _POS, _MASS, _LEVER, _INERTIA, _ARMATURE, _BODY, _NCOL = 0, 3, 12, 15, 16, 19, 28, 29, 65
# workspace columns per joint (one preallocated float table: no allocation per call)
# (_W_OR: the joint's world rotation, filled by the ABA only when a world-axes wrench acts)
_W_R, _W_P, _W_S, _W_V, _W_C, _W_IA, _W_PA, _W_U, _W_D, _W_UU, _W_A, _W_TMP, _W_X, _W_T, _W_OR, _WCOL = (
    0, 9, 12, 18, 24, 30, 66, 72, 78, 79, 80, 86, 92, 128, 164, 173)


@njit
def _joint_kinematics(g, wj, wp, kind, qj, qd, has_parent):
    """Joint j's placement liMi (R, p), motion subspace S, velocity v = liMi^-1 v_parent + S qd
    and bias c = v x (S qd) into its workspace row ``wj`` (``wp``: the parent's row)."""
    a0, a1, a2 = g[0], g[1], g[2]
    for r in range(6):
        wj[_W_S + r] = 0.0
    if kind == 0:  # revolute: liMi = (Rp Rot(axis, q), pp), Rot by Rodrigues
        cq, sq = math.cos(qj), math.sin(qj)
        oc = 1.0 - cq
        RJ00, RJ01, RJ02 = cq + oc * a0 * a0, oc * a0 * a1 - sq * a2, oc * a0 * a2 + sq * a1
        RJ10, RJ11, RJ12 = oc * a0 * a1 + sq * a2, cq + oc * a1 * a1, oc * a1 * a2 - sq * a0
        RJ20, RJ21, RJ22 = oc * a0 * a2 - sq * a1, oc * a1 * a2 + sq * a0, cq + oc * a2 * a2
        for r in range(3):
            p0, p1, p2 = g[3 + 3 * r], g[4 + 3 * r], g[5 + 3 * r]
            wj[_W_R + 3 * r] = p0 * RJ00 + p1 * RJ10 + p2 * RJ20
            wj[_W_R + 3 * r + 1] = p0 * RJ01 + p1 * RJ11 + p2 * RJ21
            wj[_W_R + 3 * r + 2] = p0 * RJ02 + p1 * RJ12 + p2 * RJ22
            wj[_W_P + r] = g[12 + r]
        wj[_W_S + 3], wj[_W_S + 4], wj[_W_S + 5] = a0, a1, a2
    else:  # prismatic: liMi = (Rp, pp + Rp axis q)
        for r in range(3):
            for k in range(3):
                wj[_W_R + 3 * r + k] = g[3 + 3 * r + k]
            wj[_W_P + r] = g[12 + r] + qj * (g[3 + 3 * r] * a0 + g[4 + 3 * r] * a1 + g[5 + 3 * r] * a2)
        wj[_W_S], wj[_W_S + 1], wj[_W_S + 2] = a0, a1, a2
    # velocity: v_j = liMi^-1 v_parent + S qd
    for r in range(6):
        wj[_W_V + r] = wj[_W_S + r] * qd
    if has_parent:
        _motion_in_child(wj, wp, _W_V, wj, _W_V, True)
    # c = v x (S qd)
    _cross_motion(wj, _W_V, wj, _W_S, qd, wj, _W_C)


@njit
def _body_inertia(g, wj):
    """The rigid-body spatial inertia of joint j's body into ``wj``'s IA columns (Pinocchio
    order): [[m I, -m[c]x], [m[c]x, Ic - m[c]x[c]x]]."""
    m = g[15]
    cx, cy, cz = g[16], g[17], g[18]
    ia = _W_IA
    for r in range(36):
        wj[ia + r] = 0.0
    wj[ia + 0] = wj[ia + 7] = wj[ia + 14] = m
    # -m[c]x in the upper-right block, m[c]x in the lower-left one
    wj[ia + 4], wj[ia + 5] = m * cz, -m * cy
    wj[ia + 9], wj[ia + 11] = -m * cz, m * cx
    wj[ia + 15], wj[ia + 16] = m * cy, -m * cx
    wj[ia + 19], wj[ia + 20] = -m * cz, m * cy
    wj[ia + 24], wj[ia + 26] = m * cz, -m * cx
    wj[ia + 30], wj[ia + 31] = -m * cy, m * cx
    # Ic - m [c]x[c]x = Ic + m (|c|^2 I - c c^T)
    cc = cx * cx + cy * cy + cz * cz
    cv = (cx, cy, cz)
    for r in range(3):
        for k in range(3):
            wj[ia + 6 * (3 + r) + 3 + k] = g[19 + 3 * r + k] + m * ((cc if r == k else 0.0) - cv[r] * cv[k])


@njit
def _fill_body_inertias(geo, w):
    """Each joint's constant body inertia (:func:`_body_inertia`) into its ``geo`` columns _BODY.."""
    for j in range(geo.shape[0]):
        _body_inertia(geo[j], w[j])
        for r in range(36):
            geo[j, _BODY + r] = w[j, _W_IA + r]


@njit
def _load_body_inertia(g, wj):
    """wj's IA columns = the body inertia stored by :func:`_fill_body_inertias`."""
    for r in range(36):
        wj[_W_IA + r] = g[_BODY + r]


@njit
def _inertia_force(wj, col, dst):
    """dst[dst:+6] = I m + m x* (I v): the force that gives joint j's body (inertia in IA,
    velocity v) the spatial acceleration ``m`` = wj[col:+6] (col = _W_V: the bias force
    v x* (I v) alone)."""
    for r in range(6):
        acc = 0.0
        for k in range(6):
            acc += wj[_W_IA + 6 * r + k] * wj[_W_V + k]
        wj[_W_TMP + r] = acc
    vx, vy, vz, ox, oy, oz = (wj[_W_V], wj[_W_V + 1], wj[_W_V + 2], wj[_W_V + 3], wj[_W_V + 4], wj[_W_V + 5])
    fx, fy, fz, nx, ny, nz = (wj[_W_TMP], wj[_W_TMP + 1], wj[_W_TMP + 2], wj[_W_TMP + 3], wj[_W_TMP + 4],
                              wj[_W_TMP + 5])
    # v x* f = (w x f_l, w x f_a + v_l x f_l)
    wj[dst] = oy * fz - oz * fy
    wj[dst + 1] = oz * fx - ox * fz
    wj[dst + 2] = ox * fy - oy * fx
    wj[dst + 3] = oy * nz - oz * ny + vy * fz - vz * fy
    wj[dst + 4] = oz * nx - ox * nz + vz * fx - vx * fz
    wj[dst + 5] = ox * ny - oy * nx + vx * fy - vy * fx
    if col != _W_V:
        for r in range(6):
            acc = 0.0
            for k in range(6):
                acc += wj[_W_IA + 6 * r + k] * wj[col + k]
            wj[dst + r] += acc


@njit
def _motion_in_child(wj, src, src_col, dst, dst_col, add):
    """dst[dst_col:+6] (+)= liMi^-1 . src[src_col:+6] for joint j's (R, p) in ``wj``:
    (v; w) in the parent frame -> R^T (v - p x w; w)."""
    w0, w1, w2 = src[src_col + 3], src[src_col + 4], src[src_col + 5]
    p0, p1, p2 = wj[_W_P], wj[_W_P + 1], wj[_W_P + 2]
    b0 = src[src_col] - (p1 * w2 - p2 * w1)
    b1 = src[src_col + 1] - (p2 * w0 - p0 * w2)
    b2 = src[src_col + 2] - (p0 * w1 - p1 * w0)
    for r in range(3):
        R0, R1, R2 = wj[_W_R + r], wj[_W_R + 3 + r], wj[_W_R + 6 + r]  # column r of R
        lin = R0 * b0 + R1 * b1 + R2 * b2
        ang = R0 * w0 + R1 * w1 + R2 * w2
        if add:
            dst[dst_col + r] += lin
            dst[dst_col + 3 + r] += ang
        else:
            dst[dst_col + r] = lin
            dst[dst_col + 3 + r] = ang


@njit
def _force_to_parent(wj, col, wp, dst_col):
    """wp[dst_col:+6] += liMi . wj[col:+6] (a force in joint j's frame, in the parent's):
    (R f_l; R f_a + p x R f_l)."""
    f0, f1, f2, n0, n1, n2 = wj[col], wj[col + 1], wj[col + 2], wj[col + 3], wj[col + 4], wj[col + 5]
    p0, p1, p2 = wj[_W_P], wj[_W_P + 1], wj[_W_P + 2]
    R = wj[_W_R:_W_R + 9]
    l0 = R[0] * f0 + R[1] * f1 + R[2] * f2
    l1 = R[3] * f0 + R[4] * f1 + R[5] * f2
    l2 = R[6] * f0 + R[7] * f1 + R[8] * f2
    wp[dst_col] += l0
    wp[dst_col + 1] += l1
    wp[dst_col + 2] += l2
    wp[dst_col + 3] += R[0] * n0 + R[1] * n1 + R[2] * n2 + (p1 * l2 - p2 * l1)
    wp[dst_col + 4] += R[3] * n0 + R[4] * n1 + R[5] * n2 + (p2 * l0 - p0 * l2)
    wp[dst_col + 5] += R[6] * n0 + R[7] * n1 + R[8] * n2 + (p0 * l1 - p1 * l0)


@njit
def _cross_motion(wa, ca, wb, cb, scale_b, dst, dc):
    """dst[dc:+6] = a x (scale_b b) (motion cross motion)."""
    a0, a1, a2, a3, a4, a5 = wa[ca], wa[ca + 1], wa[ca + 2], wa[ca + 3], wa[ca + 4], wa[ca + 5]
    b0, b1, b2 = wb[cb] * scale_b, wb[cb + 1] * scale_b, wb[cb + 2] * scale_b
    b3, b4, b5 = wb[cb + 3] * scale_b, wb[cb + 4] * scale_b, wb[cb + 5] * scale_b
    dst[dc] = a4 * b2 - a5 * b1 + a1 * b5 - a2 * b4
    dst[dc + 1] = a5 * b0 - a3 * b2 + a2 * b3 - a0 * b5
    dst[dc + 2] = a3 * b1 - a4 * b0 + a0 * b4 - a1 * b3
    dst[dc + 3] = a4 * b5 - a5 * b4
    dst[dc + 4] = a5 * b3 - a3 * b5
    dst[dc + 5] = a3 * b4 - a4 * b3


@njit
def _rnea(geo, ints, gravity, q, v, a, tau, w):
    """tau = RNEA(q, v, a) = M(q) a + C(q, v) v + G(q) (as ``pinocchio.rnea``, armature included);
    ``w``: (njoints, _WCOL) workspace."""
    nj = geo.shape[0]
    for j in range(nj):  # forward: velocities, accelerations, body forces
        g = geo[j]
        wj = w[j]
        parent, kind, iv = ints[j, 0], ints[j, 1], ints[j, 2]
        _joint_kinematics(g, wj, w[parent], kind, q[iv], v[iv], parent >= 0)
        if parent >= 0:
            _motion_in_child(wj, w[parent], _W_A, wj, _W_A, False)
        else:  # base acceleration = -gravity
            for r in range(6):
                wj[_W_TMP + r] = -gravity[r] if r < 3 else 0.0
            _motion_in_child(wj, wj, _W_TMP, wj, _W_A, False)
        aj = a[iv]
        for r in range(6):
            wj[_W_A + r] += wj[_W_C + r] + wj[_W_S + r] * aj
        _load_body_inertia(g, wj)
        _inertia_force(wj, _W_A, _W_PA)  # f = I a + v x* (I v)
    for j in range(nj - 1, -1, -1):  # backward: joint torques, forces to the parents
        wj = w[j]
        parent, iv = ints[j, 0], ints[j, 2]
        acc = geo[j, _ARMATURE] * a[iv]
        for r in range(6):
            acc += wj[_W_S + r] * wj[_W_PA + r]
        tau[iv] = acc
        if parent >= 0:
            _force_to_parent(wj, _W_PA, w[parent], _W_PA)
