"""Real-time iteration back end: one convex QP per program per cycle (``solver="rti"``).

Each program of the method (the same NLPs as :mod:`mobo.backends.ipopt`) is
linearised at the warm start (the best coarse-grid candidate, or the previous
program's result in a sequence) and ONE quadratic program is solved for the step
``dx`` (docs/solvers.md, section "rti"):

    min  1/2 dx' H dx + grad_f' dx + rho s
    s.t. lbg - s <= g0 + J dx <= ubg + s,   s >= 0,
         lbx - x0 <= dx <= ubx - x0        (v, omega inside ``Problem.search_box()``)

- ``grad_f``, ``g0`` and ``J`` are the objective gradient, constraint values and
  Jacobian at ``x0`` from one CasADi function per program and per number of point
  slots, built once per configuration (SX, module-level cache, like
  :func:`mobo.backends.ipopt.build`) and evaluated into preallocated buffers;
- ``H`` is the Hessian of the objective (``hessian="objective"``, default) or of the
  Lagrangian with the previous cycle's QP multipliers (``hessian="lagrangian"``),
  made positive definite: the (v, omega, free) block, scaled by the trust box, is
  eigen-decomposed and its eigenvalues clipped below ``margin``; the other
  variables get ``margin`` on the diagonal (they enter every program linearly);
- ``s`` is one elastic slack (an l-infinity penalty ``rho``), so the QP is always
  feasible even where the linearised clearance constraints are not;
- the QP goes to ``qp_solver`` (default ``"osqp"``; any of
  ``qpsolvers.available_solvers``: ``"daqp"``, ``"clarabel"``, ``"proxqp"``,
  ``"piqp"``, ...). ``"osqp"`` keeps one OSQP workspace per program (the sparsity
  of H and J is fixed at build time) and only updates its numbers and warm-starts
  it from the previous cycle's primal and dual solution; the other solvers are
  called through :func:`qpsolvers.solve_problem` (``initvals`` warm start where
  the solver uses it).

The step is one Newton-type iteration, not a converged solution: the controller
scores it with the exact behaviours, keeps the better of it and the warm start and
polishes it (``Controller.step``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from mobo.backends.base import BACKENDS, Backend, BackendConfig, BackendResult, Problem
from mobo.backends.ipopt import (
    parameter_layout,
    point_slots,
    relevant_points,
    shared_parameters,
)
from mobo.exceptions import ConfigError
from mobo.geometry import surrogate_point_distance
from mobo.methods.base import NLPResult
from mobo.situation import Candidates, SymbolicCandidate

DEFAULT_RTI_OPTIONS: dict[str, Any] = {
    "qp_solver": "osqp",
    "hessian": "objective",
    "margin": 1e-5,
    "rho": 1e3,
    "qp_options": {},
}

#: OSQP settings of the persistent workspace (tight enough that polishing finds the active set).
OSQP_SETTINGS: dict[str, Any] = {
    "verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "polishing": True, "max_iter": 4000,
    "warm_starting": True, "adaptive_rho": True,
}


@dataclass
class SymProgram:
    """One program written out symbolically (the NLP of :func:`mobo.backends.ipopt.build`)."""

    x: Any
    p: Any
    f: Any
    g: Any
    b: Any
    lbg: np.ndarray
    ubg: np.ndarray
    lbx_extra: np.ndarray
    ubx_extra: np.ndarray
    x0_extra: Any
    n_extra_p: int


def symbolic_programs(config: BackendConfig, slots: int) -> dict[str, SymProgram]:
    """The method's programs over the shared (v, omega, free) variables, for ``slots`` points.

    The same construction as :func:`mobo.backends.ipopt.build` (shared
    variables, per-point surrogate epigraph rows, admissibility row, the
    method's extra variables and rows), without creating an ``nlpsol``.
    """
    spec, L, P = config.spec, config.sensing_range, slots
    v, w, z = ca.SX.sym("v"), ca.SX.sym("omega"), ca.SX.sym("free")
    params: dict[str, Any] = {}
    pieces = []
    for name, size in parameter_layout(config, P):
        s = ca.SX.sym(name, size)
        params[name] = s if size > 1 or name == "points" else s[0]
        pieces.append(s)
    p_shared = ca.vertcat(*pieces)
    pts = params["points"]
    g_shared = [2.0 * spec.a_brake * L * z - v * v]
    if P:
        g_shared.insert(0, surrogate_point_distance(v, w, pts[:P], pts[P:], spec.radius, L) / L - z)
    sym = SymbolicCandidate(v, w, z, params, spec, L)
    b = [beh.expression(sym) for beh in config.behaviours]
    out = {}
    for name, prog in config.method.programs(b, sym).items():
        xe = prog.x if prog.x is not None else ca.SX(0, 1)
        pe = prog.p if prog.p is not None else ca.SX(0, 1)
        g = ca.vertcat(*g_shared, *prog.g) if prog.g else ca.vertcat(*g_shared)
        out[name] = SymProgram(
            ca.vertcat(v, w, z, xe), ca.vertcat(p_shared, pe), prog.f, g, ca.vertcat(*b),
            np.concatenate([np.zeros(P), [0.0], np.asarray(prog.lbg, float)]),
            np.concatenate([np.full(P, np.inf), [np.inf], np.asarray(prog.ubg, float)]),
            np.asarray(prog.lbx, float), np.asarray(prog.ubx, float), prog.x0, pe.numel())
    return out


@dataclass
class _QPData:
    """Built functions and fixed QP structure of one program."""

    fun: Any  # (x, p, lam) -> (grad_f, H, g, J), dense
    post: Any  # (x, p) -> (f, b)
    nx: int
    ng: int
    lbg: np.ndarray
    ubg: np.ndarray
    lbx_extra: np.ndarray
    ubx_extra: np.ndarray
    x0_extra: Any
    n_extra_p: int
    rows_lo: np.ndarray  # constraint rows with a finite lower bound
    rows_hi: np.ndarray  # constraint rows with a finite upper bound
    pattern_j: np.ndarray  # structural nonzeros of J (ng, nx), bool
    pattern_h: np.ndarray  # structural nonzeros of H (nx, nx), bool


_CACHE: dict[Any, dict[str, _QPData]] = {}


def build_qp(config: BackendConfig, slots: int, hessian: str,
             compile_fn: Any = None) -> dict[str, _QPData]:
    """Build (or fetch from the cache) the QP-data functions of every program.

    Args:
        config: the back-end configuration.
        slots: number of point slots.
        hessian: ``"objective"`` or ``"lagrangian"``.
        compile_fn: optional ``(name, casadi.Function) -> casadi.Function`` that
            replaces a function by a compiled one (the ``compiled`` back end).
    """
    key = (config.method.key(), config.spec, config.sensing_range, slots, hessian,
           compile_fn is not None)
    if key in _CACHE:
        return _CACHE[key]
    out = {}
    for name, sp in symbolic_programs(config, slots).items():
        nx, ng = sp.x.numel(), sp.g.numel()
        lam = ca.SX.sym("lam", ng)
        lag = sp.f + ca.dot(lam, sp.g) if hessian == "lagrangian" else sp.f
        hess = ca.hessian(lag, sp.x)[0]
        jac = ca.jacobian(sp.g, sp.x)
        grad = ca.gradient(sp.f, sp.x)
        tag = f"{config.method.name}_{name}_{slots}"
        fun = ca.Function(f"rti_qp_{tag}", [sp.x, sp.p, lam],
                          [ca.densify(grad), ca.densify(hess), ca.densify(sp.g), ca.densify(jac)],
                          ["x", "p", "lam"], ["grad", "H", "g", "J"])
        post = ca.Function(f"rti_post_{tag}", [sp.x, sp.p], [sp.f, sp.b], ["x", "p"], ["f", "b"])
        if compile_fn is not None:
            fun, post = compile_fn(fun), compile_fn(post)
        pj = np.zeros((ng, nx), bool)
        r, c = jac.sparsity().get_triplet()
        pj[r, c] = True
        ph = np.zeros((nx, nx), bool)
        r, c = hess.sparsity().get_triplet()
        ph[r, c] = True
        out[name] = _QPData(fun, post, nx, ng, sp.lbg, sp.ubg, sp.lbx_extra, sp.ubx_extra,
                            sp.x0_extra, sp.n_extra_p,
                            np.flatnonzero(np.isfinite(sp.lbg)), np.flatnonzero(np.isfinite(sp.ubg)),
                            pj, ph)
    _CACHE[key] = out
    return out


def convexify(H: np.ndarray, scale: np.ndarray, margin: float) -> np.ndarray:
    """Positive-definite version of H: eigenvalue clipping on the scaled (v, omega, free) block.

    Args:
        H: symmetric Hessian (nx, nx).
        scale: variable scales (nx,) (the trust-box widths of v and omega, 1 otherwise).
        margin: smallest eigenvalue in scaled variables.

    Returns:
        The convexified Hessian; rows/columns beyond the block are decoupled from it
        and get ``margin`` (scaled) on the diagonal.
    """
    n = H.shape[0]
    k = min(3, n)
    Hs = H * scale[:, None] * scale[None, :]
    out = np.zeros_like(H)
    blk = 0.5 * (Hs[:k, :k] + Hs[:k, :k].T)
    lam, vec = np.linalg.eigh(blk)
    out[:k, :k] = (vec * np.maximum(lam, margin)) @ vec.T
    if n > k:
        rest = np.diag(Hs)[k:]
        out[k:, k:] = np.diag(np.maximum(rest, margin))
    return out / scale[:, None] / scale[None, :]


class RTIBackend(Backend):
    """One linearisation and one convex QP per program per cycle (a real-time iteration).

    Options (``solver_options``): ``qp_solver`` (``"osqp"`` default, or any
    installed qpsolvers solver), ``hessian`` (``"objective"`` | ``"lagrangian"``),
    ``margin`` (smallest scaled eigenvalue, 1e-5), ``rho`` (elastic penalty, 1e3),
    ``qp_options`` (keyword arguments passed through to the QP solver).

    Raises:
        ConfigError: an unknown option value.
        MissingDependency: (at registration) qpsolvers / osqp missing.
    """

    name = "rti"
    compile_fn: Any = None

    def __init__(self, config: BackendConfig) -> None:
        super().__init__(config)
        import qpsolvers

        opts = dict(DEFAULT_RTI_OPTIONS)
        unknown = set(config.options) - set(opts)
        if unknown:
            raise ConfigError("solver_options", f"unknown rti option(s) {sorted(unknown)}; "
                              f"known: {sorted(opts)}")
        opts.update(config.options)
        self.options = opts
        qp = str(opts["qp_solver"])
        if qp not in qpsolvers.available_solvers:
            raise ConfigError("qp_solver", f"{qp!r} is not an installed qpsolvers solver; "
                              f"available: {sorted(qpsolvers.available_solvers)}")
        if opts["hessian"] not in ("objective", "lagrangian"):
            raise ConfigError("hessian", f"must be 'objective' or 'lagrangian', got "
                              f"{opts['hessian']!r}")
        self.qp_solver = qp
        self.sparse = qp in qpsolvers.sparse_solvers and qp not in qpsolvers.dense_solvers
        self.margin = float(opts["margin"])
        self.rho = float(opts["rho"])
        self.slots = point_slots(config.max_points)
        self.variants = {n: build_qp(config, n, opts["hessian"], self.compile_fn)
                         for n in self.slots}
        self._warm: dict[tuple[Any, ...], Any] = {}
        self._ws: dict[tuple[int, str], Any] = {}  # persistent OSQP workspaces

    def reset(self) -> None:
        """Forget QP warm starts and multipliers."""
        self._warm.clear()

    # ------------------------------------------------------------------------------------------
    def _qp(self, key: tuple[int, str], qd: _QPData, Hc: np.ndarray, grad: np.ndarray,
            g0: np.ndarray, J: np.ndarray, lo: np.ndarray, hi: np.ndarray
            ) -> tuple[np.ndarray | None, np.ndarray | None, str]:
        """Solve the elastic QP; returns (dx and slack, multipliers of g (ng,), status)."""
        nx = qd.nx
        rl, rh = qd.rows_lo, qd.rows_hi
        # rows: -(J dx) - s <= g0 - lbg (lower), J dx - s <= ubg - g0 (upper)
        Gm = np.zeros((rl.size + rh.size, nx + 1))
        Gm[: rl.size, :nx] = -J[rl]
        Gm[rl.size:, :nx] = J[rh]
        Gm[:, nx] = -1.0
        h = np.concatenate([g0[rl] - qd.lbg[rl], qd.ubg[rh] - g0[rh]])
        Pm = np.zeros((nx + 1, nx + 1))
        Pm[:nx, :nx] = Hc
        Pm[nx, nx] = self.margin
        q = np.concatenate([grad, [self.rho]])
        lb = np.concatenate([lo, [0.0]])
        ub = np.concatenate([hi, [np.inf]])
        s0 = max(0.0, float(np.max(-h))) if h.size else 0.0
        if self.qp_solver == "osqp":
            return self._osqp(key, qd, Pm, q, Gm, h, lb, ub, s0)
        import qpsolvers

        x0 = np.zeros(nx + 1)
        x0[nx] = s0
        if self.sparse:
            import scipy.sparse as sp

            P_, G_ = sp.csc_matrix(Pm), sp.csc_matrix(Gm)
        else:
            P_, G_ = Pm, Gm
        try:
            sol = qpsolvers.solve_problem(qpsolvers.Problem(P_, q, G_, h, lb=lb, ub=ub),
                                          solver=self.qp_solver, initvals=x0,
                                          **self.options["qp_options"])
        except Exception as e:  # noqa: BLE001 - a QP solver error is a failed cycle
            return None, None, f"qp error: {type(e).__name__}: {e}"
        if not sol.found or sol.x is None or not np.isfinite(sol.x).all():
            return None, None, "qp not solved"
        lam = np.zeros(qd.ng)
        if sol.z is not None:
            lam[rl] -= sol.z[: rl.size]
            lam[rh] += sol.z[rl.size:]
        return np.asarray(sol.x, float), lam, "qp solved"

    def _osqp(self, key: tuple[int, str], qd: _QPData, Pm: np.ndarray, q: np.ndarray,
              Gm: np.ndarray, h: np.ndarray, lb: np.ndarray, ub: np.ndarray, s0: float
              ) -> tuple[np.ndarray | None, np.ndarray | None, str]:
        """OSQP with a persistent workspace per program (fixed sparsity), warm-started."""
        import osqp
        import scipy.sparse as sp

        nx = qd.nx
        n = nx + 1
        m = Gm.shape[0]
        st = self._ws.get(key)
        # constraint matrix [G; I] with l <= A x <= u (G rows: -inf <= G x <= h)
        A = np.vstack([Gm, np.eye(n)])
        lo = np.concatenate([np.full(m, -np.inf), lb])
        up = np.concatenate([h, ub])
        if st is None:
            rl, rh = qd.rows_lo, qd.rows_hi
            patG = np.zeros((m, n), bool)
            patG[: rl.size, :nx] = qd.pattern_j[rl]
            patG[rl.size:, :nx] = qd.pattern_j[rh]
            patG[:, nx] = True
            patA = np.vstack([patG, np.eye(n, dtype=bool)])
            patP = np.zeros((n, n), bool)
            blk = min(3, nx)
            patP[:blk, :blk] = True
            patP[np.arange(n), np.arange(n)] = True
            patP[:nx, :nx] |= qd.pattern_h
            patP = np.triu(patP | patP.T)
            Ai = sp.csc_matrix(patA.astype(float))
            Pi = sp.csc_matrix(patP.astype(float))
            Ai.sort_indices()
            Pi.sort_indices()
            a_rows, a_cols = _csc_coords(Ai)
            p_rows, p_cols = _csc_coords(Pi)
            Ai.data = A[a_rows, a_cols]
            Pi.data = Pm[p_rows, p_cols]
            solver = osqp.OSQP()
            settings = {**OSQP_SETTINGS, **self.options["qp_options"]}
            solver.setup(Pi, q, Ai, lo, up, **settings)
            st = {"solver": solver, "a": (a_rows, a_cols), "p": (p_rows, p_cols)}
            self._ws[key] = st
        else:
            solver = st["solver"]
            a_rows, a_cols = st["a"]
            p_rows, p_cols = st["p"]
            solver.update(q=q, l=lo, u=up, Px=Pm[p_rows, p_cols], Ax=A[a_rows, a_cols])
        warm = self._warm.get(key)
        x0 = np.zeros(n)
        x0[nx] = s0
        y0 = warm[1] if warm is not None and warm[1].shape[0] == m + n else np.zeros(m + n)
        solver.warm_start(x=x0, y=y0)
        res = solver.solve()
        ok = res.info.status_val in (1, 2)  # solved, solved inaccurate
        x = np.asarray(res.x, float)
        if not ok or not np.isfinite(x).all():
            return None, None, f"qp {res.info.status}"
        y = np.asarray(res.y, float)
        self._warm[key] = (x, y)
        rl, rh = qd.rows_lo, qd.rows_hi
        lam = np.zeros(qd.ng)
        lam[rl] -= y[: rl.size]
        lam[rh] += y[rl.size: m]
        return x, lam, f"qp {res.info.status}"

    def solve(self, problem: Problem) -> BackendResult:
        """Linearise each program of the method's sequence at its warm start; one QP each."""
        t0 = time.perf_counter()
        s, box = problem.situation, problem.search_box()
        cfg = self.config
        pts = relevant_points(s, problem.window, cfg.max_points)
        P = next(n for n in self.slots if n >= pts.shape[0])
        built = self.variants[P]
        p_shared = shared_parameters(cfg, s, pts, P)
        L = cfg.sensing_range
        state = {"iters": 0, "status": [], "slack": 0.0}
        dv = max(box.v_hi - box.v_lo, 1e-9)
        dw = max(box.w_hi - box.w_lo, 1e-9)

        def run(name: str, warm: tuple[float, float], p_extra: np.ndarray | None) -> NLPResult:
            qd = built[name]
            v0, w0 = box.clip(*warm)
            c = Candidates([v0], [w0], s)
            free0 = float(min(c.distance[0], L) / L)
            s0 = np.array([beh.evaluate(c)[0] for beh in cfg.behaviours])
            xe0 = np.asarray(qd.x0_extra(s0), float) if qd.x0_extra is not None else \
                np.zeros(qd.nx - 3)
            x0 = np.concatenate([[v0, w0, free0], xe0])
            p = p_shared if p_extra is None else np.concatenate([p_shared, p_extra])
            key = (P, name)
            warm_st = self._warm.get(("lam",) + key)
            lam0 = warm_st if warm_st is not None else np.zeros(qd.ng)
            grad, H, g0, J = (np.asarray(a, float) for a in qd.fun(x0, p, lam0))
            grad, g0 = grad.reshape(-1), g0.reshape(-1)
            lbx = np.concatenate([[box.v_lo, box.w_lo, 0.0], qd.lbx_extra])
            ubx = np.concatenate([[box.v_hi, box.w_hi, 1.0], qd.ubx_extra])
            scale = np.ones(qd.nx)
            scale[0], scale[1] = dv, dw
            Hc = convexify(H, scale, self.margin)
            sol, lam, status = self._qp(key, qd, Hc, grad, g0, J, lbx - x0, ubx - x0)
            state["iters"] += 1
            state["status"].append(f"{name}: {status}")
            if sol is None:
                return NLPResult(v0, w0, float("nan"), False, s0, state["iters"],
                                 status=f"{name}: {status}", converged=False)
            x = np.clip(x0 + sol[: qd.nx], lbx, ubx)
            slack = float(sol[qd.nx])
            state["slack"] = max(state["slack"], slack)
            if lam is not None:
                self._warm[("lam",) + key] = lam
            f, b = qd.post(x, p)
            bv = np.asarray(b, float).reshape(-1)
            ok = bool(np.isfinite(x).all() and np.isfinite(bv).all())
            extra = lam[P + 1:] if lam is not None else None
            return NLPResult(float(x[0]), float(x[1]), float(f), ok, bv, state["iters"], extra,
                             x[3:], f"{name}: {status}", slack <= 1e-6)

        try:
            res = cfg.method.solve(run, problem.warm, s)
        except RuntimeError as e:  # CasADi raises RuntimeError on evaluation errors
            return BackendResult(False, time=time.perf_counter() - t0, status=f"error: {e}")
        dt = time.perf_counter() - t0
        info = {"nlp_points": P, "converged": False, "qp_solver": self.qp_solver,
                "elastic_slack": state["slack"]}
        if not res.success:
            return BackendResult(False, res.v, res.omega, state["iters"], dt,
                                 f"qp failed ({res.status})", info)
        return BackendResult(True, res.v, res.omega, state["iters"], dt,
                             "; ".join(state["status"]), info)


def _csc_coords(M: Any) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every stored entry of a CSC matrix, in storage order."""
    cols = np.repeat(np.arange(M.shape[1]), np.diff(M.indptr))
    return M.indices.copy(), cols


BACKENDS.add("rti", RTIBackend)
