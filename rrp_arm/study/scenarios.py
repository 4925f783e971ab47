"""A study: every asked scenario under every asked controller, in one batch; ``summary.json``."""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from importlib.metadata import version
from typing import Any

import numpy as np

from rrp_arm._version import __version__
from rrp_arm.arm.model import ArmModel
from rrp_arm.control import check_controller, controller_class, controller_names
from rrp_arm.exceptions import UnknownNameError
from rrp_arm.motion.plan import PlanSamples
from rrp_arm.sim.result import SimulationResult
from rrp_arm.study.batch import Spec, run_batch
from rrp_arm.study.config import RunConfig
from rrp_arm.study.engine import Setup as Setup
from rrp_arm.study.engine import prepare as prepare
from rrp_arm.study.engine import simulated_arm

TRACKING_THRESHOLD = 0.01  # the error ratio between tracking and losing the plan

_LIMIT = f"{100 * TRACKING_THRESHOLD:g} %"
STATUS_MEANINGS = {
    "tracked": f"the error ratio stayed within {_LIMIT} of the path length throughout",
    "converged": f"it rose above {_LIMIT} (a perturbed start) and was back within it at the end",
    "diverged": f"it ended above {_LIMIT}",
}
TIMING_FIELDS = ("wall_s",)  # the keys, at any depth of the summaries, that vary run to run


def check_scenarios(config: RunConfig, names: Sequence[str]) -> tuple[str, ...]:
    """The scenario names (a str is one name) if the configuration defines each of them.

    Raises:
        UnknownNameError: A name is not a ``[scenarios.NAME]`` (the message lists them).
    """
    names = (names,) if isinstance(names, str) else tuple(names)
    for name in names:
        if name not in config.scenarios:
            raise UnknownNameError("scenario", name, tuple(config.scenarios))
    return names


@dataclass(frozen=True)
class ScenarioResult:
    """One scenario simulated under one controller.

    Attributes:
        payload: Payload of the simulated arm [kg].
        samples: The plan on the output grid.
        p_world_ee: Simulated tip positions [m], shape (n, 3) (n: samples simulated).
        ee_error_ratio: ‖p − p_d‖ / L (the tip path's length) at each simulated sample, shape (n,).
        status: A key of :data:`STATUS_MEANINGS`, or the simulator's reason for stopping early.
    """

    name: str
    controller: str
    arm: ArmModel
    payload: float
    samples: PlanSamples
    simulation: SimulationResult
    p_world_ee: np.ndarray
    ee_error_ratio: np.ndarray
    status: str

    def error_after(self, t: float) -> float:
        """Largest error ratio from time t [s] on (the transient left out); NaN if none."""
        late = self.simulation.t >= t - 1e-12
        return float(self.ee_error_ratio[late].max()) if np.any(late) else float("nan")

    @property
    def at_effort_limit(self) -> np.ndarray:
        """Whether each sample's effort is at its motor's limit (or beyond, unsaturated), (n, 3)."""
        return np.abs(self.simulation.tau) >= self.arm.effort_limit * (1.0 - 1e-12)

    @property
    def saturated_s(self) -> list[float]:
        """Seconds at each joint's effort limit [s]: a sample counts for the step it starts."""
        steps = self.at_effort_limit[:-1] * np.diff(self.simulation.t)[:, None]
        return [float(v) for v in steps.sum(axis=0)]

    def to_document(self) -> dict[str, Any]:
        """The controller's record in ``summary.json`` (strict JSON: no NaN, None instead)."""
        sim = self.simulation
        after = self.error_after(0.5)
        return {
            "status": self.status,
            "max_ee_error_ratio": float(self.ee_error_ratio.max()),
            "final_ee_error_ratio": float(self.ee_error_ratio[-1]),
            "max_ee_error_ratio_after_0_5_s": None if np.isnan(after) else after,
            "limit_violation_time": sim.limit_violation_time,
            "limit_violation": sim.limit_violation,
            "end_time": sim.end_time,
            "nfev": sim.nfev,
            "wall_s": sim.wall_s,
            "max_abs_tau": [float(v) for v in np.abs(sim.tau).max(axis=0)],
            "saturated_s": self.saturated_s,
            "contacts": [contact.as_dict() for contact in sim.contacts],
            "final_q": [float(v) for v in sim.q[-1]],
            **{f"{name}_final": float(values[-1]) for name, values in sim.estimates.items()},
        }


def run_scenario(setup: Setup, name: str, controller: str = "open-loop") -> ScenarioResult:
    """Simulate one scenario under one controller (the open loop continuously, as ``[solver]``).

    Raises:
        UnknownNameError: The scenario or the controller is not known.
        PlanError: The scenario's start point is unreachable.
    """
    (result,) = run_scenarios(setup, [(name, controller)])
    return result


def run_scenarios(setup: Setup, runs: Sequence[tuple[str, str]]) -> list[ScenarioResult]:
    """Simulate each (scenario, controller) pair as :func:`run_scenario` does, in one batch."""
    config = setup.config
    check_scenarios(config, [name for name, _ in runs])
    specs = [
        Spec(
            controller,
            config.scenarios[name].start_offset,
            config.scenario_payload(name),
            friction=config.scenario_friction(name),
            continuous=config.control.continuous or not controller_class(controller).feedback,
            name=name,
        )
        for name, controller in runs
    ]
    batch = run_batch(setup, specs, trajectories=True)
    assert batch.runs is not None and batch.p_world_ee is not None  # trajectories were kept
    out = []
    for k, spec in enumerate(specs):
        sim, M = batch.runs[k], spec.M
        error = batch.ee_error_ratio[: len(sim.t), k]
        out.append(
            ScenarioResult(
                name=spec.name,
                controller=spec.controller,
                arm=simulated_arm(setup, spec),
                payload=M,
                samples=setup.samples,
                simulation=sim,
                p_world_ee=batch.p_world_ee[k],
                ee_error_ratio=error,
                status=tracking_status(sim.stop_reason, error),
            )
        )
    return out


def tracking_status(stop_reason: str | None, ee_error_ratio: np.ndarray) -> str:
    """``tracked``, ``converged`` or ``diverged`` (:data:`STATUS_MEANINGS`), or why it stopped."""
    if stop_reason is not None:
        return stop_reason
    if ee_error_ratio[-1] > TRACKING_THRESHOLD:
        return "diverged"
    return "converged" if ee_error_ratio.max() > TRACKING_THRESHOLD else "tracked"


@dataclass(frozen=True)
class StudyResults:
    """The scenarios of one study (``runs``: by scenario, then by controller, as asked)."""

    setup: Setup
    runs: dict[str, dict[str, ScenarioResult]]

    def results(self) -> list[ScenarioResult]:
        """Every run, scenario-major."""
        return [r for by_controller in self.runs.values() for r in by_controller.values()]

    def to_document(self) -> dict[str, Any]:
        """The ``summary.json`` document: ``config``, ``plan``, ``scenarios`` and ``versions``."""
        config, dynamics = self.setup.config.as_dict(), self.setup.dynamics
        packages = ("pin", "numpy", "scipy", "matplotlib")
        return {
            "config": config,
            "plan": {
                "T": self.setup.plan.T,
                "length": self.setup.plan.length,
                "samples": len(self.setup.samples.t),
                "max_abs_tau": [float(v) for v in np.abs(dynamics.tau).max(axis=0)],
                "max_abs_f2_axis": float(np.abs(dynamics.f2_axis).max()),
            },
            "scenarios": {
                name: config["scenarios"][name]
                | {"controllers": {c: r.to_document() for c, r in by_controller.items()}}
                for name, by_controller in self.runs.items()
            },
            "versions": {"rrp_arm": __version__} | {name: version(name) for name in packages},
        }


def resolve_controllers(
    choice: str | tuple[str, ...] | list[str], continuous: bool = False
) -> tuple[str, ...]:
    """Controller names from a CLI choice: ``"all"`` (every registered one), a name or names.

    Under ``[control] continuous``, ``"all"`` leaves out with a warning those run sampled only.

    Raises:
        UnknownNameError: A name is not registered.
    """
    if choice == "all":
        names = controller_names()
        if not continuous:
            return names
        skipped = [name for name in names if controller_class(name).stateful]
        if skipped:
            warnings.warn(
                f"[control] continuous = true: {', '.join(skipped)} left out (sampled only)",
                stacklevel=2,
            )
        return tuple(name for name in names if name not in skipped)
    names = (choice,) if isinstance(choice, str) else tuple(choice)
    return tuple(check_controller(name) for name in names)


def run_study(
    config: RunConfig,
    names: tuple[str, ...] | list[str] | None = None,
    controllers: str | tuple[str, ...] | list[str] = ("open-loop",),
    urdf: str | os.PathLike[str] | None = None,
) -> StudyResults:
    """Simulate each scenario (default: all) under each controller; ``urdf`` as :func:`prepare`.

    A str is one scenario name, or one controller name (``"all"``: every registered one).

    Raises:
        UnknownNameError: A scenario or controller name is unknown.
        PlanError: The plan or a start point is infeasible.
        ModelError: The URDF is unusable.
    """
    names = check_scenarios(config, tuple(config.scenarios) if names is None else names)
    controllers = resolve_controllers(controllers, config.control.continuous)
    setup = prepare(config, urdf)
    pairs = [(name, c) for name in names for c in controllers]
    runs: dict[str, dict[str, ScenarioResult]] = {name: {} for name in names}
    for (name, c), result in zip(pairs, run_scenarios(setup, pairs), strict=True):
        runs[name][c] = result
    return StudyResults(setup, runs)
