"""A compiled plant integrator: Featherstone's articulated-body algorithm plus RK4 (numba).

The plant side of the closed loop calls forward dynamics four times per RK4 step; through
Pinocchio's Python bindings each call costs ~0.8 us plus the interpreted RK4 arithmetic
(~25 us per step for the two-link arm, measured). This module runs the whole RK4
step, ABA included, in one compiled call, for kinematic trees of 1-DOF revolute and
prismatic joints (every built-in robot; anything else uses Pinocchio).

Conventions follow Pinocchio: spatial vectors are (linear; angular) in the joint frame,
``liMi = jointPlacement * joint motion``, rotor inertia ``armature`` added to the
articulated inertia of its joint, gravity ``model.gravity``; no damping or friction (as
``pinocchio.aba``). ``tests/test_compiled.py`` checks ABA against ``pinocchio.aba``
and the RK4 step against the interpreted one.
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..jit import njit

_REVOLUTE, _PRISMATIC = 0, 1
#: columns of the per-joint float table ``geo``
_AXIS, _ROT, _POS, _MASS, _LEVER, _INERTIA, _ARMATURE, _NCOL = 0, 3, 12, 15, 16, 19, 28, 29


class UnsupportedModel(ValueError):
    """The model has a joint this integrator does not implement."""


def _joint_kind(joint) -> tuple[int, np.ndarray]:
    short = joint.shortname()
    for prefix, kind in (("JointModelR", _REVOLUTE), ("JointModelP", _PRISMATIC)):
        if short in (prefix + "X", prefix + "Y", prefix + "Z"):
            axis = np.zeros(3)
            axis["XYZ".index(short[-1])] = 1.0
            return kind, axis
    if short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        return (_REVOLUTE if "Revolute" in short else _PRISMATIC), np.array(joint.extract().axis, dtype=float)
    raise UnsupportedModel(f"joint type {short} (only 1-DOF revolute/prismatic joints are compiled)")


class CompiledTree:
    """The tables the compiled ABA reads, from a ``pinocchio.Model``."""

    def __init__(self, model: pin.Model) -> None:
        nj = model.njoints - 1
        if model.nq != model.nv or model.nv != nj:
            raise UnsupportedModel(f"nq = {model.nq}, nv = {model.nv}, {nj} joints: needs one DOF per joint")
        self.nv = model.nv
        geo = np.zeros((nj, _NCOL))
        ints = np.zeros((nj, 3), dtype=np.int64)  # parent (-1 = base), kind, velocity index
        for j in range(1, model.njoints):
            kind, axis = _joint_kind(model.joints[j])
            placement, inertia = model.jointPlacements[j], model.inertias[j]
            row = geo[j - 1]
            row[_AXIS:_AXIS + 3] = axis
            row[_ROT:_ROT + 9] = np.asarray(placement.rotation).ravel()
            row[_POS:_POS + 3] = placement.translation
            row[_MASS] = inertia.mass
            row[_LEVER:_LEVER + 3] = inertia.lever
            row[_INERTIA:_INERTIA + 9] = np.asarray(inertia.inertia).ravel()
            row[_ARMATURE] = model.armature[model.joints[j].idx_v]
            ints[j - 1] = (model.parents[j] - 1, kind, model.joints[j].idx_v)
        if (ints[:, 0] >= np.arange(nj)).any():
            raise UnsupportedModel("joints must be ordered parents first")
        self.geo, self.ints = geo, ints
        self.gravity = np.array(model.gravity.linear, dtype=float)
        self._work = np.zeros((nj, _WCOL))  # scratch of the compiled calls (not thread-safe)
        self._no_sines = np.zeros((0, 4, self.nv))
        # compile (or load from numba's cache) now, not in the middle of a real-time loop
        zeros = np.zeros(self.nv)
        self.rk4(zeros, zeros, zeros, 1e-4, 1)  # (no disturbance = an empty sine table)
        self.rk4(zeros, zeros, zeros, 1e-4, 1, d=np.zeros((3, self.nv)))

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ddq = ABA(q, v, tau) (as ``pinocchio.aba``)."""
        out = np.empty(self.nv)
        _aba(self.geo, self.ints, self.gravity, np.asarray(q, float), np.asarray(v, float),
             np.asarray(tau, float), out, self._work)
        return out

    def rk4(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float, n_sub: int, t0: float = 0.0,
            d: np.ndarray | None = None, sines: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``n_sub`` RK4 steps of ``h`` from time ``t0`` with ``tau`` held. The disturbance at
        t, t + h/2, t + h of each sub-step: ``d`` ((2 n_sub + 1, nv) values), or evaluated
        here from ``sines`` (a ``Term.sine_table()``), or none."""
        use_sines = d is None  # no values: sines, or none (an empty table adds nothing)
        if use_sines:
            d = _NO_VALUES
            if sines is None:
                sines = self._no_sines
        else:
            sines = _NO_SINES
        return _rk4(self.geo, self.ints, self.gravity, q, v, tau, float(h), int(n_sub), self._work,
                    float(t0), d, sines, use_sines)


_NO_VALUES = np.zeros((0, 0))
_NO_SINES = np.zeros((0, 4, 0))


def sine_values(table: np.ndarray, times: np.ndarray) -> np.ndarray:
    """A ``Term.sine_table()`` evaluated at each of ``times``: (m, n) (as the Python terms)."""
    out = np.empty((times.size, table.shape[2]))
    _sine_rows(table, np.ascontiguousarray(times, dtype=float), out)
    return out


@njit
def _sine_rows(table, times, out):
    zero = np.zeros(out.shape[1])
    for r in range(times.shape[0]):
        _sines(table, times[r], zero, out[r])


@njit
def _sines(table, t, tau, out):
    """out = tau + Σ_k offset_k + amplitude_k sin(omega_k t + phase_k) (``Sum``'s order)."""
    for i in range(out.shape[0]):
        acc = 0.0
        for k in range(table.shape[0]):
            acc += table[k, 0, i] + table[k, 1, i] * math.sin(table[k, 2, i] * t + table[k, 3, i])
        out[i] = tau[i] + acc


# workspace columns per joint (one preallocated float table: no allocation per call)
_W_R, _W_P, _W_S, _W_V, _W_C, _W_IA, _W_PA, _W_U, _W_D, _W_UU, _W_A, _W_TMP, _W_X, _W_T, _WCOL = (
    0, 9, 12, 18, 24, 30, 66, 72, 78, 79, 80, 86, 92, 128, 164)


@njit
def _aba(geo, ints, gravity, q, v, tau, ddq, w):
    """ddq = ABA(q, v, tau); ``w``: (njoints, _WCOL) workspace."""
    nj = geo.shape[0]
    # pass 1: kinematics, rigid-body inertias (as IA) and bias forces (as pA)
    for j in range(nj):
        g = geo[j]
        wj = w[j]
        parent, kind, iv = ints[j, 0], ints[j, 1], ints[j, 2]
        a0, a1, a2 = g[0], g[1], g[2]
        qj = q[iv]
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
        qd = v[iv]
        for r in range(6):
            wj[_W_V + r] = wj[_W_S + r] * qd
        if parent >= 0:
            _motion_in_child(wj, w[parent], _W_V, wj, _W_V, True)
        # c = v x (S qd)
        _cross_motion(wj, _W_V, wj, _W_S, qd, wj, _W_C)
        # rigid-body spatial inertia (Pinocchio order): [[m I, -m[c]x], [m[c]x, Ic - m[c]x[c]x]]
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
        # bias force pA = v x* (I v) = (w x f_l, w x f_a + v_l x f_l)
        for r in range(6):
            acc = 0.0
            for k in range(6):
                acc += wj[ia + 6 * r + k] * wj[_W_V + k]
            wj[_W_TMP + r] = acc
        vx, vy, vz, ox, oy, oz = (wj[_W_V], wj[_W_V + 1], wj[_W_V + 2], wj[_W_V + 3], wj[_W_V + 4], wj[_W_V + 5])
        fx, fy, fz, nx, ny, nz = (wj[_W_TMP], wj[_W_TMP + 1], wj[_W_TMP + 2], wj[_W_TMP + 3], wj[_W_TMP + 4],
                                  wj[_W_TMP + 5])
        wj[_W_PA] = oy * fz - oz * fy
        wj[_W_PA + 1] = oz * fx - ox * fz
        wj[_W_PA + 2] = ox * fy - oy * fx
        wj[_W_PA + 3] = oy * nz - oz * ny + vy * fz - vz * fy
        wj[_W_PA + 4] = oz * nx - ox * nz + vz * fx - vx * fz
        wj[_W_PA + 5] = ox * ny - oy * nx + vx * fy - vy * fx
    # pass 2: articulated inertias and bias forces, leaves to root
    for j in range(nj - 1, -1, -1):
        wj = w[j]
        parent, iv = ints[j, 0], ints[j, 2]
        ia = _W_IA
        d = geo[j, _ARMATURE]
        uu = tau[iv]
        for r in range(6):
            acc = 0.0
            for k in range(6):
                acc += wj[ia + 6 * r + k] * wj[_W_S + k]
            wj[_W_U + r] = acc
            d += wj[_W_S + r] * acc
            uu -= wj[_W_S + r] * wj[_W_PA + r]
        wj[_W_D] = d
        wj[_W_UU] = uu
        if parent >= 0:
            # Ia = IA - U U^T / D (in place), pa = pA + Ia c + U u / D (in TMP)
            for r in range(6):
                for k in range(6):
                    wj[ia + 6 * r + k] -= wj[_W_U + r] * wj[_W_U + k] / d
            for r in range(6):
                acc = wj[_W_PA + r] + wj[_W_U + r] * (uu / d)
                for k in range(6):
                    acc += wj[ia + 6 * r + k] * wj[_W_C + k]
                wj[_W_TMP + r] = acc
            _add_to_parent(wj, w[parent])
    # pass 3: accelerations, root to leaves (base acceleration = -gravity)
    for j in range(nj):
        wj = w[j]
        parent, iv = ints[j, 0], ints[j, 2]
        if parent >= 0:
            _motion_in_child(wj, w[parent], _W_A, wj, _W_A, False)
        else:
            for r in range(6):
                wj[_W_TMP + r] = -gravity[r] if r < 3 else 0.0
            _motion_in_child(wj, wj, _W_TMP, wj, _W_A, False)
        for r in range(6):
            wj[_W_A + r] += wj[_W_C + r]
        acc = wj[_W_UU]
        for r in range(6):
            acc -= wj[_W_U + r] * wj[_W_A + r]
        qdd = acc / wj[_W_D]
        ddq[iv] = qdd
        for r in range(6):
            wj[_W_A + r] += wj[_W_S + r] * qdd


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
def _add_to_parent(wj, wp):
    """IA_parent += X^T Ia X, pA_parent += X^T pa, with X = [[R^T, -R^T[p]x], [0, R^T]]
    for joint j's (R, p); Ia in wj's IA, pa in wj's TMP."""
    X = wj[_W_X:_W_X + 36].reshape((6, 6))
    T = wj[_W_T:_W_T + 36].reshape((6, 6))  # Ia X
    for r in range(3):
        for k in range(3):
            X[3 + r, k] = 0.0
    p0, p1, p2 = wj[_W_P], wj[_W_P + 1], wj[_W_P + 2]
    for r in range(3):
        for k in range(3):
            rt = wj[_W_R + 3 * k + r]  # R^T[r, k]
            X[r, k] = rt
            X[3 + r, 3 + k] = rt
    for r in range(3):  # -R^T [p]x, column k of [p]x is p x e_k
        R0, R1, R2 = wj[_W_R + r], wj[_W_R + 3 + r], wj[_W_R + 6 + r]
        X[r, 3] = -(R1 * p2 - R2 * p1)
        X[r, 4] = -(R2 * p0 - R0 * p2)
        X[r, 5] = -(R0 * p1 - R1 * p0)
    for r in range(6):
        for k in range(6):
            acc = 0.0
            for m in range(6):
                acc += wj[_W_IA + 6 * r + m] * X[m, k]
            T[r, k] = acc
    for r in range(6):
        for k in range(6):
            acc = 0.0
            for m in range(6):
                acc += X[m, r] * T[m, k]
            wp[_W_IA + 6 * r + k] += acc
        acc = 0.0
        for m in range(6):
            acc += X[m, r] * wj[_W_TMP + m]
        wp[_W_PA + r] += acc


@njit
def _rk4(geo, ints, gravity, q, v, tau, h, n_sub, w, t0, d, sines, use_sines):
    """Classical RK4, the same formulas and order as ``sim.plant._rk4_arrays``."""
    half = 0.5 * h
    sixth = h / 6.0
    n = q.shape[0]
    a1 = np.empty(n)
    a2 = np.empty(n)
    a3 = np.empty(n)
    a4 = np.empty(n)
    u1 = np.empty(n)
    u2 = np.empty(n)
    u4 = np.empty(n)
    for j in range(n_sub):
        if use_sines:
            t = t0 + j * h
            if j == 0:
                _sines(sines, t, tau, u1)
            else:
                u1[:] = u4
            _sines(sines, t + half, tau, u2)
            _sines(sines, t + h, tau, u4)
        else:
            for i in range(n):
                u1[i] = tau[i] + d[2 * j, i]
                u2[i] = tau[i] + d[2 * j + 1, i]
                u4[i] = tau[i] + d[2 * j + 2, i]
        _aba(geo, ints, gravity, q, v, u1, a1, w)
        q2 = q + half * v
        v2 = v + half * a1
        _aba(geo, ints, gravity, q2, v2, u2, a2, w)
        q3 = q + half * v2
        v3 = v + half * a2
        _aba(geo, ints, gravity, q3, v3, u2, a3, w)
        q4 = q + h * v3
        v4 = v + h * a3
        _aba(geo, ints, gravity, q4, v4, u4, a4, w)
        q = q + sixth * (v + 2.0 * (v2 + v3) + v4)
        v = v + sixth * (a1 + 2.0 * (a2 + a3) + a4)
    return q, v
