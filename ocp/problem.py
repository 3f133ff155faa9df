"""Multi-phase direct-collocation NLP of a second-order system, solved by Ipopt.

The builder knows transcription, not robots: it takes :class:`~ocp.phase.Phase` and
:class:`~ocp.phase.Transition` objects and a :class:`~ocp.transcription.Transcription`.
Unknowns: the free entries of the static vectors (:mod:`ocp.static`: the phases' duration
fractions τ where free, and the problem's own), then per phase the node values
(y, v, a, u, f) and inner-point values (a, u, f), then the transitions' λ.  Dynamics and
path constraints are evaluated with ``Function.map`` over the collocation points, and
Ipopt gets exact derivatives assembled per block (:mod:`ocp.assembly`).  Guesses and
results are in :mod:`ocp.solution`.
"""
from __future__ import annotations

import time
from types import SimpleNamespace

import casadi as ca
import numpy as np

from ocp import budget
from ocp.assembly import Block, BlockNLP
from ocp.ipopt import DEFAULT_IPOPT, interruptible
from ocp.names import function_name
from ocp.phase import Phase, Transition, call, check_static_names
from ocp.solution import Guess, Multipliers, PhaseGuess, PhaseResult, Result  # noqa: F401 (re-exported)
from ocp.static import DURATIONS, StaticLayout, StaticVariable
from ocp.transcription import Transcription

KINDS = ("y", "v", "a", "u", "f")
class _Vars:
    """Lays out the decision variables in x, with bounds and an initial guess."""

    def __init__(self) -> None:
        self.shapes, self.lb, self.ub, self.size = [], [], [], 0

    def add(self, shape: tuple[int, int], lb=-np.inf, ub=np.inf) -> np.ndarray:
        """Append a (rows, cols) variable; returns its positions in x, column-major."""
        n = shape[0] * shape[1]
        self.shapes.append(shape)
        self.lb.append(np.broadcast_to(np.asarray(lb, float).reshape(-1, 1), shape).ravel(order="F"))
        self.ub.append(np.broadcast_to(np.asarray(ub, float).reshape(-1, 1), shape).ravel(order="F"))
        index = self.size + np.arange(n).reshape(shape, order="F")
        self.size += n
        return index


def _drop_unused(z: ca.SX, index: np.ndarray, droppable: np.ndarray,
                 exprs: list) -> tuple[ca.SX, np.ndarray]:
    """z and its rows of ``index`` without the ``droppable`` entries (the static ones) on
    which no expression depends, so that a block holds only the static unknowns it uses
    (not, say, τ_j of another phase when it has no timed constraint)."""
    e = ca.vertcat(*[ca.vec(x) for x in exprs])
    keep = [k for k in range(z.numel()) if not droppable[k] or ca.depends_on(e, z[k])]
    if len(keep) == z.numel():
        return z, index
    return (ca.vertcat(*[z[k] for k in keep]) if keep else ca.SX.sym("z", 0)), index[keep]


class _Rows:
    """Collects the constraint rows of one block: expressions with their bounds."""

    def __init__(self) -> None:
        self.g, self.lb, self.ub = [], [], []

    def add(self, expr, lo, hi) -> None:
        self.g.append(expr)
        self.lb.append(np.broadcast_to(np.asarray(lo, float).ravel(), expr.shape[0]))
        self.ub.append(np.broadcast_to(np.asarray(hi, float).ravel(), expr.shape[0]))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return tuple(np.concatenate(b) if b else np.zeros(0) for b in (self.lb, self.ub))

    def block(self, name: str, z: ca.SX, p: ca.SX, index: np.ndarray, w: ca.SX | None = None,
              data: np.ndarray | None = None, n_static: int = 0) -> Block:
        """A cost-free block of these rows on variables z, with data w (the same values
        ``data`` for every instance; none by default); the last ``n_static`` entries of z
        are static ones, dropped where unused."""
        w = ca.SX.sym("w", 0) if w is None else w
        g = ca.vertcat(*self.g)
        droppable = np.arange(z.numel()) >= z.numel() - n_static
        z, index = _drop_unused(z, index, droppable, [g])
        fn = ca.Function(function_name(name), [z, w, p], [g, 0])
        n = index.shape[1]
        data = np.zeros(0) if data is None else np.asarray(data, float)
        lb, ub = self.bounds()
        return Block(fn, index, np.tile(data[:, None], (1, n)), np.tile(lb[:, None], (1, n)),
                     np.tile(ub[:, None], (1, n)))


class MultiPhaseProblem:
    """A cyclic (or open) sequence of phases joined by transitions.

    Parameters
    ----------
    phases : the phases in time order
    transitions : ``len(phases)`` transitions if ``cyclic`` (the last closes the cycle),
        else ``len(phases) - 1``
    transcription : collocation scheme
    period : total duration T [s], a number or a Function (p[, θ…]) → T of the
        parameters and of the static vectors named in ``period_static``; phase k lasts
        τ_k·T, and Σ τ_k = 1 when some τ_k are free
    n_params : size of the parameter vector p that every Function takes after the point;
        one solver then serves every value of p (for example every speed of a sweep)
    cyclic : whether the last transition joins the last phase to the first
    cost_terms : optional Functions (y, v, a, u, f, p[, θ…]) → vector whose integrals are
        reported (for example each joint's share of the cost); one per phase, same output
        size, taking the phase's static vectors like its other Functions
    static : the static vectors (:class:`~ocp.static.StaticVariable`) that phases and
        transitions may name in their ``static``.  The duration fractions are one more,
        declared here as ``"tau"`` (n_phases × 1): τ_k is free within phase k's duration
        bounds, or fixed at its duration; timed constraints receive it, and any phase or
        transition may name it.
    period_static : names of the static vectors that ``period`` takes after p (say a free
        step length d, with T = d/v); every mesh interval then uses them
    """

    def __init__(self, phases: list[Phase], transitions: list[Transition],
                 transcription: Transcription, period: float | ca.Function = 1.0,
                 n_params: int = 0, cyclic: bool = True,
                 cost_terms: list[ca.Function] | None = None,
                 static: tuple[StaticVariable, ...] = (),
                 period_static: tuple[str, ...] = ()) -> None:
        expected = len(phases) if cyclic else len(phases) - 1
        if len(transitions) != expected:
            raise ValueError(f"transitions: expected {expected}, got {len(transitions)}")
        if any(v.name == DURATIONS for v in static):
            raise ValueError(f"static: {DURATIONS!r} is the duration fractions' name")
        self.phases, self.transitions, self.tr = phases, transitions, transcription
        self.period, self.n_params = period, n_params
        self.cyclic, self.cost_terms = cyclic, cost_terms
        self.static = (self._durations(),) + tuple(static)
        self._period_fn = period if isinstance(period, ca.Function) else \
            ca.Function("period", [ca.SX.sym("p", n_params)], [ca.SX(float(period))])
        self.period_static = tuple(period_static)
        check_static_names("period", self.period_static)
        if self._period_fn.n_in() != 1 + len(self.period_static):
            raise ValueError(f"period: must take p and the static vectors {list(period_static)}")
        self._check_static()
        self._callbacks: list[budget.IterationCallback] = []
        self._build()

    def _durations(self) -> StaticVariable:
        """τ as a static vector: τ_k = (duration of phase k)/T, between the bounds of a free
        duration (started at their middle unless the guess says otherwise), or fixed."""
        lo = [ph.duration[0] if ph.free_duration else float(ph.duration) for ph in self.phases]
        hi = [ph.duration[1] if ph.free_duration else float(ph.duration) for ph in self.phases]
        return StaticVariable(DURATIONS, len(self.phases), np.array(lo), np.array(hi), 1.0,
                              (np.array(lo) + np.array(hi)) / 2)

    def _check_static(self) -> None:
        """Every named static vector is declared, and every Function that takes static
        vectors takes them with their sizes."""
        sizes = {v.name: v.size for v in self.static}
        owners = [(ph, [(ph.dynamics, 6), (ph.running_cost, 6)]
                   + [(c.fn, c.arity) for c in ph.constraints]
                   + ([(self.cost_terms[i], 6)] if self.cost_terms is not None else []))
                  for i, ph in enumerate(self.phases)]
        owners += [(trn, [(trn.residual, 6)] + [(c.fn, 6) for c in trn.constraints])
                   for trn in self.transitions]
        owners.append((SimpleNamespace(name="period", static=self.period_static),
                       [(self._period_fn, 1)]))
        for owner, fns in owners:
            missing = [n for n in owner.static if n not in sizes]
            if missing:
                raise ValueError(f"{owner.name}: static {missing} not declared (have {list(sizes)})")
            for fn, base in fns:
                if fn.n_in() == base:
                    continue
                got = [fn.size_in(base + k) for k in range(fn.n_in() - base)]
                want = [(sizes[n], 1) for n in owner.static]
                if got != want:
                    raise ValueError(f"{owner.name}: {fn.name()} takes static inputs of sizes "
                                     f"{got}, expected {want} for {list(owner.static)}")

    # ------------------------------------------------------------------ build
    def _interval_function(self, ph: Phase, index: int) -> tuple[ca.Function, np.ndarray, np.ndarray]:
        """SX Function of one mesh interval: its constraints, cost and cost terms.

        Inputs (h, s0, ws, tau, y0, v0, a0, u0, f0, y1, v1, a1, u1, f1, a_in, u_in, f_in, p,
        θ…): the interval's length h [s], its start s0 and width ws in the phase's
        normalized time, the phases' duration fractions tau (for timed constraints), the
        collocation points (node 0 and the inner points; node 1 belongs to the next
        interval), the parameters and the phase's static vectors.
        """
        tr, ni = self.tr, self.tr.n_inner
        n = dict(y=ph.ny, v=ph.ny, a=ph.ny, u=ph.nu, f=ph.nf)
        h, s0, ws = ca.SX.sym("h"), ca.SX.sym("s0"), ca.SX.sym("ws")
        tau = ca.SX.sym("tau", len(self.phases))
        p0 = [ca.SX.sym(f"{k}0", n[k]) for k in KINDS]
        p1 = [ca.SX.sym(f"{k}1", n[k]) for k in KINDS]
        inner = [ca.SX.sym(f"{k}_in", n[k], ni) for k in "auf"]
        prm = ca.SX.sym("p", self.n_params)
        sizes = {v.name: v.size for v in self.static}
        th = [ca.SX.sym(name, sizes[name]) for name in ph.static]
        st = tr.inner_states(h, *p0[:3], *p1[:3], [inner[0][:, j] for j in range(ni)])
        pts = [p0 + [prm]] + [[st[j][0], st[j][1]] + [m[:, j] for m in inner] + [prm] for j in range(ni)]
        times = [s0] + [s0 + t * ws for t in tr.inner_tau]
        p1 = p1 + [prm]
        rows = _Rows()
        for d in tr.defects(h, *p0[:3], *p1[:3], [inner[0][:, j] for j in range(ni)]):
            rows.add(d, 0.0, 0.0)
        for k, pt in enumerate(pts):
            rows.add(call(ph.dynamics, pt, th), 0.0, 0.0)
            for c in ph.constraints:
                if c.where == "all" or (c.where == "nodes" and k == 0):
                    rows.add(c(pt, times[k], tau, th), *c.bounds())
        for d in tr.start_rows(p0[3], [inner[1][:, j] for j in range(ni)], p1[3]):
            rows.add(d, 0.0, 0.0)  # held at the phase's first node only (_interval_block)
        for c in ph.constraints:  # masked at the phase's first node in _build
            if c.where == "after_start":
                rows.add(c(pts[0], s0, tau, th), *c.bounds())
        L = [call(ph.running_cost, pt, th) for pt in pts + [p1]]
        cost = tr.quadrature(h, L[0], L[1:-1], L[-1])
        if self.cost_terms is not None:
            T = [call(self.cost_terms[index], pt, th) for pt in pts + [p1]]
            terms = tr.quadrature(h, T[0], T[1:-1], T[-1])
        else:
            terms = ca.SX.zeros(1)
        fn = ca.Function(f"interval_{function_name(ph.name)}", [h, s0, ws, tau, *p0, *p1[:-1], *inner, prm, *th],
                         [ca.vertcat(*rows.g), cost, terms])
        return fn, *rows.bounds()

    def _interval_block(self, i: int, layout: list, p: ca.SX) -> tuple[Block, tuple]:
        """The mapped block of phase ``i``'s mesh intervals, and its cost-terms part.

        Local variables z: the free entries of τ, of the phase's static vectors and of the
        period's, then nodes 0 and 1 and the inner points; data w: (ws, s0) and the fixed
        static entries.  The interval lasts h = τ_i·T(p, θ…)·ws.
        """
        ph, ni = self.phases[i], self.tr.n_inner
        N, (node, inner) = ph.intervals, layout[i]
        sizes = dict(y=ph.ny, v=ph.ny, a=ph.ny, u=ph.nu, f=ph.nf)
        fn, lb, ub = self._interval_function(ph, i)
        st = self._static.inputs((DURATIONS, *ph.static, *self.period_static))
        pieces = [np.tile(st.index[:, None], (1, N))] + [node[k][:, :-1] for k in KINDS] \
            + [node[k][:, 1:] for k in KINDS] + [inner[k].reshape(sizes[k] * ni, N, order="F") for k in "auf"]
        index = np.vstack(pieces)
        z, w = ca.SX.sym("z", index.shape[0]), ca.SX.sym("w", 2 + st.data.size)
        parts = ca.vertsplit(z, np.cumsum([0] + [q.shape[0] for q in pieces]).tolist())
        droppable = np.arange(index.shape[0]) < st.index.size
        theta = st.build(parts.pop(0), w[2:])
        tau = theta[DURATIONS]
        h = tau[i] * self._period(p, theta) * w[0]
        nodes = 2 * len(KINDS)  # (y, v, a, u, f) at node 0, then at node 1; then the inner a, u, f
        args = parts[:nodes] + [ca.reshape(q, sizes[k], ni) for q, k in zip(parts[nodes:], "auf")]
        g, cost, terms = fn(h, w[1], w[0], tau, *args, p, *(theta[n] for n in ph.static))
        lbg, ubg = np.tile(lb, (N, 1)).T, np.tile(ub, (N, 1)).T
        n_as = sum(c.fn.size1_out(0) for c in ph.constraints if c.where == "after_start")
        if n_as:  # the first interval's node 0 is the phase start: free these rows
            r0 = lbg.shape[0] - n_as
            lbg[r0:, 0], ubg[r0:, 0] = -np.inf, np.inf
        r0, n_st = lbg.shape[0] - n_as - self.tr.start_conditions * ph.nu, self.tr.start_conditions * ph.nu
        lbg[r0:r0 + n_st, 1:], ubg[r0:r0 + n_st, 1:] = -np.inf, np.inf  # the start rows: first interval only
        data = np.vstack([ph.widths, ph.edges[:-1], np.tile(st.data[:, None], (1, N))])
        z, index = _drop_unused(z, index, droppable, [g, cost, terms])
        block = Block(ca.Function(f"intervals_{function_name(ph.name)}", [z, w, p], [g, cost]), index, data, lbg, ubg)
        return block, (ca.Function(f"terms_{function_name(ph.name)}", [z, w, p], [terms]), index, data)

    def _node_blocks(self, i: int, layout: list, p: ca.SX) -> list[Block]:
        """Blocks of phase ``i``'s last node and of its constraints imposed at one node.

        z: the node's (y, v, a, u, f), then the free entries of the phase's static vectors
        (and of τ if a constraint is timed); w: their fixed entries.
        """
        ph, (node, _) = self.phases[i], layout[i]
        timed = any(c.timed for c in ph.constraints)
        st = self._static.inputs(((DURATIONS,) if timed else ()) + ph.static)
        parts = [ca.SX.sym(kind, n) for kind, n in zip(KINDS, (ph.ny, ph.ny, ph.ny, ph.nu, ph.nf))]
        z_s, w_s = ca.SX.sym("z_s", st.index.size), ca.SX.sym("w_s", st.data.size)
        theta = st.build(z_s, w_s)
        z, point, tau = ca.vertcat(*parts, z_s), parts + [p], theta.get(DURATIONS)
        th = [theta[n] for n in ph.static]

        def column(k: int) -> np.ndarray:
            return np.concatenate([node[kind][:, k] for kind in KINDS] + [st.index])[:, None]
        rows = _Rows()
        rows.add(call(ph.dynamics, point, th), 0, 0)
        for c in ph.constraints:
            if c.where in ("all", "after_start", "nodes", "end"):
                rows.add(c(point, 1.0, tau, th), *c.bounds())
        blocks = [rows.block(f"end_{ph.name}", z, p, column(ph.intervals), w_s, st.data, z_s.numel())]
        for c in ph.constraints:
            if c.where in ("start", "middle"):
                k = 0 if c.where == "start" else int(np.argmin(np.abs(ph.edges - 0.5)))
                rows = _Rows()
                rows.add(c(point, float(ph.edges[k]), tau, th), *c.bounds())
                blocks.append(rows.block(f"{c.name}_{ph.name}", z, p, column(k), w_s, st.data,
                                         z_s.numel()))
        return blocks

    def _transition_block(self, i: int, layout: list, lam: np.ndarray, p: ca.SX) -> Block:
        """z: (y⁻, v⁻) at the end of phase i, (y⁺, v⁺) at the start of the next, λ, then the
        free entries of the transition's static vectors; w: their fixed entries."""
        trn = self.transitions[i]
        a, b = i, (i + 1) % len(self.phases)
        na, nb = layout[a][0], layout[b][0]
        st = self._static.inputs(trn.static)
        index = np.concatenate([na["y"][:, -1], na["v"][:, -1], nb["y"][:, 0], nb["v"][:, 0],
                                lam[:, 0], st.index])[:, None]
        ny_a, ny_b = self.phases[a].ny, self.phases[b].ny
        z, w = ca.SX.sym("z", index.shape[0]), ca.SX.sym("w", st.data.size)
        sizes = [0, ny_a, ny_a, ny_b, ny_b, trn.n_lambda, st.index.size]
        targs = ca.vertsplit(z, np.cumsum(sizes).tolist())
        theta = st.build(targs.pop(), w)
        targs, th = targs + [p], [theta[n] for n in trn.static]
        rows = _Rows()
        rows.add(call(trn.residual, targs, th), 0, 0)
        for c in trn.constraints:
            rows.add(c(targs, static=th), *c.bounds())
        return rows.block(trn.name, z, p, index, w, st.data, st.index.size)

    def _sum_block(self, p: ca.SX) -> list[Block]:
        """Σ_k τ_k = 1 over all phases (fixed τ_k as data), when some τ_k are free."""
        st = self._static.inputs((DURATIONS,))
        if not st.index.size:
            return []
        z, w = ca.SX.sym("z", st.index.size), ca.SX.sym("w", st.data.size)
        rows = _Rows()
        rows.add(ca.sum1(st.build(z, w)[DURATIONS]) - 1, 0, 0)
        return [rows.block("durations", z, p, st.index[:, None], w, st.data)]

    def _build(self) -> None:
        V, ni, npar = _Vars(), self.tr.n_inner, self.n_params
        self._static = StaticLayout(list(self.static), V.add)
        layout = []
        for ph in self.phases:
            sizes = dict(y=ph.ny, v=ph.ny, a=ph.ny, u=ph.nu, f=ph.nf)
            box = {k: ph.bounds.get(k, (-np.inf, np.inf)) for k in KINDS}
            node = {k: V.add((sizes[k], ph.intervals + 1), *box[k]) for k in KINDS}
            inner = {k: V.add((sizes[k], ph.intervals * ni), *box[k]) for k in "auf"}
            layout.append((node, inner))
        lams = [V.add((trn.n_lambda, 1)) for trn in self.transitions]
        p = ca.SX.sym("p", npar)
        blocks: list[Block] = []
        terms_parts = []
        for i in range(len(self.phases)):
            block, terms = self._interval_block(i, layout, p)
            blocks += [block] + self._node_blocks(i, layout, p)
            terms_parts.append(terms)
        blocks += [self._transition_block(i, layout, lam, p) for i, lam in enumerate(lams)]
        blocks += self._sum_block(p)

        self._layout, self._lams = layout, lams
        self._lbx, self._ubx = np.concatenate(V.lb), np.concatenate(V.ub)
        self._nlp = BlockNLP(blocks, V.size, npar)
        self._lbg, self._ubg = self._nlp.lbg, self._nlp.ubg
        self._f, self._g = self._nlp.expressions()
        x, pm = self._nlp.x, self._nlp.p
        terms = 0
        for fn, index, data in terms_parts:
            terms += ca.sum2(fn.map(index.shape[1])(*self._nlp.local(index, data)))
        self._eval = ca.Function("eval", [x, pm], [self._f, terms])

    def _period(self, p, theta: dict):
        """T(p, θ…) with the period's static vectors taken from ``theta`` by name."""
        return call(self._period_fn, [p], [theta[n] for n in self.period_static])

    @property
    def n_variables(self) -> int:
        return self._nlp.n_x

    @property
    def n_constraints(self) -> int:
        return self._nlp.n_g

    # ----------------------------------------------------------------- guess
    def _initial_point(self, guess: Guess, p: np.ndarray) -> np.ndarray:
        """x0 from the guess, in the layout of x, clipped to the bounds: the static
        vectors' free entries ξ = θ/σ (θ from ``guess.static``, τ otherwise from the phase
        durations over the period, the rest from their declared guess; names the problem
        does not have are ignored), the phases' values interpolated at the collocation
        points, the λ."""
        x0, tr = [], self.tr
        period = float(self._period(p, {n: self._static.start(n, guess.static.get(n))
                                        for n in self.period_static}))
        for v in self.static:
            value = guess.static.get(v.name)
            if value is None and v.name == DURATIONS:
                value = [pg.duration / period for pg in guess.phases]
            x0.append(self._static.initial(v.name, value))
        for i, ph in enumerate(self.phases):
            pg = guess.phases[i]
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
        """An Ipopt solver of this NLP with ``options``; inside :func:`ocp.budget.monitored`
        it counts its iterations and stops past the budget."""
        opts = dict(DEFAULT_IPOPT)
        opts.update(self._nlp.derivatives())
        opts.update(options or {})
        if budget.active() is not None:  # kept alive with the problem: Ipopt calls it
            self._callbacks.append(budget.IterationCallback(self.n_variables, self.n_constraints, self._nlp.n_p))
            opts["iteration_callback"] = self._callbacks[-1]
        return ca.nlpsol("nlp", "ipopt", self.casadi_nlp(), opts)

    def casadi_nlp(self) -> dict:
        """The NLP as CasADi's ``nlpsol`` takes it, {x, p, f, g}, for another solver plugin
        (e.g. benchmarks/fatrop_probe.py); its bounds are :meth:`bounds`."""
        return {"x": self._nlp.x, "p": self._nlp.p, "f": self._f, "g": self._g}

    def bounds(self) -> dict[str, np.ndarray]:
        """lbx, ubx, lbg, ubg, as ``nlpsol``'s call takes them."""
        return {"lbx": self._lbx, "ubx": self._ubx, "lbg": self._lbg, "ubg": self._ubg}

    def solve(self, guess: Guess, p=(), options: dict | None = None,
              solver: ca.Function | None = None) -> Result:
        """Solve from ``guess`` for parameters ``p``; ``success`` is True only if Ipopt
        reports an optimal point."""
        p = np.asarray(p, float).ravel()
        if p.size != self.n_params:
            raise ValueError(f"p: expected {self.n_params} parameters, got {p.size}")
        solver = solver or self.solver(options)
        x0 = self._initial_point(guess, p)
        mult = guess.multipliers
        warm = dict(lam_x0=mult.lam_x, lam_g0=mult.lam_g) \
            if mult is not None and mult.mesh == self.mesh_signature else {}
        monitor = budget.active()
        if monitor is not None:
            monitor.begin(f"{guess.label}, {sum(ph.intervals for ph in self.phases)} intervals")
        t0 = time.perf_counter()
        with interruptible():
            sol = solver(x0=x0, p=p, **self.bounds(), **warm)
        elapsed = time.perf_counter() - t0
        stats = solver.stats()
        res = self._result(np.array(sol["x"]).ravel(), np.array(sol["g"]).ravel(), p, stats,
                           elapsed, guess.label)
        res.multipliers = Multipliers(np.array(sol["lam_x"]).ravel(), np.array(sol["lam_g"]).ravel(),
                                      self.mesh_signature)
        if monitor is not None:
            monitor.record(self, res)  # raises BudgetExceeded when the budget stopped it
        return res

    @property
    def mesh_signature(self) -> tuple:
        """What makes two problems' multipliers interchangeable: the transcription, the
        sizes of x and g, and every phase's interval widths."""
        return (self.tr.name, self.n_variables, self.n_constraints,
                tuple(tuple(np.round(ph.widths, 12)) for ph in self.phases))

    def _phase_result(self, ph: Phase, x: np.ndarray, layout: tuple, T: float,
                      start: float) -> PhaseResult:
        """Phase ``ph`` at its collocation points in time order, lasting T from ``start``."""
        tr, ni = self.tr, self.tr.n_inner
        node = {kind: x[idx] for kind, idx in layout[0].items()}
        inner = {kind: x[idx] for kind, idx in layout[1].items()}
        N, h, edges, s_inner = ph.intervals, T * ph.widths, ph.edges, ph.inner_times(tr.inner_tau)
        y0, v0, a0 = node["y"][:, :-1], node["v"][:, :-1], node["a"][:, :-1]
        y1, v1, a1 = node["y"][:, 1:], node["v"][:, 1:], node["a"][:, 1:]
        st = tr.inner_states(h, y0, v0, a0, y1, v1, a1, [inner["a"][:, j::ni] for j in range(ni)])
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
        return PhaseResult(ph.name, start + s * T, s, np.array(is_node), values, T, start)

    def _result(self, x, gval, p, stats, elapsed, label) -> Result:
        J, terms = (np.array(v, float).ravel() for v in self._eval(x, p))
        viol = max(np.max(np.maximum(self._lbg - gval, 0), initial=0),
                   np.max(np.maximum(gval - self._ubg, 0), initial=0),
                   np.max(np.maximum(self._lbx - x, 0), initial=0),
                   np.max(np.maximum(x - self._ubx, 0), initial=0))
        static = self._static.values(x)
        period = float(self._period(p, static))
        phases, start = [], 0.0
        for ph, layout, tau in zip(self.phases, self._layout, static[DURATIONS]):
            phases.append(self._phase_result(ph, x, layout, float(tau * period), start))
            start += phases[-1].duration
        status = stats.get("return_status", "unknown")
        return Result(
            phases=phases, lambdas=[x[lam[:, 0]] for lam in self._lams], cost=float(J[0]),
            cost_terms=terms if self.cost_terms is not None else None, status=status,
            success=bool(stats.get("success", False)) and status in ("Solve_Succeeded",),
            iterations=int(stats.get("iter_count", -1)), solve_time=elapsed,
            max_violation=float(viol), transcription=self.tr.name,
            intervals=[ph.intervals for ph in self.phases], label=label, static=static)
