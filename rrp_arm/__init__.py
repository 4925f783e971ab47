"""rrp_arm: model, check and simulate the dynamics of a 3-DoF RRP serial arm with Pinocchio.

The layers, from the bottom up (each imports only from those below it)::

    arm/      parameters, URDF, Pinocchio model, dynamics, closed form, kinematics
    verify/   Pinocchio against the closed form; rigid-body identities
    motion/   the straight-line plan; feed-forward efforts and the joint-2 reaction
    control/  controllers on batches of states, one module each, and their registry
    sim/      continuous (solve_ivp) and fixed-step (RK4, batched) integrators; Φ(t)
    study/    configuration schema, scenarios, sweeps: results as plain data
    io/       file layout, tables, atomic writes, figures, animations, the report
    app/      the command line and the live viewer

What a user touches is re-exported here.
"""

from rrp_arm._version import __version__
from rrp_arm.arm.dynamics import ArmDynamics, JointWrench
from rrp_arm.arm.model import ArmModel, load_arm, with_payload
from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.arm.urdf import render_urdf
from rrp_arm.control import Controller, Gains, controller_names, make_controller, register
from rrp_arm.exceptions import (
    ConfigError,
    ModelError,
    NonFiniteError,
    OutputError,
    ParameterError,
    PlanError,
    ReachError,
    RRPArmError,
    ShapeError,
    UnknownNameError,
    ViewerError,
)
from rrp_arm.motion.plan import PlanSamples, StraightLinePlan
from rrp_arm.sim.result import SimulationResult
from rrp_arm.sim.sampled import simulate_sampled
from rrp_arm.sim.simulate import simulate
from rrp_arm.study.config import RunConfig, from_dict
from rrp_arm.study.config_file import dump_toml, load_config
from rrp_arm.study.run import StudyResults, run_study
from rrp_arm.study.scenarios import ScenarioResult, Setup, prepare, run_scenario
from rrp_arm.study.sweep import SweepResults, run_sweeps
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
    "ConfigError",
    "Controller",
    "Gains",
    "IdentityReport",
    "JointWrench",
    "ModelError",
    "NonFiniteError",
    "OutputError",
    "ParallelDynamics",
    "ParameterError",
    "PlanError",
    "PlanSamples",
    "RRPArmError",
    "ReachError",
    "RunConfig",
    "ScenarioResult",
    "Setup",
    "ShapeError",
    "SimulationResult",
    "StraightLinePlan",
    "StudyResults",
    "SweepResults",
    "UnknownNameError",
    "ViewerError",
    "__version__",
    "check_identities",
    "controller_names",
    "dump_toml",
    "from_dict",
    "load_arm",
    "load_config",
    "make_controller",
    "prepare",
    "register",
    "render_urdf",
    "run_check",
    "run_scenario",
    "run_study",
    "run_sweeps",
    "simulate",
    "simulate_sampled",
    "with_payload",
]
