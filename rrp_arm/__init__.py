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

import os

# Pinocchio's parallel algorithms run on OpenMP, whose idle threads spin by default: on a machine
# whose cores are busy, every small parallel call then waits for a time slice. rrp_arm's own
# batches run single-threaded Pinocchio in worker processes; for a caller's parallel calls,
# threads wait passively. GNU OpenMP reads this once, when it loads, so it is set before
# anything imports Pinocchio; a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

from rrp_arm._version import __version__  # noqa: E402
from rrp_arm.arm.dynamics import ArmDynamics, JointWrench  # noqa: E402
from rrp_arm.arm.model import ArmModel, load_arm, with_payload  # noqa: E402
from rrp_arm.arm.parallel import ParallelDynamics  # noqa: E402
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters  # noqa: E402
from rrp_arm.arm.urdf import render_urdf  # noqa: E402
from rrp_arm.control import Controller, Gains, controller_names, make_controller, register  # noqa: E402
from rrp_arm.exceptions import (  # noqa: E402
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
from rrp_arm.motion.plan import PlanSamples, StraightLinePlan  # noqa: E402
from rrp_arm.sim.result import SimulationResult  # noqa: E402
from rrp_arm.sim.sampled import simulate_sampled  # noqa: E402
from rrp_arm.sim.simulate import simulate  # noqa: E402
from rrp_arm.study.config import RunConfig, from_dict  # noqa: E402
from rrp_arm.study.config_file import dump_toml, load_config  # noqa: E402
from rrp_arm.study.run import StudyResults, run_study  # noqa: E402
from rrp_arm.study.scenarios import ScenarioResult, Setup, prepare, run_scenario  # noqa: E402
from rrp_arm.study.sweep import SweepResults, run_sweeps  # noqa: E402
from rrp_arm.verify.checker import CheckReport, CheckResult, run_check  # noqa: E402
from rrp_arm.verify.identities import IdentityReport, check_identities  # noqa: E402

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
