"""rrp_arm: dynamics of a 3-DoF RRP arm with Pinocchio; the public names, loaded on first use."""

import importlib
import os

# Spinning idle OpenMP threads starve Pinocchio's small parallel calls on busy cores; GNU OpenMP
# reads this once, when it loads (before Pinocchio).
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
    "rrp_arm.arm.model": ["ArmModel", "load_arm", "render_urdf", "with_payload"],
    "rrp_arm.arm.dynamics": ["ArmDynamics", "JointWrench", "ParallelDynamics"],
    "rrp_arm.verify.checker": ["CheckReport", "run_check"],
    "rrp_arm.verify.identities": ["IdentityReport", "check_identities"],
    "rrp_arm.motion.plan": ["Plan", "PlanSamples", "line_plan"],
    "rrp_arm.control": ["Controller", "Gains", "controller_names", "make_controller", "register"],
    "rrp_arm.sim.simulate": ["SimulationResult", "simulate"],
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
