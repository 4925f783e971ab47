"""Scenarios: the plan, its efforts, and one simulation of the arm per scenario and controller.

A scenario departs from the plan in how the simulated arm starts (``start_offset``) and what it
carries (``M``); it is configuration data (``[scenarios.NAME]``). The report's three are the
defaults: ``nominal`` (on the plan), ``perturbed-start`` (at rest 1 cm above A) and
``heavy-payload`` (0.6 kg while every controller assumes 0.5 kg).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from rrp_arm.arm.dynamics import check_consistent
from rrp_arm.arm.kinematics import ReachError, inverse_kinematics
from rrp_arm.arm.model import ArmModel, load_arm, with_payload
from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.control import OpenLoop, make_controller
from rrp_arm.exceptions import ParameterError, UnknownNameError
from rrp_arm.motion.feedforward import PlanDynamics, plan_dynamics
from rrp_arm.motion.plan import PlanError, PlanSamples, StraightLinePlan
from rrp_arm.sim.result import STATUS_COMPLETED, SimulationResult
from rrp_arm.sim.sampled import simulate_sampled_batch
from rrp_arm.sim.simulate import REPORT_METHOD, efforts_of, simulate
from rrp_arm.study.config import RunConfig

TRACKING_THRESHOLD = 0.01
"""Error ratio that separates tracking from losing the plan (1 % of the path length)."""

STATUS_MEANINGS = {
    "tracked": f"the error ratio stayed within {100 * TRACKING_THRESHOLD:g} % of the path length "
    "throughout",
    "converged": f"it rose above {100 * TRACKING_THRESHOLD:g} % (a perturbed start) and was back "
    "within it at the end",
    "diverged": f"it ended above {100 * TRACKING_THRESHOLD:g} %",
}
"""What each tracking status means (the simulator's own reasons are spelled out in full)."""


@dataclass(frozen=True)
class Setup:
    """What every scenario shares: the nominal arm, the plan and the efforts along it.

    Attributes:
        config: The configuration.
        arm: The nominal arm (payload ``[arm] M``).
        plan: The plan.
        samples: The plan on the output grid.
        dynamics: Efforts and joint-2 reaction along the plan, for the nominal arm.
    """

    config: RunConfig
    arm: ArmModel
    plan: StraightLinePlan
    samples: PlanSamples
    dynamics: PlanDynamics

    def to_document(self) -> dict[str, Any]:
        """The plan's facts for ``summary.json`` (its definition is in the configuration)."""
        return {
            "length": self.plan.length,
            "samples": len(self.samples.t),
            "max_abs_tau": [float(v) for v in np.abs(self.dynamics.tau).max(axis=0)],
            "max_abs_f2_axis": float(np.abs(self.dynamics.f2_axis).max()),
        }


def prepare(config: RunConfig, urdf: str | os.PathLike[str] | None = None) -> Setup:
    """Load the arm, build and sample the plan, and compute the efforts along it.

    Args:
        config: The configuration.
        urdf: A URDF to load instead of rendering ``config.arm``; it must agree with it.

    Returns:
        The shared setup.

    Raises:
        PlanError: A or B is unreachable, or the path crosses a joint limit.
        ModelError: The URDF cannot be loaded, or disagrees with the parameters.
    """
    arm = load_arm(urdf, params=config.arm)
    if urdf is not None:
        check_consistent(arm, config.arm)
    p = config.plan
    plan = StraightLinePlan(config.arm, p.A, p.B, p.T, p.profile)
    samples = plan.sample(p.dt)
    return Setup(config, arm, plan, samples, plan_dynamics(arm, samples))


def check_scenarios(config: RunConfig, names: tuple[str, ...] | list[str]) -> None:
    """Refuse scenario names that the configuration does not define.

    Raises:
        UnknownNameError: A name is not a ``[scenarios.NAME]`` (the message lists them).
    """
    for name in names:
        if name not in config.scenarios:
            raise UnknownNameError("scenario", name, tuple(config.scenarios))


def start_state(setup: Setup, offset: npt.ArrayLike, what: str) -> tuple[np.ndarray, np.ndarray]:
    """Where a simulation starts: on the plan, or at rest at IK(A + offset).

    Args:
        setup: The plan.
        offset: Start offset of the tip from A, world frame [m], shape (3,).
        what: What starts there, for the message (a scenario, a sweep's δz).

    Returns:
        (q0, q̇0).

    Raises:
        PlanError: A + offset is unreachable or outside the joint limits.
    """
    offset = np.asarray(offset, dtype=float)
    if not np.any(offset):
        return np.array(setup.samples.q[0]), np.array(setup.samples.qd[0])
    try:
        return inverse_kinematics(setup.config.arm, np.asarray(setup.plan.A) + offset), np.zeros(3)
    except ReachError as exc:
        raise PlanError(f"the start of {what}: {exc}") from None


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


def _simulate_alone(setup: Setup, controller: str, arm: ArmModel, q0, qd0) -> SimulationResult:
    """A run that is not sampled feedback: the open loop, or continuous feedback (solve_ivp)."""
    config = setup.config
    nominal = ParallelDynamics(setup.arm)
    ctl = make_controller(controller, nominal, setup.plan, config.control.gains)
    t, solver = setup.samples.t, config.solver
    if ctl.stateful and config.control.continuous:
        raise ParameterError(
            "[control] continuous", "true",
            f"false for controller {controller!r} (it updates an estimate at every sample)",
        )  # fmt: skip
    if not ctl.feedback and solver.torque_interp == "linear":
        ctl = OpenLoop.interpolated(nominal, setup.plan, t, setup.dynamics.tau)
        return simulate(arm, efforts_of(ctl), q0, qd0, t, atol=solver.atol, **REPORT_METHOD)
    return simulate(arm, efforts_of(ctl), q0, qd0, t, rtol=solver.rtol, atol=solver.atol)


def run_scenario(setup: Setup, name: str, controller: str = "open-loop") -> ScenarioResult:
    """Simulate one scenario under one controller.

    The open loop applies the feed-forward exactly (DOP853), or with ``torque_interp =
    "linear"`` the report's interpolated samples (RK45); feedback is sampled every ``[control]
    period`` on the fixed-step engine, or evaluated continuously with ``[control] continuous``.

    Args:
        setup: From :func:`prepare`.
        name: A scenario of the configuration.
        controller: A registered controller.

    Returns:
        The scenario's results.

    Raises:
        UnknownNameError: The scenario or the controller is not known.
        PlanError: The scenario's start point is unreachable.
    """
    (result,) = run_scenarios(setup, [(name, controller)])
    return result


def run_scenarios(setup: Setup, runs: Sequence[tuple[str, str]]) -> list[ScenarioResult]:
    """Simulate each (scenario, controller) as :func:`run_scenario` does, the same bits.

    The sampled feedback runs are integrated together, one column each, on the fixed-step
    engine (each column moves as it would alone); the others one by one.

    Args:
        setup: From :func:`prepare`.
        runs: (scenario, controller) pairs.

    Returns:
        The results, in the order of ``runs``.

    Raises:
        UnknownNameError: A scenario or a controller is not known.
        PlanError: A scenario's start point is unreachable.
    """
    config = setup.config
    check_scenarios(config, [name for name, _ in runs])
    nominal = ParallelDynamics(setup.arm)
    gains = config.control.gains
    instances = {c: make_controller(c, nominal, setup.plan, gains)
                 for c in dict.fromkeys(c for _, c in runs)}  # fmt: skip
    starts = [start_state(setup, config.scenarios[name].start_offset, repr(name))
              for name, _ in runs]  # fmt: skip
    payloads = [config.scenario_payload(name) for name, _ in runs]
    batched = [k for k, (_, c) in enumerate(runs)
               if instances[c].feedback and not config.control.continuous]  # fmt: skip
    sims: dict[int, SimulationResult] = {}
    if batched:
        names = [runs[k][1] for k in batched]
        controllers = [(instances[c], np.flatnonzero(np.array(names) == c))
                       for c in dict.fromkeys(names)]  # fmt: skip
        q0, qd0 = (np.array([starts[k][i] for k in batched]).T for i in (0, 1))
        sims = dict(zip(batched, simulate_sampled_batch(
            setup.arm, [payloads[k] for k in batched], controllers, q0, qd0, setup.samples.t,
            config.control.period), strict=True))  # fmt: skip
    out = []
    for k, (name, controller) in enumerate(runs):
        M = payloads[k]
        arm = setup.arm if M == setup.arm.payload_mass else with_payload(setup.arm, M)
        sim = sims[k] if k in sims else _simulate_alone(setup, controller, arm, *starts[k])
        out.append(_scenario_result(setup, name, controller, arm, M, sim))
    return out


def _scenario_result(
    setup: Setup, name: str, controller: str, arm: ArmModel, payload: float, sim: SimulationResult
) -> ScenarioResult:
    p_world_ee = _tip_positions(arm, sim.q)
    error = np.linalg.norm(p_world_ee - setup.samples.p[: len(sim.t)], axis=1) / setup.plan.length
    return ScenarioResult(
        name=name,
        controller=controller,
        arm=arm,
        payload=payload,
        samples=setup.samples,
        simulation=sim,
        p_world_ee=p_world_ee,
        ee_error_ratio=error,
        status=tracking_status(sim.status, error),
    )


def tracking_status(simulator_status: str, ee_error_ratio: np.ndarray) -> str:
    """``tracked``, ``converged`` or ``diverged`` (:data:`STATUS_MEANINGS`), or why it stopped."""
    if simulator_status != STATUS_COMPLETED:
        return simulator_status
    if ee_error_ratio[-1] > TRACKING_THRESHOLD:
        return "diverged"
    return "converged" if ee_error_ratio.max() > TRACKING_THRESHOLD else "tracked"


def _tip_positions(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    # The simulated model's own kinematics, so that a URDF given by the user is measured by itself.
    data = arm.model.createData()
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(arm.model, data, qk)
        out[k] = data.oMf[arm.ee_frame_id].translation
    return out
