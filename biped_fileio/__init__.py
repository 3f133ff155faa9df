"""Files written atomically: the one helper every layer uses (stdlib only).

It lives below the four packages because both ``models`` (a robot's TOML) and ``ocp`` (the
disk cache of derivatives) write files, and neither may import the other; this package
imports nothing of the project.
"""
from biped_fileio.atomic import atomic_write_bytes, atomic_write_text

__all__ = ["atomic_write_bytes", "atomic_write_text"]
