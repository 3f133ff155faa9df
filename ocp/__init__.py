"""Multi-phase direct collocation of second-order systems (knows no biped).

The curated API (``from ocp import …``): phases, transitions and constraints describe a
problem, :class:`MultiPhaseProblem` transcribes it (:class:`HermiteSimpson` or
:class:`Trapezoidal`) and solves it with Ipopt from a :class:`Guess` into a :class:`Result`.

Modules: ``phase`` and ``static`` (what a problem is made of), ``transcription`` (the
schemes and the Lagrange interpolant), ``mesh`` (meshes as data), ``problem`` (the NLP),
``assembly``, ``entries`` and ``compiled`` (its derivatives, cached on disk and compiled),
``ipopt`` (how Ipopt is run and when a stop is solved again), ``solution``.  It imports
only ``biped_fileio`` of this project, never ``models``, ``gaits`` or ``biped``.
"""
from ocp.phase import Constraint, Phase, Transition
from ocp.problem import MultiPhaseProblem
from ocp.solution import Guess, PhaseGuess, PhaseResult, Result
from ocp.static import DURATIONS, StaticVariable
from ocp.transcription import TRANSCRIPTIONS, HermiteSimpson, Transcription, Trapezoidal, make_transcription

__all__ = ["Constraint", "Phase", "Transition", "MultiPhaseProblem", "Guess", "PhaseGuess",
           "PhaseResult", "Result", "DURATIONS", "StaticVariable", "TRANSCRIPTIONS", "HermiteSimpson",
           "Transcription", "Trapezoidal", "make_transcription"]
