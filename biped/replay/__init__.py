"""The MuJoCo replay: a solved gait walked in MuJoCo under a feedback law, and its report.

Everything here needs mujoco, an optional dependency (``pip install 'biped-gaits[mujoco]'``):
importing this package without it raises one :class:`ImportError` whose message says so.

May import: mujoco, ``gaits``, ``models``.  Not ``biped.cli``, ``biped.batch`` nor
``biped.figures``.
"""
try:
    import mujoco  # noqa: F401  (the optional dependency, checked once for the whole package)
except ImportError as exc:
    raise ImportError(f"biped.replay needs mujoco (pip install 'biped-gaits[mujoco]'): {exc}",
                      name="mujoco") from None
