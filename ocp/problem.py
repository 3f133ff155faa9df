"""Multi-phase direct-collocation NLP of a second-order system, solved by Ipopt.

The builder knows transcription, not robots: it takes :class:`~ocp.phase.Phase` and
:class:`~ocp.phase.Transition` objects and a :class:`~ocp.transcription.Transcription`.
Unknowns per phase: node values (y, v, a, u, f), inner-point values (a, u, f), and the
duration when it is free.  Dynamics and path constraints are evaluated with
``Function.map`` over the collocation points; the NLP is expanded to SX for Ipopt.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ocp.phase import Constraint, Phase, Transition
from ocp.transcription import Transcription

KINDS = ("y", "v", "a", "u", "f")
DEFAULT_IPOPT = {
    "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
    "ipopt.tol": 1e-8, "ipopt.constr_viol_tol": 1e-9, "ipopt.max_iter": 3000,
    "ipopt.mu_strategy": "adaptive",
}


@dataclass
class PhaseGuess:
    """Values at normalized times s ∈ [0, 1] of a phase, one row per time."""

    s: np.ndarray
    values: dict[str, np.ndarray]  # kind -> (len(s), n)
    duration: float

    def at(self, s_new: np.ndarray, kind: str) -> np.ndarray:
        vals = self.values[kind]
        return np.column_stack([np.interp(s_new, self.s, vals[:, j]) for j in range(vals.shape[1])]) \
            if vals.shape[1] else np.zeros((len(s_new), 0))


@dataclass
class Guess:
    phases: list[PhaseGuess]
    lambdas: list[np.ndarray] = field(default_factory=list)
    label: str = "guess"


@dataclass
class PhaseResult:
    """Solution of one phase at its collocation points, in time order."""

    name: str
    t: np.ndarray
    s: np.ndarray
    is_node: np.ndarray
    values: dict[str, np.ndarray]
    duration: float
    start: float


@dataclass
class Result:
    phases: list[PhaseResult]
    lambdas: list[np.ndarray]
    cost: float
    cost_terms: np.ndarray | None
    status: str
    success: bool
    iterations: int
    solve_time: float
    max_violation: float
    transcription: str
    intervals: list[int]
    label: str = ""

    def as_guess(self) -> Guess:
        return Guess([PhaseGuess(p.s, p.values, p.duration) for p in self.phases],
                     [lam.copy() for lam in self.lambdas], label=self.label)


class _Vars:
    """Collects decision variables with bounds and an initial guess."""

    def __init__(self) -> None:
        self.syms, self.lb, self.ub, self.x0 = [], [], [], []

    def add(self, name: str, shape: tuple[int, int], lb=-np.inf, ub=np.inf) -> ca.MX:
        sym = ca.MX.sym(name, *shape)
        n = shape[0] * shape[1]
        self.syms.append(sym)
        self.lb.append(np.broadcast_to(np.asarray(lb, float).reshape(-1, 1), shape).ravel(order="F"))
        self.ub.append(np.broadcast_to(np.asarray(ub, float).reshape(-1, 1), shape).ravel(order="F"))
        self.x0.append(np.zeros(n))
        return sym

    def offsets(self) -> list[int]:
        return list(np.cumsum([0] + [s.numel() for s in self.syms]))


class MultiPhaseProblem:
    """A cyclic (or open) sequence of phases joined by transitions.

    Parameters
    ----------
    phases : the phases in time order
    transitions : ``len(phases)`` transitions if ``cyclic`` (the last closes the cycle),
        else ``len(phases) - 1``
    transcription : collocation scheme
    period : total duration [s], a number or a Function p → T of the parameters; phase
        durations are fractions of it, and their sum is 1 when some are free
    n_params : size of the parameter vector p that every Function takes last; one solver
        then serves every value of p (for example every speed of a sweep)
    cost_terms : optional Function (y, v, a, u, f, p) → vector whose integrals are reported
        (for example each joint's share of the cost); per phase, same output size
    """

    def __init__(self, phases: list[Phase], transitions: list[Transition],
                 transcription: Transcription, period: float | ca.Function = 1.0,
                 n_params: int = 0, cyclic: bool = True,
                 cost_terms: list[ca.Function] | None = None) -> None:
        expected = len(phases) if cyclic else len(phases) - 1
        if len(transitions) != expected:
            raise ValueError(f"transitions: expected {expected}, got {len(transitions)}")
        self.phases, self.transitions, self.tr = phases, transitions, transcription
        self.period, self.n_params = period, n_params
        self.cyclic, self.cost_terms = cyclic, cost_terms
        self._p = ca.MX.sym("p", n_params)
        self._period_fn = period if isinstance(period, ca.Function) else \
            ca.Function("period", [self._p], [ca.MX(float(period))])
        self._build()

    # ------------------------------------------------------------------ build
    def _interval_function(self, ph: Phase, index: int) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        """SX Function of one mesh interval: its constraints, cost and cost terms.

        Inputs (h, y0, v0, a0, u0, f0, y1, v1, a1, u1, f1, a_in, u_in, f_in); the collocation
        points are node 0 and the inner points (node 1 belongs to the next interval).
        """
        tr, ni = self.tr, self.tr.n_inner
        n = dict(y=ph.ny, v=ph.ny, a=ph.ny, u=ph.nu, f=ph.nf)
        h = ca.SX.sym("h")
        p0 = [ca.SX.sym(f"{k}0", n[k]) for k in KINDS]
        p1 = [ca.SX.sym(f"{k}1", n[k]) for k in KINDS]
        inner = [ca.SX.sym(f"{k}_in", n[k], ni) for k in "auf"]
        prm = ca.SX.sym("p", self.n_params)
        st = tr.inner_states(h, *p0[:3], *p1[:3])
        pts = [p0 + [prm]] + [[st[j][0], st[j][1]] + [m[:, j] for m in inner] + [prm] for j in range(ni)]
        p1 = p1 + [prm]
        g, lb, ub = [], [], []

        def add(expr, lo, hi):
            g.append(expr)
            lb.append(np.broadcast_to(lo, expr.shape[0]))
            ub.append(np.broadcast_to(hi, expr.shape[0]))

        for d in tr.defects(h, *p0[:3], *p1[:3], [inner[0][:, j] for j in range(ni)]):
            add(d, 0.0, 0.0)
        for k, pt in enumerate(pts):
            add(ph.dynamics(*pt), 0.0, 0.0)
            for c in ph.constraints:
                if c.where == "all" or (c.where == "nodes" and k == 0):
                    add(c.fn(*pt), *c.bounds())
        for c in ph.constraints:  # masked at the phase's first node in _build
            if c.where == "after_start":
                add(c.fn(*pts[0]), *c.bounds())
        L = [ph.running_cost(*pt) for pt in pts] + [ph.running_cost(*p1)]
        cost = tr.quadrature(h, L[0], L[1:-1], L[-1])
        if self.cost_terms is not None:
            T = [self.cost_terms[index](*pt) for pt in pts] + [self.cost_terms[index](*p1)]
            terms = tr.quadrature(h, T[0], T[1:-1], T[-1])
        else:
            terms = ca.SX.zeros(1)
        fn = ca.Function(f"interval_{ph.name}", [h, *p0, *p1[:-1], *inner, prm],
                         [ca.vertcat(*g), cost, terms])
        return fn, np.concatenate(lb), np.concatenate(ub)

    def _build(self) -> None:
        tr, V = self.tr, _Vars()
        g, lbg, ubg, J, terms = [], [], [], 0, 0
        ends, durations = [], []
        prm, period, fractions = self._p, self._period_fn(self._p), []

        def add_constraint(expr, lb, ub):
            g.append(ca.vec(expr))
            for out, b in ((lbg, lb), (ubg, ub)):
                b = np.asarray(b, float)
                b = b if b.shape == expr.shape else b.reshape(-1, 1)
                out.append(np.broadcast_to(b, expr.shape).ravel(order="F"))

        for i, ph in enumerate(self.phases):
            N, ni = ph.intervals, tr.n_inner
            sizes = dict(y=ph.ny, v=ph.ny, a=ph.ny, u=ph.nu, f=ph.nf)
            frac = V.add(f"tau{i}", (1, 1), *ph.duration) if ph.free_duration else ca.MX(float(ph.duration))
            fractions.append(frac)
            T = frac * period
            durations.append(T)
            box = {k: ph.bounds.get(k, (-np.inf, np.inf)) for k in KINDS}
            node = {k: V.add(f"{ph.name}_{k}", (sizes[k], N + 1), *box[k]) for k in KINDS}
            inner = {k: V.add(f"{ph.name}_{k}_in", (sizes[k], N * ni), *box[k]) for k in "auf"}
            fn, lb, ub = self._interval_function(ph, i)
            lb, ub = np.tile(lb, (N, 1)).T, np.tile(ub, (N, 1)).T
            n_as = sum(c.fn.size1_out(0) for c in ph.constraints if c.where == "after_start")
            if n_as:  # the first interval's node 0 is the phase start: free these rows
                rows = lb.shape[0] - n_as
                lb[rows:rows + n_as, 0], ub[rows:rows + n_as, 0] = -np.inf, np.inf
            out = fn.map(N)(T * ca.DM(ph.widths).T, *[node[k][:, :-1] for k in KINDS], *[node[k][:, 1:] for k in KINDS],
                            *[inner[k] for k in "auf"], prm)
            add_constraint(out[0], lb, ub)
            J += ca.sum2(out[1])
            if self.cost_terms is not None:
                terms += ca.sum2(out[2])
            last = [node[k][:, -1] for k in KINDS] + [prm]
            add_constraint(ph.dynamics(*last), 0, 0)
            for c in ph.constraints:
                if c.where in ("all", "after_start", "nodes", "end"):  # the last node
                    add_constraint(c.fn(*last), *c.bounds())
                elif c.where in ("start", "middle"):
                    k = 0 if c.where == "start" else int(np.argmin(np.abs(ph.edges - 0.5)))
                    add_constraint(c.fn(*[node[kind][:, k] for kind in KINDS], prm), *c.bounds())
            ends.append({k: (node[k][:, 0], node[k][:, -1]) for k in ("y", "v")})

        for i, trn in enumerate(self.transitions):
            a, b = i, (i + 1) % len(self.phases)
            lam = V.add(f"lam_{trn.name}", (trn.n_lambda, 1))
            targs = [ends[a]["y"][1], ends[a]["v"][1], ends[b]["y"][0], ends[b]["v"][0], lam, prm]
            add_constraint(trn.residual(*targs), 0, 0)
            for c in trn.constraints:
                add_constraint(c.fn(*targs), *c.bounds())
        if any(ph.free_duration for ph in self.phases):
            add_constraint(sum(fractions) - 1, 0, 0)

        self._x = ca.vertcat(*[ca.vec(s) for s in V.syms])
        self._lbx, self._ubx = np.concatenate(V.lb), np.concatenate(V.ub)
        self._g = ca.vertcat(*g)
        self._lbg, self._ubg = np.concatenate(lbg), np.concatenate(ubg)
        self._J = J
        self._unpack = ca.Function("unpack", [self._x], V.syms)
        self._eval = ca.Function("eval", [self._x, prm], [J, terms if self.cost_terms else ca.MX(0)]
                                 + durations)

    @property
    def n_variables(self) -> int:
        return self._x.numel()

    @property
    def n_constraints(self) -> int:
        return self._g.numel()

    # ----------------------------------------------------------------- guess
    def _initial_point(self, guess: Guess, p: np.ndarray) -> np.ndarray:
        x0 = []
        tr, period = self.tr, float(self._period_fn(p))
        for i, ph in enumerate(self.phases):
            pg = guess.phases[i]
            if ph.free_duration:
                x0.append(np.clip([pg.duration / period], *ph.duration))
            s_nodes, s_inner = ph.edges, ph.inner_times(tr.inner_tau)
            for kind in KINDS:
                x0.append(pg.at(s_nodes, kind).T.ravel(order="F"))
            for kind in "auf":
                x0.append(pg.at(s_inner, kind).T.ravel(order="F"))
        for i, trn in enumerate(self.transitions):
            lam = guess.lambdas[i] if i < len(guess.lambdas) else np.zeros(trn.n_lambda)
            x0.append(np.asarray(lam, float).ravel())
        x = np.concatenate(x0)
        return np.clip(x, self._lbx, self._ubx)

    # ----------------------------------------------------------------- solve
    def solver(self, options: dict | None = None) -> ca.Function:
        opts = dict(DEFAULT_IPOPT, expand=True)
        opts.update(options or {})
        return ca.nlpsol("nlp", "ipopt", {"x": self._x, "p": self._p, "f": self._J, "g": self._g}, opts)

    def solve(self, guess: Guess, p=(), options: dict | None = None,
              solver: ca.Function | None = None) -> Result:
        """Solve from ``guess`` for parameters ``p``; ``success`` is True only if Ipopt
        reports an optimal point."""
        p = np.asarray(p, float).ravel()
        if p.size != self.n_params:
            raise ValueError(f"p: expected {self.n_params} parameters, got {p.size}")
        solver = solver or self.solver(options)
        x0 = self._initial_point(guess, p)
        t0 = time.perf_counter()
        sol = solver(x0=x0, p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        elapsed = time.perf_counter() - t0
        stats = solver.stats()
        return self._result(np.array(sol["x"]).ravel(), np.array(sol["g"]).ravel(), p, stats,
                            elapsed, guess.label)

    def _result(self, x, gval, p, stats, elapsed, label) -> Result:
        parts = [np.array(v) for v in self._unpack(x)]
        J, terms, *Ts = (np.array(v, float).ravel() for v in self._eval(x, p))
        viol = max(np.max(np.maximum(self._lbg - gval, 0), initial=0),
                   np.max(np.maximum(gval - self._ubg, 0), initial=0),
                   np.max(np.maximum(self._lbx - x, 0), initial=0),
                   np.max(np.maximum(x - self._ubx, 0), initial=0))
        phases, k, start = [], 0, 0.0
        tr, ni = self.tr, self.tr.n_inner
        for i, ph in enumerate(self.phases):
            if ph.free_duration:
                k += 1
            node = {kind: parts[k + j] for j, kind in enumerate(KINDS)}
            inner = {kind: parts[k + 5 + j] for j, kind in enumerate("auf")}
            k += 8
            N, T = ph.intervals, float(Ts[i][0])
            h, edges, s_inner = T * ph.widths, ph.edges, ph.inner_times(tr.inner_tau)
            y0, v0, a0 = node["y"][:, :-1], node["v"][:, :-1], node["a"][:, :-1]
            y1, v1, a1 = node["y"][:, 1:], node["v"][:, 1:], node["a"][:, 1:]
            st = tr.inner_states(h, y0, v0, a0, y1, v1, a1)
            cols = {kind: [] for kind in KINDS}
            s, is_node = [], []
            for kk in range(N + 1):
                for kind in KINDS:
                    cols[kind].append(node[kind][:, kk])
                s.append(edges[kk])
                is_node.append(True)
                if kk == N:
                    break
                for j in range(ni):
                    cols["y"].append(st[j][0][:, kk])
                    cols["v"].append(st[j][1][:, kk])
                    for kind in "auf":
                        cols[kind].append(inner[kind][:, kk * ni + j])
                    s.append(s_inner[kk * ni + j])
                    is_node.append(False)
            s = np.array(s)
            values = {kind: np.array(cols[kind]).reshape(len(s), -1) for kind in KINDS}
            phases.append(PhaseResult(ph.name, start + s * T, s, np.array(is_node), values, T, start))
            start += T
        lambdas = [np.array(p).ravel() for p in parts[k:k + len(self.transitions)]]
        status = stats.get("return_status", "unknown")
        return Result(
            phases=phases, lambdas=lambdas, cost=float(J[0]),
            cost_terms=terms if self.cost_terms is not None else None, status=status,
            success=bool(stats.get("success", False)) and status in ("Solve_Succeeded",),
            iterations=int(stats.get("iter_count", -1)), solve_time=elapsed,
            max_violation=float(viol), transcription=tr.name,
            intervals=[ph.intervals for ph in self.phases], label=label)
