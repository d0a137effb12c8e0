"""Image-based visual servoing (SPEC §3): the loop, its quality (ω_r, ω_v, ω) and its cost.

One trajectory moves the camera from its start (the arm at ``robot.home``, or the free
camera at ``robot.start``) until the item's feature points are seen where they are seen
from the goal pose ``wMc* = wMx · Tz(standoff) · Rx(π) · Rz(yaw)``.

Per sample k = 0, 1, 2, … (k = control steps applied so far):

1. camera pose (forward kinematics of q, or wMc), points in the camera frame, pixels;
2. a point with Z <= 0 fails ``behind_camera``; a pixel outside 0 <= u < width,
   0 <= v < height fails ``left_image``;  (a failing sample is not recorded)
3. arm: a joint outside its URDF limits fails ``joint_limit``;
4. ω_r = sqrt(det(J Jᵀ)), ω_v = sqrt(det(LᵀL)) with L at the current features and depths,
   ω = k_r·ω_r + k_v·ω_v (free camera: ω_r is None, ω = k_v·ω_v); the sample is recorded;
5. arm: ω_r < 1e-9 fails ``singular``;
6. every feature within ``tolerance`` pixels of its goal: converged, iterations = k;
7. k == max_iterations fails ``max_iterations``;
8. v = −λ L⁺ (s − s*) (normalized coordinates, L per ``interaction``); arm:
   q ← q + J_c(q)⁺ v · dt; free camera: wMc ← wMc · exp6(v · dt).

C_r = min ω over the recorded samples; servo(X, t) = weight / C_r, infinite on failure.
A trajectory that cannot start fails with no sample: ``goal_not_visible`` (a goal feature
in the goal camera's focal plane, Z* = 0, has no image) or ``no_start`` (a free camera
without start). A goal outside the image is not checked up front: the loop fails with
``left_image`` when the features get there, as SPEC §3 words it.

``simulate`` runs an arm's trajectories in the compiled kernel (kernel.py, numba) when numba
is installed, each on its own. Otherwise, and for the free camera and for the trajectories
the kernel hands back, it steps many trajectories at once with numpy: projections,
interaction matrices, the arm's kinematics (robot.chain_kinematics, or Pinocchio per
trajectory for a chain it does not model) and pseudo-inverses of all running trajectories
together, with the same arithmetic for each whatever it is batched with. A pseudo-inverse is
taken through the normal equations (one refinement step) when the matrix is well
conditioned, which gives np.linalg.pinv's result to rounding, and through np.linalg.pinv
otherwise.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np
import pinocchio as pin

from ..product.model import Camera, ServoSettings
from ..progress import TaskState
from . import camera as cam
from . import kernel
from .robot import chain_kinematics
from .tasks import ServoTask

FORMAT = "disasm-servo/1"
SINGULAR_THRESHOLD = 1e-9

# failure code -> human description (the message adds the details of the case)
FAILURES = {
    "behind_camera": "a feature point went behind the camera",
    "left_image": "a feature left the image",
    "joint_limit": "a joint left its limits",
    "singular": "the arm reached a singularity (ω_r < 1e-9)",
    "max_iterations": "no convergence within max_iterations control steps",
    "goal_not_visible": "a goal feature has no image (Z* = 0 at the goal pose)",
    "no_start": "the free camera has no start pose",
    "rank_deficient": "the interaction matrix cannot have rank 6 (fewer than 3 feature points)",
    "time_limit": "cut short by the time limit",
    "sample_limit": "cut short: a servo run keeps a bounded number of samples in memory",
}

# The hot path calls numpy's batched LAPACK gufuncs directly: np.linalg.det/inv add checks and
# an error-state switch per call that cost more than the 6×6 factorisations themselves. The
# loop makes its own checks (the conditioning test below, finite values), so nothing is lost.
try:
    from numpy.linalg import _umath_linalg

    def _det(a):
        return _umath_linalg.det(a, signature="d->d")

    def _cholesky(a):
        return _umath_linalg.cholesky_lo(a, signature="d->d")

except (ImportError, AttributeError):  # another numpy layout: the public functions
    _det = np.linalg.det

    def _cholesky(a):
        out = np.full_like(a, np.nan)
        for i in np.ndindex(a.shape[:-2]):
            try:
                out[i] = np.linalg.cholesky(a[i])
            except np.linalg.LinAlgError:
                pass
        return out

# Pseudo-inverses through the normal equations, G = LᵀL (or J Jᵀ) inverted, then one step of
# iterative refinement, match np.linalg.pinv to rounding (~1e-13 relative on the bundled
# products; without the refinement step it would be cond(L)²·eps ≈ 1e-10). They are used when
# tr(G)·tr(G⁻¹) <= _CONDITION_LIMIT: for a symmetric positive definite G this product bounds
# its condition number from above (λmax <= tr G, 1/λmin <= tr G⁻¹) and is at most 36 times
# it. Other matrices (rank deficient, or nearly) go through np.linalg.pinv.
_CONDITION_LIMIT = 1e12


# the samples (rows of pixels, ω, pose, q, velocity: ~300 bytes each) one simulate call keeps;
# trajectories still running when they are used up stop with failure ``sample_limit``
SAMPLE_BUDGET = 1_000_000

# at most this many trajectories are stepped together (see simulate)
_MAX_BATCH = 512

# the compiled kernel runs each trajectory this many steps at a time, in rounds of at most
# _ARENA_ROWS samples in all (see _run_group_kernel)
_KERNEL_CHUNK = 4096
_ARENA_ROWS = 8192


# --------------------------------------------------------------------------------------
# geometry


def interaction_matrix(x, y, Z) -> np.ndarray:
    """The point-feature interaction matrix (SPEC §3), stacked: (…, 2N, 6) for x, y, Z (…, N).

    Row pair of point i:  [-1/Z  0  x/Z  xy  -(1+x²)  y ;  0  -1/Z  y/Z  1+y²  -xy  -x],
    columns vx, vy, vz, wx, wy, wz (camera frame).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    Z = np.asarray(Z, dtype=float)
    iz = 1.0 / Z
    zero = np.zeros_like(x)
    row_x = np.stack([-iz, zero, x * iz, x * y, -(1.0 + x * x), y], axis=-1)
    row_y = np.stack([zero, -iz, y * iz, 1.0 + y * y, -x * y, -x], axis=-1)
    L = np.stack([row_x, row_y], axis=-2)  # (…, N, 2, 6)
    return L.reshape(L.shape[:-3] + (2 * L.shape[-3], 6))


# On the hot path the interaction matrix is a linear map of the monomials of each point:
# with a = [x, y, 1, 1/Z] and w = [x, y, 1], m = w ⊗ a =
#   [xx, xy, x, x/Z,  yx, yy, y, y/Z,  x, y, 1, 1/Z]
# and the point's two rows (flattened, 12 values) are m @ _A_BASIS.
def _a_basis() -> np.ndarray:
    B = np.zeros((12, 12))
    # row x: [-1/Z, 0, x/Z, xy, -(1+x²), y]
    B[11, 0] = -1.0
    B[3, 2] = 1.0
    B[1, 3] = 1.0
    B[10, 4] = -1.0
    B[0, 4] = -1.0
    B[9, 5] = 1.0
    # row y: [0, -1/Z, y/Z, 1+y², -xy, -x]
    B[11, 7] = -1.0
    B[7, 8] = 1.0
    B[10, 9] = 1.0
    B[5, 9] = 1.0
    B[1, 10] = -1.0
    B[8, 11] = -1.0
    return B


_A_BASIS = _a_basis()


def _fast_interaction(xy: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """interaction_matrix for xy (b, N, 2), Z (b, N), computed as on the hot path."""
    b, n = Z.shape
    a = np.concatenate((xy, np.ones((b, n, 1)), 1.0 / Z[..., None]), -1)
    return np.matmul((a[..., :3, None] * a[..., None, :]).reshape(b, n, 12), _A_BASIS).reshape(b, 2 * n, 6)


# --------------------------------------------------------------------------------------
# problem and result


@dataclass
class Trajectory:
    item: str
    tool: str
    converged: bool
    failure: Optional[str]  # a FAILURES code, or None
    failure_message: str
    iterations: int  # control steps applied
    c_r: Optional[float]  # min ω over the samples (None without samples)
    omega: np.ndarray  # (samples,)
    omega_r: Optional[np.ndarray]  # (samples,), None for the free camera
    omega_v: np.ndarray  # (samples,)
    features_px: np.ndarray  # (samples, N, 2)
    desired_px: np.ndarray  # (N, 2)
    q: Optional[np.ndarray]  # (samples, n), None for the free camera
    camera_velocity: np.ndarray  # (steps, 6): vx vy vz wx wy wz, camera frame
    camera_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))  # (samples, 4, 4)
    free_camera: bool = False

    @property
    def samples(self) -> int:
        return int(self.omega.shape[0])


def servo_cost(traj: Optional[Trajectory], settings: ServoSettings) -> float:
    """servo(X, t) for a computed trajectory: weight / C_r, or inf when it failed."""
    if not settings.enabled:
        return 0.0
    if traj is None or not traj.converged or traj.c_r is None or not traj.c_r > 0:
        return math.inf
    return float(settings.weight) / traj.c_r


# --------------------------------------------------------------------------------------
# the loop


def run_servo(task: ServoTask, state: Optional[TaskState] = None,
              deadline: Optional[float] = None) -> Optional[Trajectory]:
    """One trajectory (None only when cancelled)."""
    return simulate([task], state, deadline)[0]


def simulate(tasks: list, state: Optional[TaskState] = None, deadline: Optional[float] = None) -> list:
    """Run every task; trajectories are stepped together, group by group.

    Tasks sharing the robot, camera, settings and number of feature points form a group
    that is vectorised. Returns one Trajectory per task, in order; when ``state`` is
    cancelled the unfinished ones are None. ``deadline`` (a ``time.monotonic()`` instant):
    the trajectories still running then stop, with failure ``time_limit`` and the samples
    they have (those not started get none).
    """
    results = [None] * len(tasks)
    groups = {}
    for i, task in enumerate(tasks):
        groups.setdefault(_group_key(task), []).append(i)
    done = [0]
    total = max(len(tasks), 1)
    budget = [SAMPLE_BUDGET]  # samples the trajectories may still keep
    for group in groups.values():
        first = tasks[group[0]]
        if first.robot is not None and first.robot.chain is not None and kernel.ready():
            # the compiled loop, in rounds over the group's trajectories; those it hands back (an
            # ill-conditioned Gram matrix on the way) go through the numpy loop below
            try:
                out = _run_group_kernel([tasks[i] for i in group], state, done, total, deadline, budget)
            except Exception as exc:  # numba could not compile the kernel here (its errors vary)
                if not isinstance(exc, kernel.compile_errors()):
                    raise
                kernel.disable(str(exc))
                out = [None] * len(group)
            for i, traj in zip(group, out):
                results[i] = traj
            if state is not None and state.cancelled:
                break
            group = [i for i, traj in zip(group, out) if traj is None]
        # a group is stepped in chunks: arrays of a few hundred trajectories stay in the cache
        for c in range(0, len(group), _MAX_BATCH):
            if state is not None and state.cancelled:
                break
            members = group[c : c + _MAX_BATCH]
            out = _run_group([tasks[i] for i in members], state, done, total, deadline, budget)
            for i, traj in zip(members, out):
                results[i] = traj
    return results


def cut_short(trajectories) -> list:
    """The trajectories stopped by a time limit (failure ``time_limit``)."""
    return [t for t in trajectories if t is not None and t.failure == "time_limit"]


def _group_key(task: ServoTask) -> tuple:
    c = task.camera
    s = task.settings
    return (
        id(task.robot) if task.robot is not None else None,
        task.points_w.shape[0],
        (c.fx, c.fy, c.cx, c.cy, c.width, c.height),
        (s.gain, s.dt, s.max_iterations, s.tolerance, s.interaction, s.k_r, s.k_v),
    )


def _apply_pinv_fallback(A: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """np.linalg.pinv(A) @ rhs for a stack A (b, m, n), rhs (b, m)."""
    return np.matmul(np.linalg.pinv(A), rhs[..., None])[..., 0]


def _well_conditioned(G: np.ndarray, Ginv: np.ndarray) -> np.ndarray:
    """Flags (same leading shape as G): the Gram matrices G (…, 6, 6) whose inverses Ginv the
    normal equations may use, see _CONDITION_LIMIT. The inverse of a singular G is NaN or
    huge (of either sign), so such a G is never flagged."""
    p = G.trace(axis1=-2, axis2=-1) * Ginv.trace(axis1=-2, axis2=-1)
    return np.abs(p) <= _CONDITION_LIMIT


def _gram_batch(G: np.ndarray) -> tuple:
    """(sqrt(det G) (…,), G⁻¹ (…, 6, 6), ok (…,)) for symmetric positive semi-definite G.

    Through the Cholesky factor G = C Cᵀ: sqrt(det G) is the product of C's diagonal and
    G⁻¹ = C⁻ᵀ C⁻¹, C⁻¹ by forward substitution vectorised over the stack (one LAPACK
    factorisation per matrix instead of LU, inverse and a second LU for the determinant).
    Where the factorisation fails or G is not well conditioned (ok False), sqrt(det G)
    comes from the LU determinant, sqrt(max(det, 0)), as np.linalg would give it, and the
    caller solves with np.linalg.pinv.
    """
    C = _cholesky(G)  # NaN where G is not (numerically) positive definite
    d = C.diagonal(axis1=-2, axis2=-1)
    root = d.prod(-1)
    n = G.shape[-1]
    X = np.zeros_like(C)  # C⁻¹, row by row
    for i in range(n):
        row = -np.matmul(C[..., i : i + 1, :i], X[..., :i, :])[..., 0, :]
        row[..., i] += 1.0
        X[..., i, :] = row / d[..., i : i + 1]
    Ginv = np.matmul(X.swapaxes(-1, -2), X)
    ok = _well_conditioned(G, Ginv)
    if not ok.all():
        bad = ~ok
        root[bad] = np.sqrt(np.maximum(_det(G[bad]), 0.0))
    return root, Ginv, ok


def _least_squares(L, Lt, e, Minv, ok, all_ok) -> np.ndarray:
    """L⁺ e (b, 6) for tall L (b, 2N, 6): (LᵀL)⁻¹ Lᵀ e refined once, or np.linalg.pinv where not ok."""
    Lp = np.matmul(Minv, Lt)
    e1 = e[..., None]
    x = np.matmul(Lp, e1)
    x += np.matmul(Lp, e1 - np.matmul(L, x))
    x = x[..., 0]
    if not all_ok and not ok.all():
        bad = ~ok
        x[bad] = _apply_pinv_fallback(L[bad], e[bad])
    return x


def _control_batch(L, Lt, e, L_star_pinv, Linv, L_ok, J, Jt, JJt, JJinv, J_ok, lam: float):
    """v = −λ L⁺ e (b, 6) and q̇ = J⁺ v (b, n) (None without J) for b trajectories at once.

    Linv = (LᵀL)⁻¹ and JJinv = (J Jᵀ)⁻¹ come from _gram_batch: the normal equations with one
    refinement step give np.linalg.pinv's result to rounding for the matrices flagged ok,
    np.linalg.pinv solves the others. q̇ = Jᵀ (J Jᵀ)⁻¹ v also for a square J (= J⁻¹ v).
    """
    if L_star_pinv is not None:
        x = np.matmul(L_star_pinv, e[..., None])[..., 0]
    else:
        x = _least_squares(L, Lt, e, Linv, L_ok, L_ok.all())
    v = -lam * x
    if J is None:
        return v, None
    v1 = v[..., None]
    y = np.matmul(JJinv, v1)
    y += np.matmul(JJinv, v1 - np.matmul(JJt, y))
    qdot = np.matmul(Jt, y)[..., 0]
    if not J_ok.all():
        bad = ~J_ok
        qdot[bad] = _apply_pinv_fallback(J[bad], v[bad])
    return v, qdot


def _inverse_poses(T: np.ndarray) -> np.ndarray:
    """Inverses of rigid transforms T (…, 4, 4)."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.matmul(Rt, T[..., :3, 3, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


class _Running:
    """The state of the trajectories still running, one row each (kept together)."""

    FIELDS = ("idx", "P", "P_h", "s_star", "L_star", "L_star_pinv", "q", "C")

    def __init__(self, **values):
        for name in self.FIELDS:
            setattr(self, name, values.get(name))

    def keep(self, mask) -> None:
        for name in self.FIELDS:
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, value[mask])


class _Records:
    """Per-sample (or per-step) rows of several arrays, in preallocated buffers that double
    when full: memory stays proportional to the rows kept, with no per-step objects."""

    def __init__(self, shapes: dict, capacity: int):
        self.n = 0
        self.buf = {name: np.empty((capacity,) + shape) for name, shape in shapes.items()}
        self.idx = np.empty(capacity, dtype=np.intp)

    def add(self, idx: np.ndarray, **values) -> None:
        m = len(idx)
        if self.n + m > len(self.idx):
            cap = max(2 * len(self.idx), self.n + m)
            self.idx = _grown(self.idx, cap)
            self.buf = {name: _grown(a, cap) for name, a in self.buf.items()}
        s = slice(self.n, self.n + m)
        self.idx[s] = idx
        for name, value in values.items():
            self.buf[name][s] = value
        self.n += m

    def by_task(self, B: int) -> tuple:
        """(arrays with the rows of each task together, in step order; row offsets (B+1,))."""
        idx = self.idx[: self.n]
        order = np.argsort(idx, kind="stable")
        cut = np.concatenate(([0], np.cumsum(np.bincount(idx, minlength=B))))
        return {name: a[: self.n][order] for name, a in self.buf.items()}, cut


def _grown(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty((cap,) + a.shape[1:], dtype=a.dtype)
    out[: len(a)] = a
    return out


def _pinocchio_kinematics(robot, data, q: np.ndarray) -> tuple:
    """(wMc (b, 4, 4), J (b, 6, n)) from Pinocchio, one joint vector at a time."""
    b = q.shape[0]
    J = np.empty((b, 6, robot.n))
    wMj = np.empty((b, 4, 4))
    model, fid, oMi = robot.model, robot.camera_frame_id, data.oMi
    for j in range(b):
        pin.computeJointJacobians(model, data, q[j])
        J[j] = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        wMj[j] = oMi[robot.joint_id].homogeneous
    return np.matmul(wMj, robot.jMc), J


def _run_group(tasks: list, state, done: list, total: int, deadline: Optional[float] = None,
               budget: Optional[list] = None) -> list:
    """Step the trajectories of one group (same robot, camera, settings, point count) together."""
    B = len(tasks)
    first = tasks[0]
    camera = first.camera
    settings = first.settings
    robot = first.robot
    arm = robot is not None
    N = first.points_w.shape[0]
    lam = float(settings.gain)
    dt = float(settings.dt)
    tol2 = float(settings.tolerance) ** 2
    max_it = int(settings.max_iterations)
    mode = settings.interaction
    W, H = float(camera.width), float(camera.height)
    f2 = np.array([camera.fx, camera.fy])
    f2sq = f2 * f2

    results = [None] * B
    P = np.stack([t.points_w for t in tasks])  # (B, N, 3)
    goals = np.stack([t.goal for t in tasks])
    pc_star = cam.to_camera_frame(goals, P)
    Z_star = pc_star[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy_star = pc_star[..., :2] / Z_star[..., None]
    uv_star = xy_star * f2 + (camera.cx, camera.cy)

    # trajectories that cannot start (or start after the deadline)
    live = np.ones(B, dtype=bool)
    late = deadline is not None and time.monotonic() >= deadline
    for i, t in enumerate(tasks):
        problem = _start_problem(t, Z_star[i], uv_star[i], camera)
        if problem is None and late:
            problem = ("time_limit", "the time limit was reached before this trajectory started")
        if problem is not None:
            live[i] = False
            results[i] = _empty_trajectory(t, problem[0], problem[1], uv_star[i], arm)
            done[0] += 1
    idx = np.flatnonzero(live)
    b = len(idx)
    L_star = _fast_interaction(xy_star[idx], Z_star[idx]) if mode != "current" else None
    run = _Running(
        idx=idx,
        P=P[idx],
        s_star=xy_star[idx],
        L_star=L_star,
        L_star_pinv=np.linalg.pinv(L_star) if mode == "desired" else None,
    )
    if arm:
        run.q = np.array([np.asarray(tasks[i].start, float) for i in idx]).reshape(b, robot.n)
        data = robot.model.createData()  # our own: a cached robot may serve several threads
        n = robot.n
        square = n == 6
        lower, upper = robot.lower, robot.upper
        chain = robot.chain
    else:  # the free camera is tracked as cMw (world to camera), the points homogeneous
        starts = np.array([np.asarray(tasks[i].start, float) for i in idx]).reshape(b, 4, 4)
        run.C = _inverse_poses(starts)
        run.P_h = np.concatenate((run.P, np.ones((b, N, 1))), -1)

    # The image in normalized coordinates: 0 <= u < W  <=>  lo_x <= x < hi_x (same for v, y).
    # a = [x, y, 1, 1/Z] is unchanged by clipping to [lo4, hi4] (hi4 just below the bounds)
    # when every point is in front of the camera and inside the image; otherwise the slow
    # path redoes the checks in pixels and names the failure.
    lo4 = np.array([-camera.cx / camera.fx, -camera.cy / camera.fy, 0.0, 0.0])
    hi4 = np.nextafter(np.array([(W - camera.cx) / camera.fx, (H - camera.cy) / camera.fy, 2.0, np.inf]), -np.inf)

    # records: one row per sample (pose: wMc for the arm, cMw for the free camera), per step
    shapes = {"xy": (N, 2), "wv": (), "pose": (4, 4)}
    if arm:
        shapes.update(wr=(), q=(n,))
    cap = max(b, 1) * 64
    samples = _Records(shapes, cap)
    steps = _Records({"v": (6,)}, cap)
    ends = {}  # task index -> (failure code or None, message, iterations)

    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        k = 0
        while b:
            if state is not None:
                if state.cancelled:
                    break
                if k % 16 == 0:
                    state.progress(done[0] / total, f"servo step {k}, {b} running")
            over = budget is not None and budget[0] < b
            if over or (deadline is not None and time.monotonic() >= deadline):
                end = _cut_short("sample_limit" if over else "time_limit", k)
                for i in run.idx:
                    ends[i] = end
                done[0] += b
                break
            # 1. camera pose and features a = [x, y, 1, 1/Z]
            pc = np.empty((b, N, 4))
            if arm:
                q = run.q
                if chain is not None:
                    pose, J = chain_kinematics(chain, q)
                else:
                    pose, J = _pinocchio_kinematics(robot, data, q)
                np.matmul(run.P - pose[:, None, :3, 3], pose[:, :3, :3], out=pc[..., :3])
            else:
                pose = run.C  # [X, Y, Z, 1] = cMw · [P, 1], as one product
                np.matmul(run.P_h, pose.transpose(0, 2, 1), out=pc)
            pc[..., 3] = 1.0
            a = pc / pc[..., 2:3]
            # 2-3. failures before the sample (the whole batch is checked first)
            if not (np.minimum(np.maximum(a, lo4), hi4) == a).all() or (
                arm and ((q < lower) | (q > upper)).any()
            ):
                uv = a[..., :2] * f2 + (camera.cx, camera.cy)
                bad = _pre_sample_failures(k, pc[..., 2], uv, W, H, q if arm else None, robot, camera, run.idx, ends)
                if bad.any():
                    keep = ~bad
                    run.keep(keep)
                    pose, a = pose[keep], a[keep]
                    if arm:
                        q, J = run.q, J[keep]
                    done[0] += int(bad.sum())
                    b = len(run.idx)
                    if b == 0:
                        break
            # 4. quality (ω_r, ω_v), recorded
            L = np.matmul((a[..., :3, None] * a[..., None, :]).reshape(b, N, 12), _A_BASIS).reshape(b, 2 * N, 6)
            Lt = L.transpose(0, 2, 1)
            # G[0] = LᵀL; arm: G[1] = J Jᵀ. sqrt(det) and inverses through one Cholesky each.
            G = np.empty((2, b, 6, 6)) if arm else np.empty((1, b, 6, 6))
            np.matmul(Lt, L, out=G[0])
            if arm:
                Jt = J.transpose(0, 2, 1)
                np.matmul(J, Jt, out=G[1])
            roots, Ginv, ok = _gram_batch(G)
            omega_v = roots[0]
            if arm:
                omega_r = roots[1]  # ω_r = sqrt(det(J Jᵀ))
                if square and not ok[1].all():  # = |det J|, which LU gives to rounding near a singularity
                    near = ~ok[1]
                    omega_r[near] = np.abs(_det(J[near]))
                samples.add(run.idx, xy=a[..., :2], wv=omega_v, pose=pose, wr=omega_r, q=q)
            else:
                samples.add(run.idx, xy=a[..., :2], wv=omega_v, pose=pose)
            if budget is not None:
                budget[0] -= b
            # 5-7. stop rules
            e = a[..., :2] - run.s_star  # (b, N, 2) normalized feature error
            err = np.matmul(e * e, f2sq).max(1)  # worst squared pixel error per trajectory
            if k >= max_it or err.min() <= tol2 or (arm and omega_r.min() < SINGULAR_THRESHOLD):
                stop = np.ones(b, dtype=bool) if k >= max_it else err <= tol2
                if arm:
                    stop |= omega_r < SINGULAR_THRESHOLD
                for j in np.flatnonzero(stop):
                    if arm and omega_r[j] < SINGULAR_THRESHOLD:
                        ends[run.idx[j]] = ("singular", f"ω_r = {omega_r[j]:.3g} < 1e-9 at step {k}", k)
                    elif err[j] <= tol2:
                        ends[run.idx[j]] = (None, "", k)
                    else:
                        ends[run.idx[j]] = ("max_iterations", f"not converged after {k} control steps", k)
                keep = ~stop
                run.keep(keep)
                e, L, Lt, G, pose = e[keep], L[keep], Lt[keep], G[:, keep], pose[keep]
                Ginv, ok = Ginv[:, keep], ok[:, keep]
                if arm:
                    q, J, Jt = run.q, J[keep], Jt[keep]
                done[0] += int(stop.sum())
                b = len(run.idx)
                if b == 0:
                    break
            # 8. control: v = -λ L⁺ e, then the arm or the camera moves
            e = e.reshape(b, 2 * N)
            if mode == "mean":  # (ω_v was taken from the current L above)
                L = 0.5 * (L + run.L_star)
                Lt = L.transpose(0, 2, 1)
            if mode == "mean":
                _, Linv, L_ok = _gram_batch(np.matmul(Lt, L))
            elif mode == "current":
                Linv, L_ok = Ginv[0], ok[0]
            else:
                Linv = L_ok = None
            if arm:
                v, qdot = _control_batch(L, Lt, e, run.L_star_pinv, Linv, L_ok, J, Jt, G[1], Ginv[1], ok[1], lam)
            else:
                v, qdot = _control_batch(L, Lt, e, run.L_star_pinv, Linv, L_ok, None, None, None, None, None, lam)
            steps.add(run.idx, v=v)
            if arm:
                run.q = q + qdot * dt
            else:
                # wMc ← wMc · exp(v dt)  <=>  cMw ← exp(-v dt) · cMw
                run.C = np.stack([pin.exp6(-dt * v[j]).homogeneous @ pose[j] for j in range(b)])
            k += 1

    if state is not None:
        state.progress(done[0] / total, "servo")
    return _assemble(tasks, results, ends, robot, N, settings, camera, uv_star, samples, steps)


def _run_group_kernel(tasks: list, state, done: list, total: int, deadline: Optional[float],
                      budget: list) -> list:
    """The trajectories of one arm group through the compiled kernel (kernel.py); None for
    those it hands back to the numpy loop, and, when ``state`` is cancelled, for the rest.

    The kernel steps them in rounds: each round gives every trajectory still running up to
    _KERNEL_CHUNK steps, one after another, into one arena of at most _ARENA_ROWS rows
    (their samples are views of it), so a deadline or a cancel is seen within a round and a
    slow trajectory does not starve the others of the time there is."""
    first = tasks[0]
    camera, settings, robot = first.camera, first.settings, first.robot
    B = len(tasks)
    N = first.points_w.shape[0]
    f2 = np.array([camera.fx, camera.fy])
    mode = settings.interaction
    k_r, k_v = float(settings.k_r), float(settings.k_v)
    chunk = min(int(settings.max_iterations) + 1, _KERNEL_CHUNK)

    def stopped():
        return (state is not None and state.cancelled) or (deadline is not None and time.monotonic() >= deadline)

    results = [None] * B
    P = np.stack([t.points_w for t in tasks])  # (B, N, 3)
    pc_star = cam.to_camera_frame(np.stack([t.goal for t in tasks]), P)
    Z_star = pc_star[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy_star = pc_star[..., :2] / Z_star[..., None]
    uv_star = xy_star * f2 + (camera.cx, camera.cy)
    L_star = _fast_interaction(xy_star, Z_star) if mode != "current" else None
    L_star_pinv = np.linalg.pinv(L_star) if mode == "desired" else None
    order = []
    for i, task in enumerate(tasks):
        problem = _start_problem(task, Z_star[i], uv_star[i], camera)
        if problem is not None:
            results[i] = _empty_trajectory(task, problem[0], problem[1], uv_star[i], True)
            done[0] += 1
        else:
            order.append(i)
    q0 = np.stack([t.start if t.start is not None else robot.home for t in tasks]).astype(float)
    batch = kernel.Batch(q0, P, xy_star, L_star, L_star_pinv, kernel.MODES[mode], settings, camera, robot.chain,
                         robot.lower, robot.upper, _CONDITION_LIMIT)
    parts = [[] for _ in range(B)]  # per trajectory: (arena, first row, samples, steps) of each round
    order = np.array(order, dtype=np.int64)
    over = False
    while order.size and not stopped():
        over = budget[0] < chunk
        if over:
            break
        need = int(np.minimum(chunk, int(settings.max_iterations) + 1 - batch.k[order]).sum())
        rows = min(_ARENA_ROWS, budget[0], need)
        arena = kernel.Arena(N, robot.n, rows)
        k_before = batch.k[order].copy()
        count = batch.step(order, chunk, arena)
        stepped = order[:count]
        used = int(batch.samples[stepped].sum())
        budget[0] -= used
        if used < rows // 2:  # most of the arena unused (a few short trajectories): keep what is used
            arena = arena.trimmed(used)
        status = batch.status[stepped]
        steps = batch.k[stepped] - k_before[:count]
        running = []
        for j, st, first_row, n_samples, n_steps in zip(stepped.tolist(), status.tolist(),
                                                        batch.first[stepped].tolist(),
                                                        batch.samples[stepped].tolist(), steps.tolist()):
            if st == kernel.FALLBACK:  # stays None: the numpy loop runs it
                parts[j] = []
                continue
            parts[j].append((arena, first_row, n_samples, n_steps))
            if st == kernel.RUNNING:
                running.append(j)
            else:
                code = kernel.CODES[st]
                msg = _kernel_message(code, int(batch.k[j]), batch.info[j], robot, camera)
                results[j] = _kernel_trajectory(tasks[j], parts[j], int(batch.k[j]), code, msg, uv_star[j], k_r, k_v)
                done[0] += 1
        # those not reached this round go first in the next, then those still running
        order = np.concatenate([order[count:], np.array(running, dtype=np.int64)])
        if state is not None:
            state.progress(done[0] / total, f"servo: {order.size} trajectories running")
    if state is None or not state.cancelled:
        for j in order.tolist():  # cut short by the deadline or the sample budget
            code, msg, _ = _cut_short("sample_limit" if over else "time_limit", int(batch.k[j]))
            results[j] = _kernel_trajectory(tasks[j], parts[j], int(batch.k[j]), code, msg, uv_star[j], k_r, k_v)
            done[0] += 1
    if state is not None:
        state.progress(done[0] / total, "servo")
    return results


def _cut_short(code: str, k: int) -> tuple:
    """The end (code, message, iterations) of a trajectory stopped by the deadline or the budget."""
    if code == "time_limit":
        return code, f"cut short by the time limit after {k} control steps", k
    return code, f"{SAMPLE_BUDGET:,} samples kept in all, used up after {k} control steps", k


def _kernel_rows(parts) -> tuple:
    """(uv, wv, wr, pose, q, v) of a trajectory's rounds: views of its arena when it ran in one."""
    views = [(a.uv[f:f + n], a.wv[f:f + n], a.wr[f:f + n], a.pose[f:f + n], a.q[f:f + n], a.v[f:f + s])
             for a, f, n, s in parts]
    if len(views) == 1:
        return views[0]
    return tuple(np.concatenate(z) for z in zip(*views))


def _kernel_trajectory(task, parts, k: int, code, msg, uv_star, k_r: float, k_v: float) -> Trajectory:
    if not parts:
        return _empty_trajectory(task, code, msg, uv_star, True)
    uv, wv, wr, pose, qs, v = _kernel_rows(parts)
    omega = k_r * wr + k_v * wv
    return Trajectory(
        item=task.item,
        tool=task.tool,
        converged=code is None,
        failure=code,
        failure_message=f"{FAILURES[code]}: {msg}" if code else "",
        iterations=k,
        c_r=float(omega.min()) if omega.size else None,
        omega=omega,
        omega_r=wr,
        omega_v=wv,
        features_px=uv,
        desired_px=uv_star,
        q=qs,
        camera_velocity=v,
        camera_poses=pose,
        free_camera=False,
    )


def _kernel_message(code, k, info, robot, camera) -> str:
    """The details of a failure the kernel reported, worded as the numpy loop words them."""
    if code == "behind_camera":
        return f"feature {int(info[0])} at Z = {info[1]:.4g} m at step {k}"
    if code == "left_image":
        return (f"feature {int(info[0])} at ({info[1]:.1f}, {info[2]:.1f}) px is outside the "
                f"{camera.width}×{camera.height} image at step {k}")
    if code == "joint_limit":
        a = int(info[0])
        return (f"joint {robot.joint_names[a]} at {info[1]:.4f} rad is outside "
                f"[{robot.lower[a]:.4f}, {robot.upper[a]:.4f}] at step {k}")
    if code == "singular":
        return f"ω_r = {info[1]:.3g} < 1e-9 at step {k}"
    if code == "max_iterations":
        return f"not converged after {k} control steps"
    return ""


def _start_problem(task: ServoTask, Z_star, uv_star, camera: Camera):
    """(code, message) when a trajectory cannot start, else None.

    SPEC §3 does not stop a trajectory for where its goal is: goal features outside the image
    (or behind the goal camera) still run, and the loop fails as the features go there
    (``left_image``...). Only a goal feature with no image at all (Z* = 0) cannot start, nor
    can fewer than 3 feature points: their 2N×6 interaction matrix has rank 2N < 6 at every
    pose, ω_v = 0 all along and L⁺ leaves camera motions unobserved."""
    n = task.points_w.shape[0]
    if n < 3:
        return "rank_deficient", (f"{n} feature point{'s' if n != 1 else ''} give a {2 * n}×6 L, of rank at most "
                                  f"{2 * n} < 6 (at least 3 points are needed)")
    if not np.isfinite(uv_star).all():
        j = int(np.argmin(np.all(np.isfinite(uv_star), axis=-1)))
        return "goal_not_visible", f"feature {j} lies in the focal plane of the goal camera (Z* = 0)"
    if task.start is None:
        return "no_start", FAILURES["no_start"]
    return None


def _pre_sample_failures(k, Z, uv, W, H, q, robot, camera, idx, ends) -> np.ndarray:
    """Flag (and describe in ``ends``) the trajectories failing before their sample k."""
    behind = (Z <= 0).any(1)
    off = (uv[..., 0] < 0) | (uv[..., 0] >= W) | (uv[..., 1] < 0) | (uv[..., 1] >= H) | ~np.isfinite(uv).all(-1)
    outside = off.any(1)
    if q is not None:
        joints = (q < robot.lower) | (q > robot.upper)
        limits = joints.any(1)
    else:
        limits = np.zeros(len(idx), dtype=bool)
    bad = behind | outside | limits
    for j in np.flatnonzero(bad):
        if behind[j]:
            p = int(np.argmax(Z[j] <= 0))
            ends[idx[j]] = ("behind_camera", f"feature {p} at Z = {Z[j, p]:.4g} m at step {k}", k)
        elif outside[j]:
            p = int(np.argmax(off[j]))
            ends[idx[j]] = (
                "left_image",
                f"feature {p} at ({uv[j, p, 0]:.1f}, {uv[j, p, 1]:.1f}) px is outside the "
                f"{camera.width}×{camera.height} image at step {k}",
                k,
            )
        else:
            a = int(np.argmax(joints[j]))
            ends[idx[j]] = (
                "joint_limit",
                f"joint {robot.joint_names[a]} at {q[j, a]:.4f} rad is outside "
                f"[{robot.lower[a]:.4f}, {robot.upper[a]:.4f}] at step {k}",
                k,
            )
    return bad


def _assemble(tasks, results, ends, robot, N, settings, camera, uv_star, samples, steps) -> list:
    """Per-trajectory results from the per-sample and per-step records."""
    arm = robot is not None
    k_r, k_v = float(settings.k_r), float(settings.k_v)
    B = len(tasks)
    rec, cut = samples.by_task(B)
    vel, cut_v = steps.by_task(B)
    uv_all = rec["xy"] * (camera.fx, camera.fy) + (camera.cx, camera.cy)
    T_all = rec["pose"] if arm else _inverse_poses(rec["pose"])
    for i, task in enumerate(tasks):
        if results[i] is not None or i not in ends:
            continue  # could not start, or cancelled
        code, msg, iterations = ends[i]
        s = slice(cut[i], cut[i + 1])
        wv = rec["wv"][s]
        wr = rec["wr"][s] if arm else None
        omega = k_r * wr + k_v * wv if arm else k_v * wv
        results[i] = Trajectory(
            item=task.item,
            tool=task.tool,
            converged=code is None,
            failure=code,
            failure_message=f"{FAILURES[code]}: {msg}" if code else "",
            iterations=int(iterations),
            c_r=float(omega.min()) if omega.size else None,
            omega=omega,
            omega_r=wr,
            omega_v=wv,
            features_px=uv_all[s],
            desired_px=uv_star[i],
            q=rec["q"][s] if arm else None,
            camera_velocity=vel["v"][cut_v[i] : cut_v[i + 1]],
            camera_poses=T_all[s],
            free_camera=not arm,
        )
    return results


def _empty_trajectory(task: ServoTask, code: str, msg: str, desired_px, arm: bool) -> Trajectory:
    N = task.points_w.shape[0]
    return Trajectory(
        item=task.item,
        tool=task.tool,
        converged=False,
        failure=code,
        failure_message=f"{FAILURES[code]}: {msg}" if msg != FAILURES[code] else msg,
        iterations=0,
        c_r=None,
        omega=np.zeros(0),
        omega_r=np.zeros(0) if arm else None,
        omega_v=np.zeros(0),
        features_px=np.zeros((0, N, 2)),
        desired_px=np.asarray(desired_px, dtype=float),
        q=np.zeros((0, task.robot.n)) if arm else None,
        camera_velocity=np.zeros((0, 6)),
        camera_poses=np.zeros((0, 4, 4)),
        free_camera=not arm,
    )



def relabel(traj: Trajectory, item: str, tool: str) -> Trajectory:
    """The same trajectory under another item/tool name (cache hits)."""
    return replace(traj, item=item, tool=tool)


# --------------------------------------------------------------------------------------
# JSON


def _num(x):
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def trajectory_to_json(traj: Trajectory, cost: Optional[float] = None) -> dict:
    """The ``disasm-servo/1`` document of SPEC §5."""
    doc = {
        "format": FORMAT,
        "item": traj.item,
        "tool": traj.tool,
        "converged": bool(traj.converged),
        "failure": traj.failure,
        "failure_message": traj.failure_message or None,
        "iterations": int(traj.iterations),
        "c_r": _num(traj.c_r),
        "servo_cost": _num(cost) if cost is not None else None,
        "omega": [float(w) for w in traj.omega],
        "omega_r": None if traj.omega_r is None else [float(w) for w in traj.omega_r],
        "omega_v": [float(w) for w in traj.omega_v],
        "features_px": np.asarray(traj.features_px, dtype=float).tolist(),
        "desired_px": np.asarray(traj.desired_px, dtype=float).tolist(),
        "camera_velocity": np.asarray(traj.camera_velocity, dtype=float).tolist(),
    }
    if traj.q is not None:
        doc["q"] = np.asarray(traj.q, dtype=float).tolist()
    return doc


def summary_text(traj: Trajectory, cost: Optional[float] = None) -> str:
    """A short human summary of one trajectory."""
    head = f"servo {traj.item} with {traj.tool}: "
    if traj.converged:
        head += f"converged in {traj.iterations} steps"
    else:
        head += f"FAILED ({traj.failure}) after {traj.iterations} steps — {traj.failure_message}"
    lines = [head]
    if traj.c_r is not None:
        lines.append(f"  C_r = min ω = {traj.c_r:.6g}")
    if traj.samples:
        lines.append(
            f"  ω_v: {traj.omega_v.min():.4g} .. {traj.omega_v.max():.4g}"
            + (f", ω_r: {traj.omega_r.min():.4g} .. {traj.omega_r.max():.4g}" if traj.omega_r is not None else "")
        )
        err = np.sqrt(((traj.features_px[-1] - traj.desired_px) ** 2).sum(-1)).max()
        lines.append(f"  final feature error {err:.3f} px over {traj.features_px.shape[1]} points")
    if cost is not None:
        lines.append(f"  servo cost {cost:.6g}" if math.isfinite(cost) else "  servo cost inf (tool unusable)")
    return "\n".join(lines)
