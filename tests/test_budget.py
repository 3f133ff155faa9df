"""The time budget of a run of solves (ocp/budget.py, gaits/budget.py, ``biped solve
--max-time``): Ipopt's iterations counted and reported, Ipopt stopped past the budget, the
best point so far written as NAME.failed.csv, exit code 1."""
from __future__ import annotations

import io
import json
import time

import numpy as np
import pytest

import ocp.budget as B
from biped.cli.solving import ProgressLine
from test_transcription import _guess, pendulum_problem


def test_the_monitor_counts_ipopt_iterations_of_each_attempt(monkeypatch):
    monkeypatch.setattr(B, "REPORT_EVERY", 0.0)
    seen = []
    with B.monitored(report=lambda attempt, it, t: seen.append((attempt, it))) as m:
        problem = pendulum_problem("hermite-simpson", 40)
        first = problem.solve(_guess())
        second = problem.solve(first.as_guess())
    assert first.success and second.success
    for label, res in (("guess, 40 intervals", first), ("guess, 40 intervals", second)):
        its = [it for a, it in seen if a == label]
        assert its[: res.iterations + 1] == list(range(res.iterations + 1))  # Ipopt's own iter_count
    assert [it for _, it in seen].count(0) == 2 and m.records == [(problem, first), (problem, second)]


def test_outside_a_monitored_run_nothing_is_counted():
    problem = pendulum_problem("hermite-simpson", 10)
    assert problem.solve(_guess()).success and B.active() is None
    assert not problem._callbacks  # no callback: no cost per iteration


def test_ipopt_stops_once_the_budget_is_spent(monkeypatch):
    monkeypatch.setattr(B, "REPORT_EVERY", 0.0)
    problem = pendulum_problem("hermite-simpson", 200)
    with B.monitored():  # built in a monitored run: it carries the callback
        solver = problem.solver()
    with pytest.raises(B.BudgetExceeded) as caught:
        with B.monitored(0.05, report=lambda *_: time.sleep(0.03)):  # two iterations fill the budget
            problem.solve(_guess(), solver=solver)
    res = caught.value.result
    assert res.status == B.STOPPED and not res.success
    assert res.iterations == caught.value.monitor.iteration <= 3  # stopped where the budget ran out
    unlimited = problem.solve(_guess())
    assert unlimited.success and unlimited.iterations > res.iterations
    assert "ran out during guess, 200 intervals" in str(caught.value)


def test_a_solve_past_the_budget_does_not_start():
    problem = pendulum_problem("trapezoidal", 10)
    with pytest.raises(B.BudgetExceeded) as caught:
        with B.monitored(1e-9):
            time.sleep(0.001)
            problem.solve(_guess())
    assert caught.value.result is None and caught.value.monitor.records == []


def test_a_cpu_time_budget_is_not_spent_by_waiting():
    """With ``clock=time.process_time`` (``biped discover``'s limits) the budget counts this
    process's CPU time: sleeping, as a solve waits for a core on a loaded machine, spends none
    of it, while the default wall-time budget is spent by the same wait."""
    problem = pendulum_problem("trapezoidal", 10)
    with B.monitored(0.05, clock=time.process_time) as cpu:
        time.sleep(0.1)  # wall time passes, almost no CPU time
        assert problem.solve(_guess()).success and not cpu.expired
    with pytest.raises(B.BudgetExceeded):
        with B.monitored(0.05):
            time.sleep(0.1)
            problem.solve(_guess())


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_line_is_rewritten_in_place_and_erased():
    term = _Terminal()
    line = ProgressLine(30.0, term)
    line("crouched, 10 intervals", 57, 3.24)
    line("straight, 40 intervals", 8, 4.0)
    line.close()
    text = term.getvalue()
    assert text.startswith("\r  3.2 of 30 s  crouched, 10 intervals: iteration 57\r")
    assert "\r  4.0 of 30 s  straight, 40 intervals: iteration 8" in text and text.endswith("\r")
    assert "\n" not in text
    quiet = io.StringIO()  # not a terminal: nothing
    ProgressLine(None, quiet)("x", 1, 1.0)
    assert quiet.getvalue() == ""


def _run(capsys, *argv):
    from biped.cli.app import main
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_max_time_writes_the_best_point_so_far_and_exits_1(capsys, tmp_path, monkeypatch):
    """The budget runs out in the second start (made deterministic: it expires at its third
    iteration): the first start's optimum is the best point, written as NAME.failed.csv."""
    def spent(self):
        self.expired = self.expired or (len(self.records) >= 1 and self.iteration >= 3)
        return self.expired
    monkeypatch.setattr(B.Monitor, "spent", spent)
    code, out, err = _run(capsys, "solve", "--intervals", "8", "--refine", "none", "--max-time", "600",
                          "--out", str(tmp_path), "--name", "late")
    assert code == 1
    assert err.count("\n") == 1 and "--max-time 600 s ran out during" in err and "(iteration 3)" in err
    assert (tmp_path / "late.failed.csv").exists() and not (tmp_path / "late.csv").exists()
    summary = json.loads((tmp_path / "late.json").read_text())
    first, stopped = summary["attempts"][:2]
    assert first["success"] and stopped["status"] == B.STOPPED and stopped["iterations"] == 3
    assert summary["cost"] == first["cost"] and summary["ipopt_status"] == "Solve_Succeeded"
    assert summary["verified"] is False and summary["budget_exceeded"]["kept_status"] == "Solve_Succeeded"
    rows = np.genfromtxt(tmp_path / "late.failed.csv", delimiter=",", names=True)
    assert rows.size > 8  # the trajectory itself, on the 8 intervals


def test_a_tiny_budget_exits_1_with_one_line(capsys, tmp_path):
    code, out, err = _run(capsys, "solve", "--intervals", "8", "--max-time", "1e-6", "--out", str(tmp_path))
    assert code == 1 and err.count("\n") == 1 and "--max-time 1e-06 s ran out" in err
    assert not list(tmp_path.glob("*.csv"))  # nothing solved: no point to write


def test_a_bad_budget_exits_2(capsys):
    code, _, err = _run(capsys, "solve", "--max-time", "-3")
    assert code == 2 and "--max-time" in err
