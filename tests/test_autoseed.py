"""Gait files without a ``seed`` are seeded automatically (issue 22, the bounded tail): the
rule that picks the seed, checked against its definition case by case, and a small solve in
which a gait written without a seed reaches the optimum of the same gait seeded by hand."""
from __future__ import annotations

import dataclasses

import pytest

from gaits.definitions import GAITS, SS_TOE, Gait, PhaseSpec, TransitionSpec, with_constraints, with_ground
from gaits.discovery import automatic_seed, candidate, parse_sequence
from gaits.ground import ground_from_dict
from gaits.solve import GaitSolver, same_optimum


def _sequence(name: str) -> Gait:
    return candidate(parse_sequence(name)).gait


@pytest.mark.parametrize("gait,seed", [
    (GAITS["ss"], None), (GAITS["ds-ss"], None), (GAITS["run"], None),  # kinematic starts, as before
    (GAITS["heel-toe"], "ss"),  # its own seed
    (with_ground(GAITS["ss"], ground_from_dict({"slope": 5.0})), None),  # a built-in on a slope
    (with_constraints(GAITS["ds-ss"], clearance=0.02), None),  # … with other constraints
    (_sequence("FF.F-"), None),  # ds-ss's contacts, other names and bounds: solved as ds-ss
    (dataclasses.replace(GAITS["heel-toe"], seed=None), "ss"),  # heel-toe's contacts: as heel-toe
    (SS_TOE, "ss"), (_sequence("H-.F-.T-"), "ss"),  # no match, single support first: ss
    (_sequence("TT.T-.F-.T-"), "ds-ss"), (_sequence("HF.H-.F-"), "ds-ss"),  # double support first: ds-ss
    (_sequence("FT.F-.T-"), "ds-ss"),
    (_sequence("H-.--"), "run"), (_sequence("F-.T-.--"), "run"),  # a flight phase: run
    (dataclasses.replace(SS_TOE, seed="ds-ss"), "ds-ss"),  # a seed named in the file wins
])
def test_the_automatic_seed_is_the_closest_builtin(gait, seed):
    assert automatic_seed(gait) == seed


def test_a_builtin_gait_keeps_its_kinematic_starts():
    """The goldens' gaits (ss, ds-ss) are not seeded: the solver's seed is None."""
    from models import BipedModel
    for name in ("ss", "ds-ss", "run"):
        assert GaitSolver(BipedModel("CK"), GAITS[name], intervals=12).seed is None


#: F-.T- (flat stance, heel-off) written without a seed, on a small mesh
FLAT_TOE = Gait("flat-toe", "no seed", (PhaseSpec("flat", "flat", "none", share=0.7, duration=(0.3, 0.95)),
                                        PhaseSpec("toe", "toe", "none", share=0.3, duration=(0.05, 0.5),
                                                  end_grading=0.5)),
                (TransitionSpec("continuous"), TransitionSpec("impact")))
MESH = 10


@pytest.mark.slow  # 5.3 s CPU with the import under load average 10 (two solves of ss and FLAT_TOE)
def test_a_gait_without_a_seed_is_seeded_and_reaches_the_seeded_optimum(models):
    """FLAT_TOE without a seed: the events say that the ss optimum seeded it automatically,
    the attempts start with ss's own multi-start, and the cost is the one of the same gait
    with ``seed = "ss"`` written in (the built-in heel-toe's path, Ipopt's adaptive barrier)."""
    auto = GaitSolver(models["CK"], FLAT_TOE, intervals=MESH).solve(0.75, 0.5)
    by_hand = GaitSolver(models["CK"], dataclasses.replace(FLAT_TOE, seed="ss"), intervals=MESH).solve(0.75, 0.5)
    assert auto.success and by_hand.success
    seeded = [e for e in auto.events if e["kind"] == "seeded"]
    assert seeded and seeded[0]["seed"] == "ss" and seeded[0]["automatic"] is True
    assert auto.attempts[0]["start"].startswith("seed ss: ") and auto.attempts[-1]["start"] == "from ss"
    assert [e["automatic"] for e in by_hand.events if e["kind"] == "seeded"] == [False]
    assert same_optimum(auto.result.cost, by_hand.result.cost, 1e-6), (auto.result.cost, by_hand.result.cost)
