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
from typing import TYPE_CHECKING

# Pinocchio's parallel algorithms run on OpenMP, whose idle threads spin by default: on a machine
# whose cores are busy, every small parallel call then waits for a time slice. rrp_arm's own
# batches run single-threaded Pinocchio in worker processes; for a caller's parallel calls,
# threads wait passively. GNU OpenMP reads this once, when it loads, so it is set before
# anything imports Pinocchio; a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

# A name is imported when it is first used (PEP 562): ``import rrp_arm`` and the command line's
# start-up stay light, and Matplotlib and SciPy's integrators load only for what needs them.
_EXPORTS = {
    "__version__": "rrp_arm._version",
    "ArmDynamics": "rrp_arm.arm.dynamics",
    "JointWrench": "rrp_arm.arm.dynamics",
    "ArmModel": "rrp_arm.arm.model",
    "load_arm": "rrp_arm.arm.model",
    "with_payload": "rrp_arm.arm.model",
    "ParallelDynamics": "rrp_arm.arm.parallel",
    "JOINT_NAMES": "rrp_arm.arm.parameters",
    "Q_LOWER": "rrp_arm.arm.parameters",
    "Q_UPPER": "rrp_arm.arm.parameters",
    "ArmParameters": "rrp_arm.arm.parameters",
    "render_urdf": "rrp_arm.arm.urdf",
    "Controller": "rrp_arm.control",
    "Gains": "rrp_arm.control",
    "controller_names": "rrp_arm.control",
    "make_controller": "rrp_arm.control",
    "register": "rrp_arm.control",
    "ConfigError": "rrp_arm.exceptions",
    "DataError": "rrp_arm.exceptions",
    "ModelError": "rrp_arm.exceptions",
    "NonFiniteError": "rrp_arm.exceptions",
    "OutputError": "rrp_arm.exceptions",
    "ParameterError": "rrp_arm.exceptions",
    "PlanError": "rrp_arm.exceptions",
    "ReachError": "rrp_arm.exceptions",
    "RRPArmError": "rrp_arm.exceptions",
    "ShapeError": "rrp_arm.exceptions",
    "UnknownNameError": "rrp_arm.exceptions",
    "ViewerError": "rrp_arm.exceptions",
    "PlanSamples": "rrp_arm.motion.plan",
    "StraightLinePlan": "rrp_arm.motion.plan",
    "SimulationResult": "rrp_arm.sim.result",
    "simulate_sampled": "rrp_arm.sim.sampled",
    "simulate": "rrp_arm.sim.simulate",
    "RunConfig": "rrp_arm.study.config",
    "Identification": "rrp_arm.study.identify",
    "Recording": "rrp_arm.study.identify",
    "identify": "rrp_arm.study.identify",
    "from_dict": "rrp_arm.study.config",
    "dump_toml": "rrp_arm.study.config_file",
    "load_config": "rrp_arm.study.config_file",
    "StudyResults": "rrp_arm.study.run",
    "run_study": "rrp_arm.study.run",
    "ScenarioResult": "rrp_arm.study.scenarios",
    "Setup": "rrp_arm.study.scenarios",
    "prepare": "rrp_arm.study.scenarios",
    "run_scenario": "rrp_arm.study.scenarios",
    "SweepResults": "rrp_arm.study.sweep",
    "run_sweeps": "rrp_arm.study.sweep",
    "CheckReport": "rrp_arm.verify.checker",
    "CheckResult": "rrp_arm.verify.checker",
    "run_check": "rrp_arm.verify.checker",
    "IdentityReport": "rrp_arm.verify.identities",
    "check_identities": "rrp_arm.verify.identities",
}

if TYPE_CHECKING:  # what the names are, for type checkers and IDEs
    from rrp_arm._version import __version__
    from rrp_arm.arm.dynamics import ArmDynamics, JointWrench
    from rrp_arm.arm.model import ArmModel, load_arm, with_payload
    from rrp_arm.arm.parallel import ParallelDynamics
    from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER, ArmParameters
    from rrp_arm.arm.urdf import render_urdf
    from rrp_arm.control import Controller, Gains, controller_names, make_controller, register
    from rrp_arm.exceptions import (
        ConfigError,
        DataError,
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
    from rrp_arm.study.identify import Identification, Recording, identify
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
    "DataError",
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
    "Identification",
    "Recording",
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
    "identify",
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


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'rrp_arm' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
