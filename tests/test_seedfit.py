"""The homotopy seed fitted to a phase's contacts (gaits/seedfit.py, issues 20 and 22): the ss
optimum cut into heel-toe's phases, checked with the model's own points and the ground's
definition, not with the fit's formula.

In heel-toe's double support the rear toe holds the ground while ss's rear foot already
swings.  The fitted seed must hold the rear toe at its footprint (the model's toe point at
the ground's toe anchor) and keep the body where the seed had it: the hip, the trunk and the
front leg, which hold in both gaits; its rates must be those of its own path.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from gaits.builder import GaitBuilder, StepTask
from gaits.definitions import HEEL_TOE, get_gait, with_ground
from gaits.ground import Ground
from gaits.guess import STARTS, guess_from_rows, seed_durations
from gaits.solve import solve_gait, trajectory
from models.kinematics import HIP, TRUNK

SPEED, STEP = 0.75, 0.5


@pytest.fixture(scope="module")
def ss_rows(models):
    """ground → the CK ss optimum's rows there (0.75 m/s, 0.5 m, one start on 12 intervals)."""
    out = {}

    def rows(ground: Ground):
        if ground not in out:
            sol = solve_gait(models["CK"], with_ground(get_gait("ss"), ground), StepTask(SPEED, STEP, intervals=12),
                             starts=STARTS[:1], coarse=12)
            assert sol.success
            out[ground] = trajectory(sol)
        return out[ground]
    return rows


def seeded(model, rows, ground: Ground, fit: bool):
    """(heel-toe's builder, the guess cut from the ss rows ``rows`` on ``ground``, its durations [s])."""
    builder = GaitBuilder(model, with_ground(HEEL_TOE, ground))
    task = StepTask(SPEED, STEP, intervals=12)
    durations = [f * task.period for f in seed_durations(builder.gait)]
    guess = guess_from_rows(builder, rows, durations, "from ss", task=task if fit else None, model=model)
    return builder, durations, guess


def configurations(builder, phase: int, guess):
    """X, Ẋ (n, 9) of a phase of the guess, through the NLP's own chart of that phase."""
    spec, pg = builder.gait.phases[phase], guess.phases[phase]
    _, fn = builder.coordinate_maps(STEP)[spec.name]
    out = [fn(pg.values["y"][k], pg.values["v"][k], pg.values["a"][k]) for k in range(len(pg.s))]
    return np.array([np.array(o[0]).ravel() for o in out]), np.array([np.array(o[1]).ravel() for o in out])


def seed_rows_at(rows, times: np.ndarray) -> np.ndarray:
    """The seed's X (n, 9) at ``times`` [s] from its start, interpolated per coordinate."""
    t = rows["t"] - rows["t"][0]
    keep = np.r_[True, np.diff(t) > 0]
    return np.column_stack([np.interp(times, t[keep], rows["X"][keep][:, j]) for j in range(9)])


@pytest.mark.parametrize("ground", [Ground()], ids=["level"])  # slope10 passes too: 5 s, left out
def test_the_fitted_double_support_holds_the_rear_toe_and_keeps_the_body(models, ss_rows, ground):
    model, rows = models["CK"], ss_rows(ground)
    builder, durations, guess = seeded(model, rows, ground, fit=True)
    X, dX = configurations(builder, 0, guess)  # phase 0: front heel, rear toe
    p, a = model.params, math.radians(ground.slope)
    # the rear toe on its footprint, one step back along the ground: (−d + Lp − lp)·(cos α, sin α)
    toe = np.array([np.array(model.point("toe_R")(x)).ravel() for x in X])
    expected = (-STEP + p.Lp - p.lp) * np.array([math.cos(a), math.sin(a)])
    np.testing.assert_allclose(toe, np.tile(expected, (len(X), 1)), atol=1e-9)
    # the body where the seed had it: the hip, the trunk and the front leg (foot, shin, thigh),
    # up to the seed's own error, its front ankle off its footprint between the rows' nodes
    seed = seed_rows_at(rows, guess.phases[0].s * durations[0])
    ankle = np.array([np.array(model.point("ankle_L")(x)).ravel() for x in seed])
    own = np.max(np.abs(ankle - ankle[0]))  # the ankle of a flat foot does not move
    assert own < 1e-3
    np.testing.assert_allclose(X[:, HIP], seed[:, HIP], atol=own + 1e-6)
    np.testing.assert_allclose(X[:, [0, 1, 2, TRUNK]], seed[:, [0, 1, 2, TRUNK]], atol=own / model.params.l1 + 1e-6)
    # the rear foot stays close to the seed's (the fit moves it only as far as the toe needs)
    assert np.max(np.abs(X[:, 5] - seed[:, 5])) < 0.5
    # the rates are those of the path: Ẋ = J(y)·ẏ (the chart's) against a central difference
    # of the configurations over the phase's nodes
    t = guess.phases[0].s * guess.phases[0].duration
    fd = (X[2:] - X[:-2]) / (t[2:] - t[:-2])[:, None]
    np.testing.assert_allclose(dX[1:-1], fd, atol=1e-3 * np.max(np.abs(fd)))


def test_phases_whose_contacts_the_seed_holds_take_its_rows_unchanged(models, ss_rows):
    """The projection acts only where the chart would move a foot: heel-toe's heel, flat and
    toe phases (left heel, flat or toe, the right foot in the air) get the plain cut."""
    _, _, fitted = seeded(models["CK"], ss_rows(Ground()), Ground(), fit=True)
    _, _, plain = seeded(models["CK"], ss_rows(Ground()), Ground(), fit=False)
    for k in range(1, 4):
        for key in ("y", "v", "a"):
            np.testing.assert_array_equal(fitted.phases[k].values[key], plain.phases[k].values[key])
    assert np.max(np.abs(fitted.phases[0].values["y"] - plain.phases[0].values["y"])) > 1e-3


def test_fitted_forces_are_the_seeds_own_where_the_contacts_agree(models, ss_rows):
    """In heel-toe's flat phase (the left foot flat, as in ss) the forces fitted to the
    dynamics with the seed's torques are the ss optimum's own F_L = (Fx, Fz, M), which the
    solve balanced; the weight shares (Fz = M·g, Fx = M = 0) are not."""
    model, rows = models["CK"], ss_rows(Ground())
    builder, durations, guess = seeded(model, rows, Ground(), fit=True)
    pg = guess.phases[2]
    t0 = sum(durations[:2])
    t = rows["t"] - rows["t"][0]
    keep = np.r_[True, np.diff(t) > 0]
    inner = slice(2, -2)  # away from the ends, where the interpolation crosses no phase boundary
    F = np.column_stack([np.interp(t0 + pg.s * durations[2], t[keep], rows["FL"][keep][:, j]) for j in range(3)])
    scale = np.max(np.abs(F[:, 1]))
    np.testing.assert_allclose(pg.values["f"][inner], F[inner], atol=0.02 * scale)
    assert np.max(np.abs(pg.values["f"][inner, 0])) > 0.02 * scale  # Fx is not the weight shares' 0


HEEL_DS = {  # benchmarks/gaits/heel-ds.toml: heel strike into a double support on the front heel
    "name": "heel-ds", "description": "heel strike, double support on heel and rear sole",
    "phases": [{"name": "ds", "contact_L": "heel", "contact_R": "flat", "duration": [0.02, 0.25], "share": 0.15},
               {"name": "heel", "contact_L": "heel", "contact_R": "none", "duration": [0.02, 0.25], "share": 0.15},
               {"name": "flat", "contact_L": "flat", "contact_R": "none", "duration": [0.4, 0.95], "share": 0.7}],
    "transitions": [{"kind": "continuous"}, {"kind": "impact"}, {"kind": "impact"}]}


def test_a_projection_never_ends_farther_than_it_starts(models):
    """The ds-ss optimum cut into heel-ds's double support (front heel, rear sole), where the
    chart can barely close the chain: every fitted row is at most as far from the seed's
    configuration as the plain cut, the weighted distance ½‖W·(X(y) − X̂)‖² of the module with
    X(y) from the NLP's own chart, and the shins stay within a quarter turn.  Undamped, the
    Gauss–Newton steps left the start behind by up to 145 rad on the default mesh and the
    fitted forces reached 1e10 N (docs/performance.md)."""
    from gaits.files import gait_from_dict
    from gaits.seedfit import moved_sides, weights
    model = models["CK"]
    ds = solve_gait(model, get_gait("ds-ss"), StepTask(SPEED, STEP, intervals=12), starts=STARTS[:1], coarse=12)
    assert ds.success
    rows = trajectory(ds)
    builder = GaitBuilder(model, gait_from_dict(HEEL_DS))
    task = StepTask(SPEED, STEP, intervals=12)
    durations = [f * task.period for f in seed_durations(builder.gait)]
    fitted = guess_from_rows(builder, rows, durations, "from ds-ss", task=task, model=model)
    plain = guess_from_rows(builder, rows, durations, "from ds-ss")
    Xf, _ = configurations(builder, 0, fitted)
    Xp, _ = configurations(builder, 0, plain)
    seed = seed_rows_at(rows, fitted.phases[0].s * durations[0])
    sides = moved_sides(model, Xp, seed)
    assert sides  # the double support holds a contact that ds-ss's rows do not
    w = weights(sides)
    far_fit, far_cut = (np.sum((w * (X - seed)) ** 2, axis=1) for X in (Xf, Xp))
    assert np.all(far_fit <= far_cut * (1 + 1e-9)), np.max(far_fit / far_cut)
    shins = fitted.phases[0].values["y"][:, [builder.chart(builder.gait.phases[0]).coords.index(i) for i in (1, 4)]]
    assert np.max(np.abs(shins)) < math.pi / 2
