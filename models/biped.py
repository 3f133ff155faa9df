"""Lagrangian dynamics of the seven-body, 9-DOF planar biped as CasADi Functions.

The model is derived, not transcribed: the kinetic energy

    T = Σ_b ½·m_b·|ṗ_b|² + ½·I_b·ω_b²

and the potential energy V = Σ_b m_b·g·z_b of the seven bodies (point mass at the
COM plus a rotational inertia) are built from :mod:`models.kinematics`, and

    D = ∂²T/∂Ẋ²,   H = C(X, Ẋ)·Ẋ = (∂(D·Ẋ)/∂X)·Ẋ − ∂T/∂X,   Q = ∂V/∂X,
    B = (∂φ/∂X)ᵀ  (φ: the angles the motors turn),   Ac = ∂p_c/∂X,

so that  D(X)·Ẍ + H(X, Ẋ) + Q(X) = B·Γ + Σ Acᵀ·F.
"""
from __future__ import annotations

from functools import cached_property

import casadi as ca

from models.kinematics import (HIP, KNEES, NQ, NU, SIDES, TRUNK, actuated_angles, e_up, legs, other_side,
                               relabel_matrix)
from models.params import ParameterError, RobotParams

CONTACT_MODES = ("flat", "heel", "toe")
POINT_NAMES = ("hip", "knee_L", "knee_R", "ankle_L", "ankle_R", "heel_L", "heel_R",
               "toe_L", "toe_R", "trunk_com", "trunk_top", "com")


def kkt_matrix(D, Ac):
    """The matrix of a contact-constrained system (SX or MX), [[D, −Acᵀ], [Ac, 0]]: with
    D (nq×nq) the inertia matrix and Ac (nc×nq) the stacked contact Jacobians, both the
    forward dynamics (unknowns Ẍ, F) and the impact map (dX⁺, Λ) solve a system with it."""
    nc = Ac.shape[0]
    return ca.blockcat([[D, -Ac.T], [Ac, type(Ac).zeros(nc, nc)]])


class BipedModel:
    """The biped with classical ('CK') or rolling ('RK') knees.

    Parameters
    ----------
    knee : 'CK' or 'RK'
    params : robot parameters; default :meth:`RobotParams.default`.  Fields may be
        ``casadi.SX`` symbols: every Function then takes one more input ``p``, the
        vector :attr:`parameter_symbols`.

    Every Function takes ``X`` (9×1, [q0…q6, xH, zH] in [rad] and [m]) first, then
    ``dX`` where it needs velocities.
    """

    nq = NQ
    nu = NU

    def __init__(self, knee: str = "CK", params: RobotParams | None = None) -> None:
        if knee not in KNEES:
            raise ParameterError(f"knee: must be one of {', '.join(KNEES)}, got {knee!r}")
        self.knee = knee
        self.params = params if params is not None else RobotParams.default()
        if knee == "RK":
            self.params.check_rolling_knee()
        self._p = ca.vertcat(*self.params.symbols())
        self._X = ca.SX.sym("X", self.nq)
        self._dX = ca.SX.sym("dX", self.nq)
        self._legs = legs(self.params, knee, self._X)
        self._memo: dict[tuple[str, ...], ca.Function] = {}  # point, contact_point, contact_jacobian

    # ------------------------------------------------------------ plumbing
    @property
    def parameter_symbols(self) -> ca.SX:
        """Column of the free parameter symbols (empty for numeric parameters)."""
        return self._p

    def _function(self, name: str, inputs: list, in_names: list[str], outputs: list,
                  out_names: list[str]) -> ca.Function:
        if self._p.numel():
            inputs, in_names = inputs + [self._p], in_names + ["p"]
        return ca.Function(name, inputs, outputs, in_names, out_names)

    # --------------------------------------------------------- kinematics
    @cached_property
    def _points(self) -> dict[str, ca.SX]:
        X, p, L, R = self._X, self.params, self._legs["L"], self._legs["R"]
        hip = X[HIP]
        pts = {"hip": hip, "trunk_com": hip + p.s3 * e_up(X[TRUNK]),
               "trunk_top": hip + p.trunk_length * e_up(X[TRUNK])}
        for side, leg in (("L", L), ("R", R)):
            for part in ("knee", "ankle", "heel", "toe"):
                pts[f"{part}_{side}"] = getattr(leg, part)
        pts["com"] = sum((m * c for m, c in self._masses()), ca.SX.zeros(2)) / p.total_mass
        return {n: pts[n] for n in POINT_NAMES}

    def _masses(self) -> list[tuple]:
        p, L, R = self.params, self._legs["L"], self._legs["R"]
        out = [(p.m3, self._X[HIP] + p.s3 * e_up(self._X[TRUNK]))]
        for leg in (L, R):
            out += [(p.m0, leg.com_foot), (p.m1, leg.com_shin), (p.m2, leg.com_thigh)]
        return out

    @cached_property
    def points(self) -> ca.Function:
        """X → the named points of the stick figure [m], each 2×1 (see ``POINT_NAMES``)."""
        return self._function("points", [self._X], ["X"], list(self._points.values()),
                              list(self._points))

    def _memoised(self, key: tuple[str, ...], build) -> ca.Function:
        """The Function ``build()`` made once per ``key`` on this model."""
        if key not in self._memo:
            self._memo[key] = build()
        return self._memo[key]

    def point(self, name: str) -> ca.Function:
        """X → one named point (2×1) [m] (one Function per name and model)."""
        if name not in POINT_NAMES:
            raise ValueError(f"point: must be one of {POINT_NAMES}, got {name!r}")
        return self._memoised(("point", name), lambda: self._function(
            name, [self._X], ["X"], [self._points[name]], [name]))

    # ----------------------------------------------------------- energies
    @cached_property
    def _kinetic(self) -> ca.SX:
        p, X, dX = self.params, self._X, self._dX
        T = 0
        for m, c in self._masses():
            v = ca.jtimes(c, X, dX)
            T += 0.5 * m * ca.dot(v, v)
        for inertia, i in ((p.I0, 0), (p.I1, 1), (p.I2, 2), (p.I2, 3), (p.I1, 4), (p.I0, 5), (p.I3, 6)):
            T += 0.5 * inertia * dX[i] ** 2
        return T

    @cached_property
    def _potential(self) -> ca.SX:
        return sum(m * self.params.g * c[1] for m, c in self._masses())

    def _bodies(self) -> list[tuple]:
        """(mass [kg], COM [m], inertia about the COM [kg·m²], index of the body's angle in X)
        of the seven bodies: the order of :meth:`_masses` (trunk; foot, shin, thigh of each leg)."""
        p, (trunk, *legs) = self.params, self._masses()
        inertias = ((p.I0, 0), (p.I1, 1), (p.I2, 2), (p.I0, 5), (p.I1, 4), (p.I2, 3))
        return [(*trunk, p.I3, TRUNK)] + [(m, c, inertia, i) for (m, c), (inertia, i) in zip(legs, inertias)]

    @cached_property
    def centroidal(self) -> ca.Function:
        """(X, dX, ddX) → (G, dG, ddG, H_G): the centre of mass G = Σ m_b·c_b / M [m], its
        velocity and acceleration [m/s, m/s²], and the angular momentum about it [kg·m²/s],

            H_G = Σ_b m_b·((c_b − G) × (ċ_b − Ġ)) + I_b·q̇_b,   a × b = a_x·b_z − a_z·b_x,

        counterclockwise positive (as the segment angles).  In flight the only external force
        is gravity, through G: G̈ = (0, −g) and H_G is constant.
        """
        X, dX, ddX = self._X, self._dX, ca.SX.sym("ddX", self.nq)
        G = self._points["com"]
        dG = ca.jtimes(G, X, dX)
        ddG = ca.jtimes(G, X, ddX) + ca.jtimes(dG, X, dX)
        H = 0
        for m, c, inertia, i in self._bodies():
            r, v = c - G, ca.jtimes(c, X, dX) - dG
            H += m * (r[0] * v[1] - r[1] * v[0]) + inertia * dX[i]
        return self._function("centroidal", [X, dX, ddX], ["X", "dX", "ddX"], [G, dG, ddG, H],
                              ["G", "dG", "ddG", "H_G"])

    @cached_property
    def energy(self) -> ca.Function:
        """(X, dX) → (T, V, E) kinetic, potential and total energy [J]."""
        T, V = self._kinetic, self._potential
        return self._function("energy", [self._X, self._dX], ["X", "dX"], [T, V, T + V],
                              ["T", "V", "E"])

    # ----------------------------------------------------------- dynamics
    @cached_property
    def _D(self) -> ca.SX:
        return ca.simplify(ca.hessian(self._kinetic, self._dX)[0])

    @cached_property
    def D(self) -> ca.Function:
        """X → inertia matrix D (9×9) [kg, kg·m, kg·m²]."""
        return self._function("D", [self._X], ["X"], [self._D], ["D"])

    @cached_property
    def H(self) -> ca.Function:
        """(X, dX) → H = C(X, dX)·dX (9×1), Coriolis and centrifugal terms [N, N·m]."""
        X, dX = self._X, self._dX
        H = ca.jtimes(self._D @ dX, X, dX) - ca.gradient(self._kinetic, X)
        return self._function("H", [X, dX], ["X", "dX"], [H], ["H"])

    @cached_property
    def C(self) -> ca.Function:
        """(X, dX) → C (9×9) from the Christoffel symbols of D; C·dX = H, Ḋ − 2C skew."""
        X, dX, D = self._X, self._dX, self._D
        n = self.nq
        dD = [ca.jacobian(D[:, j], X) for j in range(n)]  # dD[j][i, k] = ∂D_ij/∂X_k
        C = ca.SX.zeros(n, n)
        for i in range(n):
            for j in range(n):
                C[i, j] = sum(0.5 * (dD[j][i, k] + dD[k][i, j] - dD[k][j, i]) * dX[k]
                              for k in range(n))
        return self._function("C", [X, dX], ["X", "dX"], [C], ["C"])

    @cached_property
    def Q(self) -> ca.Function:
        """X → gravity vector Q = ∂V/∂X (9×1) [N, N·m]."""
        return self._function("Q", [self._X], ["X"], [ca.gradient(self._potential, self._X)], ["Q"])

    @cached_property
    def B(self) -> ca.Function:
        """X → control matrix B (9×6); generalized force B·Γ of the motor torques Γ [N·m]."""
        phi = actuated_angles(self.params, self.knee, self._X)
        return self._function("B", [self._X], ["X"], [ca.jacobian(phi, self._X).T], ["B"])

    # ------------------------------------------------------------ contact
    def _contact_coordinates(self, side: str, mode: str) -> ca.SX:
        if side not in SIDES:
            raise ValueError(f"side: must be 'L' or 'R', got {side!r}")
        if mode not in CONTACT_MODES:
            raise ValueError(f"mode: must be one of {CONTACT_MODES}, got {mode!r}")
        leg = self._legs[side]
        pt = leg.sole_point(mode)
        return ca.vertcat(pt, leg.q_foot) if mode == "flat" else pt

    def contact_point(self, side: str, mode: str) -> ca.Function:
        """X → contact point (2×1) [m] of foot ``side`` in ``mode``; the ankle for 'flat'
        (one Function per side, mode and model)."""
        pt = self._contact_coordinates(side, mode)[:2]
        return self._memoised(("contact_point", side, mode), lambda: self._function(
            f"contact_point_{side}_{mode}", [self._X], ["X"], [pt], ["point"]))

    def contact_jacobian(self, side: str, mode: str) -> ca.Function:
        """X → Ac: 3×9 ∂(ankle x, ankle z, foot angle)/∂X for 'flat', 2×9 ∂(point)/∂X otherwise.

        Its wrench F is (Fx [N], Fz [N], M [N·m]) at the ankle, or (Fx, Fz) at heel or toe.
        One Function per side, mode and model.
        """
        c = self._contact_coordinates(side, mode)
        return self._memoised(("contact_jacobian", side, mode), lambda: self._function(
            f"Ac_{side}_{mode}", [self._X], ["X"], [ca.jacobian(c, self._X)], ["Ac"]))

    # ------------------------------------------------- constrained dynamics
    def _parameter_inputs(self, kind: type) -> list:
        """[p] of ``kind`` (SX or MX) when the parameters are symbolic, else []."""
        return [kind.sym("p", self._p.numel())] if self._p.numel() else []

    def _stacked_jacobian(self, contacts: tuple[tuple[str, str], ...], args: list):
        """Ac = [Ac_1; Ac_2; …] of the held contacts ((side, mode), …), at ``args`` = [X(, p)];
        0 × nq with no contact (flight: D·Ẍ + H + Q = B·Γ alone)."""
        if not contacts:
            return type(args[0]).zeros(0, self.nq)
        return ca.vertcat(*[self.contact_jacobian(side, mode)(*args) for side, mode in contacts])

    def forward_dynamics(self, contacts: tuple[tuple[str, str], ...]) -> ca.Function:
        """The constrained forward dynamics with the ``contacts`` ((side, mode), …) held:
        Ẍ and the contact forces F solve

            [ D    −Acᵀ ] [ Ẍ ]   [ B·Γ − H − Q ]
            [ Ac    0   ] [ F ] = [ −Ȧc·Ẋ       ]

        (:func:`kkt_matrix`), i.e. D·Ẍ + H + Q = B·Γ + Acᵀ·F and Ac·Ẍ + Ȧc·Ẋ = 0 (the contacts
        do not accelerate).

        Returns
        -------
        Function (X, dX, G) → (ddX, F) [m/s², rad/s², N, N·m] (one per contact set and model).
        """
        contacts = tuple((side, mode) for side, mode in contacts)
        key = ("forward",) + tuple(f"{side}_{mode}" for side, mode in contacts)
        return self._memoised(key, lambda: self._forward(contacts))

    def kkt_system(self, contacts: tuple[tuple[str, str], ...]) -> ca.Function:
        """The SX Function (X, dX, G[, p]) → (K, r) of the linear system that
        :meth:`forward_dynamics` solves, K·[Ẍ; F] = r (one per contact set and model)."""
        contacts = tuple((side, mode) for side, mode in contacts)
        key = ("kkt",) + tuple(f"{side}_{mode}" for side, mode in contacts)
        return self._memoised(key, lambda: self._kkt(contacts))

    def _kkt(self, contacts: tuple[tuple[str, str], ...]) -> ca.Function:
        nq = self.nq
        X, dX, G = ca.SX.sym("X", nq), ca.SX.sym("dX", nq), ca.SX.sym("G", self.nu)
        args = [X] + ([self._p] if self._p.numel() else [])
        Ac = self._stacked_jacobian(contacts, args)
        K = kkt_matrix(self.D(*args), Ac)
        rhs = ca.vertcat(self.B(*args) @ G - self.H(X, dX, *args[1:]) - self.Q(*args),
                         -ca.jtimes(Ac @ dX, X, dX))
        return ca.Function("kkt_" + "_".join(f"{side}_{mode}" for side, mode in contacts),
                           [X, dX, G, *args[1:]], [K, rhs])

    def _forward(self, contacts: tuple[tuple[str, str], ...]) -> ca.Function:
        name = "forward_" + "_".join(f"{side}_{mode}" for side, mode in contacts)
        return self.solved_kkt(self.kkt_system(contacts), name)

    def solved_kkt(self, kkt: ca.Function, name: str) -> ca.Function:
        """(X, dX, G[, p]) → (ddX, F) of a :meth:`kkt_system` (or of a Function that
        evaluates the same, e.g. its compiled C), its system solved by LU."""
        nq = self.nq
        Xm, dXm, Gm = ca.MX.sym("X", nq), ca.MX.sym("dX", nq), ca.MX.sym("G", self.nu)
        pm = self._parameter_inputs(ca.MX)
        Km, rm = kkt(Xm, dXm, Gm, *pm)
        sol = ca.solve(Km, rm, "lapacklu", {})
        return ca.Function(name, [Xm, dXm, Gm, *pm], [sol[:nq], sol[nq:]],
                           ["X", "dX", "G"] + ["p"] * len(pm), ["ddX", "F"])

    def impact_map(self, side: str, mode: str, other: str | None = None) -> ca.Function:
        """Perfectly inelastic impact of foot ``side`` landing in ``mode``.

        The other foot leaves the ground (``other=None``) or stays on it in mode ``other``.
        With Ac the stacked Jacobians of the constrained contacts, the post-impact velocity
        and the impulses Λ solve (:func:`kkt_matrix`, as the forward dynamics)

            [ D    −Acᵀ ] [ dX⁺ ]   [ D·dX⁻ ]
            [ Ac    0   ] [ Λ   ] = [ 0     ],   i.e. D·(dX⁺ − dX⁻) = Acᵀ·Λ,   Ac·dX⁺ = 0.

        Returns
        -------
        Function (X, dX_minus) → (dX_plus, impulse, impulse_other) [m/s, rad/s, N·s, N·m·s];
        ``impulse_other`` is empty when the other foot leaves.
        """
        nq = self.nq
        X, dXm = ca.MX.sym("X", nq), ca.MX.sym("dX_minus", nq)
        args = [X] + self._parameter_inputs(ca.MX)
        contacts = [(side, mode)] + ([(other_side(side), other)] if other is not None else [])
        Ac = self._stacked_jacobian(tuple(contacts), args)
        D = self.D(*args)
        sol = ca.solve(kkt_matrix(D, Ac), ca.vertcat(D @ dXm, ca.MX.zeros(Ac.shape[0])), "lapacklu", {})
        n1 = self.contact_jacobian(side, mode).size1_out(0)
        outs = [sol[:nq], sol[nq:nq + n1], sol[nq + n1:]]
        return ca.Function(f"impact_{side}_{mode}_{other or 'leaves'}", [X, dXm, *args[1:]], outs,
                           ["X", "dX_minus"] + ["p"] * (len(args) - 1), ["dX_plus", "impulse", "impulse_other"])

    # --------------------------------------------------------- relabeling
    relabel = staticmethod(relabel_matrix)

    def summary(self) -> str:
        """A short human-readable description of the model."""
        p = self.params
        lines = [f"BipedModel knee={self.knee}: 9 DOF (q0..q6, xH, zH), 6 motors"]
        if not p.is_symbolic():
            lines += [f"  {k:>3} = {v:.6g}" for k, v in p.as_dict().items()]
            lines.append(f"  total mass = {float(p.total_mass):.4g} kg")
        return "\n".join(lines)
