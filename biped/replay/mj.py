"""The MuJoCo model of the biped and the map between MuJoCo's state and the model's Xe.

MuJoCo's qpos is not Xe: it holds relative joint angles (and, for RK, two hinges per knee).
Every joint of :func:`models.mjcf.joint_layout` is linear in Xe, so

    qpos = J·Xe,   qvel = J·Ẋe,   J = ∂qpos/∂Xe  (constant, nq_mj × 9),

and J̇ = 0.  Back from MuJoCo, Xe = J⁺·qpos (least squares; exact while the RK rolling
equality holds, and the nearest rolling configuration when MuJoCo's soft equality drifts).
In Xe the MuJoCo dynamics read Jᵀ·M·J·Ẍe + Jᵀ·qfrc_bias = Jᵀ·(qfrc_actuator + contact
forces): Jᵀ·M·J is the model's D and Jᵀ·qfrc_bias its H + Q (``tests/test_mujoco.py``).
"""
from __future__ import annotations

from functools import cached_property

import mujoco
import numpy as np

from models import COORDINATES, RobotParams
from models.kinematics import JOINTS, SIDES
from models.mjcf import joint_layout, mjcf_xml, motor_layout
from models.terrain import Terrain

#: geoms meant to touch the floor; any other robot geom on the floor is a fall
SOLES = {side: f"sole_{side}" for side in SIDES}


def full_inertia(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """MuJoCo's dense mass matrix M (nv × nv) [kg, kg·m, kg·m²] (mj_fullM of MuJoCo 3 and 4)."""
    M = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, M)  # MuJoCo >= 4: (m, d, dst)
    except TypeError:
        mujoco.mj_fullM(model, M, data.qM)  # MuJoCo 3: (m, dst, M)
    return M


class MjBiped:
    """The biped in MuJoCo: model, data and the state map to and from Xe.

    Parameters
    ----------
    params : robot parameters
    knee : 'CK' or 'RK'
    torque_bound : |Γ| limit of every motor [N·m] (the actuators' ctrlrange); None: none
    terrain : the ground (default flat)
    """

    def __init__(self, params: RobotParams, knee: str, torque_bound: float | None = 200.0,
                 terrain: Terrain = Terrain()) -> None:
        self.params, self.knee, self.terrain = params, knee, terrain
        self.xml = mjcf_xml(params, knee, torque_bound, terrain=terrain)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.joints = joint_layout(params, knee)
        self.motors = motor_layout(knee)

    # -------------------------------------------------------------- maps
    @cached_property
    def J(self) -> np.ndarray:
        """∂qpos/∂Xe (nq × 9); row of each joint at its ``jnt_qposadr`` (= dof address here)."""
        J = np.zeros((self.model.nq, len(COORDINATES)))
        for j in self.joints:
            J[self.model.joint(j.name).qposadr[0]] = j.row()
        return J

    @cached_property
    def J_pinv(self) -> np.ndarray:
        """J⁺ (9 × nq): Xe from qpos, exact on the rolling manifold."""
        return np.linalg.pinv(self.J)

    @cached_property
    def actuator_ids(self) -> np.ndarray:
        """MuJoCo actuator index of Γ1 … Γ6 (the order of :data:`JOINTS`)."""
        by_torque = {m.torque: self.model.actuator(m.name).id for m in self.motors}
        return np.array([by_torque[name] for name in JOINTS])

    @cached_property
    def hip_z_address(self) -> int:
        """qpos index of the hip's height."""
        return int(self.model.joint("hip_z").qposadr[0])

    def geom_id(self, name: str) -> int:
        return self.model.geom(name).id

    # ------------------------------------------------------------- state
    def set_state(self, X: np.ndarray, dX: np.ndarray) -> None:
        """qpos = J·X, qvel = J·dX; then the position and velocity stages (no time step)."""
        self.data.qpos[:] = self.J @ np.asarray(X, float)
        self.data.qvel[:] = self.J @ np.asarray(dX, float)
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(Xe, Ẋe) of the current MuJoCo state [rad, m, rad/s, m/s]."""
        return self.J_pinv.dot(self.data.qpos), self.J_pinv.dot(self.data.qvel)

    def set_torques(self, G: np.ndarray) -> None:
        """ctrl of the six motors from the model's Γ1 … Γ6 [N·m] (ctrlrange clips them)."""
        self.data.ctrl[self.actuator_ids] = G

    # ---------------------------------------------------- reduced terms
    def reduced_dynamics(self) -> tuple[np.ndarray, np.ndarray]:
        """(Jᵀ·M·J, Jᵀ·qfrc_bias) at the current state: the model's D and H + Q in Xe."""
        M = full_inertia(self.model, self.data)
        return self.J.T @ M @ self.J, self.J.T @ self.data.qfrc_bias

    def actuator_force(self) -> np.ndarray:
        """Jᵀ·qfrc_actuator (9,): the generalized motor force in Xe [N, N·m]."""
        return self.J.T @ self.data.qfrc_actuator

    # ---------------------------------------------------------- contact
    @cached_property
    def ground(self) -> frozenset[int]:
        """Geom ids of the ground (the only geoms with ``contype`` 1, ``models.mjcf``)."""
        return frozenset(int(g) for g in np.flatnonzero(self.model.geom_contype == 1))

    @cached_property
    def geom_names(self) -> list[str]:
        """Every geom's name, by id (MuJoCo's named accessors are slow in a control loop)."""
        return [self.model.geom(i).name for i in range(self.model.ngeom)]

    @cached_property
    def site_ids(self) -> dict[str, int]:
        return {self.model.site(i).name: i for i in range(self.model.nsite)}

    @cached_property
    def _pyramidal(self) -> bool:
        return self.model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL

    def floor_contacts(self) -> dict[str, float]:
        """Normal force [N] on each robot geom touching the ground, summed over its contacts.

        A contact's normal force is ``mj_contactForce``'s: with MuJoCo's pyramidal friction
        cone (the model's) f_n = Σ_k f_k over the 2·(dim − 1) pyramid edges' constraint
        forces ``efc_force``, summed in the same order as MuJoCo does (so the same bits), read
        here without one MuJoCo call per contact; other cones call ``mj_contactForce``.
        """
        out: dict[str, float] = {}
        n = self.data.ncon
        if n == 0:
            return out
        contact, ground = self.data.contact, self.ground
        pairs, address, dims = contact.geom.tolist(), contact.efc_address.tolist(), contact.dim.tolist()
        pyramid, efc = self._pyramidal, self.data.efc_force.tolist()
        f = np.zeros(6)
        for i, ((a, b), adr, dim) in enumerate(zip(pairs, address, dims)):
            if a not in ground and b not in ground:
                continue
            if adr < 0:
                force = 0.0
            elif pyramid and dim > 1:
                force = sum(efc[adr:adr + 2 * (dim - 1)])
            else:
                mujoco.mj_contactForce(self.model, self.data, i, f)
                force = float(f[0])
            name = self.geom_names[b if a in ground else a]
            out[name] = out.get(name, 0.0) + force
        return out

    def hip(self) -> np.ndarray:
        """(x, z) of the hip [m]: the trunk body's origin."""
        return self.data.xpos[self._trunk][[0, 2]]

    @cached_property
    def _trunk(self) -> int:
        return self.model.body("trunk").id

    def site(self, name: str) -> np.ndarray:
        """(x, z) of a site [m]."""
        return self.data.site_xpos[self.site_ids[name]][[0, 2]]

    def site_velocity(self, name: str) -> np.ndarray:
        """(ẋ, ż) of a site in the world frame [m/s]."""
        v = np.zeros(6)  # (angular, linear)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE,
                                 self.model.site(name).id, v, 0)
        return v[[3, 5]].copy()
