"""Scenarios: one simulation of the arm per scenario and controller, on the one engine.

A scenario (``[scenarios.NAME]``) departs from the plan in where the simulated arm starts
(``start_offset``) and what it carries (``M``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rrp_arm.arm.model import ArmModel, with_payload
from rrp_arm.control import controller_class
from rrp_arm.exceptions import UnknownNameError
from rrp_arm.motion.plan import PlanSamples
from rrp_arm.sim.result import SimulationResult
from rrp_arm.study.batch import Spec, run_batch
from rrp_arm.study.config import RunConfig
from rrp_arm.study.engine import Setup as Setup
from rrp_arm.study.engine import prepare as prepare

TRACKING_THRESHOLD = 0.01
"""Error ratio that separates tracking from losing the plan (1 % of the path length)."""

_LIMIT = f"{100 * TRACKING_THRESHOLD:g} %"
STATUS_MEANINGS = {
    "tracked": f"the error ratio stayed within {_LIMIT} of the path length throughout",
    "converged": f"it rose above {_LIMIT} (a perturbed start) and was back within it at the end",
    "diverged": f"it ended above {_LIMIT}",
}
"""What each tracking status means."""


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
        name: Scenario name.
        controller: Controller name.
        arm: The simulated arm.
        payload: Payload of the simulated arm [kg].
        samples: The plan on the output grid.
        simulation: The simulated motion.
        p_world_ee: Simulated tip positions [m], shape (n, 3) (n: samples simulated).
        ee_error_ratio: ‖p − p_d‖ / ‖B − A‖ at each simulated sample, shape (n,).
        status: ``"tracked"``, ``"converged"``, ``"diverged"`` (see :data:`STATUS_MEANINGS`),
            or the simulator's reason for stopping early.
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
            **{f"{name}_final": float(values[-1]) for name, values in sim.estimates.items()},
        }


def run_scenario(setup: Setup, name: str, controller: str = "open-loop") -> ScenarioResult:
    """Simulate one scenario of the configuration under one registered controller.

    The open loop is integrated continuously (``[solver]``); feedback is sampled every
    ``[control] period``, or evaluated continuously with ``[control] continuous``.

    Raises:
        UnknownNameError: The scenario or the controller is not known.
        PlanError: The scenario's start point is unreachable.
    """
    (result,) = run_scenarios(setup, [(name, controller)])
    return result


def run_scenarios(setup: Setup, runs: Sequence[tuple[str, str]]) -> list[ScenarioResult]:
    """Simulate each (scenario, controller) pair as :func:`run_scenario` does, in one batch.

    Returns:
        The results, in the order of ``runs``.
    """
    config = setup.config
    check_scenarios(config, [name for name, _ in runs])
    specs = [
        Spec(
            controller,
            config.scenarios[name].start_offset,
            config.scenario_payload(name),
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
                arm=setup.arm if M == setup.arm.payload_mass else with_payload(setup.arm, M),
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
