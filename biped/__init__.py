"""The ``biped`` command line: a thin pipeline over ``models``, ``gaits`` and ``ocp``.

Its rooms: ``biped.cli`` (the parser and the commands), ``biped.batch`` (compare, sweep,
codesign, their executor and summary CSV), ``biped.studies`` (terrain, walk-run, discovery:
many results into one table), ``biped.figures`` (PNG and GIF), ``biped.replay`` (MuJoCo,
optional) and ``biped.robustness`` (the closed loop's envelope in MuJoCo).  A solve's CSV and JSON are written and read by ``gaits.results``.  Each
room's docstring says what it may import; ``biped.cli`` sits on top and nothing imports it.
"""
