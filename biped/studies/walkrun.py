"""Walking against running (``make walk-run``): the ``biped compare --step free`` folders of
ss, heel-toe and run, gathered into one table per knee, criterion and speed.

From ``FOLDER/GAIT/summary.csv`` (one per gait of :data:`GAITS`) it writes in FOLDER:

- ``summary.csv``: one row per gait, knee, criterion and speed (:data:`COLUMNS`), every row
  kept whatever its status (a failed or unverified row is never dropped); ``binding`` names
  the motors whose peak |Γ| reaches the torque bound, ``flight_share`` is a run's flight
  time over its step time;
- ``cheapest.csv``: per landing rule (:data:`WALKING`), knee, criterion and speed the
  cheapest *verified* gait among the rule's walks and run;
- ``crossover.csv``: per landing rule, knee and criterion the walk–run crossover (:func:`crossover`);
- ``cost_vs_speed.png`` and ``step_vs_speed.png`` (:mod:`biped.figures.walkrun`).

It also writes the running table of ``make running``, ``running.csv``, from every
``biped solve`` of a folder (NAME.json and its rows). Columns of ``running.csv``:

knee, speed [m/s], step [m], torque_bound [N·m], cost, status, verified
stance, flight [s]          the durations of the phases on the ground and in the air
landing_speed [m/s]         largest |ṗ| of a landing point just before the impact
landing_normal_speed [m/s]  its component into the ground
impact_loss [J]             ½·ΔẊᵀ·D·ΔẊ of the step's impacts (:mod:`gaits.landing`)
binding                     each motor at the bound, |Γ| ≥ bound − 1e-3 N·m, with the phase
                            and the share of that phase's rows where it is, "knee_L stance 38%"

Run it as ``python -m biped.studies.walkrun FOLDER`` (walk-run) or ``python -m
biped.studies.walkrun --running FOLDER`` (the running table).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from biped.batch.summary import read_summary, rows_csv, write_rows
from biped_fileio import atomic_write_text
from gaits.definitions import Constraints
from gaits.trajectory import Trajectory
from models import JOINTS

GAITS = ("ss", "ss-soft", "heel-toe", "run")
#: The walking gaits each running is compared with: as the built-in walks are (their landings
#: only from above), or ss with its landings as soft as the run's (docs/gaits/ss-soft.toml,
#: ≤ 1 m/s); the run's flight landing is bounded in both (Constraints.flight_landing_speed).
WALKING = {"free walking landings": ("ss", "heel-toe"), "every landing <= 1 m/s": ("ss-soft",)}
SERIES = (("CK", "torque"), ("RK", "torque"), ("RK", "joint-torque"))
COLUMNS = ("gait", "knee", "criterion", "speed", "cost", "step", "verified", "status", "binding",
           "flight_share", "csv")
#: |Γ| within this of the bound counts as binding [N·m] (Ipopt's bound tolerance is 1e-8 relative)
BINDING_TOLERANCE = 1e-3


RUNNING_COLUMNS = ("knee", "speed", "step", "torque_bound", "cost", "status", "verified", "stance", "flight",
           "landing_speed", "landing_normal_speed", "impact_loss", "binding", "csv")


def binding(tr: Trajectory, bound: float | None) -> str:
    """The motors at the bound, per phase, with the share of the phase's rows [%]."""
    if bound is None:
        return ""
    at = np.abs(tr.G) >= bound - BINDING_TOLERANCE
    out = []
    for j, joint in enumerate(JOINTS):
        for rows in tr.phase_rows():
            share = at[rows, j].mean()
            if share > 0:
                out.append(f"{joint} {tr.phase[rows[0]]} {100 * share:.0f}%")
    return ", ".join(out)


def durations(tr: Trajectory) -> dict[str, float]:
    """Time [s] on the ground (a foot down) and in flight (both feet up) over the step."""
    air = (np.asarray(tr.contact_L) == "none") & (np.asarray(tr.contact_R) == "none")
    out = {"stance": 0.0, "flight": 0.0}
    for rows in tr.phase_rows():
        out["flight" if air[rows].all() else "stance"] += float(tr.t[rows[-1]] - tr.t[rows[0]])
    return out


def running_row(folder: Path, json_path: Path) -> dict:
    """One row of ``running.csv`` from a ``biped solve`` JSON."""
    data = json.loads(json_path.read_text())
    bound = data["constraints"].get("torque_bound")
    row = dict(knee=data["knee"], speed=data["speed"], step=data["step"], torque_bound=bound,
               cost=data["cost"], status=data["ipopt_status"], verified=data.get("verified") is True,
               csv=data["csv"])
    figures = data.get("verification", {})
    row.update({k: figures.get(k, float("nan")) for k in ("landing_speed", "landing_normal_speed", "impact_loss")})
    if data["success"]:
        tr = Trajectory.from_csv(folder / data["csv"])
        row.update(durations(tr), binding=binding(tr, bound))
    return row


def flight_share(folder: Path, csv: str) -> float:
    """Flight time over step time of a run's rows [-] (0 without flight)."""
    tr = Trajectory.from_csv(folder / csv)
    air = (np.asarray(tr.contact_L) == "none") & (np.asarray(tr.contact_R) == "none")
    flight = sum(tr.t[rows[-1]] - tr.t[rows[0]] for rows in tr.phase_rows() if air[rows].all())
    return float(flight / (tr.t[-1] - tr.t[0]))


def gather(folder: Path, bound: float | None = Constraints().torque_bound) -> list[dict]:
    """The rows of every gait's ``summary.csv`` under ``folder`` (:data:`COLUMNS`), in the
    order gait, knee, criterion, speed; a gait whose folder is missing gives no rows."""
    out = []
    for gait in GAITS:  # GAIT/ and any GAIT@PART/ (speeds solved apart, make walk-run WALK_RUN_PART)
        for path in sorted(folder.glob(f"{gait}/summary.csv")) + sorted(folder.glob(f"{gait}@*/summary.csv")):
            out += _gait_rows(folder, gait, path, bound)
    return sorted(out, key=lambda r: (GAITS.index(r["gait"]), r["knee"], r["criterion"], r["speed"]))


def _gait_rows(folder: Path, gait: str, path: Path, bound: float | None) -> list[dict]:
    """The rows of one gait's ``summary.csv`` at ``path`` (:func:`gather`)."""
    out, here = [], path.parent
    for r in read_summary(path):
        ok = r["success"] == "True"
        binding = [j for j in JOINTS if ok and bound is not None and float(r[f"peak_{j}"]) >= bound - BINDING_TOLERANCE]
        share = flight_share(here, r["csv"]) if ok and gait == "run" else float("nan")
        out.append(dict(gait=gait, knee=r["knee"], criterion=r["criterion"], speed=float(r["speed"]),
                        cost=float(r["cost"]) if ok else float("nan"), step=float(r["step"]),
                        verified=r["verified"] == "True", status=r["status"], binding=" ".join(binding),
                        flight_share=share, csv=f"{here.name}/{r['csv']}"))
    return out


def cheapest(rows: list[dict], gaits: tuple[str, ...] = GAITS) -> list[dict]:
    """Per knee, criterion and speed, the verified row of least cost among ``gaits`` (none
    verified: a row with gait '' and the status 'none verified')."""
    out = []
    for knee, criterion in SERIES:
        mine = [r for r in rows if (r["knee"], r["criterion"]) == (knee, criterion) and r["gait"] in gaits]
        for v in sorted({r["speed"] for r in mine}):
            ok = [r for r in mine if r["speed"] == v and r["verified"]]
            best = min(ok, key=lambda r: r["cost"]) if ok else None
            out.append(dict(knee=knee, criterion=criterion, speed=v, gait=best["gait"] if best else "",
                            cost=best["cost"] if best else float("nan"), step=best["step"] if best else float("nan"),
                            status="verified" if best else "none verified"))
    return out


def crossover(rows: list[dict], knee: str, criterion: str,
              walking: tuple[str, ...] = WALKING["free walking landings"]) -> dict:
    """The walk–run crossover of one knee and criterion.

    At each speed v with a verified run and a verified walk (the cheapest of the gaits
    ``walking``), Δ(v) = C_run(v) − C_walk(v).  The crossover is the speed where Δ changes sign
    from + to − for the last time, linearly interpolated between the two speeds around it,
    v* = v₁ − Δ₁·(v₂ − v₁)/(Δ₂ − Δ₁); 'walk' or 'run' when Δ keeps its sign over the speeds
    compared, and '' when no speed has both.
    """
    mine = [r for r in rows if (r["knee"], r["criterion"]) == (knee, criterion) and r["verified"]]
    diffs = []
    for v in sorted({r["speed"] for r in mine}):
        run = [r["cost"] for r in mine if r["speed"] == v and r["gait"] == "run"]
        walk = [r["cost"] for r in mine if r["speed"] == v and r["gait"] in walking]
        if run and walk:
            diffs.append((v, min(run) - min(walk)))
    out = dict(knee=knee, criterion=criterion, speeds_compared=" ".join(f"{v:g}" for v, _ in diffs),
               crossover_speed=float("nan"), between="", cheaper="")
    if not diffs:
        return out
    changes = [k for k in range(1, len(diffs)) if diffs[k - 1][1] > 0 >= diffs[k][1]]
    if not changes:
        out["cheaper"] = "walk" if all(d > 0 for _, d in diffs) else "run" if all(d < 0 for _, d in diffs) \
            else "mixed"  # Δ = C_run − C_walk
        return out
    (v1, d1), (v2, d2) = diffs[changes[-1] - 1], diffs[changes[-1]]
    out.update(crossover_speed=v1 - d1 * (v2 - v1) / (d2 - d1), between=f"{v1:g}-{v2:g}", cheaper="run above")
    return out


def write_tables(folder: Path) -> list[Path]:
    """summary.csv, cheapest.csv and crossover.csv of ``folder`` (atomic writes), and the figures."""
    from biped.figures.walkrun import cost_vs_speed, step_vs_speed

    rows = gather(folder)
    best = [dict(landings=rule, **r) for rule, walks in WALKING.items() for r in cheapest(rows, walks + ("run",))]
    cross = [dict(landings=rule, **crossover(rows, k, c, walks)) for rule, walks in WALKING.items() for k, c in SERIES]
    tables = {"summary.csv": (rows, COLUMNS), "cheapest.csv": (best, None), "crossover.csv": (cross, None)}
    paths = []
    for name, (table, columns) in tables.items():
        atomic_write_text(folder / name, rows_csv(table, columns))
        paths.append(folder / name)
    figures = [cost_vs_speed(rows, folder / "cost_vs_speed.png"), step_vs_speed(rows, folder / "step_vs_speed.png")]
    return paths + figures


def write_running(folder: Path) -> Path:
    """``running.csv`` of the ``biped solve`` outputs in ``folder`` (replay reports left out)."""
    rows = [running_row(folder, p) for p in sorted(folder.glob("*.json")) if not p.stem.endswith("_replay")]
    write_rows(rows, folder / "running.csv", RUNNING_COLUMNS)
    return folder / "running.csv"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    running = args[:1] == ["--running"]
    args = args[1:] if running else args
    if len(args) != 1 or not Path(args[0]).is_dir():
        print("usage: python -m biped.studies.walkrun [--running] FOLDER (of GAIT/summary.csv, or with "
              "--running of biped solve outputs)", file=sys.stderr)
        return 2
    if running:
        print(f"wrote {write_running(Path(args[0]))}")
        return 0
    import matplotlib
    matplotlib.use("Agg")  # a make target's figures, no display
    for path in write_tables(Path(args[0])):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
