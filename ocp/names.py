"""Names of CasADi Functions derived from user labels (phase names, transition names).

CasADi accepts a Function name only if it starts with a letter and goes on with letters,
digits and single underscores.  Users name phases ``heel-off``, ``toe off`` or ``Flug``
with an umlaut; :func:`function_name` turns any label into such a name, the same label
always into the same name, so that labels that are already valid names are unchanged.
"""
from __future__ import annotations

import re


def function_name(label: str) -> str:
    """A valid CasADi Function name derived from ``label``.

    Every ASCII letter and digit is kept; any other ASCII character (hyphen, space, dot …)
    becomes ``_``; a non-ASCII character c becomes ``u`` followed by the four or more hex
    digits of its code point, between underscores (so ``ü`` → ``_u00fc_``); runs of
    underscores are then merged and stripped from the ends, and a name that does not start
    with a letter gets the prefix ``n_``.  Distinct labels can give the same name
    (``heel-off`` and ``heel off``): whoever takes labels from users refuses those clashes.
    """
    out = []
    for ch in label:
        if ch.isascii():
            out.append(ch if ch.isalnum() else "_")
        else:
            out.append(f"_u{ord(ch):04x}_")
    name = re.sub("_+", "_", "".join(out)).strip("_")
    if not name or not name[0].isalpha():
        name = "n_" + name if name else "n"
    return name
