"""Charts: independent coordinates of each contact set, in which its contacts hold exactly.

For a contact set (:class:`gaits.contacts.ContactSet`) the chart's coordinates y are the
components ``coords`` of X = [q0 … q6, xH, zH] listed by
:attr:`~gaits.contacts.ContactSet.coordinates`, and X(y) places the contacts at their
anchors (:func:`gaits.contacts.anchor`), so that they hold in position, velocity and
acceleration at every point of every transcription, midpoints included:

    Ẋ = J(y)·ẏ,   Ẍ = J(y)·ÿ + J̇(y, ẏ)·ẏ,   J = ∂X/∂y.

* single support on foot S in mode m: the hip is the anchor of S's contact point minus
  that point's position with the hip at the origin, X(y) = [q(y), a_S − p_S(q(y), 0)];
  a flat foot's angle is 0, a heel's or toe's is a coordinate;
* double support (the left foot in front, the rear right one at −d): each ankle follows
  from its anchor and its foot angle, a = a_c − (p_c − p_ankle)(q_foot), and the thighs
  close the chain from the two ankles and shins (:func:`models.kinematics.closed_chain_thighs`);
  the hip is the left ankle minus the left leg.  A rolling knee's thighs φ(y) are Newton
  steps on the closure c(y, φ) = 0; their rates come from the implicit-function theorem,

      φ̇ = G·ẏ,   G = −(∂c/∂φ)⁻¹ ∂c/∂y,

  with X written in (y, φ) and φ(y) put in last, so that nothing differentiates the Newton
  steps for Ẋ and Ẍ (a heel–toe double support's dynamics Hessian has 57 K instructions
  this way, against 223 K through the steps; docs/performance.md);

* flight (both feet in the air): X(y) = y, all nine coordinates free, no contact.

All are unconstrained in y: no closure constraint is imposed anywhere, so none twice.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from gaits.contacts import FOOT, FOOTPRINT, SIDES, ContactSet
from gaits.ground import LEVEL, Ground
from models import BipedModel
from models.kinematics import chain_closure, closed_chain_thighs, leg_offset


@dataclass(frozen=True, eq=False)
class Chart:
    """Independent coordinates of one contact set.

    contacts : the contact set
    coords : indices in X = [q0 … q6, xH, zH] of the coordinates y (so ẏ and ÿ are the
        same components of Ẋ and Ẍ)
    y, v, a : the SX symbols of y, ẏ, ÿ
    X, dX, ddX : X(y), Ẋ and Ẍ as SX expressions of (y, v, a), the NLP parameters p and
        the static vectors θ… (a design's free fields, a free step; none by default)
    state_map : Function (y, v, a, p, θ…) → (X, dX, ddX)
    """

    contacts: ContactSet
    coords: tuple[int, ...]
    y: ca.SX
    v: ca.SX
    a: ca.SX
    X: ca.SX
    dX: ca.SX
    ddX: ca.SX
    state_map: ca.Function

    @property
    def name(self) -> str:
        return f"L{self.contacts.L}_R{self.contacts.R}"

    @property
    def ny(self) -> int:
        return len(self.coords)


@dataclass(frozen=True)
class ClosedChain:
    """The thighs of a double support kept as symbols while X(y) is differentiated.

    thighs : SX symbols (q_thigh_L, q_thigh_R) [rad] that X is written in
    closure : the closure residual c(y, thighs) [m] (:func:`models.kinematics.chain_closure`)
    value : the thighs that close the chain, as expressions of y
    """

    thighs: ca.SX
    closure: ca.SX
    value: ca.SX


def placement(model: BipedModel, contacts: ContactSet, step: ca.SX, y: ca.SX,
              ground: Ground = LEVEL) -> tuple[ca.SX, ClosedChain | None]:
    """X [rad, m] of a contact set, for the step length ``step`` [m] on ``ground`` (see the
    module; a flat foot lies at the ground's angle α), as an expression of y and, for a
    rolling-knee double support, of the thighs' symbols held by its :class:`ClosedChain`
    (None otherwise: CK's thighs close the chain in closed form, X is X(y))."""
    if contacts.flight:  # no contact: X(y) = y
        return y, None
    p, q = model.params, [ca.SX(0)] * 7
    for side in contacts.grounded:
        if contacts.mode(side) == "flat":
            q[FOOT[side]] = ca.SX(ground.angle)
    for k, i in enumerate(contacts.coordinates):
        q[i] = y[k]

    def at_origin() -> ca.SX:
        return ca.vertcat(*q, 0, 0)

    def anchored(side: str) -> ca.SX:
        return ca.vertcat(*ground.anchor(p, side, contacts.mode(side), FOOTPRINT[side], step))

    if not contacts.double:
        (side,) = contacts.grounded
        hip = anchored(side) - model.contact_point(side, contacts.mode(side))(at_origin())
        return ca.vertcat(*q, hip), None
    ankles = {}
    for side in SIDES:
        X0 = at_origin()  # (contact point − ankle) depends on the foot angle only
        offset = model.contact_point(side, contacts.mode(side))(X0) - model.point(f"ankle_{side}")(X0)
        ankles[side] = anchored(side) - offset
    value = ca.vertcat(*closed_chain_thighs(p, model.knee, ankles["L"], ankles["R"], q[1], q[4]))
    chain = None
    if model.knee == "RK":  # Newton steps: differentiated by the implicit-function theorem
        thighs = ca.SX.sym("thighs", 2)
        chain = ClosedChain(thighs, chain_closure(p, model.knee, ankles["L"], ankles["R"], q[1], q[4],
                                                  thighs[0], thighs[1]), value)
        value = thighs
    q[2], q[3] = value[0], value[1]
    return ca.vertcat(*q, ankles["L"] - leg_offset(p, model.knee, q[2], q[1])), chain


def make_chart(model: BipedModel, contacts: ContactSet, inputs: list, step: ca.SX,
               ground: Ground = LEVEL) -> Chart:
    """The chart of ``contacts``, X(y) differentiated for Ẋ and Ẍ; ``inputs`` are the
    symbols [p, θ…] after (y, v, a) of the state map, ``step`` the step length as an
    expression of them.  With a :class:`ClosedChain`, J = ∂X/∂y + ∂X/∂φ·G and
    Ẍ = J·ÿ + ∂(J·ẏ)/∂y·ẏ + ∂(J·ẏ)/∂φ·G·ẏ, φ the thighs (the module's G).  ``model`` has
    numeric parameters, or is a :class:`gaits.design.BoundModel` whose symbols are among
    ``inputs``."""
    n = len(contacts.coordinates)
    y, v, a = ca.SX.sym("y", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    X, chain = placement(model, contacts, step, y, ground)
    J = ca.jacobian(X, y)
    if chain is not None:  # thighs φ(y) with c(y, φ(y)) = 0: ∂φ/∂y = G = −(∂c/∂φ)⁻¹ ∂c/∂y
        G = -ca.solve(ca.jacobian(chain.closure, chain.thighs), ca.jacobian(chain.closure, y))
        J = J + ca.jacobian(X, chain.thighs) @ G
    dX = J @ v
    ddX = J @ a + ca.jtimes(dX, y, v)
    if chain is not None:
        ddX = ddX + ca.jtimes(dX, chain.thighs, G @ v)
        X, dX, ddX = ca.substitute([X, dX, ddX], [chain.thighs], [chain.value])
    name = f"L{contacts.L}_R{contacts.R}"
    names = ["y", "v", "a", "p"] + [f"theta{k}" for k in range(len(inputs) - 1)]
    fn = ca.Function(f"state_map_{name}", [y, v, a, *inputs], [X, dX, ddX], names, ["X", "dX", "ddX"])
    return Chart(contacts, contacts.coordinates, y, v, a, X, dX, ddX, fn)
