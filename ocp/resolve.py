"""The re-solve policy: an Ipopt stop at its acceptable tolerances is not an optimum.

Ipopt ends with ``Solved_To_Acceptable_Level`` when it has met its looser acceptable
tolerances for some iterations without meeting the requested ones.  Such a point is solved
once more from itself (primal and dual), which then usually converges in a few iterations
to the optimum (measured on the biped: acceptable after 798 iterations, optimal 65 later;
acceptable at 6763.9 after 89, optimal at 6751.1 after 19 more).
"""
from __future__ import annotations

from collections.abc import Callable

from ocp.solution import Guess, Result

#: Ipopt's status when it stops at its acceptable tolerances (not an optimum).
ACCEPTABLE = "Solved_To_Acceptable_Level"


def solve_polished(solve: Callable[[Guess], Result], guess: Guess) -> tuple[Result, Result | None]:
    """``solve(guess)``, and when it stopped at :data:`ACCEPTABLE`, ``solve`` once more from
    its point (``as_guess()``).  Returns (the first result, the second or None when no
    second solve was needed); the second is the answer when there is one."""
    first = solve(guess)
    if first.status != ACCEPTABLE:
        return first, None
    return first, solve(first.as_guess())
