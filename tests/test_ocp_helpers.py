"""The transcription and solver knowledge of ocp/ that knows no biped: meshes (ocp/mesh.py),
the Lagrange interpolant (ocp/transcription.py) and the re-solve policy (ocp/ipopt.py),
each checked against its definition."""
from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from ocp.mesh import counts_by_share, mesh_key, mesh_size, result_mesh, split_mesh
from ocp.ipopt import ACCEPTABLE, solve_polished
from ocp.transcription import lagrange_basis, lagrange_weights


@pytest.mark.parametrize("taus", [(0.0, 1.0), (0.0, 0.5, 1.0), (0.0, 0.2, 0.55, 0.9, 1.0)])
def test_lagrange_interpolant_reproduces_polynomials_of_its_degree(taus):
    """Σ_j p(τ_j)·ℓ_j(s) = p(s) for every p of degree len(taus) − 1 (numpy's polyval), and
    ℓ_j(τ_i) = δ_ij; one degree more is not reproduced."""
    rng = np.random.default_rng(len(taus))
    s = np.linspace(-0.3, 1.4, 23)
    for degree in range(len(taus)):
        c = rng.normal(size=degree + 1)
        at_nodes = np.polyval(c, np.array(taus))
        got = sum(at_nodes[j] * lagrange_basis(taus, j, s) for j in range(len(taus)))
        np.testing.assert_allclose(got, np.polyval(c, s), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose([lagrange_weights(taus, t) for t in taus], np.eye(len(taus)), atol=1e-15)
    c = rng.normal(size=len(taus) + 1)
    got = lagrange_weights(taus, 0.37) @ np.polyval(c, np.array(taus))
    assert abs(got - np.polyval(c, 0.37)) > 1e-6


def test_lagrange_basis_takes_casadi_expressions():
    s = ca.SX.sym("s")
    f = ca.Function("l1", [s], [lagrange_basis((0.0, 0.5, 1.0), 1, s)])
    assert float(f(0.25)) == pytest.approx(0.75)  # 4·s·(1 − s) at 1/4


def test_mesh_key_is_scale_free_and_hashable():
    a, b = ((1.0, 2.0, 1.0), (3.0,)), ((0.5, 1.0, 0.5), (7.0,))
    assert mesh_key(a) == mesh_key(b) == ((0.25, 0.5, 0.25), (1.0,))
    assert hash(mesh_key(a)) == hash(mesh_key(b))
    assert mesh_key(np.int64(40)) == 40 and isinstance(mesh_key(np.int64(40)), int)
    assert mesh_key(((1.0, 2.0),)) != mesh_key(((2.0, 1.0),))


def test_mesh_size_counts_every_interval():
    assert mesh_size(40) == 40
    assert mesh_size(((1.0, 1.0, 2.0), (1.0,), ())) == 4


def test_result_mesh_is_the_node_spacing():
    s = np.array([0.0, 0.125, 0.25, 0.5, 0.75, 1.0])  # nodes and, between them, inner points
    nodes = np.array([True, False, True, False, False, True])
    res = SimpleNamespace(phases=[SimpleNamespace(s=s, is_node=nodes)])
    assert result_mesh(res) == ((0.25, 0.75),)


def test_split_mesh_keeps_each_phases_total_width():
    mesh = ((0.5, 1.0, 1.0, 0.5), (1.0, 2.0))
    new = split_mesh(mesh, [np.array([1, 3, 1, 2]), np.array([2, 1])])
    assert [len(ph) for ph in new] == [7, 3]
    assert [sum(ph) for ph in new] == pytest.approx([sum(ph) for ph in mesh])
    assert new[0][1:4] == pytest.approx((1 / 3,) * 3)


def _fake_solve(statuses: list[str]):
    calls = []

    def solve(guess):
        calls.append(guess)
        status = statuses[len(calls) - 1]
        res = SimpleNamespace(status=status, point=f"point {len(calls)}")
        res.as_guess = lambda: f"from {res.point}"
        return res
    return solve, calls


def test_an_acceptable_stop_is_solved_once_more_from_its_point():
    solve, calls = _fake_solve([ACCEPTABLE, "Solve_Succeeded"])
    first, again = solve_polished(solve, "start")
    assert calls == ["start", "from point 1"]
    assert first.status == ACCEPTABLE and again.status == "Solve_Succeeded"


@pytest.mark.parametrize("status", ["Solve_Succeeded", "Infeasible_Problem_Detected", "Maximum_Iterations_Exceeded"])
def test_any_other_stop_is_not_solved_again(status):
    solve, calls = _fake_solve([status])
    first, again = solve_polished(solve, "start")
    assert calls == ["start"] and first.status == status and again is None


@pytest.mark.parametrize("total, shares", [(30, [0.4, 0.6]), (40, [0.01, 0.1, 0.6, 0.29]), (8, [1e-3, 0.999]),
                                           (10, [1, 1, 1]), (120, [0.37, 0.63])])
def test_counts_by_share_are_the_shares_rounded_with_a_floor(total, shares):
    """Σ n_k = total, every n_k ≥ 2, and each within one interval of total·s_k unless the
    floor of 2 lifted it (then the others gave way)."""
    counts = counts_by_share(total, shares, least=2)
    exact = total * np.asarray(shares) / sum(shares)
    assert sum(counts) == total and min(counts) >= 2
    lifted = exact < 2
    if not lifted.any():
        assert all(abs(n - e) < 1 for n, e in zip(counts, exact))
    assert all(n == 2 for n, low in zip(counts, lifted) if low)


def test_counts_by_share_refuses_what_cannot_be_split():
    for total, shares in ((3, [0.5, 0.5]), (10, [0.5, 0.0]), (10, [])):
        with pytest.raises(ValueError, match="counts_by_share"):
            counts_by_share(total, shares)
