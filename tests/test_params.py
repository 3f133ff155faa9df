"""RobotParams: reference values, TOML round trip and validation that names the field."""
from __future__ import annotations

import math

import pytest

from models import BipedModel, ParameterError, RobotParams


def test_default_reference_values():
    p = RobotParams.default()
    assert p.m0 == pytest.approx(1.015)
    assert p.m1 == pytest.approx(3.255)
    assert p.m2 == pytest.approx(7.0)
    assert p.m3 == pytest.approx(47.46)
    assert p.l1 == pytest.approx(0.4305)
    assert p.l2 == pytest.approx(0.42875)
    assert p.I2 == pytest.approx(0.1343, abs=1e-4)  # the issue quotes 4 figures of rounded l2
    assert (p.r1, p.r2) == (0.06, 0.03)
    assert p.lp == pytest.approx(0.25 * p.Lp) and p.sx == pytest.approx(0.25 * p.Lp)
    assert p.sz == pytest.approx(p.hp / 2)
    assert float(p.total_mass) == pytest.approx(70.0)


def test_anthropometric_scales_lengths_and_masses():
    a, b = RobotParams.anthropometric(1.5, 50.0), RobotParams.anthropometric(3.0, 100.0)
    assert b.l1 == pytest.approx(2 * a.l1) and b.m3 == pytest.approx(2 * a.m3)
    assert b.I1 == pytest.approx(8 * a.I1)  # m·L²


def test_toml_round_trip(tmp_path):
    p = RobotParams.default().replace(m3=40.0, r1=0.05)
    path = tmp_path / "p.toml"
    p.to_toml(path)
    assert RobotParams.from_toml(path) == p


def test_partial_toml_takes_defaults(tmp_path):
    path = tmp_path / "p.toml"
    path.write_text("m3 = 50.0\nr2 = 0.02\n")
    p = RobotParams.from_toml(path)
    assert p == RobotParams.default().replace(m3=50.0, r2=0.02)


@pytest.mark.parametrize("text,field", [("m9 = 1.0\n", "m9"), ("m0 = 'heavy'\n", "m0"),
                                        ("m0 = -1.0\n", "m0"), ("l1 = 0.0\n", "l1")])
def test_bad_toml_is_rejected_by_name(tmp_path, text, field):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=rf"^{field}\b"):
        RobotParams.from_toml(path)


def test_malformed_or_missing_toml(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("m0 = = 1\n")
    with pytest.raises(ParameterError, match="malformed TOML"):
        RobotParams.from_toml(bad)
    with pytest.raises(ParameterError, match="not found"):
        RobotParams.from_toml(tmp_path / "missing.toml")


POSITIVE = ["m0", "m1", "m2", "m3", "I0", "I1", "I2", "I3", "l1", "l2", "s1", "s2", "s3",
            "sx", "sz", "hp", "lp", "Lp", "g"]


@pytest.mark.parametrize("field", POSITIVE)
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_rejected(field, bad):
    with pytest.raises(ParameterError, match=rf"^{field}: must be finite and > 0"):
        RobotParams.default().replace(**{field: bad})


@pytest.mark.parametrize("inner,outer", [("s1", "l1"), ("s2", "l2"), ("lp", "Lp")])
def test_inner_length_must_be_shorter(inner, outer):
    p = RobotParams.default()
    with pytest.raises(ParameterError, match=rf"^{inner}: must satisfy 0 < {inner} < {outer}"):
        p.replace(**{inner: getattr(p, outer) * 1.01})


@pytest.mark.parametrize("r,l", [("r1", "l1"), ("r2", "l2")])
def test_rolling_knee_radii(r, l):
    p = RobotParams.default()
    for bad in (0.0, getattr(p, l) * 1.01):
        q = p.replace(**{r: bad})
        BipedModel("CK", q)  # the classical knee ignores the radii
        with pytest.raises(ParameterError, match=rf"^{r}: RK needs 0 < {r} < {l}"):
            BipedModel("RK", q)
    with pytest.raises(ParameterError, match=rf"^{r}: must be finite"):
        p.replace(**{r: -0.01})


def test_unknown_field_and_knee():
    with pytest.raises(ParameterError, match="^mass: unknown parameter"):
        RobotParams.default().replace(mass=3.0)
    with pytest.raises(ParameterError, match="^knee: must be one of"):
        BipedModel("XK")
