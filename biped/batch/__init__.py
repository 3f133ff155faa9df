"""Batch jobs of many solves: ``compare`` (CK vs RK over speeds), ``sweep`` (one robot
parameter) and ``codesign`` (the best knee design per speed), the executor that runs them
(a process pool or a Dask cluster) and their summary CSV.

May import: ``gaits``, ``models``, ``ocp``.  Not ``biped.cli``, ``biped.figures``
nor ``biped.replay``.
"""
