"""The report's sections 2–6 as scenarios, each simulated under the nominal feed-forward efforts.

A scenario shares the plan, the efforts and the joint-2 reaction (sections 2 and 3), and departs
from the plan in how the simulated arm starts or what it carries (sections 4 to 6):

- ``nominal``: the arm starts on the plan.
- ``perturbed-start``: it starts at rest 1 cm above A (inverse kinematics of A + (0, 0, 0.01) m).
- ``heavy-payload``: it carries 0.6 kg while the efforts are those computed for 0.5 kg.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrp_arm import closed_form as cf
from rrp_arm.config import SCENARIO_NAMES, RunConfig
from rrp_arm.control import make_controller
from rrp_arm.dynamics import ArmDynamics
from rrp_arm.exceptions import ModelError, UnknownNameError
from rrp_arm.feedforward import InterpolatedFeedForward, PlanDynamics, plan_dynamics
from rrp_arm.kinematics import ReachError, format_point, inverse_kinematics
from rrp_arm.model import ArmModel, load_arm, with_payload
from rrp_arm.plan import PlanError, PlanSamples, StraightLinePlan
from rrp_arm.simulate import REPORT_METHOD, STATUS_COMPLETED, SimulationResult, simulate

TRACKING_THRESHOLD = 0.01
"""Error ratio that separates tracking from losing the plan (1 % of the path length)."""


@dataclass(frozen=True)
class ScenarioResult:
    """Everything one scenario produced.

    Attributes:
        name: Scenario name.
        controller: Controller name.
        arm: The simulated arm.
        payload: Payload of the simulated arm [kg].
        samples: The plan on the output grid.
        dynamics: Feed-forward efforts and joint-2 reaction along the plan.
        simulation: The simulated motion.
        p_world_ee: Simulated tip positions [m], shape (n, 3) (n: samples simulated).
        ee_error_ratio: ‖p − p_d‖ / ‖B − A‖ at each simulated sample, shape (n,).
        status: ``"tracked"`` (error ratio ≤ 1 % throughout), ``"converged"`` (above 1 % at
            some time, within it at the end), ``"diverged"`` (above 1 % at the end), or the
            simulator's reason for stopping early.
    """

    name: str
    controller: str
    arm: ArmModel
    payload: float
    samples: PlanSamples
    dynamics: PlanDynamics
    simulation: SimulationResult
    p_world_ee: np.ndarray
    ee_error_ratio: np.ndarray
    status: str

    def summary(self, *, effort: bool = False) -> dict:
        """The scenario's record in ``summary.json``.

        Args:
            effort: Add ``max_ee_error_ratio_after_0_5_s`` (the error once the transient of a
                perturbed start is over) and ``max_abs_tau``, the peak |effort| of each joint
                [N·m, N·m, N].
        """
        sim = self.simulation
        record = {
            "max_ee_error_ratio": float(self.ee_error_ratio.max()),
            "final_ee_error_ratio": float(self.ee_error_ratio[-1]),
            "limit_violation_time": sim.limit_violation_time,
            "status": self.status,
            "nfev": sim.nfev,
            "wall_s": sim.wall_s,
        }
        if effort:
            record["max_ee_error_ratio_after_0_5_s"] = self.error_after(0.5)
            record["max_abs_tau"] = [float(v) for v in np.abs(sim.tau).max(axis=0)]
        return record

    def error_after(self, t: float) -> float:
        """Largest error ratio from time t [s] on (the transient left out)."""
        late = self.simulation.t >= t - 1e-12
        return float(self.ee_error_ratio[late].max()) if np.any(late) else float("nan")


def check_names(names: list[str] | tuple[str, ...]) -> None:
    """Refuse scenario names that are not known.

    Raises:
        UnknownNameError: A name is not one of :data:`SCENARIO_NAMES` (the message lists them).
    """
    for name in names:
        if name not in SCENARIO_NAMES:
            raise UnknownNameError("scenario", name, SCENARIO_NAMES)


def check_consistent(arm: ArmModel, config: RunConfig) -> None:
    """Refuse a URDF whose kinematics or payload differ from the ``[arm]`` parameters.

    The plan's inverse kinematics uses the parameters; a URDF that disagrees with them would
    be driven along another path than the one planned.

    Raises:
        ModelError: The tip positions or the payload differ.
    """
    dyn = ArmDynamics(arm)
    for q in ([0.0, 0.0, 0.0], [0.7, -0.4, 0.3], [-2.0, 1.2, 0.45]):
        expected = cf.ee_position(config.arm, q)
        got = dyn.ee_position(q)
        if not np.allclose(got, expected, rtol=0, atol=1e-9):
            raise ModelError(
                arm.source,
                f"its tip at q = {q} is {format_point(got)}, the [arm] parameters put it at "
                f"{format_point(expected)}",
            )
    if abs(arm.payload_mass - config.arm.M) > 1e-12:
        raise ModelError(
            arm.source, f"its payload is {arm.payload_mass} kg, [arm] M is {config.arm.M} kg"
        )


@dataclass(frozen=True)
class Setup:
    """What the scenarios share: the nominal arm, the plan and the efforts along it.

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
        check_consistent(arm, config)
    plan_cfg = config.plan
    plan = StraightLinePlan(config.arm, plan_cfg.A, plan_cfg.B, plan_cfg.T, plan_cfg.profile)
    samples = plan.sample(plan_cfg.dt)
    return Setup(config, arm, plan, samples, plan_dynamics(arm, samples))


def _start_state(setup: Setup, name: str) -> tuple[np.ndarray, np.ndarray]:
    offset = np.asarray(setup.config.scenarios[name].start_offset)
    if not np.any(offset):
        return np.array(setup.samples.q[0]), np.array(setup.samples.qd[0])
    start = np.asarray(setup.plan.A) + offset
    try:
        return inverse_kinematics(setup.config.arm, start), np.zeros(3)
    except ReachError as exc:
        raise PlanError(f"the start of {name!r}: {exc}") from None


def run_scenario(setup: Setup, name: str, controller: str = "open-loop") -> ScenarioResult:
    """Simulate one scenario under one controller.

    The open loop applies the feed-forward exactly (or, with ``torque_interp = "linear"``, the
    report's interpolated samples); feedback controllers are sampled every ``[control] period``
    with a zero-order hold, unless ``[control] continuous``.

    Args:
        setup: From :func:`prepare`.
        name: One of :data:`SCENARIO_NAMES`.
        controller: One of :data:`CONTROLLER_NAMES`.

    Returns:
        The scenario's results.

    Raises:
        UnknownNameError: The scenario or the controller is not known.
        PlanError: The scenario's start point is unreachable.
    """
    check_names([name])
    config = setup.config
    payload = config.scenario_payload(name)
    simulated = setup.arm if payload == setup.arm.payload_mass else with_payload(setup.arm, payload)
    q0, qd0 = _start_state(setup, name)
    t = setup.samples.t
    solver = config.solver
    ctl = make_controller(controller, setup.arm, setup.plan, config.control)
    if ctl.feedback:
        period = None if config.control.continuous else config.control.period
        sim = simulate(
            simulated, ctl.efforts, q0, qd0, t, rtol=solver.rtol, atol=solver.atol, period=period
        )
    elif solver.torque_interp == "exact":
        sim = simulate(simulated, ctl.efforts, q0, qd0, t, rtol=solver.rtol, atol=solver.atol)
    else:
        tau = InterpolatedFeedForward(t, setup.dynamics.tau)
        sim = simulate(simulated, tau, q0, qd0, t, atol=solver.atol, **REPORT_METHOD)

    p_world_ee = _tip_positions(simulated, sim.q)
    error = np.linalg.norm(p_world_ee - setup.samples.p[: len(sim.t)], axis=1) / setup.plan.length
    if sim.status != STATUS_COMPLETED:
        status = sim.status
    elif error[-1] > TRACKING_THRESHOLD:
        status = "diverged"
    elif error.max() > TRACKING_THRESHOLD:
        status = "converged"
    else:
        status = "tracked"
    return ScenarioResult(
        name=name,
        controller=controller,
        arm=simulated,
        payload=payload,
        samples=setup.samples,
        dynamics=setup.dynamics,
        simulation=sim,
        p_world_ee=p_world_ee,
        ee_error_ratio=error,
        status=status,
    )


def _tip_positions(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    data = arm.model.createData()
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(arm.model, data, qk)
        out[k] = data.oMf[arm.ee_frame_id].translation
    return out
