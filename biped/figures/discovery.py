"""The figures of ``biped discover``: the chronophotography and the heel and toe heights of
the cheapest verified gaits (:mod:`biped.studies.discover`)."""
from __future__ import annotations

from pathlib import Path

from biped.studies import discover
from biped.figures.gait import chronophotography_figure, foot_heights_figure, save_figure
from gaits.trajectory import Trajectory


def discovery_figures(task: discover.DiscoverTask, rows: list[dict]) -> list[Path]:
    """The chronophotography and foot heights of the three cheapest verified gaits per
    speed and knee, under OUT/figures/."""
    out, paths = Path(task.out) / "figures", []
    out.mkdir(parents=True, exist_ok=True)
    for v in task.speeds:
        for knee in task.knees:
            for r in discover.cheapest(rows, knee, v):
                tr = Trajectory.from_csv(Path(task.out) / r["csv"])
                model = tr.model()
                what = f"{knee} {r['sequence']} at {v:g} m/s (rank {r['rank']}, cost {r['cost']:.0f})"
                stem = out / f"v{v:g}_{knee}_{r['rank']}_{r['sequence']}"
                paths.append(save_figure(chronophotography_figure(model, tr, title=f"{what}, later = darker"),
                                         Path(f"{stem}_chronophotography.png")))
                paths.append(save_figure(foot_heights_figure(model, tr, f"Heel and toe heights, {what}"),
                                         Path(f"{stem}_foot_heights.png")))
    return paths
