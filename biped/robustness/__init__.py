"""How much a replayed gait survives: disturbances, orbital stability and the envelope (issue 19).

Lives here: the disturbances of a replay (``perturb``: pushes on the trunk, an unexpected step,
trunk mass and friction in MuJoCo), the closed loop's Poincaré map and its Floquet multipliers
(``floquet``), the bisections of the robustness envelope (``envelope``) and its JSON and figure
(``report``).

May import: ``biped.replay`` (and mujoco), ``biped.batch`` (its executor), ``biped.figures``, ``gaits``,
``models``.  Not the command line.
"""
