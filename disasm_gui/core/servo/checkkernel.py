"""Compiled (numba) broad phases of the SPEC §7 checks (offenders.py), sample by sample.

``offenders.check_sweep`` decides the same things with numpy over all samples at once; these
loops do it without the big intermediate arrays (poses of every shape at every sample, every
segment of every remaining (part, sample) pair) and stop each (trajectory, part) at its
first hit:

- ``shape_centres``: the forward kinematics of revolute and prismatic joints (any axis, the
  formulas of ``robotgeometry.joint_poses``, which the tests compare with Pinocchio), giving
  only each link shape's bounding-sphere centre per sample;
- ``collision_candidates``: per (trajectory, allowed part), samples in order, shapes in
  order (the camera box last), the (part, sample, shape) triples whose bounding sphere's
  box meets the part's world box: the order in which Coal must decide them (the first
  penetration > T of a pair is its hit);
- ``occlusions``: per (trajectory, allowed part), samples in order, the culls of
  ``offenders._occlusions`` (the reach box, the axis–sphere gap, the time blocks), then the
  separating-axis depth of each line of sight into the part's box (``segment_box_depths``'
  formula); a part that is its box has its hit at the first (sample, feature) deeper than T;
  for any other part the (sample, feature) pairs deeper than T into its box are handed back,
  in order, for Coal to confirm.

Numba is imported and the functions compiled (or read from numba's on-disk cache) by
``load()``. The checks use them when they are ``ready()``: loaded, or held by numba's cache
(a first compile, seconds, is left to ``load()``'s own callers and to
``warmup.warm_cache_elsewhere``'s process: core/numbacache.py). Without numba, without its cache, or
when it fails, offenders.py runs its numpy checks (the same results: the tests compare both).
"""

from __future__ import annotations

import importlib.util
import math

import numpy as np

from .. import interrupts, numbacache
from .robotgeometry import joint_motion

_compiled = {}  # name -> numba dispatcher, filled by load()
_failed = []  # why numba could not be used in this process

REVOLUTE, PRISMATIC = 0, 1
BLOCK = 8  # samples per time block of the occlusion cull (offenders' numpy checks too)


def available() -> bool:
    """numba is installed (nothing imported) and has not failed in this process."""
    return not _failed and importlib.util.find_spec("numba") is not None


def loaded() -> bool:
    return "occlusions" in _compiled


def cached() -> bool:
    """Whether numba's cache holds the four functions (core/numbacache.py)."""
    return available() and numbacache.cache_holds([_depth, _shape_centres, _collision_candidates, _occlusions])


def ready() -> bool:
    """Use the compiled checks in this run: loaded already, or loaded now from numba's
    cache (never a first compile)."""
    return loaded() or (cached() and load())


def load() -> bool:
    """Import numba and compile the checks (numba's cache makes this quick after the first
    time); False without numba, or when it failed before in this process."""
    if not available():
        return False
    if loaded():
        return True
    try:
        with interrupts.held():  # Ctrl+C waits for numba (core/interrupts.py)
            import numba

            def jit(f):
                # numba's on-disk cache (core/numbacache.py finds it); where it has no place
                # (RuntimeError) the numpy checks run instead
                return numba.njit(cache=True, nogil=True)(f)

            g = globals()
            g["_depth"] = jit(_depth)  # the callee first: numba binds it
            _compiled["centres"] = jit(_shape_centres)
            _compiled["collisions"] = jit(_collision_candidates)
            _compiled["occlusions"] = jit(_occlusions)
            _warm_up()  # compiled (or read from the cache) now, with the types of every later call
    except Exception as exc:  # numba missing or unusable: the numpy checks run
        _failed.append(f"{type(exc).__name__}: {exc}")
        _compiled.clear()
        return False
    return True


def _warm_up() -> None:
    """One call of each function on tiny inputs of the types the checks pass."""
    model = (np.zeros(2, np.int64), np.zeros(2, np.int64), np.zeros((2, 3)), np.zeros(2, np.int64),
             np.tile(np.eye(4), (2, 1, 1)))
    centres = shape_centres(model, np.zeros((1, 1)), np.ones(1, np.int64), np.zeros((1, 3)))
    collision_candidates(centres, np.ones(1), np.array([0, 1]), np.ones((1, 1), bool), -np.ones((1, 3)), np.ones((1, 3)))
    occlusions(np.zeros((1, 3)), np.array([0, 1]), np.ones((1, 1, 3)), np.ones((1, 1), bool), np.ones((1, 1), bool),
               np.eye(3)[None], np.zeros((1, 3)), np.zeros((1, 3)), np.ones((1, 3)), np.zeros((1, 3)), np.ones(1),
               -np.ones((1, 3)), np.ones((1, 3)), np.ones(1, bool), 0.001)


# --------------------------------------------------------------------------------------
# forward kinematics: the link shapes' bounding-sphere centres


def joint_model(robot):
    """(parents, kinds, axes, q_index, placements) of the robot's joints for
    ``shape_centres``, or None when one is neither revolute nor prismatic (the types
    ``robotgeometry.joint_poses`` composes itself; it asks Pinocchio for the others)."""
    model = robot.model
    nj = model.njoints
    parents = np.zeros(nj, dtype=np.int64)
    kinds = np.zeros(nj, dtype=np.int64)
    axes = np.zeros((nj, 3))
    q_index = np.zeros(nj, dtype=np.int64)
    placements = np.zeros((nj, 4, 4))
    placements[0] = np.eye(4)
    for j in range(1, nj):
        joint = model.joints[j]
        motion = joint_motion(joint)
        if motion is None:
            return None
        name, axis = motion
        if name.startswith("R"):
            kinds[j] = REVOLUTE
            axis = axis / np.linalg.norm(axis)
        else:
            kinds[j] = PRISMATIC
        parents[j] = int(model.parents[j])
        axes[j] = axis
        q_index[j] = int(joint.idx_q)
        placements[j] = model.jointPlacements[j].homogeneous
    return parents, kinds, axes, q_index, placements


def _shape_centres(Q, parents, kinds, axes, q_index, placements, shape_joint, shape_centre, out):
    """out[k, s] = world position of point shape_centre[s] (in the frame of joint
    shape_joint[s]) at joint vector Q[k]. Joint frames: X = parent · placement, then
    X · exp(q [axis]×) (Rodrigues) for a revolute joint, or X · translation(q · axis)."""
    K = Q.shape[0]
    nj = parents.shape[0]
    S = shape_joint.shape[0]
    F = np.zeros((nj, 3, 4))
    X = np.empty((3, 4))
    Rot = np.empty((3, 3))
    for r in range(3):
        F[0, r, r] = 1.0
    for k in range(K):
        for j in range(1, nj):
            p = parents[j]
            Pj = placements[j]
            for r in range(3):
                for c in range(4):
                    s = F[p, r, 0] * Pj[0, c] + F[p, r, 1] * Pj[1, c] + F[p, r, 2] * Pj[2, c]
                    if c == 3:
                        s += F[p, r, 3]
                    X[r, c] = s
            th = Q[k, q_index[j]]
            a0, a1, a2 = axes[j, 0], axes[j, 1], axes[j, 2]
            if kinds[j] == REVOLUTE:
                cs, sn = math.cos(th), math.sin(th)
                v = 1.0 - cs
                Rot[0, 0] = cs + a0 * a0 * v
                Rot[0, 1] = a0 * a1 * v - a2 * sn
                Rot[0, 2] = a0 * a2 * v + a1 * sn
                Rot[1, 0] = a1 * a0 * v + a2 * sn
                Rot[1, 1] = cs + a1 * a1 * v
                Rot[1, 2] = a1 * a2 * v - a0 * sn
                Rot[2, 0] = a2 * a0 * v - a1 * sn
                Rot[2, 1] = a2 * a1 * v + a0 * sn
                Rot[2, 2] = cs + a2 * a2 * v
                for r in range(3):
                    for c in range(3):
                        F[j, r, c] = X[r, 0] * Rot[0, c] + X[r, 1] * Rot[1, c] + X[r, 2] * Rot[2, c]
                    F[j, r, 3] = X[r, 3]
            else:
                for r in range(3):
                    for c in range(3):
                        F[j, r, c] = X[r, c]
                    F[j, r, 3] = X[r, 3] + th * (X[r, 0] * a0 + X[r, 1] * a1 + X[r, 2] * a2)
        for s in range(S):
            jj = shape_joint[s]
            c0, c1, c2 = shape_centre[s, 0], shape_centre[s, 1], shape_centre[s, 2]
            for r in range(3):
                out[k, s, r] = F[jj, r, 0] * c0 + F[jj, r, 1] * c1 + F[jj, r, 2] * c2 + F[jj, r, 3]


def shape_centres(model: tuple, Q: np.ndarray, joints: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(K, S, 3) world positions of the points ``centres`` (S, 3), each in the frame of its
    joint ``joints`` (S,), at the joint vectors Q (K, nq); ``model`` from ``joint_model``."""
    parents, kinds, axes, q_index, placements = model
    Q = np.ascontiguousarray(Q, dtype=float)
    out = np.empty((Q.shape[0], len(joints), 3))
    _compiled["centres"](Q, parents, kinds, axes, q_index, placements,
                         np.ascontiguousarray(joints, dtype=np.int64), np.ascontiguousarray(centres, dtype=float), out)
    return out


# --------------------------------------------------------------------------------------
# collisions


def _collision_candidates(centres, radii, starts, allowed, olo, ohi, out):
    """Rows (part m, sample k, shape i) into ``out`` (as many as fit), ordered by trajectory,
    part, sample, shape, where the box of shape i's bounding sphere at sample k (centre
    centres[k, i], radius radii[i]) meets part m's world box and trajectory j may hit m
    (allowed[j, m]). Returns how many there are (more than out holds: call again)."""
    J = starts.shape[0] - 1
    S = radii.shape[0]
    M = olo.shape[0]
    cap = out.shape[0]
    glo = np.empty((S, 3))
    ghi = np.empty((S, 3))
    ok = np.zeros(S, dtype=np.bool_)
    n = 0
    for j in range(J):
        k0, k1 = starts[j], starts[j + 1]
        if k1 <= k0:
            continue
        # each shape's box over the whole trajectory: most parts are out at once
        for i in range(S):
            for a in range(3):
                lo = np.inf
                hi = -np.inf
                for k in range(k0, k1):
                    x = centres[k, i, a]
                    if x < lo:
                        lo = x
                    if x > hi:
                        hi = x
                glo[i, a] = lo - radii[i]
                ghi[i, a] = hi + radii[i]
        for m in range(M):
            if not allowed[j, m]:
                continue
            some = False
            for i in range(S):
                ok[i] = (glo[i, 0] <= ohi[m, 0] and glo[i, 1] <= ohi[m, 1] and glo[i, 2] <= ohi[m, 2]
                         and ghi[i, 0] >= olo[m, 0] and ghi[i, 1] >= olo[m, 1] and ghi[i, 2] >= olo[m, 2])
                some = some or ok[i]
            if not some:
                continue
            for k in range(k0, k1):
                for i in range(S):
                    if not ok[i]:
                        continue
                    r = radii[i]
                    if (centres[k, i, 0] - r <= ohi[m, 0] and centres[k, i, 1] - r <= ohi[m, 1]
                            and centres[k, i, 2] - r <= ohi[m, 2] and centres[k, i, 0] + r >= olo[m, 0]
                            and centres[k, i, 1] + r >= olo[m, 1] and centres[k, i, 2] + r >= olo[m, 2]):
                        if n < cap:
                            out[n, 0] = m
                            out[n, 1] = k
                            out[n, 2] = i
                        n += 1
    return n


def collision_candidates(centres, radii, starts, allowed, olo, ohi) -> np.ndarray:
    """(n, 3) rows (part, sample, shape) in the order Coal decides them (see above)."""
    args = (np.ascontiguousarray(centres, dtype=float), np.ascontiguousarray(radii, dtype=float),
            np.ascontiguousarray(starts, dtype=np.int64), np.ascontiguousarray(allowed, dtype=np.bool_),
            np.ascontiguousarray(olo, dtype=float), np.ascontiguousarray(ohi, dtype=float))
    out = np.empty((1024, 3), dtype=np.int64)
    n = _compiled["collisions"](*args, out)
    if n > out.shape[0]:
        out = np.empty((n, 3), dtype=np.int64)
        _compiled["collisions"](*args, out)
    return out[:n]


# --------------------------------------------------------------------------------------
# occlusions


def _depth(a0, a1, a2, b0, b1, b2, h0, h1, h2):
    """``offenders.segment_box_depths`` of one segment a→b and the box [−h, h]."""
    face = min(max(a0, b0) + h0, h0 - min(a0, b0))
    face = min(face, min(max(a1, b1) + h1, h1 - min(a1, b1)))
    face = min(face, min(max(a2, b2) + h2, h2 - min(a2, b2)))
    dx, dy, dz = b0 - a0, b1 - a1, b2 - a2
    small = 1e-12 * (1.0 + abs(dx) + abs(dy) + abs(dz))
    depth = face
    # n = d × e_x = (0, dz, −dy), d × e_y = (−dz, 0, dx), d × e_z = (dy, −dx, 0)
    norm = math.sqrt(dz * dz + dy * dy)
    if norm > small:
        depth = min(depth, (h1 * abs(dz) + h2 * abs(dy) - abs(a1 * dz - a2 * dy)) / norm)
    norm = math.sqrt(dz * dz + dx * dx)
    if norm > small:
        depth = min(depth, (h0 * abs(dz) + h2 * abs(dx) - abs(-a0 * dz + a2 * dx)) / norm)
    norm = math.sqrt(dy * dy + dx * dx)
    if norm > small:
        depth = min(depth, (h0 * abs(dy) + h1 * abs(dx) - abs(a0 * dy - a1 * dx)) / norm)
    return depth


def _occlusions(C, starts, points, valid, allowed, R, t, c0, h, centre_w, radius, wlo, whi, is_box, T,
                hits, out):
    """hits[j, m] = (sample, feature) of the first line of sight of trajectory j deeper
    than T into part m's box, for the parts that are their box (is_box); for the others,
    rows (j, m, sample index k, feature) into ``out`` (as many as fit), in that order, of
    every line of sight deeper than T into the box. Returns how many rows there are."""
    J = starts.shape[0] - 1
    N = points.shape[1]
    M = R.shape[0]
    K = C.shape[0]
    cap = out.shape[0]
    n_out = 0
    # ρ of each time block (how far the camera gets from the block's first sample), per sample
    rho = np.zeros(K)
    for j in range(J):
        for kb in range(starts[j], starts[j + 1], BLOCK):
            r = 0.0
            for k in range(kb, min(kb + BLOCK, starts[j + 1])):
                d0, d1, d2 = C[k, 0] - C[kb, 0], C[k, 1] - C[kb, 1], C[k, 2] - C[kb, 2]
                r = max(r, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
            rho[kb] = r
    A = np.empty(3)
    B = np.empty((N, 3))
    for j in range(J):
        k0, k1 = starts[j], starts[j + 1]
        if k1 <= k0:
            continue
        # the features' centroid, their spread about it, and the box of the lines of sight
        cnt = 0
        pb0 = pb1 = pb2 = 0.0
        for nn in range(N):
            if valid[j, nn]:
                cnt += 1
                pb0 += points[j, nn, 0]
                pb1 += points[j, nn, 1]
                pb2 += points[j, nn, 2]
        den = max(cnt, 1)
        pb0, pb1, pb2 = pb0 / den, pb1 / den, pb2 / den
        r_f = 0.0
        tlo = np.full(3, np.inf)
        thi = np.full(3, -np.inf)
        for nn in range(N):
            if valid[j, nn]:
                e0, e1, e2 = points[j, nn, 0] - pb0, points[j, nn, 1] - pb1, points[j, nn, 2] - pb2
                r_f = max(r_f, math.sqrt(e0 * e0 + e1 * e1 + e2 * e2))
                for a in range(3):
                    tlo[a] = min(tlo[a], points[j, nn, a])
                    thi[a] = max(thi[a], points[j, nn, a])
        for k in range(k0, k1):
            for a in range(3):
                tlo[a] = min(tlo[a], C[k, a])
                thi[a] = max(thi[a], C[k, a])
        for m in range(M):
            if not allowed[j, m]:
                continue
            if not (tlo[0] <= whi[m, 0] and tlo[1] <= whi[m, 1] and tlo[2] <= whi[m, 2]
                    and thi[0] >= wlo[m, 0] and thi[1] >= wlo[m, 1] and thi[2] >= wlo[m, 2]):
                continue
            reach2 = (radius[m] + r_f) ** 2 + 1e-12
            # the feature points in the part's box frame
            for nn in range(N):
                for a in range(3):
                    B[nn, a] = ((points[j, nn, 0] - t[m, 0]) * R[m, 0, a] + (points[j, nn, 1] - t[m, 1]) * R[m, 1, a]
                                + (points[j, nn, 2] - t[m, 2]) * R[m, 2, a]) - c0[m, a]
            h0, h1, h2 = h[m, 0], h[m, 1], h[m, 2]
            block = 0  # the current time block: 0 not looked at, 1 open, 2 clear
            done = False
            for k in range(k0, k1):
                if (k - k0) % BLOCK == 0:
                    block = 0
                    kb = k
                # 1. the axis C_k → centroid against the part's bounding sphere
                d0, d1, d2 = pb0 - C[k, 0], pb1 - C[k, 1], pb2 - C[k, 2]
                w0, w1, w2 = centre_w[m, 0] - C[k, 0], centre_w[m, 1] - C[k, 1], centre_w[m, 2] - C[k, 2]
                dd = max(d0 * d0 + d1 * d1 + d2 * d2, 1e-300)
                u = min(max((w0 * d0 + w1 * d1 + w2 * d2) / dd, 0.0), 1.0)
                g0, g1, g2 = w0 - u * d0, w1 - u * d1, w2 - u * d2
                if g0 * g0 + g1 * g1 + g2 * g2 > reach2:
                    continue
                # 2. the time block: clear when its first lines of sight clear the box by > ρ
                if block == 0:
                    for a in range(3):
                        A[a] = ((C[kb, 0] - t[m, 0]) * R[m, 0, a] + (C[kb, 1] - t[m, 1]) * R[m, 1, a]
                                + (C[kb, 2] - t[m, 2]) * R[m, 2, a]) - c0[m, a]
                    deepest = -np.inf
                    for nn in range(N):
                        if valid[j, nn]:
                            deepest = max(deepest, _depth(A[0], A[1], A[2], B[nn, 0], B[nn, 1], B[nn, 2], h0, h1, h2))
                    block = 2 if deepest < -rho[kb] else 1
                if block == 2:
                    continue
                # 3. each line of sight of sample k
                for a in range(3):
                    A[a] = ((C[k, 0] - t[m, 0]) * R[m, 0, a] + (C[k, 1] - t[m, 1]) * R[m, 1, a]
                            + (C[k, 2] - t[m, 2]) * R[m, 2, a]) - c0[m, a]
                for nn in range(N):
                    if not valid[j, nn]:
                        continue
                    if _depth(A[0], A[1], A[2], B[nn, 0], B[nn, 1], B[nn, 2], h0, h1, h2) > T:
                        if is_box[m]:
                            hits[j, m, 0] = k - k0
                            hits[j, m, 1] = nn
                            done = True
                            break
                        if n_out < cap:
                            out[n_out, 0] = j
                            out[n_out, 1] = m
                            out[n_out, 2] = k
                            out[n_out, 3] = nn
                        n_out += 1
                if done:
                    break
    return n_out


def occlusions(C, starts, points, valid, allowed, R, t, c0, h, centre_w, radius, wlo, whi, is_box, T) -> tuple:
    """(hits (J, M, 2): (sample, feature) or −1, rows (n, 4): (j, m, k, feature) for Coal),
    as ``_occlusions`` describes."""
    f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
    args = (f(C), np.ascontiguousarray(starts, dtype=np.int64), f(points), np.ascontiguousarray(valid, dtype=np.bool_),
            np.ascontiguousarray(allowed, dtype=np.bool_), f(R), f(t), f(c0), f(h), f(centre_w), f(radius), f(wlo),
            f(whi), np.ascontiguousarray(is_box, dtype=np.bool_), float(T))
    J, M = allowed.shape
    hits = np.full((J, M, 2), -1, dtype=np.int64)
    out = np.empty((1024, 4), dtype=np.int64)
    n = _compiled["occlusions"](*args, hits, out)
    if n > out.shape[0]:
        hits[:] = -1
        out = np.empty((n, 4), dtype=np.int64)
        _compiled["occlusions"](*args, hits, out)
    return hits, out[:n]
