"""The ``biped`` command line: a thin pipeline over ``models``, ``gaits`` and ``ocp``.

Its rooms: ``biped.cli`` (the parser and the commands), ``biped.batch`` (compare, sweep,
codesign, their executor and summary CSV), ``biped.figures`` (PNG and GIF) and ``biped.replay``
(MuJoCo, optional).  A solve's CSV and JSON are written and read by ``gaits.results``.  Each
room's docstring says what it may import; ``biped.cli`` sits on top and nothing imports it.
"""
