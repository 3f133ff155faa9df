"""The ``biped`` command line: a thin pipeline over ``models``, ``gaits`` and ``ocp``.

Its rooms: ``biped.cli`` (the parser and the commands), ``biped.batch`` (compare, sweep,
codesign, their executor and summary CSV), ``biped.figures`` (PNG and GIF) and ``biped.replay``
(MuJoCo, optional).  ``biped.io`` writes a solve's CSV and JSON.  Each room's docstring says
what it may import; ``biped.cli`` sits on top and nothing imports it.
"""

#: The command line of the running ``biped`` command (set by biped.cli.main), recorded in
#: every result's provenance.
COMMAND: list[str] | None = None
