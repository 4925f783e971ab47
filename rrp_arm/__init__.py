"""rrp_arm: model, check and simulate the dynamics of a 3-DoF RRP serial arm with Pinocchio.

Data flows one way: parameters → URDF → Pinocchio model → dynamics → checker.
"""

__version__ = "0.1.0"

from rrp_arm.arm.dynamics import ArmDynamics, JointWrench
from rrp_arm.arm.model import ArmModel, load_arm, with_payload
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.arm.urdf import render_urdf
from rrp_arm.exceptions import (
    ModelError,
    NonFiniteError,
    OutputError,
    ParameterError,
    RRPArmError,
    ShapeError,
    UnknownNameError,
)
from rrp_arm.verify.checker import CheckReport, CheckResult, run_check
from rrp_arm.verify.identities import IdentityReport, check_identities

__all__ = [
    "JOINT_NAMES",
    "Q_LOWER",
    "Q_UPPER",
    "ArmDynamics",
    "ArmModel",
    "ArmParameters",
    "CheckReport",
    "CheckResult",
    "IdentityReport",
    "JointWrench",
    "ModelError",
    "NonFiniteError",
    "OutputError",
    "ParameterError",
    "RRPArmError",
    "ShapeError",
    "UnknownNameError",
    "__version__",
    "check_identities",
    "load_arm",
    "render_urdf",
    "run_check",
    "with_payload",
]
