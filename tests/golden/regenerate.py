"""Rewrite the golden summaries that tests/test_golden.py checks.

Usage: .venv/bin/python tests/golden/regenerate.py

The summaries only guard against an unintended change of optimum (see tests/test_golden.py
for what is compared and at which tolerances, chosen to survive a CasADi or Ipopt patch
release); they are not a check of the physics.  Run it only when a change is meant to move
the optima (a new start, a new constraint, a model fix), and say why in the commit: the diff
of these files is the review.  A diff within the tolerances is not a reason to regenerate.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from tests.test_golden import CASES, summary  # noqa: E402


def main() -> None:
    for name in CASES:
        path = Path(__file__).with_name(f"{name}.json")
        path.write_text(json.dumps(summary(name), indent=2, sort_keys=True) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
