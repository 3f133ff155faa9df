"""Gait discovery: the enumeration of contact sequences against a count derived by hand,
refusals that are the grammar's own, ``biped discover``'s bad input, and one tiny run."""
from __future__ import annotations

import csv
import itertools
import json

import pytest

from biped.cli import main
from gaits.contacts import MODES, ContactSet
from gaits.definitions import GAITS, Gait, GaitError, PhaseSpec, TransitionSpec
from gaits.discovery import (GRAMMAR, REDUNDANT, builtin_match, candidate, enumerate_sequences,
                             parse_sequence, sequence_name, valid_sequences)

# The count by hand.  A sequence of phases P1 … Pn, Pk = (left mode, right mode); the step
# ends with the closing impact Pn → (mode of R in P1, mode of L in P1) (the relabeling).
# The grammar's rules used: (a) the left foot stands in P1; (b) the closing impact lands the
# right foot from the air (R is 'none' in Pn) and the left foot keeps its mode or leaves;
# (c) within the step a transition either lifts points off (flat → heel/toe, any → none) or
# is an impact of exactly one foot touching down, which, as no foot may land twice, can only
# be a heel or toe stance coming down flat (heel/toe → flat); (d) two equal consecutive phases
# are one phase cut in two (redundant).
#
# One phase, P1 = (a, b): (b) needs b = none, then R lands none → a, and L goes a → b = none
# (it leaves): any a ≠ none by (a).  a ∈ {flat, heel, toe}: 3 sequences, F-, H-, T-.
#
# Two phases, P1 = (a1, b1), P2 = (a2, b2); (b): b2 = none, and L at the closing goes
# a2 → b1, so a2 = b1 or b1 = none.
# - b1 = none (R in the air all step): P2 = (a2, none), a2 ≠ a1 by (d), reached from a1 by
#   one change (c): from flat to heel, toe or none (3); from heel to none or flat (2); from
#   toe to none or flat (2): 7 sequences.
# - b1 ≠ none (a double support first): a2 = b1, so P2 = (b1, none): R leaves b1 → none and
#   L goes a1 → b1: unchanged (a1 = b1, flat/heel/toe: 3), lifting points off (flat → heel,
#   flat → toe: 2) or coming down flat at an impact while R leaves (heel → flat, toe → flat:
#   2): 7 sequences.
# 14 sequences of two phases.  Of the 16² = 256, the 16 with P1 = P2 are redundant.
ONE_PHASE = {"F-", "H-", "T-"}
TWO_PHASES = {"F-.H-", "F-.T-", "F-.--", "H-.--", "H-.F-", "T-.--", "T-.F-",
              "FF.F-", "HH.H-", "TT.T-", "FH.H-", "FT.T-", "HF.F-", "TF.F-"}


def test_the_counts_of_one_and_two_phases_are_those_derived_by_hand():
    one, two = enumerate_sequences(1, 1), enumerate_sequences(2, 2)
    assert len(one) == 16 and len(two) == 256  # every pair of MODES per phase
    assert {c.name for c in one if c.gait is not None} == ONE_PHASE
    assert {c.name for c in two if c.gait is not None} == TWO_PHASES
    assert sum(c.refusal == REDUNDANT for c in two) == 16
    assert len(valid_sequences(2)) == 3 + 14


def _gaits_by_hand(sequence: tuple[ContactSet, ...]):
    """The outcome of building the sequence's gait directly, for every choice of the kinds
    of its transitions within the step (the last is the closing impact): a Gait or the
    GaitError's message."""
    for kinds in itertools.product(("continuous", "impact"), repeat=len(sequence) - 1):
        phases = tuple(PhaseSpec(f"p{k + 1}", c.L, c.R, duration=(0.05, 0.95) if len(sequence) > 1 else None)
                       for k, c in enumerate(sequence))
        try:
            yield Gait("g", "", phases, tuple(TransitionSpec(k) for k in (*kinds, "impact")))
        except GaitError as exc:
            yield str(exc)


def test_a_sequence_is_accepted_exactly_when_the_grammar_accepts_one_choice_of_kinds():
    """Refused by the grammar: no choice of transition kinds gives a Gait; accepted: exactly
    one does, with the candidate's contacts and kinds (the redundant ones are accepted by the
    grammar, and refused by the discovery's own rule)."""
    for c in enumerate_sequences(2):
        outcomes = list(_gaits_by_hand(c.sequence))
        built = [g for g in outcomes if isinstance(g, Gait)]
        if c.refusal == GRAMMAR:
            assert not built, c.name
            assert c.reason
        elif c.refusal == REDUNDANT:
            assert any(a == b for a, b in zip(c.sequence, c.sequence[1:])) and len(built) <= 1, c.name
        else:
            assert len(built) == 1, c.name
            assert [t.kind for t in built[0].transitions] == [t.kind for t in c.gait.transitions]
            assert [p.contacts for p in c.gait.phases] == list(c.sequence)


@pytest.mark.parametrize("name,message", [
    ("--", "the left foot is the stance foot of the first phase"),
    ("FF", "an impact needs exactly one foot touching down"),
    ("F-.FT.T-", "touches down again within the step"),
    ("FF.FH", "landing from the air at its new footprint"),  # R on its heel at −d before the landing
    ("F-.HT", "as continuous"),  # both kinds refused by the grammar, each with its reason
])
def test_refused_sequences_carry_the_grammar_s_message(name, message):
    c = candidate(parse_sequence(name))
    assert c.gait is None and c.refusal == GRAMMAR
    assert message in c.reason
    if len(c.sequence) == 1:  # the message is the grammar's own, as a user's gait file gets it
        (outcome,) = _gaits_by_hand(c.sequence)  # the same but for the phase's name
        assert outcome.split(": ", 1)[1] == c.reason.split(": ", 1)[1]


def test_a_phase_cut_in_two_is_redundant_and_names_the_shorter_sequence():
    c = candidate(parse_sequence("FF.FF.F-"))
    assert c.refusal == REDUNDANT and "FF.F-" in c.reason


def test_names_and_the_built_in_gaits():
    for name in ("F-", "FF.F-", "F-.--", "HT.H-.F-.T-"):
        assert sequence_name(parse_sequence(name)) == name
    assert {g.name: builtin_match(tuple(p.contacts for p in g.phases)) for g in GAITS.values()} == \
        {g: g for g in GAITS}
    names = {c.name for c in valid_sequences(3)}
    assert {"F-", "FF.F-", "F-.--", "F-.T-"} <= names  # ss, ds-ss, run, ss-toe
    with pytest.raises(GaitError, match="'FX'"):
        parse_sequence("F-.FX")


def test_every_mode_pair_is_a_phase_and_flight_is_among_them():
    pairs = {c.sequence[0] for c in enumerate_sequences(1, 1)}
    assert pairs == {ContactSet(L, R) for L in MODES for R in MODES}
    assert any(c.flight for c in valid_sequences(2))


@pytest.mark.parametrize("argv,needle", [
    (["--phases", "4"], "--phases"), (["--phases", "0"], "--phases"), (["--knees", "CK,XK"], "--knees"),
    (["--knees", "CK,CK"], "--knees"), (["--speeds", "-1"], "--speeds"), (["--speeds", "1,1"], "--speeds"),
    (["--screen-max-time", "0"], "--screen-max-time"), (["--screen-intervals", "3"], "--screen-intervals"),
    (["--refine-best", "-1"], "--refine-best"), (["--refine-max-time", "nan"], "--refine-max-time"),
    (["--workers", "0"], "--workers"), (["--step", "0"], "--step"),
])
def test_bad_input_exits_2_naming_the_option(capsys, tmp_path, argv, needle):
    code = main(["discover", "--out", str(tmp_path), *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.slow
def test_a_tiny_discovery_ranks_verified_gaits_and_says_why_of_the_others(tmp_path, capsys):
    """One speed, CK, the three one-phase sequences on a 12-interval screen, the cheapest
    refined: every ranked row is verified (its trajectory re-verified here from its CSV by
    `biped verify`), every other row says why, and every refused sequence has its reason."""
    code = main(["discover", "--speeds", "0.75", "--knees", "CK", "--phases", "1", "--refine-best", "1",
                 "--workers", "1", "--out", str(tmp_path)])
    assert code == 0
    rows = list(csv.DictReader(open(tmp_path / "summary.csv")))
    assert {r["sequence"] for r in rows} == ONE_PHASE
    ranked = [r for r in rows if r["rank"]]
    assert len(ranked) == 1 and ranked[0]["verified"] == "True" and ranked[0]["status"] == "verified"
    assert all(r["status"].startswith(("screened only", "screen failed")) for r in rows if not r["rank"])
    assert main(["verify", str(tmp_path / ranked[0]["csv"])]) == 0
    refused = list(csv.DictReader(open(tmp_path / "refused.csv")))
    assert len(refused) == 13 and all(r["refusal"] == GRAMMAR and r["reason"] for r in refused)
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["screened"] == 3 and run["refined"] == 1 and run["ranked"] == 1 and run["wall_time"] > 0
    # the run's CPU time (getrusage of the process and its workers) holds the rows' own
    # (process_time within each screen and refinement)
    assert run["cpu_time"] >= run["cpu_time_screens"] + run["cpu_time_refinements"] > 0
    assert (tmp_path / "figures" / f"v0.75_CK_1_{ranked[0]['sequence']}_chronophotography.png").exists()


def _row(knee, sequence, cost, screened, verified=True, success=True):
    """A screened (and, with a cost, refined) record as the discovery's stages leave it."""
    r = dict(sequence=sequence, knee=knee, speed=1.0, phases=len(sequence.split(".")), screened_cost=screened,
             result=object() if screened is not None else None, screen_status="Solve_Succeeded")
    if cost is not None:
        r.update(refine_status="Solve_Succeeded" if success else "Maximum_Iterations_Exceeded", success=success,
                 verified=verified, cost=cost, failures="" if verified else "local_error 2e-3 > 1e-4")
    return r


def test_rows_are_ranked_among_the_verified_and_rk_ck_is_taken_from_verified_pairs():
    rows = [_row("CK", "F-", 100.0, 90.0), _row("RK", "F-", 120.0, 95.0),
            _row("CK", "T-", 80.0, 70.0), _row("RK", "T-", 99.0, 60.0, verified=False),
            _row("CK", "H-", None, 200.0), _row("RK", "H-", 150.0, 140.0, success=False),
            _row("CK", "FF.F-", None, None)]
    from biped.studies.discover import rank_rows, summary_rows
    rank_rows(rows)
    by = {(r["knee"], r["sequence"]): r for r in rows}
    assert [by["CK", s]["rank"] for s in ("T-", "F-", "H-")] == [1, 2, None]
    assert by["RK", "F-"]["rank"] == 1 and by["RK", "T-"]["rank"] is None
    assert by["RK", "F-"]["rk_ck"] == pytest.approx(1.2) and by["CK", "F-"]["rk_ck"] == pytest.approx(1.2)
    assert by["RK", "T-"]["rk_ck"] is None and by["RK", "T-"]["rk_ck_screened"] == pytest.approx(60 / 70)
    assert by["RK", "T-"]["status"].startswith("unverified: local_error")
    assert by["RK", "H-"]["status"] == "solver failed: Ipopt returned Maximum_Iterations_Exceeded"
    assert by["CK", "H-"]["status"].startswith("screened only")
    assert by["CK", "FF.F-"]["status"].startswith("screen failed")
    table = summary_rows(rows)
    assert [(r["knee"], r["sequence"]) for r in table][:3] == [("CK", "T-"), ("CK", "F-"), ("CK", "H-")]
    assert {r["builtin"] for r in table if r["sequence"] == "F-"} == {"ss"}
