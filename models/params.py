"""Robot parameters of the seven-body planar biped, with the report's names.

All values are SI: masses [kg], inertias about the body COM [kg·m²], lengths [m],
gravity [m/s²].  A field may also hold a CasADi symbol (``casadi.SX``), so that a
design parameter such as a knee radius can be optimized with the gait; symbolic
fields are not range-checked.
"""
from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Union

import casadi as ca

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

Scalar = Union[float, ca.SX, ca.MX]

#: Coulomb friction coefficient μ [-] of a sole on the floor: the gaits' friction cone
#: (|Fx| ≤ μ·Fz) and the MuJoCo contacts use this one value.
FRICTION_COEFFICIENT = 0.7

#: Segment table of Winter (Biomechanics and Motor Control of Human Movement).
WINTER = {
    "mass": {"foot": 0.0145, "shank": 0.0465, "thigh": 0.100},
    "length": {"shank": 0.246, "thigh": 0.245, "foot": 0.152, "ankle": 0.039, "hat": 0.288},
    "com": {"shank": 0.433, "thigh": 0.433, "hat": 0.626},
    "gyration": {"foot": 0.475, "shank": 0.302, "thigh": 0.323, "hat": 0.496},
}

_MASSES = ("m0", "m1", "m2", "m3")
_INERTIAS = ("I0", "I1", "I2", "I3")
_LENGTHS = ("l1", "l2", "s1", "s2", "s3", "sx", "sz", "hp", "lp", "Lp")


class ParameterError(ValueError):
    """A robot parameter breaks a rule; the message names the field."""


@dataclass(frozen=True)
class RobotParams:
    """Physical parameters of the biped (report notation, SI units).

    Attributes
    ----------
    m0, m1, m2, m3 : mass of a foot, a shin, a thigh and the trunk [kg]
    I0, I1, I2, I3 : their inertias about their own COM [kg·m²]
    l1, l2 : shin length (knee to ankle) and thigh length (hip to knee) [m]
    s1 : shin COM distance from the knee (from the shin's upper rolling surface for RK) [m]
    s2 : thigh COM distance from the hip [m]
    s3 : trunk COM distance from the hip [m]
    sx, sz : foot COM ahead of and below the ankle, in the foot frame [m]
    hp : ankle height above the sole [m]
    lp : heel-to-ankle distance along the sole [m]
    Lp : foot length, heel to toe [m]
    r1, r2 : rolling-knee radii of the shin and thigh surfaces (RK only) [m]
    g : gravitational acceleration [m/s²]
    l3 : trunk length from hip to top, for drawing only [m]; ``None`` means s3/0.626
    """

    m0: Scalar
    m1: Scalar
    m2: Scalar
    m3: Scalar
    I0: Scalar
    I1: Scalar
    I2: Scalar
    I3: Scalar
    l1: Scalar
    l2: Scalar
    s1: Scalar
    s2: Scalar
    s3: Scalar
    sx: Scalar
    sz: Scalar
    hp: Scalar
    lp: Scalar
    Lp: Scalar
    r1: Scalar
    r2: Scalar
    g: Scalar = 9.81
    l3: Scalar | None = None

    # ------------------------------------------------------------------ build
    @classmethod
    def anthropometric(cls, height: float, mass: float, r1: float = 0.06,
                       r2: float = 0.03, g: float = 9.81) -> "RobotParams":
        """Parameters of a human-sized biped from Winter's segment table.

        Parameters
        ----------
        height : body height H [m]
        mass : body mass M [kg]
        r1, r2 : rolling-knee radii of the shin and the thigh [m]
        g : gravity [m/s²]
        """
        for name, value in (("height", height), ("mass", mass)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"{name}: must be a finite number > 0, got {value!r}")
        W = WINTER
        m0, m1, m2 = (W["mass"][k] * mass for k in ("foot", "shank", "thigh"))
        m3 = mass - 2.0 * (m0 + m1 + m2)
        l1, l2 = W["length"]["shank"] * height, W["length"]["thigh"] * height
        Lp, hp = W["length"]["foot"] * height, W["length"]["ankle"] * height
        l3 = W["length"]["hat"] * height
        lp = 0.25 * Lp
        k = W["gyration"]
        return cls(
            m0=m0, m1=m1, m2=m2, m3=m3,
            I0=m0 * (k["foot"] * Lp) ** 2, I1=m1 * (k["shank"] * l1) ** 2,
            I2=m2 * (k["thigh"] * l2) ** 2, I3=m3 * (k["hat"] * l3) ** 2,
            l1=l1, l2=l2,
            s1=W["com"]["shank"] * l1, s2=W["com"]["thigh"] * l2, s3=W["com"]["hat"] * l3,
            sx=0.5 * Lp - lp, sz=hp / 2.0, hp=hp, lp=lp, Lp=Lp,
            r1=r1, r2=r2, g=g, l3=l3,
        )

    @classmethod
    def default(cls) -> "RobotParams":
        """``anthropometric(1.75, 70.0)`` with r1 = 0.06 m (shin) and r2 = 0.03 m (thigh)."""
        return cls.anthropometric(1.75, 70.0, r1=0.06, r2=0.03)

    @classmethod
    def symbolic(cls, names: tuple[str, ...], base: "RobotParams | None" = None) -> "RobotParams":
        """Copy of ``base`` (default: :meth:`default`) with the named fields as ``casadi.SX`` symbols."""
        base = base or cls.default()
        unknown = [n for n in names if n not in cls.field_names()]
        if unknown:
            raise ParameterError(f"{unknown[0]}: unknown parameter")
        return base.replace(**{n: ca.SX.sym(n) for n in names})

    # ---------------------------------------------------------------- checks
    def __post_init__(self) -> None:
        def num(name: str) -> float | None:
            v = getattr(self, name)
            if isinstance(v, (ca.SX, ca.MX, ca.DM)) and not v.is_constant():
                return None  # symbolic: checked when it gets a value
            try:
                return float(v)
            except (TypeError, ValueError):
                raise ParameterError(f"{name}: must be a number, got {v!r}") from None

        def positive(name: str) -> float | None:
            v = num(name)
            if v is not None and not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name}: must be finite and > 0, got {v!r}")
            return v

        for name in _MASSES + _INERTIAS + _LENGTHS + ("g",):
            positive(name)
        for name in ("r1", "r2"):
            v = num(name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name}: must be finite and >= 0, got {v!r}")
        if self.l3 is not None:
            positive("l3")
        for inner, outer in (("s1", "l1"), ("s2", "l2"), ("lp", "Lp")):
            a, b = num(inner), num(outer)
            if a is not None and b is not None and not a < b:
                raise ParameterError(f"{inner}: must satisfy 0 < {inner} < {outer} = {b:g}, got {a:g}")

    def check_rolling_knee(self) -> None:
        """Raise unless 0 < r1 < l1 and 0 < r2 < l2 (required by the RK model)."""
        for r, l in (("r1", "l1"), ("r2", "l2")):
            rv, lv = getattr(self, r), getattr(self, l)
            if any(isinstance(v, (ca.SX, ca.MX)) for v in (rv, lv)):
                continue
            if not 0 < float(rv) < float(lv):
                raise ParameterError(f"{r}: RK needs 0 < {r} < {l} = {float(lv):g}, got {float(rv):g}")

    # ---------------------------------------------------------------- access
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @property
    def trunk_length(self) -> Scalar:
        """Hip-to-top trunk length used for drawing [m]."""
        return self.l3 if self.l3 is not None else self.s3 / WINTER["com"]["hat"]

    @property
    def lp1(self) -> Scalar:
        """Ankle-to-toe distance Lp - lp [m] (the report's lp1)."""
        return self.Lp - self.lp

    @property
    def total_mass(self) -> Scalar:
        return 2 * (self.m0 + self.m1 + self.m2) + self.m3

    def is_symbolic(self) -> bool:
        return bool(self.symbols())

    def symbols(self) -> list[ca.SX]:
        """Free CasADi symbols among the fields, in field order."""
        out: list[ca.SX] = []
        for name in self.field_names():
            v = getattr(self, name)
            if isinstance(v, ca.SX) and not v.is_constant():
                out.extend(ca.symvar(v))
        return out

    def symbol_names(self) -> list[str]:
        """Names of the free symbols, in the order of :meth:`symbols`."""
        return [s.name() for s in self.symbols()]

    def replace(self, **changes: Any) -> "RobotParams":
        """Copy with some fields changed (validated again)."""
        unknown = [k for k in changes if k not in self.field_names()]
        if unknown:
            raise ParameterError(f"{unknown[0]}: unknown parameter")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        """Numeric fields as a ``{name: value}`` dict (``l3`` resolved)."""
        if self.is_symbolic():
            raise ParameterError("as_dict: parameters are symbolic")
        d = {n: float(getattr(self, n)) for n in self.field_names() if n != "l3"}
        d["l3"] = float(self.trunk_length)
        return d

    # ------------------------------------------------------------------ TOML
    @classmethod
    def from_dict(cls, data: dict[str, Any], base: "RobotParams | None" = None) -> "RobotParams":
        """Fields from ``data``; the others come from ``base`` (default: :meth:`default`)."""
        base = base or cls.default()
        for key, value in data.items():
            if key not in cls.field_names():
                raise ParameterError(f"{key}: unknown parameter (known: {', '.join(cls.field_names())})")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(f"{key}: must be a number, got {value!r}")
        return base.replace(**{k: float(v) for k, v in data.items()})

    @classmethod
    def from_toml(cls, path: str | Path, base: "RobotParams | None" = None) -> "RobotParams":
        """Read a flat TOML table of fields (a ``[params]`` table is also accepted)."""
        path = Path(path)
        try:
            with path.open("rb") as fh:
                data = tomllib.load(fh)
        except FileNotFoundError:
            raise ParameterError(f"{path}: params file not found") from None
        except OSError as exc:
            raise ParameterError(f"{path}: cannot read params file ({exc.strerror})") from None
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: malformed TOML ({exc})") from None
        if set(data) == {"params"} and isinstance(data["params"], dict):
            data = data["params"]
        return cls.from_dict(data, base)

    def to_toml(self, path: str | Path) -> None:
        """Write all fields as a flat TOML table, atomically (temporary file, then rename)."""
        from biped_fileio import atomic_write_text

        lines = ["# Biped robot parameters, SI units (report notation)"]
        lines += [f"{k} = {v!r}" for k, v in self.as_dict().items()]
        atomic_write_text(Path(path), "\n".join(lines) + "\n")
