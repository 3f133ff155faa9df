"""Replay a solved gait in MuJoCo: feedforward torques plus feedback, MuJoCo's own contacts.

The plan is one step (``biped solve``'s CSV): left foot in stance at the origin, the step ending
with the right foot landing, after which the legs are relabeled (q0, q1, q2) ↔ (q5, q4, q3).
The replay walks several steps by seeing the robot, at every instant, through that relabeling:

- **plan frame**: the MuJoCo state Xe with the legs relabeled when the right foot is in stance
  (``P·Xe``) and the hip's x measured from the stance footprint, so the stance leg is always
  "L" as in the CSV (and the torques Γ are mapped back by the joints' relabeling);
- **phase** s = (xH − x_footprint − xH_plan(0)) / d ∈ [0, 1]: the hip's horizontal progress over
  the stance footprint per step length d indexes the reference (not the time), so a slow or
  fast step meets the plan where the robot actually is; the footprint is the stance ankle's x
  when that foot landed;
- **touchdown**: the swing sole's normal force in MuJoCo exceeding ``TOUCHDOWN_FORCE`` (of the
  robot's weight), once s > ``TOUCHDOWN_MIN_PHASE``, with the swing ankle more than
  ``TOUCHDOWN_MIN_STEP``·d ahead of the stance ankle and ``TOUCHDOWN_MIN_TIME`` of the planned
  step time after the last touchdown, switches the stance leg and counts a step.

Two control laws, both on top of the plan's torques Γ_plan(s), clipped at the torque bound:

- ``pd``: joint-space PD on θ = [q1−q0, q2−q1, q6−q2, q6−q3, q3−q4, q4−q5],
  Γ = Γ_plan + G⁻ᵀ·(Kp·(θ_ref − θ) + Kd·(θ̇_ref·r − θ̇)), where G = ∂φ/∂θ maps the joint
  angles to the motor angles (RK knee motor: r1/(r1+r2)) so the gains are joint stiffnesses,
  and r = ẋH/ẋH_plan(s) (clipped to ``RATE_LIMITS``) is the phase rate, dθ_ref/dt = θ_ref'(s)·ṡ;
- ``computed-torque``: with the model's D, H, Q, B and contact Jacobians and the plan's contact
  wrenches F_plan(s), Γ solves the six rows q1 … q6 of B·Γ = D·Ẍ* + H + Q − Σ Acᵀ·F_plan
  (the rows q0, xH, zH are the stance foot's ground wrench's to balance), with
  Ẍ* = Ẍ_plan·r² + ω²·(X_ref − X) + 2ζω·(Ẋ_ref·r − Ẋ) on all nine coordinates.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import casadi as ca
import numpy as np

from biped.io import DX, DDX, FORCES, TORQUES, InputFileError, read_trajectory
from biped.mj import SOLES, MjBiped
from models import COORDINATES, BipedModel, RobotParams
from models._io import atomic_write_text
from models.kinematics import joint_angles, relabel_matrix

CONTROLS = ("pd", "computed-torque")
INDEXES = ("phase", "time")  # what indexes the reference: the hip's progress, or the time
#: names of Γ1 … Γ6 in the plan frame: the stance leg is the plan's left leg
ROLES = ("stance_ankle", "stance_knee", "stance_hip", "swing_hip", "swing_knee", "swing_ankle")
TOUCHDOWN_FORCE = 0.05  # swing sole normal force that counts as a landing [fraction of m·g]
TOUCHDOWN_MIN_PHASE = 0.5  # no landing is looked for before this phase
TOUCHDOWN_MIN_STEP = 0.5  # ... nor with the swing ankle less than this many d ahead [1]
TOUCHDOWN_MIN_TIME = 0.3  # ... nor sooner than this many planned step times [1]
RATE_LIMITS = (0.0, 2.0)  # clip of the phase rate r = ẋH / ẋH_plan(s)
FALL_HEIGHT = 0.8  # fell when the hip drops below this fraction of the plan's lowest hip [1]
STALL_FACTOR = 3.0
TIMESTEP = 2e-4  # a step taking this many planned step times has stalled


@dataclass(frozen=True)
class Gains:
    """Feedback gains.

    Attributes
    ----------
    kp, kd : PD joint stiffness [N·m/rad] and damping [N·m·s/rad]
    omega, zeta : computed-torque natural frequency [rad/s] and damping ratio [1]
    """

    kp: float = 4000.0
    kd: float = 150.0
    omega: float = 20.0
    zeta: float = 1.0


# ------------------------------------------------------------------- the plan
@dataclass
class Plan:
    """One solved step, indexed by its phase s ∈ [0, 1] (rows of the CSV in time order)."""

    knee: str
    params: RobotParams
    step: float  # d [m]
    speed: float  # [m/s]
    s: np.ndarray  # (n,) phase of each row
    columns: dict[str, np.ndarray]  # (n, k) blocks: X, dX, ddX, G, FL, FR

    @classmethod
    def load(cls, csv_path: Path, json_path: Path) -> "Plan":
        """Read ``biped solve``'s CSV and JSON; raises :class:`InputFileError`."""
        try:
            meta = json.loads(Path(json_path).read_text())
            knee, step, speed = meta["knee"], float(meta["step"]), float(meta["speed"])
            params = RobotParams.from_dict(meta["params"])
        except FileNotFoundError:
            raise InputFileError(f"{json_path}: summary JSON not found (give it with --json)") from None
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise InputFileError(f"{json_path}: not a biped solve summary ({exc})") from None
        data = read_trajectory(csv_path)
        keep = np.concatenate([[True], np.diff(data["t"]) > 0])  # phase boundaries appear twice
        block = {"X": list(COORDINATES), "dX": DX, "ddX": DDX, "G": TORQUES,
                 "FL": FORCES[:3], "FR": FORCES[3:]}
        cols = {k: np.column_stack([data[n][keep] for n in names]) for k, names in block.items()}
        xH = cols["X"][:, COORDINATES.index("xH")]
        s = (xH - xH[0]) / step
        if np.any(np.diff(s) <= 0):
            raise InputFileError(f"{csv_path}: the hip does not move forward at every row; "
                                 "the replay indexes the plan by the hip's progress")
        return cls(knee, params, step, speed, s, cols)

    @property
    def hip_x0(self) -> float:
        """xH at the step's start, from the stance ankle [m]."""
        return float(self.columns["X"][0, COORDINATES.index("xH")])

    @property
    def duration(self) -> float:
        """Planned step time d / v [s]."""
        return self.step / self.speed

    def at(self, s: float) -> dict[str, np.ndarray]:
        """Every block linearly interpolated at phase s (clipped to [0, 1])."""
        s = min(max(s, 0.0), 1.0)
        i = int(np.clip(np.searchsorted(self.s, s) - 1, 0, len(self.s) - 2))
        w = (s - self.s[i]) / (self.s[i + 1] - self.s[i])
        return {k: (1 - w) * v[i] + w * v[i + 1] for k, v in self.columns.items()}


# --------------------------------------------------------- frames and terms
class Terms:
    """Constant matrices and the model's Functions the controllers need (numeric)."""

    def __init__(self, model: BipedModel) -> None:
        X = ca.SX.sym("X", 9)
        self.T = np.array(ca.Function("T", [X], [ca.jacobian(joint_angles(X), X)])(np.zeros(9)))
        self.P = np.array(relabel_matrix())
        self.R = self.T @ self.P @ np.linalg.pinv(self.T)  # θ(P·X) = R·θ(X): joints reversed
        B0 = np.array(model.B(np.zeros(9)))
        self.G = B0.T @ np.linalg.pinv(self.T)  # φ = G·θ (constant: φ linear in X)
        self.model = model

    def to_plan(self, X: np.ndarray, dX: np.ndarray, stance: str, footprint: float):
        """World (X, dX) → plan frame: legs relabeled when the right foot is in stance."""
        if stance == "R":
            X, dX = self.P @ X, self.P @ dX
        X = X.copy()
        X[COORDINATES.index("xH")] -= footprint
        return X, dX

    def torques_to_world(self, G: np.ndarray, stance: str) -> np.ndarray:
        return self.R @ G if stance == "R" else G


def pd_law(terms: Terms, ref: dict, X: np.ndarray, dX: np.ndarray, rate: float,
           gains: Gains) -> np.ndarray:
    """Γ = Γ_plan + G⁻ᵀ·(Kp·(θ_ref − θ) + Kd·(θ̇_ref·r − θ̇)) [N·m] (plan frame)."""
    T = terms.T
    e, de = T @ (ref["X"] - X), T @ (ref["dX"] * rate - dX)
    return ref["G"] + np.linalg.solve(terms.G.T, gains.kp * e + gains.kd * de)


#: coordinates the stance foot's ground wrench holds (plan frame): their rows of the equation
#: of motion are left to the ground, the other six determine the six motor torques
GROUND_HELD = ("q0", "xH", "zH")


def computed_torque_law(terms: Terms, ref: dict, X: np.ndarray, dX: np.ndarray, rate: float,
                        gains: Gains) -> np.ndarray:
    """Motor torques [N·m] realizing Ẍ* with the plan's contact wrenches: the rows of
    D·Ẍ* + H + Q − Σ Acᵀ·F_plan = B·Γ but those of :data:`GROUND_HELD`, solved for Γ."""
    m, w, z = terms.model, gains.omega, gains.zeta
    acc = ref["ddX"] * rate ** 2 + w * w * (ref["X"] - X) + 2 * z * w * (ref["dX"] * rate - dX)
    rhs = np.array(m.D(X) @ acc + m.H(X, dX) + m.Q(X)).ravel()
    for side, F in (("L", ref["FL"]), ("R", ref["FR"])):
        if np.any(F):
            rhs -= np.array(m.contact_jacobian(side, "flat")(X)).T @ F
    rows = [COORDINATES.index(c) for c in COORDINATES if c not in GROUND_HELD]
    return np.linalg.solve(np.array(m.B(X))[rows], rhs[rows])


LAWS = {"pd": pd_law, "computed-torque": computed_torque_law}


# -------------------------------------------------------------- the replay
@dataclass
class Walk:
    """What happens during a replay (world frame unless said)."""

    stance: str = "L"
    footprint: float = 0.0  # stance ankle x when it landed [m]
    touchdowns: list[float] = field(default_factory=list)  # [s]
    hip_x_at_touchdown: list[float] = field(default_factory=list)  # [m]
    t_step: float = 0.0  # when the current step began [s]
    fell_at: float | None = None
    fall_reason: str | None = None
    worst_error: np.ndarray = field(default_factory=lambda: np.zeros(6))  # plan frame [rad]
    peak_torque: np.ndarray = field(default_factory=lambda: np.zeros(6))  # plan frame [N·m]


def initial_state(sim: MjBiped, plan: Plan) -> None:
    """The CSV's first row, lifted so that the stance sole rests on the floor (z = 0)."""
    X, dX = plan.columns["X"][0].copy(), plan.columns["dX"][0]
    sim.set_state(X, dX)
    lowest = min(sim.site("heel_L")[1], sim.site("toe_L")[1])
    X[COORDINATES.index("zH")] -= lowest
    sim.set_state(X, dX)


def _fall(sim: MjBiped, contacts: dict[str, float], zH: float, low: float) -> str | None:
    others = sorted(set(contacts) - set(SOLES.values()))
    if others:
        return f"{', '.join(others)} touched the floor"
    if zH < low:
        return f"hip height {zH:.3f} m below {low:.3f} m"
    return None


def _landed(sim: MjBiped, plan: Plan, walk: Walk, s: float, force: float) -> bool:
    """A touchdown of the swing foot: its sole's normal force ``force`` [fraction of m·g] over
    ``TOUCHDOWN_FORCE``, late enough in the step (phase and time) and a step ahead of the
    stance foot, so that a skimming swing foot or a shuffle is never counted as a step."""
    swing = "R" if walk.stance == "L" else "L"
    ahead = (sim.site(f"ankle_{swing}")[0] - sim.site(f"ankle_{walk.stance}")[0]) / plan.step
    late = (sim.data.time - walk.t_step) / plan.duration
    return (force > TOUCHDOWN_FORCE and s > TOUCHDOWN_MIN_PHASE and ahead > TOUCHDOWN_MIN_STEP
            and late > TOUCHDOWN_MIN_TIME)


def _control_step(sim: MjBiped, plan: Plan, terms: Terms, walk: Walk, law, gains: Gains,
                  bound: float, index: str) -> float:
    """Set the motors for the current state; returns the phase s (see :data:`INDEXES`)."""
    Xw, dXw = sim.state()
    X, dX = terms.to_plan(Xw, dXw, walk.stance, walk.footprint)
    ix = COORDINATES.index("xH")
    if index == "phase":
        s = (X[ix] - plan.hip_x0) / plan.step
    else:
        s = (sim.data.time - walk.t_step) / plan.duration
    ref = plan.at(s)
    rate = float(np.clip(dX[ix] / max(ref["dX"][ix], 1e-6), *RATE_LIMITS))
    G = np.clip(law(terms, ref, X, dX, rate, gains), -bound, bound)
    walk.worst_error = np.maximum(walk.worst_error, np.abs(terms.T @ (ref["X"] - X)))
    walk.peak_torque = np.maximum(walk.peak_torque, np.abs(G))
    sim.set_torques(terms.torques_to_world(G, walk.stance))
    return s


def simulate(plan: Plan, steps: int, control: str = "pd", gains: Gains = Gains(),
             torque_bound: float = 200.0, index: str = "phase",
             record: Callable[[MjBiped], None] | None = None) -> tuple[Walk, MjBiped]:
    """Walk ``steps`` steps of ``plan`` in MuJoCo until they are done, it falls or stalls.

    Parameters
    ----------
    plan : the solved step
    steps : number of touchdowns to reach
    control : one of :data:`CONTROLS`
    gains : feedback gains
    torque_bound : |Γ| clip of every motor [N·m]
    index : 'phase' (the hip's progress) or 'time' (time since the step's touchdown / d·v⁻¹)
    record : called with the simulation every 10 ms (e.g. to draw frames)
    """
    import mujoco

    sim = MjBiped(plan.params, plan.knee, torque_bound)
    sim.model.opt.timestep = TIMESTEP
    terms, law, walk = Terms(BipedModel(plan.knee, plan.params)), LAWS[control], Walk()
    initial_state(sim, plan)
    weight = float(plan.params.total_mass) * float(plan.params.g)
    low = FALL_HEIGHT * float(plan.columns["X"][:, COORDINATES.index("zH")].min())
    dt = sim.model.opt.timestep
    every = max(1, int(round(0.01 / dt)))
    k = 0
    while len(walk.touchdowns) < steps:
        s = _control_step(sim, plan, terms, walk, law, gains, torque_bound, index)
        mujoco.mj_step(sim.model, sim.data)
        k += 1
        if record is not None and k % every == 0:
            record(sim)
        t = sim.data.time
        contacts = sim.floor_contacts()
        reason = _fall(sim, contacts, sim.data.qpos[sim.model.joint("hip_z").qposadr[0]], low)
        if reason is None and t - walk.t_step > STALL_FACTOR * plan.duration:
            reason = f"step {len(walk.touchdowns) + 1} not finished after {t - walk.t_step:.2f} s"
        if reason is not None:
            walk.fell_at, walk.fall_reason = float(t), reason
            break
        swing = "R" if walk.stance == "L" else "L"
        if _landed(sim, plan, walk, s, contacts.get(SOLES[swing], 0.0) / weight):
            walk.touchdowns.append(float(t))
            walk.hip_x_at_touchdown.append(float(sim.state()[0][COORDINATES.index("xH")]))
            walk.stance, walk.footprint = swing, float(sim.site(f"ankle_{swing}")[0])
            walk.t_step = t
    return walk, sim


# ------------------------------------------------------------------ report
def report(plan: Plan, walk: Walk, steps: int, control: str, gains: Gains,
           torque_bound: float, sim: MjBiped, index: str = "phase") -> dict:
    """The replay's figures (JSON-ready): distances [m], speeds [m/s], times [s], errors
    [rad] and torques [N·m]; errors and torques per joint role (:data:`ROLES`), the largest
    of all steps."""
    x0 = float(plan.hip_x0)
    if walk.touchdowns:
        t_end, x_end = walk.touchdowns[-1], walk.hip_x_at_touchdown[-1]
    else:
        t_end, x_end = float(sim.data.time), float(sim.state()[0][COORDINATES.index("xH")])
    plan_peak = np.abs(plan.columns["G"]).max(axis=0)
    return {
        "knee": plan.knee, "control": control, "index": index, "gains": asdict(gains),
        "steps_requested": steps, "steps_completed": len(walk.touchdowns),
        "completed": len(walk.touchdowns) >= steps,
        "fell": walk.fell_at is not None, "fell_at": walk.fell_at, "fall_reason": walk.fall_reason,
        "touchdown_times": walk.touchdowns, "hip_x_at_touchdown": walk.hip_x_at_touchdown,
        "distance": x_end - x0, "planned_distance": plan.step * len(walk.touchdowns),
        "mean_speed": (x_end - x0) / t_end if t_end > 0 else 0.0, "planned_speed": plan.speed,
        "worst_tracking_error": float(walk.worst_error.max()),
        "tracking_error": dict(zip(ROLES, walk.worst_error.tolist())),
        "peak_torque": dict(zip(ROLES, walk.peak_torque.tolist())),
        "planned_peak_torque": dict(zip(ROLES, plan_peak.tolist())),
        "torque_bound": torque_bound,
    }


def write_report(rep: dict, path: Path) -> None:
    atomic_write_text(path, json.dumps(rep, indent=2, allow_nan=False) + "\n")


def summary_lines(rep: dict) -> list[str]:
    """A short human-readable summary of :func:`report`'s dict."""
    lines = [f"{rep['knee']} replay ({rep['control']}, {rep['index']}-indexed): {rep['steps_completed']}/"
             f"{rep['steps_requested']} steps, hip {rep['distance']:.3f} m "
             f"(planned {rep['planned_distance']:.3f} m)",
             f"  mean speed {rep['mean_speed']:.3f} m/s (planned {rep['planned_speed']:.3f})"
             f"  worst tracking error {rep['worst_tracking_error']:.3f} rad"]
    peaks = "  ".join(f"{j} {rep['peak_torque'][j]:.0f}/{rep['planned_peak_torque'][j]:.0f}"
                      for j in ROLES)
    lines.append(f"  peak |torque| replay/plan [N·m]: {peaks}")
    if rep["fell"]:
        lines.append(f"  FELL at t = {rep['fell_at']:.3f} s: {rep['fall_reason']}")
    return lines
