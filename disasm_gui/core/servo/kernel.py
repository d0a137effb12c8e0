"""A compiled (numba) kernel of the servo loop for an arm whose kinematics ``robot.Chain`` models.

It steps one trajectory exactly as ``servo._run_group`` does (SPEC §3; the same stop and
failure rules in the same order, the normal equations with one refinement step for L⁺ and
J⁺), computing the chain's forward kinematics and LOCAL Jacobian itself (the formulas of
``robot.chain_kinematics``, which the tests compare with Pinocchio). It writes one row per
sample (pixels, ω_v, ω_r, camera pose, q) and per step (camera velocity) into buffers the
caller gives, and returns after at most ``max_steps`` steps so the caller can check a
deadline or a cancel and resume from q and k. ``_step_batch`` (``Batch.step``) runs it for
many trajectories in one call, one after another, into one ``Arena`` of rows: one call from
Python per round, and no copy per trajectory (its samples are views of the arena).

When a Gram matrix (LᵀL, the mean L's, J Jᵀ) is not positive definite or not well
conditioned (``_CONDITION_LIMIT`` as in servo.py), the kernel stops with FALLBACK before
anything of that step is recorded: the caller then runs the whole trajectory with the numpy
loop, which uses np.linalg.pinv there.

Numba is imported and the kernel compiled (or read from numba's on-disk cache, ~0.5 s in
all) by ``load()``, not when this module is imported. A run uses the kernel when it is
``ready()``: loaded, or held by numba's cache; a first compile (seconds) is left to
``load()``'s own callers and to ``warmup.warm_cache_elsewhere``'s process (see core/numbacache.py).
Without numba, or without its cache, the servo uses its numpy loop alone.
"""

from __future__ import annotations

import math

import numpy as np

import importlib.util

from .. import interrupts, numbacache

_compiled = {}  # name -> numba dispatcher, filled by load()
_failed = []  # why numba could not be used in this process


def available() -> bool:
    """numba is installed (nothing imported) and has not failed in this process."""
    return not _failed and importlib.util.find_spec("numba") is not None


def loaded() -> bool:
    return "batch" in _compiled


def cached() -> bool:
    """Whether numba's cache holds the kernel and its callees (core/numbacache.py)."""
    return available() and numbacache.cache_holds([_cholesky, _gram, _gram_solve, _least_squares, _step_trajectory,
                                                        _step_batch])


def ready() -> bool:
    """Use the kernel in this run: loaded already, or loaded now from numba's cache (never
    a first compile, which takes longer than the numpy loop on most products)."""
    return loaded() or (cached() and load())


def load() -> bool:
    """Import numba and compile the kernel (numba's cache makes this ~0.5 s after the first
    time); False without numba, or when it failed before in this process."""
    if not available():
        return False
    if loaded():
        return True
    try:
        with interrupts.held():  # Ctrl+C waits for numba (core/interrupts.py)
            import numba

            def jit(f):  # error_model="numpy": a division by zero gives inf (the kernel never divides
                # by zero: C's diagonal is > 0, and Z > 0 is checked first) instead of a check per division
                try:  # numba's on-disk cache (core/numbacache.py finds it); none where it has no place
                    return numba.njit(cache=True, nogil=True, error_model="numpy")(f)
                except RuntimeError:
                    return numba.njit(nogil=True, error_model="numpy")(f)

            g = globals()
            for name in ("_cholesky", "_gram", "_gram_solve", "_least_squares", "_step_trajectory"):
                g[name] = jit(g[name])  # callees first: numba binds them when it compiles their callers
            _compiled["batch"] = jit(_step_batch)
    except Exception as exc:  # numba missing or unusable: the numpy loop runs
        _failed.append(f"{type(exc).__name__}: {exc}")
        return False
    return True


def compile_errors() -> tuple:
    """The exceptions numba raises when it cannot compile the kernel (once loaded)."""
    from numba.core.errors import NumbaError

    return (NumbaError,)


def disable(reason: str) -> None:
    """Stop using the kernel in this process (it could not be compiled here)."""
    _failed.append(reason)
    _compiled.clear()


RUNNING, CONVERGED, BEHIND, LEFT, JOINT, SINGULAR, MAX_ITERATIONS, FALLBACK = range(8)
CODES = {CONVERGED: None, BEHIND: "behind_camera", LEFT: "left_image", JOINT: "joint_limit",
         SINGULAR: "singular", MAX_ITERATIONS: "max_iterations"}
MODES = {"current": 0, "desired": 1, "mean": 2}


def _cholesky(G, C, X, limit):
    """Cholesky G = C Cᵀ and X = C⁻¹ (so G⁻¹ = XᵀX) of a 6×6 G; returns sqrt(det G), or -1.0
    when G is not positive definite or tr(G)·tr(G⁻¹) (tr G⁻¹ = Σ X²) exceeds ``limit`` or is
    not finite. The size is a constant, not G.shape[0], so that the compiler unrolls the loops
    (a third of the kernel's instructions went to their counters when it was not)."""
    n = 6
    for j in range(n):
        for i in range(j, n):
            s = G[i, j]
            for k in range(j):
                s -= C[i, k] * C[j, k]
            if i == j:
                if not s > 0.0:
                    return -1.0
                C[j, j] = math.sqrt(s)
            else:
                C[i, j] = s / C[j, j]
    root = 1.0
    for i in range(n):
        root *= C[i, i]
    tr_g = 0.0
    tr_inv = 0.0
    for i in range(n):  # forward substitution, row by row: X = C⁻¹ (lower triangular)
        tr_g += G[i, i]
        for j in range(i + 1):
            s = 1.0 if i == j else 0.0
            for k in range(j, i):
                s -= C[i, k] * X[k, j]
            X[i, j] = s / C[i, i]
            tr_inv += X[i, j] * X[i, j]
    p = abs(tr_g * tr_inv)
    if not p <= limit:
        return -1.0
    return root


def _gram(A, G):
    """G = AᵀA for A (m×6; J Jᵀ is that of A = Jᵀ), summed over A's rows in order (the
    inner loops have constant bounds and unroll; the sums are the same, term by term, as
    Σ_t A[t, i] A[t, j])."""
    for i in range(6):
        for j in range(i + 1):
            G[i, j] = 0.0
    for t in range(A.shape[0]):  # row by row: each sum runs over t in order, as Σ_t would
        for i in range(6):
            a = A[t, i]
            for j in range(i + 1):
                G[i, j] += a * A[t, j]
    for i in range(6):
        for j in range(i):
            G[j, i] = G[i, j]


def _gram_solve(X, g, out, tmp):
    """out = G⁻¹ g = Xᵀ (X g) for X = C⁻¹ lower triangular (6×6)."""
    for i in range(6):
        s = 0.0
        for k in range(i + 1):
            s += X[i, k] * g[k]
        tmp[i] = s
    for i in range(6):
        s = 0.0
        for k in range(i, 6):
            s += X[k, i] * tmp[k]
        out[i] = s


def _least_squares(A, X, e, x, g, r, d, tmp):
    """x = A⁺ e for tall A (m×6) with X = C⁻¹ of AᵀA = C Cᵀ: the normal equations, then one
    refinement step on the residual r = e − A x."""
    m = A.shape[0]
    for i in range(6):
        g[i] = 0.0
    for j in range(m):
        for i in range(6):
            g[i] += A[j, i] * e[j]
    _gram_solve(X, g, x, tmp)
    for j in range(m):
        s = 0.0
        for k in range(6):
            s += A[j, k] * x[k]
        r[j] = e[j] - s
    for i in range(6):
        g[i] = 0.0
    for j in range(m):
        for i in range(6):
            g[i] += A[j, i] * r[j]
    _gram_solve(X, g, d, tmp)
    for i in range(6):
        x[i] += d[i]


def _step_trajectory(q, k0, max_steps, uv_out, wv_out, wr_out, pose_out, q_out, v_out,
                     P, s_star, L_star, L_star_pinv, mode, lam, dt, tol2, max_it, W, H, fx, fy, cx, cy,
                     placement, revolute, q_index, jMc, lower, upper, limit, info):
    """Steps k0, k0+1, … of one trajectory (q updated in place). Returns (status, k);
    info[0] = feature or joint index, info[1..2] = values for the message."""
    N = P.shape[0]
    n = q.shape[0]
    c = placement.shape[0]
    m = 2 * N
    T = np.zeros((c + 1, 4, 4))  # T[0] = I; T[jj + 1]: joint jj's frame in the world
    for i in range(4):
        T[0, i, i] = 1.0
    wMc = np.zeros((4, 4))
    wMc[3, 3] = 1.0
    J = np.zeros((6, n))
    L = np.empty((m, 6))
    Lm = np.empty((m, 6))
    G = np.empty((6, 6))
    C = np.zeros((6, 6))
    X = np.zeros((6, 6))  # C⁻¹ of LᵀL (or of the mean L's Gram matrix)
    JJ = np.empty((6, 6))
    XJ = np.zeros((6, 6))  # C⁻¹ of J Jᵀ
    g = np.empty(6)
    d = np.empty(6)
    tmp = np.empty(6)
    r = np.empty(m)
    e = np.empty(m)
    x = np.empty(6)
    v = np.empty(6)
    y = np.empty(6)
    y2 = np.empty(6)
    pc = np.empty((N, 3))
    a = np.empty((N, 2))
    iz = np.empty(N)
    k = k0
    while k - k0 < max_steps:
        row = k - k0
        # 1. forward kinematics of the chain (axis-aligned joint frames) and the camera pose:
        # T[jj + 1] = T[jj] · M_jj, T[0] = I; only rows 0-2 (the last row stays (0, 0, 0, 1))
        for jj in range(c):
            th = q[q_index[jj]]
            Pk = placement[jj]  # homogeneous, as M_jj = Pk · Rz(θ) (revolute) or Pk · Tz(θ)
            m02, m12, m22 = Pk[0, 2], Pk[1, 2], Pk[2, 2]
            m03, m13, m23 = Pk[0, 3], Pk[1, 3], Pk[2, 3]
            if revolute[jj]:
                cs, sn = math.cos(th), math.sin(th)
            else:
                cs, sn = 1.0, 0.0
                m03 += th * m02
                m13 += th * m12
                m23 += th * m22
            m00 = Pk[0, 0] * cs + Pk[0, 1] * sn
            m10 = Pk[1, 0] * cs + Pk[1, 1] * sn
            m20 = Pk[2, 0] * cs + Pk[2, 1] * sn
            m01 = Pk[0, 0] * (-sn) + Pk[0, 1] * cs
            m11 = Pk[1, 0] * (-sn) + Pk[1, 1] * cs
            m21 = Pk[2, 0] * (-sn) + Pk[2, 1] * cs
            for i in range(3):
                t0, t1, t2, t3 = T[jj, i, 0], T[jj, i, 1], T[jj, i, 2], T[jj, i, 3]
                T[jj + 1, i, 0] = t0 * m00 + t1 * m10 + t2 * m20
                T[jj + 1, i, 1] = t0 * m01 + t1 * m11 + t2 * m21
                T[jj + 1, i, 2] = t0 * m02 + t1 * m12 + t2 * m22
                T[jj + 1, i, 3] = t0 * m03 + t1 * m13 + t2 * m23 + t3
        for i in range(3):
            t0, t1, t2, t3 = T[c, i, 0], T[c, i, 1], T[c, i, 2], T[c, i, 3]
            for l in range(4):
                wMc[i, l] = t0 * jMc[0, l] + t1 * jMc[1, l] + t2 * jMc[2, l]
            wMc[i, 3] += t3
        # LOCAL Jacobian: axis w and origin p of each joint in the camera frame
        for jj in range(c):
            col = q_index[jj]
            w0 = T[jj + 1, 0, 2] * wMc[0, 0] + T[jj + 1, 1, 2] * wMc[1, 0] + T[jj + 1, 2, 2] * wMc[2, 0]
            w1 = T[jj + 1, 0, 2] * wMc[0, 1] + T[jj + 1, 1, 2] * wMc[1, 1] + T[jj + 1, 2, 2] * wMc[2, 1]
            w2 = T[jj + 1, 0, 2] * wMc[0, 2] + T[jj + 1, 1, 2] * wMc[1, 2] + T[jj + 1, 2, 2] * wMc[2, 2]
            d0 = T[jj + 1, 0, 3] - wMc[0, 3]
            d1 = T[jj + 1, 1, 3] - wMc[1, 3]
            d2 = T[jj + 1, 2, 3] - wMc[2, 3]
            p0 = d0 * wMc[0, 0] + d1 * wMc[1, 0] + d2 * wMc[2, 0]
            p1 = d0 * wMc[0, 1] + d1 * wMc[1, 1] + d2 * wMc[2, 1]
            p2 = d0 * wMc[0, 2] + d1 * wMc[1, 2] + d2 * wMc[2, 2]
            if revolute[jj]:
                J[0, col] = p1 * w2 - p2 * w1
                J[1, col] = p2 * w0 - p0 * w2
                J[2, col] = p0 * w1 - p1 * w0
                J[3, col] = w0
                J[4, col] = w1
                J[5, col] = w2
            else:
                J[0, col] = w0
                J[1, col] = w1
                J[2, col] = w2
                J[3, col] = 0.0
                J[4, col] = 0.0
                J[5, col] = 0.0
        # points in the camera frame, then the checks before the sample (as servo.py orders them)
        behind = -1
        for i in range(N):
            d0 = P[i, 0] - wMc[0, 3]
            d1 = P[i, 1] - wMc[1, 3]
            d2 = P[i, 2] - wMc[2, 3]
            for l in range(3):
                pc[i, l] = d0 * wMc[0, l] + d1 * wMc[1, l] + d2 * wMc[2, l]
            if behind < 0 and not pc[i, 2] > 0.0:
                behind = i
        if behind >= 0:
            info[0] = behind
            info[1] = pc[behind, 2]
            return BEHIND, k
        off = -1
        for i in range(N):
            Z = pc[i, 2]
            a[i, 0] = pc[i, 0] / Z
            a[i, 1] = pc[i, 1] / Z
            iz[i] = 1.0 / Z
            u = a[i, 0] * fx + cx
            vv = a[i, 1] * fy + cy
            if off < 0 and not (u >= 0.0 and u < W and vv >= 0.0 and vv < H):
                off = i
                info[1] = u
                info[2] = vv
        if off >= 0:
            info[0] = off
            return LEFT, k
        for j in range(n):
            if q[j] < lower[j] or q[j] > upper[j]:
                info[0] = j
                info[1] = q[j]
                return JOINT, k
        # 4. quality: ω_v = sqrt(det LᵀL), ω_r = sqrt(det J Jᵀ)
        for i in range(N):
            xx, yy, zi = a[i, 0], a[i, 1], iz[i]
            L[2 * i, 0] = -zi
            L[2 * i, 1] = 0.0
            L[2 * i, 2] = xx * zi
            L[2 * i, 3] = xx * yy
            L[2 * i, 4] = -1.0 - xx * xx
            L[2 * i, 5] = yy
            L[2 * i + 1, 0] = 0.0
            L[2 * i + 1, 1] = -zi
            L[2 * i + 1, 2] = yy * zi
            L[2 * i + 1, 3] = 1.0 + yy * yy
            L[2 * i + 1, 4] = -(xx * yy)
            L[2 * i + 1, 5] = -xx
        _gram(L, G)
        _gram(J.T, JJ)  # J Jᵀ = (Jᵀ)ᵀ Jᵀ, summed joint by joint
        omega_v = _cholesky(G, C, X, limit)
        if omega_v < 0.0:
            return FALLBACK, k
        omega_r = _cholesky(JJ, C, XJ, limit)
        if omega_r < 0.0:
            return FALLBACK, k
        if mode == 2:  # the mean L's Gram matrix, for the control below
            for i in range(m):
                for j in range(6):
                    Lm[i, j] = 0.5 * (L[i, j] + L_star[i, j])
            _gram(Lm, G)
            if _cholesky(G, C, X, limit) < 0.0:
                return FALLBACK, k
        # the sample
        for i in range(N):
            uv_out[row, i, 0] = a[i, 0] * fx + cx
            uv_out[row, i, 1] = a[i, 1] * fy + cy
        wv_out[row] = omega_v
        wr_out[row] = omega_r
        for i in range(4):
            for l in range(4):
                pose_out[row, i, l] = wMc[i, l]
        for j in range(n):
            q_out[row, j] = q[j]
        # 5-7. stop rules
        err = 0.0
        for i in range(N):
            ex = a[i, 0] - s_star[i, 0]
            ey = a[i, 1] - s_star[i, 1]
            e[2 * i] = ex
            e[2 * i + 1] = ey
            ei = ex * ex * (fx * fx) + ey * ey * (fy * fy)
            if ei > err or i == 0:
                err = ei
        if omega_r < 1e-9:
            info[1] = omega_r
            return SINGULAR, k
        if err <= tol2:
            return CONVERGED, k
        if k >= max_it:
            return MAX_ITERATIONS, k
        # 8. control
        if mode == 1:
            for i in range(6):
                s = 0.0
                for j in range(m):
                    s += L_star_pinv[i, j] * e[j]
                x[i] = s
        elif mode == 2:
            _least_squares(Lm, X, e, x, g, r, d, tmp)
        else:
            _least_squares(L, X, e, x, g, r, d, tmp)
        for i in range(6):
            v[i] = -lam * x[i]
            v_out[row, i] = v[i]
        # q̇ = Jᵀ (J Jᵀ)⁻¹ v, refined once
        _gram_solve(XJ, v, y, tmp)
        for i in range(6):
            s = 0.0
            for j in range(6):
                s += JJ[i, j] * y[j]
            y2[i] = v[i] - s
        _gram_solve(XJ, y2, d, tmp)
        for i in range(6):
            y[i] += d[i]
        for j in range(n):
            s = 0.0
            for i in range(6):
                s += J[i, j] * y[i]
            q[j] = q[j] + s * dt
        k += 1
    return RUNNING, k


def _step_batch(order, chunk, qs, ks, status, first, samples, info, uv, wv, wr, pose, q_out, v_out,
                P, s_star, L_star, L_star_pinv, mode, lam, dt, tol2, max_it, W, H, fx, fy, cx, cy,
                placement, revolute, q_index, jMc, lower, upper, limit):
    """Steps the trajectories order[0], order[1], … of a batch one after another, each up to
    ``chunk`` steps from its q and k, into the rows of one arena (uv, wv, … : each trajectory's
    rows follow the one before's). Returns how many of ``order`` it stepped: it stops when the
    arena is full. Per trajectory j: status, k, q updated; first[j] its first row, samples[j]
    its sample rows (its velocity rows: k's increase); a FALLBACK keeps no rows."""
    R = wv.shape[0]
    off = 0
    for t in range(order.shape[0]):
        if off >= R:
            return t
        j = order[t]
        k0 = ks[j]
        take = min(chunk, max_it + 1 - k0, R - off)
        end = off + take
        st, k1 = _step_trajectory(qs[j], k0, take, uv[off:end], wv[off:end], wr[off:end], pose[off:end],
                                  q_out[off:end], v_out[off:end], P[j], s_star[j], L_star[j], L_star_pinv[j],
                                  mode, lam, dt, tol2, max_it, W, H, fx, fy, cx, cy, placement, revolute,
                                  q_index, jMc, lower, upper, limit, info[j])
        used = k1 - k0
        if st == CONVERGED or st == SINGULAR or st == MAX_ITERATIONS:
            used += 1  # the last sample, with no step after it
        if st == FALLBACK:
            used = 0  # the numpy loop runs the whole trajectory again
        status[j] = st
        ks[j] = k1
        first[j] = off
        samples[j] = used
        off += used
    return order.shape[0]


class Arena:
    """Rows shared by the trajectories of one ``Batch.step``: each trajectory's samples are
    views of it (no copy per trajectory)."""

    def __init__(self, N: int, n: int, rows: int):
        self.uv = np.empty((rows, N, 2))
        self.wv = np.empty(rows)
        self.wr = np.empty(rows)
        self.pose = np.empty((rows, 4, 4))
        self.q = np.empty((rows, n))
        self.v = np.empty((rows, 6))

    def trimmed(self, rows: int) -> "Arena":
        """The first ``rows`` rows in arrays of their own (when the rest would be wasted memory)."""
        out = Arena.__new__(Arena)
        for name in ("uv", "wv", "wr", "pose", "q", "v"):
            setattr(out, name, getattr(self, name)[:rows].copy())
        return out


class Batch:
    """The arm trajectories of one group, stepped by the kernel a round at a time (``step``):
    their stacked inputs (q0 (B, n), P (B, N, 3), s* (B, N, 2), L* (B, 2N, 6) and L*⁺ (B, 6, 2N)
    or None) and each one's state (q, k, status, info, and the rows of its last round)."""

    def __init__(self, q0, P, s_star, L_star, L_star_pinv, mode: int, settings, camera, chain, lower, upper,
                 limit: float):
        B = P.shape[0]
        self.q = np.array(q0, dtype=float).reshape(B, -1)
        self.k = np.zeros(B, dtype=np.int64)
        self.status = np.full(B, RUNNING, dtype=np.int64)
        self.first = np.zeros(B, dtype=np.int64)
        self.samples = np.zeros(B, dtype=np.int64)
        self.info = np.zeros((B, 3))
        none = np.zeros((B, 0, 0))  # L* or L*⁺ not used by the interaction mode
        Ls = none if L_star is None else np.ascontiguousarray(L_star, dtype=float)
        Lsp = none if L_star_pinv is None else np.ascontiguousarray(L_star_pinv, dtype=float)
        self._inputs = (np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(s_star, dtype=float), Ls, Lsp,
                        mode, float(settings.gain), float(settings.dt), float(settings.tolerance) ** 2,
                        int(settings.max_iterations), float(camera.width), float(camera.height),
                        float(camera.fx), float(camera.fy), float(camera.cx), float(camera.cy),
                        chain.placement, chain.revolute, chain.q_index, chain.jMc, lower, upper, float(limit))

    def step(self, order: np.ndarray, chunk: int, arena: Arena) -> int:
        """One round: the trajectories ``order`` (indices), each up to ``chunk`` more steps,
        into ``arena`` until it is full; returns how many of ``order`` were stepped."""
        batch = _compiled["batch"]
        args = (order, chunk, self.q, self.k, self.status, self.first, self.samples, self.info,
                arena.uv, arena.wv, arena.wr, arena.pose, arena.q, arena.v, *self._inputs)
        if batch.signatures:
            return batch(*args)
        with interrupts.held():  # the first call: numba reads the kernel from its cache (core/interrupts.py)
            return batch(*args)
