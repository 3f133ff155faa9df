"""Every one-step contact sequence of a few phases, as data: the candidates of gait discovery.

A candidate is a sequence of n phases, each a pair of contact modes (left, right) from the
grammar's modes (:data:`gaits.contacts.MODES`, so flight, ``none``/``none``, is one of them):
16ⁿ sequences of n phases.  The kind of each transition is not chosen by hand: of
'continuous' and 'impact', the one that :func:`gaits.contacts.classify` accepts (at most
one: a continuous transition lands nothing, an impact lands exactly one foot); the last
transition is the closing impact.  A sequence is accepted only if :class:`gaits.definitions.Gait`
accepts it (the step ends with the right foot landing from the air, no foot lands twice, the
left foot stands in the first phase, …); otherwise it is refused with the grammar's message.
One rule is the discovery's own: two consecutive phases with the same contacts are one phase
cut in two, the same gait as the shorter sequence, and are refused as redundant.

Canonical names: a phase is written with one letter per foot, left then right,
F (flat), H (heel), T (toe) or ``-`` (in the air), and a sequence is its phases joined by
``.``.  So the built-in ss is ``F-``, ds-ss ``FF.F-``, run ``F-.--`` and heel-toe
``HT.H-.F-.T-``.

The gait of an accepted sequence has free durations (each phase in
[:data:`DURATION_LO`, :data:`DURATION_HI`] of the step time, a single phase the whole step),
equal shares of the mesh, the last quarter of a phase graded (0.5) before an impact, and
the default :class:`gaits.definitions.Constraints` (the default bounds).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

from gaits.contacts import MODES, ContactError, ContactSet, classify
from gaits.definitions import GAITS, Gait, GaitError, PhaseSpec, TransitionSpec

#: One letter per contact mode in the canonical names.
LETTER = {"none": "-", "flat": "F", "heel": "H", "toe": "T"}
#: Bounds of a free phase duration [fraction of the step time].
DURATION_LO, DURATION_HI = 0.05, 0.95
#: The transition kinds, in the order tried.
KINDS = ("continuous", "impact")
#: Refusal categories of :attr:`Candidate.refusal`.
GRAMMAR, REDUNDANT = "grammar", "redundant"


def phase_code(contacts: ContactSet) -> str:
    """Two letters, left then right: ``F-`` is the left foot flat, the right in the air."""
    return LETTER[contacts.L] + LETTER[contacts.R]


def sequence_name(sequence: tuple[ContactSet, ...]) -> str:
    """The canonical name of a sequence: its phase codes joined by '.' (``FF.F-``)."""
    return ".".join(phase_code(c) for c in sequence)


def parse_sequence(name: str) -> tuple[ContactSet, ...]:
    """The contact sets of a canonical name (the inverse of :func:`sequence_name`); a
    GaitError names a code that is not two mode letters."""
    mode = {v: k for k, v in LETTER.items()}
    out = []
    for code in name.split("."):
        if len(code) != 2 or any(ch not in mode for ch in code):
            raise GaitError(f"sequence {name!r}: phase {code!r} must be two of {''.join(mode)} (left, right)")
        out.append(ContactSet(mode[code[0]], mode[code[1]]))
    return tuple(out)


@dataclass(frozen=True)
class Candidate:
    """One sequence of the enumeration.

    Attributes
    ----------
    sequence : the phases' contact sets, in time order
    gait : the gait to solve, or None when the sequence is refused
    refusal : '' (accepted), :data:`GRAMMAR` or :data:`REDUNDANT`
    reason : why it is refused (the grammar's message), '' when accepted
    """

    sequence: tuple[ContactSet, ...]
    gait: Gait | None
    refusal: str = ""
    reason: str = ""

    @property
    def name(self) -> str:
        return sequence_name(self.sequence)

    @property
    def phases(self) -> int:
        return len(self.sequence)

    @property
    def flight(self) -> bool:
        """Whether a phase has both feet in the air."""
        return any(c.flight for c in self.sequence)


def transition_kind(name: str, before: ContactSet, after: ContactSet) -> str:
    """The kind of a transition within the step, from the grammar: the one of :data:`KINDS`
    that :func:`gaits.contacts.classify` accepts.  Raises ContactError with both of its
    refusals when it accepts neither."""
    refusals = []
    for kind in KINDS:
        try:
            classify(name, before, after, kind, closing=False)
            return kind
        except ContactError as exc:
            refusals.append(f"as {kind}: {exc}")
    raise ContactError("; ".join(refusals))


def phase_specs(sequence: tuple[ContactSet, ...], kinds: tuple[str, ...]) -> tuple[PhaseSpec, ...]:
    """The phases of a candidate gait: named ``p{k}_{code}``, equal mesh shares, free durations
    in [DURATION_LO, DURATION_HI] (one phase: the whole step), graded before an impact."""
    n = len(sequence)
    duration = (DURATION_LO, DURATION_HI) if n > 1 else None
    return tuple(PhaseSpec(f"p{k + 1}_{phase_code(c)}", c.L, c.R, share=1 / n, duration=duration,
                           end_grading=0.5 if kind == "impact" else 1.0)
                 for k, (c, kind) in enumerate(zip(sequence, kinds)))


def candidate(sequence: tuple[ContactSet, ...]) -> Candidate:
    """The candidate of one sequence: its gait if the grammar accepts it, else the reason."""
    name = sequence_name(sequence)
    for k in range(len(sequence) - 1):
        if sequence[k] == sequence[k + 1]:
            shorter = sequence_name(tuple(c for i, c in enumerate(sequence) if i != k + 1))
            return Candidate(sequence, None, REDUNDANT, f"phases {k + 1} and {k + 2} have the same contacts "
                                                        f"({sequence[k]}): the sequence {shorter} cut in two")
    try:
        kinds = tuple(transition_kind(f"{name}: transition {k + 1}", sequence[k], sequence[k + 1])
                      for k in range(len(sequence) - 1)) + ("impact",)
        gait = Gait(name=name, description=f"discovered contact sequence {name}",
                    phases=phase_specs(sequence, kinds), transitions=tuple(TransitionSpec(k) for k in kinds))
    except (ContactError, GaitError) as exc:
        return Candidate(sequence, None, GRAMMAR, str(exc))
    return Candidate(sequence, gait)


def enumerate_sequences(max_phases: int, min_phases: int = 1) -> list[Candidate]:
    """Every sequence of ``min_phases`` to ``max_phases`` phases, each phase any pair of
    :data:`gaits.contacts.MODES` (16ⁿ of n phases), accepted or refused, in order of the
    number of phases and then of the modes."""
    pairs = [ContactSet(L, R) for L in MODES for R in MODES]
    return [candidate(seq) for n in range(min_phases, max_phases + 1)
            for seq in itertools.product(pairs, repeat=n)]


def valid_sequences(max_phases: int, min_phases: int = 1) -> list[Candidate]:
    """The accepted candidates of :func:`enumerate_sequences`."""
    return [c for c in enumerate_sequences(max_phases, min_phases) if c.gait is not None]


def builtin_match(sequence: tuple[ContactSet, ...]) -> str:
    """The built-in gait (:data:`gaits.definitions.GAITS`) with these contacts, or ''."""
    return next((g.name for g in GAITS.values() if tuple(p.contacts for p in g.phases) == sequence), "")


def closest_builtin(gait: Gait) -> str:
    """The built-in gait nearest to ``gait`` whose optimum seeds it when nothing closer is
    known: ``run`` if ``gait`` has a flight phase (both feet in the air), else ``ss``."""
    return "run" if any(p.contacts.flight for p in gait.phases) else "ss"


def automatic_seed(gait: Gait) -> str | None:
    """The built-in gait whose optimum seeds a solve of ``gait`` (issue 22), or None for the
    kinematic starts:

    1. the gait's own ``seed``, when it names one;
    2. a gait with a built-in gait's contact sequence (:func:`builtin_match`: ss, ds-ss or
       run on a slope, with other bounds, constraints or phase names) is solved as that
       built-in is: from its seed if it has one (heel-toe's ``ss``), else from the kinematic
       starts (None);
    3. a gait whose step starts in double support (both feet on the ground in its first
       phase) and has no flight, from ds-ss's optimum (measured on FT.F-.T-, CK, 0.75 m/s,
       40 intervals: its optimum 2402 after 33 s of CPU from ds-ss; from ss not yet
       converged after 130 s);
    4. any other gait from :func:`closest_builtin`'s optimum (ss, or run with a flight
       phase), cut into its phases."""
    if gait.seed is not None:
        return gait.seed
    match = builtin_match(tuple(p.contacts for p in gait.phases))
    if match:
        return GAITS[match].seed
    closest = closest_builtin(gait)  # run with a flight phase, else ss
    return "ds-ss" if closest == "ss" and len(gait.phases[0].contacts.grounded) == 2 else closest
