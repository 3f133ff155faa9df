"""Physics of the seven-body planar biped: parameters, kinematics, Lagrangian dynamics.

This package knows nothing of optimal control and never imports ``ocp``.
"""
from models.biped import CONTACT_MODES, POINT_NAMES, BipedModel
from models.kinematics import COORDINATES, JOINTS, KNEES, RELABEL
from models.params import ParameterError, RobotParams

__all__ = ["BipedModel", "RobotParams", "ParameterError", "CONTACT_MODES", "POINT_NAMES",
           "COORDINATES", "JOINTS", "KNEES", "RELABEL"]
