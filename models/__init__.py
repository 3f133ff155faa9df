"""Physics of the seven-body planar biped: parameters, kinematics, Lagrangian dynamics.

Modules: ``params`` (the robot's numbers), ``kinematics`` (coordinates, joints and the
legs' geometry), ``biped`` (the Lagrangian model: D, H, Q, B, contacts, the constrained
forward dynamics and the impact map), ``mjcf`` (the MuJoCo model of the same robot).
This package knows nothing of optimal control: it imports only ``biped_fileio`` of this
project, never ``ocp``, ``gaits`` or ``biped``.
"""
from models.biped import CONTACT_MODES, POINT_NAMES, BipedModel
from models.kinematics import COORDINATES, JOINTS, KNEES, RELABEL
from models.params import ParameterError, RobotParams

__all__ = ["BipedModel", "RobotParams", "ParameterError", "CONTACT_MODES", "POINT_NAMES",
           "COORDINATES", "JOINTS", "KNEES", "RELABEL"]
