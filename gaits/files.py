"""Gaits from TOML files and from the solve JSON: the same data as the built-in gaits.

Schema (every length a fraction of the step time, every key checked by name)::

    name = "flat-heel-off"                 # required
    description = "…"                      # optional
    [[phases]]                             # one table per phase, in time order
    name = "ss"                            # required, unique; any characters (heel-off, toe off …)
    contact_L = "flat"                     # none | flat | heel | toe
    contact_R = "none"
    duration = [0.2, 0.9]                  # optional: a free duration within these bounds
    time_share = 1.0                       # optional: the fixed share when duration is absent
    share = 0.6                            # optional: the phase's share of the mesh intervals
    start_grading = 1.0                    # optional: relative width of the first quarter
    end_grading = 0.5                      # optional: … of the last quarter
    [[transitions]]                        # one per phase; the last lands the right foot
    kind = "continuous"                    # continuous | impact
    [constraints]                          # optional: any field of gaits.definitions.Constraints
    clearance = 0.015
    seed = "ss"                            # optional, before the tables: a built-in gait whose
                                           # optimum seeds this one instead of the kinematic starts;
                                           # without it, gaits.discovery.automatic_seed picks one
    [terrain]                              # optional (gaits.ground): level by default
    slope = 5.0                            # [deg], uphill positive; or
    stair = 0.10                           # [m] rise per footprint, negative down

The left foot is the stance foot of the first phase, its footprint at the origin; the step
length d is the distance between consecutive footprints.  What touches down and what
leaves at each transition follows from the phases (:mod:`gaits.contacts`).
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from gaits.definitions import (GAITS, Constraints, Gait, GaitError, PhaseSpec, TransitionSpec, with_constraints,
                               with_ground)
from gaits.ground import GroundError, ground_from_dict

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TOP = {"name", "description", "phases", "transitions", "constraints", "seed", "terrain"}


def _fields(cls) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def _table(where: str, value, cls) -> dict:
    if not isinstance(value, dict):
        raise GaitError(f"{where}: expected a table, got {type(value).__name__}")
    unknown = sorted(set(value) - _fields(cls))
    if unknown:
        raise GaitError(f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(_fields(cls)))})")
    return value


def _phase(k: int, value) -> PhaseSpec:
    where = f"phases[{k}]"
    d = dict(_table(where, value, PhaseSpec))
    for key in ("name", "contact_L", "contact_R"):
        if key not in d:
            raise GaitError(f"{where}: missing key {key!r}")
    if d.get("duration") is not None:  # absent (or None in a JSON): a fixed share
        dur = d["duration"]
        if not (isinstance(dur, (list, tuple)) and len(dur) == 2 and all(isinstance(x, (int, float)) for x in dur)):
            raise GaitError(f"{where}.duration: expected [lower, upper], got {dur!r}")
        d["duration"] = (float(dur[0]), float(dur[1]))
    for key in ("share", "time_share", "start_grading", "end_grading"):
        if key in d and not isinstance(d[key], (int, float)):
            raise GaitError(f"{where}.{key}: expected a number, got {d[key]!r}")
    try:
        return PhaseSpec(**d)
    except TypeError as exc:
        raise GaitError(f"{where}: {exc}") from None


def gait_from_dict(data: dict, source: str = "gait") -> Gait:
    """A :class:`Gait` from its mapping (a gait file's tables, or :meth:`Gait.as_dict`)."""
    if not isinstance(data, dict):
        raise GaitError(f"{source}: expected a table")
    unknown = sorted(set(data) - TOP)
    if unknown:
        raise GaitError(f"{source}: unknown key {unknown[0]!r} (known: {', '.join(sorted(TOP))})")
    for key in ("name", "phases", "transitions"):
        if key not in data:
            raise GaitError(f"{source}: missing key {key!r}")
    if not isinstance(data["phases"], list) or not data["phases"]:
        raise GaitError(f"{source}: phases: expected a non-empty list of tables")
    if not isinstance(data["transitions"], list) or len(data["transitions"]) != len(data["phases"]):
        raise GaitError(f"{source}: transitions: expected one table per phase ({len(data['phases'])})")
    phases = tuple(_phase(k, p) for k, p in enumerate(data["phases"]))
    transitions = tuple(TransitionSpec(**_table(f"transitions[{k}]", t, TransitionSpec))
                        for k, t in enumerate(data["transitions"]))
    constraints = Constraints.from_dict(_table("constraints", data.get("constraints", {}), Constraints))
    seed = data.get("seed")
    if seed is not None and seed not in GAITS:
        raise GaitError(f"{source}: seed: must be one of {', '.join(GAITS)}, got {seed!r}")
    try:
        ground = ground_from_dict(data.get("terrain", {}))
    except GroundError as exc:
        raise GaitError(f"{source}: terrain: {exc}") from None
    return Gait(str(data["name"]), str(data.get("description", "")), phases, transitions, constraints, seed,
                ground)


def load_gait(path: str | Path) -> Gait:
    """A gait from a TOML file; :class:`GaitError` names the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise GaitError(f"--gait: {path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GaitError(f"--gait: {path}: cannot read ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise GaitError(f"--gait: {path}: not TOML ({exc})") from None
    try:
        return gait_from_dict(data, str(path))
    except GaitError as exc:
        msg = str(exc)
        raise GaitError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def resolve_gait(name_or_path: str, terrain=None, **constraints) -> Gait:
    """A built-in gait by name, or a gait file (a path ending in .toml), with the
    :class:`Constraints` fields ``constraints`` changed (:func:`with_constraints`, validated)
    and, when ``terrain`` is given (a [terrain] table: {"slope": DEG, "stair": H}, or its
    items), walked on that ground instead of its own (:func:`gaits.ground.ground_from_dict`)."""
    if terrain is not None:
        return with_ground(resolve_gait(name_or_path, **constraints), ground_from_dict(dict(terrain)))
    if name_or_path.endswith(".toml"):
        gait = load_gait(name_or_path)
    elif name_or_path in GAITS:
        gait = GAITS[name_or_path]
    else:
        raise GaitError(f"--gait: must be one of {', '.join(GAITS)} or a FILE.toml, got {name_or_path!r}")
    return with_constraints(gait, **constraints) if constraints else gait
