"""rrp_arm: model, check and simulate the dynamics of a 3-DoF RRP serial arm with Pinocchio.

The layers, from the bottom up (each imports only from those below it)::

    arm/      parameters, URDF, Pinocchio model, dynamics, closed form, kinematics
    verify/   Pinocchio against the closed form; rigid-body identities
    motion/   the straight-line plan; feed-forward efforts and the joint-2 reaction
    control/  controllers on batches of states, one module each, and their registry
    sim/      continuous (solve_ivp) and fixed-step (RK4, batched) integrators; Φ(t)
    study/    configuration, the batch engine, scenarios, sweeps: results as plain data
    io/       file layout, tables, the output folder, figures, animations, the report
    app/      the command line and the live viewer

The names a user touches are importable from here; each is loaded on first use, so that
``import rrp_arm`` and the command line's start-up stay light.
"""

import importlib
import os

# OpenMP's idle threads spin by default: on busy cores, each of Pinocchio's small parallel calls
# then waits for a time slice. GNU OpenMP reads this once, when it loads: before Pinocchio.
os.environ.setdefault("OMP_WAIT_POLICY", "passive")

_PUBLIC = {
    "rrp_arm._version": ["__version__"],
    "rrp_arm.exceptions": [
        "ConfigError",
        "DataError",
        "ModelError",
        "NonFiniteError",
        "OutputError",
        "ParameterError",
        "PlanError",
        "ReachError",
        "RRPArmError",
        "ShapeError",
        "UnknownNameError",
        "ViewerError",
    ],
    "rrp_arm.arm.parameters": ["ArmParameters", "JOINT_NAMES", "Q_LOWER", "Q_UPPER"],
    "rrp_arm.arm.urdf": ["render_urdf"],
    "rrp_arm.arm.model": ["ArmModel", "load_arm", "with_payload"],
    "rrp_arm.arm.dynamics": ["ArmDynamics", "JointWrench"],
    "rrp_arm.arm.parallel": ["ParallelDynamics"],
    "rrp_arm.verify.checker": ["CheckReport", "run_check"],
    "rrp_arm.verify.identities": ["IdentityReport", "check_identities"],
    "rrp_arm.motion.plan": ["PlanSamples", "StraightLinePlan"],
    "rrp_arm.control": ["Controller", "Gains", "controller_names", "make_controller", "register"],
    "rrp_arm.sim.result": ["SimulationResult"],
    "rrp_arm.sim.simulate": ["simulate"],
    "rrp_arm.study.config": ["RunConfig", "dump_toml", "from_dict", "load_config"],
    "rrp_arm.study.engine": ["Setup", "prepare"],
    "rrp_arm.study.batch": ["BatchResult", "Spec", "run_batch"],
    "rrp_arm.study.scenarios": ["ScenarioResult", "StudyResults", "run_scenario", "run_study"],
    "rrp_arm.study.sweep": ["SweepResults", "run_sweeps"],
    "rrp_arm.study.identify": ["Identification", "Recording", "identify"],
}
_MODULE_OF = {name: module for module, names in _PUBLIC.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str) -> object:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'rrp_arm' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
