"""Studies: the make targets that run many solves or read many results into one table and
answer a design question with it: ``terrain`` (the cost against slopes and stairs,
``make terrain``), ``walkrun`` (walking against running, ``make walk-run`` and
``make running``) and ``discover`` (every contact sequence screened and ranked,
``biped discover``, ``make discover``).

May import: ``biped.batch`` (the executor and the summary CSV), ``gaits``, ``models``,
``ocp``.  Not ``biped.cli``, ``biped.figures`` nor ``biped.replay``.
"""
