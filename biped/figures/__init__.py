"""Figures (PNG and GIF): of one solved gait, of a batch's summary (CK vs RK, a sweep, a
replay's steps) and of a co-design.  Importing them picks no matplotlib backend (the command
line picks Agg).

May import: ``biped.batch`` (to read a summary CSV), ``gaits``, ``models``, and
matplotlib and PIL.  Not ``biped.cli`` nor ``biped.replay``.
"""
