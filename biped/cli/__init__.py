"""The ``biped`` command line: the parser and the commands, a thin layer over the rooms below.

Lives here: the entry point :func:`main` (``biped = "biped.cli:main"``, ``python -m biped``),
the parser, each command with the function that builds its parser, the argument types and
the exit codes.

May import: ``biped.batch``, ``biped.figures``, ``gaits``, ``models``, ``ocp``, and
``biped.replay`` inside the replay command only (mujoco is optional).  Nothing else in
``biped`` imports ``biped.cli``.
"""
from biped.cli.app import main

__all__ = ["main"]
