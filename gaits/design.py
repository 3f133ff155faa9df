"""Robot parameters and the step length in the loop: NLP parameters or static unknowns.

A :class:`Design` says which :class:`~models.params.RobotParams` fields are not constants
of the gait's expressions, and how each enters the NLP:

* an **NLP parameter**: appended to p = (v, d, w1 … w6, …), its value given per solve,
  so that one built solver serves every value (a sweep);
* a **free field**: an entry of the static vector θ_robot (:mod:`ocp.static`), a
  decision variable constant over the step, lb ≤ θ ≤ ub, with the scale σ = |guess|
  (co-design).

The step length d may be free too (the static vector θ_step, the period T = d/v); the
cost stays per metre walked, C = (1/d)·∫ΓᵀΓ dt.  Geometric rules that bounds alone do not
keep, when both sides of one are free or parametric, are constraints on θ
(:meth:`Design.rules`): r1 < l1, r2 < l2 (the rolling knee), s1 < l1, s2 < l2, lp < Lp,
each as a − b ≤ −ε with ε = 1 mm, and the total mass 2·(m0 + m1 + m2) + m3 held when a
mass is free (the free masses' contribution at the base's; a parametric mass, as a sweep
sets it, changes the total).

After the solve, :func:`concretize` rebuilds the numeric robot at the optimum (and the
task at the optimal step), so that the trajectory rows, the verification and the JSON
use an ordinary numeric model.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from models import BipedModel
from models.params import ParameterError, RobotParams
from ocp.static import StaticVariable

#: Fields that may be free: the radii, the segment lengths, the COM positions, the foot
#: dimensions, the masses and inertias (with the total mass held); not g nor l3.
RADII = ("r1", "r2")
LENGTHS = ("l1", "l2", "s1", "s2", "s3", "sx", "sz", "hp", "lp", "Lp")
MASSES = ("m0", "m1", "m2", "m3")
INERTIAS = ("I0", "I1", "I2", "I3")
DESIGN_FIELDS = RADII + LENGTHS + MASSES + INERTIAS
#: (smaller, larger) pairs that must stay ordered: a − b ≤ −GAP [m].
ORDERED = (("r1", "l1"), ("r2", "l2"), ("s1", "l1"), ("s2", "l2"), ("lp", "Lp"))
GAP = 1e-3
RADIUS_MIN = 0.01  # [m]
DEFAULT_BOUNDS_HELP = ("default bounds: r1, r2 in [0.01 m, l/3 of their segment]; lengths, COM "
                       "positions and foot dimensions ×0.8…×1.2 of their value; masses and "
                       "inertias ×0.5…×1.5 (total mass held)")


#: Fields that may be NLP parameters (a sweep): the design fields and g (no design chooses
#: it, but the cost's dependence on it is a fair question); not l3 (drawing only).
PARAMETER_FIELDS = DESIGN_FIELDS + ("g",)


def check_field(name: str, role: str = "free", knee: str | None = None) -> None:
    """ParameterError naming ``name`` unless it may be a ``role`` field: 'free' (a co-design
    variable, :data:`DESIGN_FIELDS`; the radii only on a rolling knee when ``knee`` is given)
    or 'parameter' (an NLP parameter, :data:`PARAMETER_FIELDS`).  The one place these
    rules live (``biped solve --free`` and ``biped sweep --param`` name their option)."""
    allowed = DESIGN_FIELDS if role == "free" else PARAMETER_FIELDS
    if name not in allowed:
        why = {"g": "fixed (g is physics, not design)", "l3": "fixed (l3 is for drawing only)"}
        raise ParameterError(f"{name}: {why.get(name, 'unknown field')}; allowed: {', '.join(allowed)}")
    if role == "free" and name in RADII and knee is not None and knee != "RK":
        raise ParameterError(f"{name}: a rolling-knee radius, the {knee} knee has none")


def default_bounds(name: str, base: RobotParams) -> tuple[float, float]:
    """Default [lb, ub] of a free field from the base geometry (:data:`DEFAULT_BOUNDS_HELP`)."""
    if name in RADII:
        return RADIUS_MIN, float(base.l1 if name == "r1" else base.l2) / 3
    v = float(getattr(base, name))
    return (0.8 * v, 1.2 * v) if name in LENGTHS else (0.5 * v, 1.5 * v)


@dataclass(frozen=True)
class Design:
    """What of the robot and the step is not a constant of the gait's expressions.

    Attributes
    ----------
    base : the numeric robot (the fixed fields, and the guess of the others)
    free : {field: (lb, ub)}, the free fields [SI], in field order when built by
        :meth:`make`
    parameters : the fields that are NLP parameters (their values given per solve)
    step : (lb, ub) of a free step length [m], or None (the step is p[1])
    step_guess : start of a free step [m]
    """

    base: RobotParams
    free: tuple[tuple[str, tuple[float, float]], ...] = ()
    parameters: tuple[str, ...] = ()
    step: tuple[float, float] | None = None
    step_guess: float = 0.5

    @classmethod
    def make(cls, base: RobotParams, free=(), bounds: dict | None = None, parameters=(),
             step: tuple[float, float] | None = None, step_guess: float | None = None) -> "Design":
        """Check the names and bounds (ParameterError naming the field), fill the default
        bounds, and order the fields as RobotParams does."""
        bounds = dict(bounds or {})
        for names, role in ((free, "free"), (parameters, "parameter")):
            for name in names:
                check_field(name, role)
            twice = next((n for n in names if list(names).count(n) > 1), None)
            if twice is not None:
                raise ParameterError(f"{twice}: named twice")
        extra = [n for n in bounds if n not in free]
        if extra:
            raise ParameterError(f"{extra[0]}: bounds given for a field that is not free")
        if set(free) & set(parameters):
            raise ParameterError(f"{sorted(set(free) & set(parameters))[0]}: both free and a parameter")
        order = [n for n in RobotParams.field_names() if n in free]
        box = tuple((n, tuple(map(float, bounds.get(n, default_bounds(n, base))))) for n in order)
        for name, (lb, ub) in box:
            _check_box(name, lb, ub, base, dict(box))
        if step is not None:
            step = (float(step[0]), float(step[1]))
            if not 0 < step[0] < step[1]:
                raise ParameterError(f"step: bounds need 0 < lb < ub, got {step[0]:g}:{step[1]:g}")
            step_guess = float(np.clip(step_guess if step_guess is not None else sum(step) / 2, *step))
        params = tuple(n for n in RobotParams.field_names() if n in parameters)
        return cls(base, box, params, step, step_guess if step_guess is not None else 0.5)

    # ---------------------------------------------------------------- symbols
    @property
    def free_names(self) -> tuple[str, ...]:
        return tuple(n for n, _ in self.free)

    @property
    def symbolic(self) -> bool:
        return bool(self.free or self.parameters)

    def symbolic_params(self) -> RobotParams:
        """The base robot with the free and parametric fields as SX symbols named after them."""
        return RobotParams.symbolic(self.free_names + self.parameters, self.base)

    def static_variables(self) -> tuple[StaticVariable, ...]:
        """θ_robot (the free fields, scaled by their guess) and θ_step (a free step)."""
        out = []
        if self.free:
            lb, ub = (np.array([b[k] for _, b in self.free]) for k in (0, 1))
            guess = np.clip([float(getattr(self.base, n)) for n in self.free_names], lb, ub)
            out.append(StaticVariable("robot", len(self.free), lb, ub, np.abs(guess), guess))
        if self.step is not None:
            out.append(StaticVariable("step", 1, *self.step, self.step_guess, self.step_guess))
        return tuple(out)

    def mesh_step(self, step: float) -> float:
        """The step length [m] of the default-intervals rule: the upper bound of a free step."""
        return self.step[1] if self.step is not None else step

    def rules(self, params: RobotParams) -> list[tuple[str, ca.SX, float, float]]:
        """Constraints (name, expression of the symbols, lb, ub) that keep the geometry valid
        where bounds do not: a − b ≤ −GAP for each ordered pair with a symbolic side, and
        the total mass with the free masses at their base values (2·(m0 + m1 + m2) + m3
        unchanged by them) when a mass is free."""
        names, free, out = set(self.free_names + self.parameters), set(self.free_names), []
        for a, b in ORDERED:  # one free side and a fixed other: its bounds keep the order
            if {a, b} <= names and {a, b} & free:
                out.append((f"{a}_below_{b}", getattr(params, a) - getattr(params, b), -np.inf, -GAP))
        if free & set(MASSES):  # the free masses keep their share: the total at the base's
            held = params.replace(**{n: getattr(self.base, n) for n in free & set(MASSES)})
            out.append(("total_mass", params.total_mass - held.total_mass, 0.0, 0.0))
        return out


def _check_box(name: str, lb: float, ub: float, base: RobotParams, box: dict) -> None:
    """A field's bounds: finite, 0 < lb < ub (r ≥ 0 for a radius), and below a fixed partner
    of an ordered pair (r1 < l1 …)."""
    if not (np.isfinite(lb) and np.isfinite(ub) and lb < ub):
        raise ParameterError(f"{name}: bounds need finite lb < ub, got {lb:g}:{ub:g}")
    if lb <= 0:
        raise ParameterError(f"{name}: bounds must be > 0, got {lb:g}:{ub:g}")
    for a, b in ORDERED:
        if name == a and b not in box and not ub < float(getattr(base, b)):
            raise ParameterError(f"{name}: upper bound {ub:g} must be < {b} = {float(getattr(base, b)):g}")
        if name == b and a not in box and not lb > float(getattr(base, a)):
            raise ParameterError(f"{name}: lower bound {lb:g} must be > {a} = {float(getattr(base, a)):g}")


def optimal_params(design: Design, static: dict, values: dict | None = None) -> RobotParams:
    """The numeric robot at the solve's θ_robot (``static["robot"]``) and the NLP
    parameters' ``values`` {field: value} (default: the base's).  θ is clipped to its
    bounds: Ipopt relaxes them by 1e-8 (relative), and a design on a bound should read
    as the bound."""
    changes = dict(values or {})
    if design.free:
        theta = np.asarray(static["robot"], float).ravel()
        lb, ub = (np.array([b[k] for _, b in design.free]) for k in (0, 1))
        changes.update(zip(design.free_names, map(float, np.clip(theta, lb, ub))))
    return design.base.replace(**changes)


def active_bounds(design: Design, params: RobotParams, step: float | None = None,
                  rel: float = 1e-4) -> dict[str, str | None]:
    """Per free field (and ``"step"``): 'lower' or 'upper' if the optimum lies within
    rel·(ub − lb) of that bound, else None."""
    boxes = list(design.free) + ([("step", design.step)] if design.step is not None else [])
    out = {}
    for name, (lb, ub) in boxes:
        v = step if name == "step" else float(getattr(params, name))
        tol = rel * (ub - lb)
        out[name] = "lower" if v - lb <= tol else "upper" if ub - v <= tol else None
    return out


def concretize(sol, design: Design, values: dict | None = None):
    """The solution on the numeric optimal robot: a numeric model and builder, the task at
    the optimal step, the NLP parameters at ``values`` (default: the task's); the Result
    itself is unchanged (its charts' coordinates are the
    same for every robot)."""
    static = sol.result.static
    params = optimal_params(design, static, dict(sol.task.robot) if values is None else values)
    model = BipedModel(sol.model.knee, params)
    task = dataclasses.replace(sol.task, robot=())  # numeric now
    if design.step is not None:
        d = float(np.clip(np.asarray(static["step"]).ravel()[0], *design.step))
        task = dataclasses.replace(task, step=d)
    return dataclasses.replace(sol, model=model, task=task, builder=sol.builder.on_model(model))


def design_report(design: Design, sol) -> dict:
    """The JSON's ``design`` entry: free fields with bounds and active bounds, the step."""
    active = active_bounds(design, sol.model.params, sol.task.step if design.step else None)
    return {"free": list(design.free_names), "parameters": list(design.parameters),
            "bounds": {n: list(b) for n, b in design.free},
            "step_free": design.step is not None,
            "step_bounds": list(design.step) if design.step is not None else None,
            "active_bounds": active,
            "optimum": {n: float(getattr(sol.model.params, n)) for n in design.free_names}}


class BoundModel:
    """A model's Functions with its parameter symbols p passed: ``m.D(X)`` is
    ``model.D(X, p)``, an expression of X and the symbolic fields (the model itself where
    the parameters are numeric)."""

    def __init__(self, model: BipedModel) -> None:
        self.model, self.knee, self.params = model, model.knee, model.params
        self._p = model.parameter_symbols

    def _bind(self, fn: ca.Function):
        return (lambda *args: fn(*args, self._p)) if self._p.numel() else fn

    def __getattr__(self, name: str):  # D, H, C, Q, B, energy, points
        return self._bind(getattr(self.model, name))

    def point(self, name: str):
        return self._bind(self.model.point(name))

    def contact_point(self, side: str, mode: str):
        return self._bind(self.model.contact_point(side, mode))

    def contact_jacobian(self, side: str, mode: str):
        return self._bind(self.model.contact_jacobian(side, mode))


#: where a free step that found no optimum starts again (:meth:`DesignSolver._from_fixed_steps`),
#: as fractions of the way from the step's lower bound to its start: 0.4 and 0.6 m for the
#: bounds 0.2–1.0 m started at 0.6 m
FIXED_STEP_STARTS = (1.0, 0.5)


class DesignSolver:
    """A :class:`~gaits.solve.GaitSolver` of a design whose solutions come back on the
    numeric robot (:func:`concretize`), so that verification and refinement
    (:mod:`gaits.refine`) treat them as any other solve.

    ``robot`` gives the NLP-parameter fields' values, ((field, value), …), used where a
    call gives none (a refined mesh is solved at the same values); :meth:`at` gives the
    same solver at other values (its NLPs are shared).  A solution keeps no
    ``alternatives``: another optimum is another robot, which this solution's numeric
    model is not.
    """

    def __init__(self, inner, design: Design, robot: tuple = ()) -> None:
        self.inner, self.design, self.robot = inner, design, tuple(robot)
        self._fixed = None  # the fixed-step solver of _from_fixed_steps, built when first needed

    def __getattr__(self, name: str):  # model, gait, cost, method, intervals, builder …
        if name == "inner":  # not set yet (a copy being made): no recursion
            raise AttributeError(name)
        return getattr(self.inner, name)

    def at(self, robot: tuple) -> "DesignSolver":
        """This solver at other NLP-parameter values."""
        return DesignSolver(self.inner, self.design, robot)

    def after_unverified(self, sol: GaitSolution) -> GaitSolution | None:
        """None: a design has no other route for an optimum that failed its verification
        (:meth:`gaits.fallback.TerrainFallbacks.after_unverified` is a fixed robot's)."""
        return None

    def with_intervals(self, intervals: int) -> "DesignSolver":
        """The design solved on another mesh (for uniform refinement)."""
        return DesignSolver(self.inner.with_intervals(intervals), self.design, self.robot)

    def concrete(self, sol):
        """``sol`` on its numeric optimal robot and step (:func:`concretize`), without its
        alternatives (they are the symbolic robot's)."""
        return dataclasses.replace(concretize(sol, self.design), alternatives=[])

    def solve(self, speed: float, step: float, warm_start=None, cost: str | None = None,
              robot: tuple = ()):
        """:meth:`GaitSolver.solve`, on the numeric robot; a free step that finds no optimum
        from its own starts is tried again from fixed steps (:meth:`_from_fixed_steps`)."""
        robot = robot or self.robot
        sol = self.inner.solve(speed, step, warm_start, cost, robot=robot)
        if not (sol.success or warm_start is not None or robot or self.design.step is None or self.design.symbolic):
            sol = self._from_fixed_steps(sol, speed, cost)  # a free step alone, on a numeric robot
        return self.concrete(sol)

    def _from_fixed_steps(self, failed, speed: float, cost: str | None):
        """``failed``'s gait solved on each fixed step d_k = d_lo + f_k·(d_0 − d_lo) of
        :data:`FIXED_STEP_STARTS` (d_lo the step's lower bound, d_0 its start), then with the
        step free from each fixed optimum; the cheapest free optimum, or ``failed`` when none
        converges.  Seen: heel-toe with a free step at 0.5 and 1.0 m/s, seeded from ss's
        free-step optimum (0.29–0.34 m steps), ends in Restoration_Failed or at 3000
        iterations for both knees; from a fixed 0.6 m step's optimum (CK, 40 intervals) it
        converges in 4 s.  The ``fixed_step_start`` event records each start."""
        if self._fixed is None:
            self._fixed = self.inner.on_fixed_step()
        lo, start = self.design.step[0], self.design.step_guess
        attempts, starts, best = list(failed.attempts), [], None
        for f in FIXED_STEP_STARTS:
            d = lo + f * (start - lo)
            fixed = self._fixed.solve(speed, d, None, cost)
            attempts += fixed.attempts
            entry = dict(step=d, fixed_status=fixed.result.status, fixed_cost=fixed.result.cost)
            if fixed.success:
                free = self.inner.solve(speed, start, fixed.result.as_guess(), cost)
                attempts += free.attempts
                entry.update(status=free.result.status, cost=free.result.cost)
                if free.success and (best is None or free.result.cost < best.result.cost):
                    best = free
            starts.append(entry)
        event = dict(kind="fixed_step_start", failed=failed.result.status, starts=starts)
        out = best if best is not None else failed
        return dataclasses.replace(out, attempts=attempts, events=failed.events + [event] + (
            out.events if out is not failed else []))

    def solve_near(self, speed: float, step: float, guess, cost: str | None = None,
                   known: tuple[float, ...] = (), robot: tuple = ()):
        """:meth:`GaitSolver.solve_near`, on the numeric robot (None: a known optimum)."""
        sol = self.inner.solve_near(speed, step, guess, cost, known, robot=robot or self.robot)
        return None if sol is None else self.concrete(sol)

    def solve_on(self, mesh, speed: float, step: float, guess, cost: str | None = None,
                 ipopt: dict | None = None, robot: tuple = ()):
        """:meth:`GaitSolver.solve_on`, on the numeric robot."""
        return self.concrete(self.inner.solve_on(mesh, speed, step, guess, cost, ipopt,
                                                 robot=robot or self.robot))
