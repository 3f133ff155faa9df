"""MJCF (MuJoCo XML) description of the planar biped, generated from :class:`RobotParams`.

Pure text generation: this module does not import ``mujoco``; ``biped.replay.mj`` loads the text.

Layout (``docs/model.md`` conventions, x forward, z up, the robot in the x–z plane):

- the trunk is the root body, at the hip, with two slide joints ``hip_x``, ``hip_z`` (along
  +x and +z: qpos = xH, zH) and the hinge ``trunk`` (qpos = q6, the absolute trunk angle);
- each thigh is hinged to the trunk at the hip (qpos = q_thigh − q6); CK: the shin is hinged
  at the knee (qpos = q_shin − q_thigh); RK: the bar turns about the thigh circle's centre
  C2, (l2 − r2) below the hip (``knee_bar``, qpos = γ − q_thigh = r1/(r1+r2)·θ with
  θ = q_shin − q_thigh), and the shin turns about the shin circle's centre C1 at the bar's
  end, (r1 + r2) further (``knee_shin``, qpos = q_shin − γ = r2/(r1+r2)·θ).  The massless bar
  is not a body of its own (MuJoCo rejects massless moving bodies): both hinges are joints of
  the shin body, the second anchored (r1 + r2) along the first's frame; a joint equality
  (``polycoef = 0, r2/r1``) holds shin = (r2/r1)·bar, which is rolling without slipping;
- each foot is hinged at the ankle (qpos = q_foot − q_shin) and carries a box sole from the
  heel (−lp) to the toe (Lp − lp), its underside hp below the ankle.

Hinge axes: MuJoCo's rotation by α about +y takes +x toward −z, so a rotation that is
counter-clockwise in the (x, z) plane, the model's positive sense, is about −y: every hinge has
``axis = 0 −1 0`` and its qpos is the model's (relative) angle, counter-clockwise positive.

Motors (``motor_<joint>`` for the joints of :data:`models.kinematics.JOINTS`) drive a parent
relative to its child: θ_hip = q6 − q_thigh, θ_knee = q_thigh − q_shin, θ_ankle = q_shin − q_foot,
i.e. minus the child's qpos, so every gear is −1; the RK knee motor drives the bar,
φ = q_thigh − γ = −qpos(bar).

Contacts: only the ground (``contype = 1, conaffinity = 0``: the plane ``floor`` and, on a
stepped ``models.terrain.Terrain``, its boxes ``floor_1`` …) collides; every robot geom has
``contype = 0, conaffinity = 1``, so robot bodies never collide with each other. The soles
(class ``sole``) are the intended contacts; the segment capsules (class ``body``) touch the floor
only when the robot falls. Friction μ = 0.7 on every contact; the floor and the soles are stiff (``CONTACT_SOLREF``) so that
a landing is close to the plan's instantaneous inelastic impact.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from models.kinematics import COORDINATES, JOINTS, KNEES, LEG_INDICES, SIDES, knee_ratio
from models.params import FRICTION_COEFFICIENT, ParameterError, RobotParams
from models.terrain import Terrain

#: Rotation axis of every hinge: counter-clockwise in the (x, z) plane is about −y.
HINGE_AXIS = "0 -1 0"
MU = FRICTION_COEFFICIENT
SOLE_HALF_WIDTH = 0.05  # [m] half the sole's width along y (out of plane: only for contact)
SOLE_HALF_THICKNESS = 0.01  # [m]
#: time step [s]: five steps per contact time constant (MuJoCo needs at least two)
TIMESTEP = 2e-4
#: sole–floor contact: time constant [s] and damping ratio.  The plan's impacts are perfectly
#: inelastic and instantaneous; MuJoCo's default (0.02 s) lets a landing foot sink for 20–35 ms
#: while the rear foot, already a swing foot for the controller, stays loaded (1.5 m·g) and
#: pushes off: replayed steps came out 0.63 m long and 46 % too fast (docs/replay.md).  At
#: 1 ms the impact is over in about 1 ms and the rear foot lifts at once, as planned.
CONTACT_SOLREF = "0.001 1"
#: the rolling equality, far stiffer than MuJoCo's default (0.02 s): with the default the
#: knee loads of walking opened the bar/shin pair by up to 1 rad (measured in a replay)
EQUALITY_SOLREF = "0.002 1"  # time constant [s] (>= 2 time steps), damping ratio
EQUALITY_SOLIMP = "0.99 0.999 0.001"


@dataclass(frozen=True)
class MjJoint:
    """One MuJoCo joint and its position as a linear function of Xe.

    Attributes
    ----------
    name : joint name in the MJCF
    kind : 'slide' or 'hinge'
    coefficients : qpos = Σ coefficients[c]·Xe[c] over coordinate names c of
        :data:`models.kinematics.COORDINATES` [m or rad]
    """

    name: str
    kind: str
    coefficients: dict[str, float]

    def row(self) -> np.ndarray:
        """∂qpos/∂Xe of this joint (9,)."""
        return np.array([self.coefficients.get(c, 0.0) for c in COORDINATES])


@dataclass(frozen=True)
class MjMotor:
    """A motor: ``name`` on ``joint`` with ``gear``, producing the model's torque ``torque``."""

    name: str
    joint: str
    gear: float
    torque: str  # one of JOINTS


def _check(params: RobotParams, knee: str) -> None:
    if knee not in KNEES:
        raise ParameterError(f"knee: must be one of {', '.join(KNEES)}, got {knee!r}")
    if params.is_symbolic():
        raise ParameterError("params: MJCF export needs numeric parameters")
    if knee == "RK":
        params.check_rolling_knee()


def _ratios(params: RobotParams) -> tuple[float, float]:
    """(r1/(r1+r2), r2/(r1+r2)): shares of θ = q_shin − q_thigh turned by the bar and the shin."""
    bar = float(knee_ratio(params))
    return bar, 1.0 - bar


def _leg_joints(params: RobotParams, knee: str, side: str) -> list[MjJoint]:
    """Joints of one leg, hip to ankle (the relabeling is in the indices, not in the code)."""
    thigh, shin, foot = (COORDINATES[i] for i in LEG_INDICES[side])
    out = [MjJoint(f"thigh_{side}", "hinge", {thigh: 1.0, "q6": -1.0})]
    if knee == "CK":
        out.append(MjJoint(f"knee_{side}", "hinge", {shin: 1.0, thigh: -1.0}))
    else:
        bar, roll = _ratios(params)
        out.append(MjJoint(f"knee_bar_{side}", "hinge", {shin: bar, thigh: -bar}))
        out.append(MjJoint(f"knee_shin_{side}", "hinge", {shin: roll, thigh: -roll}))
    out.append(MjJoint(f"ankle_{side}", "hinge", {foot: 1.0, shin: -1.0}))
    return out


def joint_layout(params: RobotParams, knee: str) -> tuple[MjJoint, ...]:
    """Every joint of the MJCF, in the file's (depth-first) order, with its map from Xe."""
    _check(params, knee)
    root = [MjJoint("hip_x", "slide", {"xH": 1.0}), MjJoint("hip_z", "slide", {"zH": 1.0}),
            MjJoint("trunk", "hinge", {"q6": 1.0})]
    return tuple(root + [j for side in SIDES for j in _leg_joints(params, knee, side)])


def motor_layout(knee: str) -> tuple[MjMotor, ...]:
    """The six motors in the order of :data:`JOINTS` (Γ1 … Γ6)."""
    knee_joint = "knee" if knee == "CK" else "knee_bar"
    joint_of = {"ankle": "ankle", "knee": knee_joint, "hip": "thigh"}
    out = []
    for name in JOINTS:
        kind, side = name.split("_")
        out.append(MjMotor(f"motor_{name}", f"{joint_of[kind]}_{side}", -1.0, name))
    return tuple(out)


# ----------------------------------------------------------------- XML
def _f(*xs: float) -> str:
    return " ".join(f"{float(x):.17g}" for x in xs)


def _inertial(body: ET.Element, mass: float, inertia: float, x: float, z: float) -> None:
    # planar motion about y: only Iyy enters; Ixx = Izz = Iyy keeps the tensor valid
    ET.SubElement(body, "inertial", pos=_f(x, 0, z), mass=_f(mass),
                  diaginertia=_f(inertia, inertia, inertia))


def _capsule(body: ET.Element, name: str, z0: float, z1: float, radius: float) -> None:
    ET.SubElement(body, "geom", name=name, type="capsule", fromto=_f(0, 0, z0, 0, 0, z1),
                  size=_f(radius), **{"class": "body"})


def _disc(body: ET.Element, name: str, radius: float, z: float) -> None:
    """A visual cylinder along y centred at (0, 0, z): a rolling-knee circle."""
    ET.SubElement(body, "geom", name=name, type="cylinder", fromto=_f(0, -0.02, z, 0, 0.02, z),
                  size=_f(radius), **{"class": "visual"})


def _hinge(body: ET.Element, name: str, z: float = 0.0) -> None:
    """A hinge about −y through (0, 0, z) of the body frame."""
    ET.SubElement(body, "joint", name=name, type="hinge", axis=HINGE_AXIS, pos=_f(0, 0, z))


def _foot(parent: ET.Element, p: RobotParams, side: str, z: float) -> None:
    foot = ET.SubElement(parent, "body", name=f"foot_{side}", pos=_f(0, 0, z))
    _hinge(foot, f"ankle_{side}")
    _inertial(foot, p.m0, p.I0, p.sx, -p.sz)
    h = SOLE_HALF_THICKNESS
    ET.SubElement(foot, "geom", name=f"sole_{side}", type="box",
                  pos=_f(0.5 * p.Lp - p.lp, 0, -p.hp + h),
                  size=_f(0.5 * p.Lp, SOLE_HALF_WIDTH, h), **{"class": "sole"})
    ET.SubElement(foot, "geom", name=f"ankle_post_{side}", type="capsule",
                  fromto=_f(0, 0, 0, 0, 0, -p.hp + 2 * h), size=_f(0.015), **{"class": "visual"})
    for site, x, zz in (("ankle", 0.0, 0.0), ("heel", -p.lp, -p.hp), ("toe", p.Lp - p.lp, -p.hp)):
        ET.SubElement(foot, "site", name=f"{site}_{side}", pos=_f(x, 0, zz), size="0.01")


def _leg(trunk: ET.Element, p: RobotParams, knee: str, side: str) -> None:
    thigh = ET.SubElement(trunk, "body", name=f"thigh_{side}", pos="0 0 0")
    _hinge(thigh, f"thigh_{side}")
    _inertial(thigh, p.m2, p.I2, 0.0, -p.s2)
    if knee == "CK":
        _capsule(thigh, f"thigh_{side}", 0.0, -p.l2, 0.035)
        shin = ET.SubElement(thigh, "body", name=f"shin_{side}", pos=_f(0, 0, -p.l2))
        _hinge(shin, f"knee_{side}")
        top, com, ankle = 0.0, -p.s1, -p.l1
    else:
        # one body, two hinges: MuJoCo refuses a massless moving body (the bar), and a body's
        # second joint turns about its own anchor after the first has moved it.  The body
        # frame starts at C2; knee_bar turns it about C2, knee_shin about C1 = C2 + (r1+r2)
        # along the bar, so the frame ends up (r1+r2) above C1 along the shin, at angle q_shin.
        bar = p.r1 + p.r2
        _capsule(thigh, f"thigh_{side}", 0.0, -(p.l2 - p.r2), 0.035)
        _disc(thigh, f"thigh_circle_{side}", p.r2, -(p.l2 - p.r2))
        shin = ET.SubElement(thigh, "body", name=f"shin_{side}", pos=_f(0, 0, -(p.l2 - p.r2)))
        _hinge(shin, f"knee_bar_{side}")
        _hinge(shin, f"knee_shin_{side}", -bar)
        _disc(shin, f"shin_circle_{side}", p.r1, -bar)
        top = -bar  # C1
        com, ankle = top - (p.s1 - p.r1), top - (p.l1 - p.r1)
    _inertial(shin, p.m1, p.I1, 0.0, com)
    _capsule(shin, f"shin_{side}", top, ankle, 0.03)
    _foot(shin, p, side, ankle)


def _defaults(root: ET.Element) -> None:
    d = ET.SubElement(root, "default")
    ET.SubElement(d, "joint", damping="0", armature="0", frictionloss="0")
    ET.SubElement(d, "geom", contype="0", conaffinity="0", friction=_f(MU, 0.005, 0.0001))
    for cls, rgba in (("visual", "0.6 0.6 0.7 0.5"), ("body", "0.3 0.5 0.8 1"),
                      ("sole", "0.2 0.2 0.2 1")):
        c = ET.SubElement(d, "default", **{"class": cls})
        ET.SubElement(c, "geom", rgba=rgba, conaffinity="0" if cls == "visual" else "1",
                      **({"solref": CONTACT_SOLREF} if cls == "sole" else {}))


#: name of the ground's plane; its boxes (a stepped ground) are FLOOR_1, FLOOR_2, …
FLOOR = "floor"


def _ground(world: ET.Element, terrain: Terrain) -> None:
    """The ground of ``terrain``: a plane (tilted by the slope about −y, so that uphill is +x)
    at the lowest tread, and one box per higher tread, its top the tread's height."""
    if terrain.slope and terrain.risers:
        raise ParameterError("terrain: a slope with risers is not supported")
    attrs = dict(contype="1", conaffinity="0", rgba="0.8 0.8 0.75 1", solref=CONTACT_SOLREF)
    treads = terrain.treads()
    low = min(z for _, _, z in treads)
    placed = {"pos": _f(0, 0, low)} if low else {}
    if terrain.slope:
        placed["euler"] = _f(0, -terrain.slope, 0)
    ET.SubElement(world, "geom", name=FLOOR, **placed, type="plane", size="0 0 0.1", **attrs)
    attrs.update(rgba="0.7 0.7 0.65 1")
    for i, (a, b, z) in enumerate((t for t in treads if t[2] > low), start=1):
        ET.SubElement(world, "geom", name=f"{FLOOR}_{i}", pos=_f(0.5 * (a + b), 0, 0.5 * (z + low)),
                      type="box", size=_f(0.5 * (b - a), 1.0, 0.5 * (z - low)), **attrs)


def mjcf_xml(params: RobotParams, knee: str, torque_bound: float | None = 200.0,
             name: str | None = None, terrain: Terrain = Terrain()) -> str:
    """The MJCF text of the biped.

    Parameters
    ----------
    params : robot parameters (numeric)
    knee : 'CK' or 'RK'
    torque_bound : |Γ| limit of every motor, the actuators' ``ctrlrange`` [N·m]; None: none
    name : the model's name (default ``biped_<knee>``)
    terrain : the ground (default flat at z = 0)
    """
    _check(params, knee)
    p = params
    root = ET.Element("mujoco", model=name or f"biped_{knee}")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", timestep=_f(TIMESTEP), gravity=_f(0, 0, -p.g),
                  integrator="implicitfast")
    _defaults(root)
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", pos="0 -3 3", dir="0 1 -1")
    _ground(world, terrain)
    trunk = ET.SubElement(world, "body", name="trunk", pos="0 0 0")
    ET.SubElement(trunk, "joint", name="hip_x", type="slide", axis="1 0 0")
    ET.SubElement(trunk, "joint", name="hip_z", type="slide", axis="0 0 1")
    _hinge(trunk, "trunk")
    _inertial(trunk, p.m3, p.I3, 0.0, p.s3)
    _capsule(trunk, "trunk", 0.0, float(p.trunk_length), 0.06)
    for side in SIDES:
        _leg(trunk, p, knee, side)
    if knee == "RK":
        eq = ET.SubElement(root, "equality")
        for side in SIDES:  # shin = (r2/r1)·bar: both relative angles follow θ (rolling)
            ET.SubElement(eq, "joint", name=f"rolling_{side}", joint1=f"knee_shin_{side}",
                          joint2=f"knee_bar_{side}", polycoef=_f(0, p.r2 / p.r1, 0, 0, 0),
                          solref=EQUALITY_SOLREF, solimp=EQUALITY_SOLIMP)
    act = ET.SubElement(root, "actuator")
    for m in motor_layout(knee):
        attrs = dict(name=m.name, joint=m.joint, gear=_f(m.gear))
        if torque_bound is not None:
            attrs["ctrlrange"] = _f(-torque_bound, torque_bound)
        ET.SubElement(act, "motor", **attrs)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
