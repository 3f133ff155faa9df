"""Exit codes of every ``biped`` command, and how a batch of results combines them.

A solve has two verdicts: Ipopt's (did it reach an optimum?) and the verification's (does
the optimum re-simulate and meet its constraints?).  Each maps to its own exit code, and
``compare`` and ``sweep`` exit with the worst code of their rows, a failed solve being
worse than a failed verification.
"""
from __future__ import annotations

from collections.abc import Iterable

OK = 0
SOLVE_FAILED = 1
#: ``replay``: fewer steps completed than requested (the robot fell or stalled)
NOT_COMPLETED = 1
BAD_INPUT = 2
UNVERIFIED = 3
INTERRUPTED = 130

#: How bad each code is, for :func:`worst`: success < failed verification < failed solve.
SEVERITY = {OK: 0, UNVERIFIED: 1, SOLVE_FAILED: 2}

TABLE = """\
exit codes:
  | code | meaning |
  |------|---------|
  | 0    | success: every solve reached an optimum and passed its verification |
  | 1    | the solver did not reach an optimum |
  | 2    | bad input (a one-line message names the option, field or file) |
  | 3    | a result was found but fails its verification |
  | 130  | interrupted (no partial output is written) |
  compare and sweep exit with the worst code of their rows: 1 if any solve failed,
  else 3 if any result fails its verification, else 0.
  replay exits 0 only when every requested step completed, 1 when not (it fell or
  stalled; the report is written either way), 2 on bad input.
"""


def solution_code(success: bool, verified: bool) -> int:
    """The exit code of one result: Ipopt's ``success`` and the verification's verdict."""
    if not success:
        return SOLVE_FAILED
    return OK if verified else UNVERIFIED


def worst(codes: Iterable[int]) -> int:
    """The worst of ``codes`` by :data:`SEVERITY` (OK for none)."""
    return max(codes, key=SEVERITY.__getitem__, default=OK)
