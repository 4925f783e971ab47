"""What a run's simulations share, and one process's share of a batch on the two integrators."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from rrp_arm._validation import as_real, as_vector
from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.closed_form import limit_violation
from rrp_arm.arm.dynamics import ParallelDynamics, check_consistent
from rrp_arm.arm.model import ArmModel, load_arm, with_friction, with_payload
from rrp_arm.arm.parameters import MAX_M
from rrp_arm.control import make_controller
from rrp_arm.exceptions import ParameterError
from rrp_arm.motion.plan import Plan, PlanDynamics, PlanSamples, plan_dynamics
from rrp_arm.sim.fixed_step import FixedStepResult, checked_efforts, integrate, step_counts
from rrp_arm.sim.plant import PayloadPlant
from rrp_arm.sim.result import (
    SimulationResult,
    blowup_status,
    describe_contact,
    describe_limit,
    failure_status,
    motion,
)
from rrp_arm.sim.simulate import REPORT_METHOD, interpolated_efforts, simulate
from rrp_arm.study.config import RunConfig
from rrp_arm.study.planning import make_plan


@dataclass(frozen=True)
class Setup:
    """What a run's simulations share.

    Attributes:
        arm: The nominal arm (payload ``[arm] M``).
        samples: The plan on the output grid.
        dynamics: Efforts and joint-2 reaction along the plan, for the nominal arm.
    """

    config: RunConfig
    arm: ArmModel
    plan: Plan
    samples: PlanSamples
    dynamics: PlanDynamics


def prepare(config: RunConfig, urdf: str | os.PathLike[str] | None = None) -> Setup:
    """Load the arm (``urdf``, which must agree with ``config.arm``, or rendered), plan, efforts.

    Raises:
        PlanError: A or B is unreachable, or the path crosses a joint limit.
        ModelError: The URDF cannot be loaded, or disagrees with the parameters.
    """
    arm = load_arm(urdf, params=config.arm)
    if urdf is not None:
        check_consistent(arm, config.arm)
    plan = make_plan(config, arm)
    samples = plan.sample(config.plan.dt)
    return Setup(config, arm, plan, samples, plan_dynamics(arm, samples))


@dataclass(frozen=True)
class Spec:
    """One simulation of a batch.

    Attributes:
        offset: Start offset of the tip from A, world frame [m] (a number: along z).
        M: Payload of the simulated arm [kg].
        gamma: Adaptation gain of an adaptive controller [kg²/J]; None: ``[control] gamma``.
        friction: Coulomb friction of the simulated arm [N·m, N·m, N]; None: ``[arm] friction``.
        continuous: Integrate with ``solve_ivp`` instead of fixed-step RK4, sampled feedback.
        name: What the simulation is, for messages (a scenario's name).

    Raises:
        ParameterError: The payload or γ is negative or not finite.
        ShapeError: The offset is not one number or three.
        NonFiniteError: It holds NaN or infinite values.
    """

    controller: str
    offset: tuple[float, float, float] | float
    M: float
    gamma: float | None = None
    friction: tuple[float, float, float] | None = None
    continuous: bool = False
    name: str = ""

    def __post_init__(self) -> None:
        """Store the offset as three floats."""
        offset = [0.0, 0.0, self.offset] if np.ndim(self.offset) == 0 else self.offset
        object.__setattr__(self, "offset", tuple(map(float, as_vector(offset, 3, "offset"))))
        M = as_real("M", self.M, f"a payload mass in [0, {MAX_M:g}] [kg]", ge=0.0, le=MAX_M)
        object.__setattr__(self, "M", M)
        if self.gamma is not None:
            as_real("gamma", self.gamma, "an adaptation gain >= 0 [kg²/J]", ge=0.0)
        if self.friction is not None:
            friction = as_vector(self.friction, 3, "friction")
            if not (friction >= 0).all():
                raise ParameterError("friction", friction.tolist(), "three frictions >= 0")
            object.__setattr__(self, "friction", tuple(map(float, friction)))

    @property
    def dz(self) -> float:
        """The offset along z [m]."""
        return self.offset[2]  # type: ignore[index]


def simulated_arm(setup: Setup, spec: Spec) -> ArmModel:
    """The arm a spec simulates: the nominal one, or with its own payload and friction."""
    arm = setup.arm if spec.M == setup.arm.payload_mass else with_payload(setup.arm, spec.M)
    if spec.friction is None or np.array_equal(spec.friction, arm.friction):
        return arm
    return with_friction(arm, spec.friction)


def tip_positions(setup: Setup, q: np.ndarray) -> np.ndarray:
    """Tip positions ``p_world_ee`` [m] of joint positions q, shape (3, ...) → (3, ...)."""
    c1, s1, c2, s2 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
    return np.array(cf.ee_position_entries(setup.config.arm, c1, s1, c2, s2, q[2]))


def run_share(
    setup: Setup,
    specs: list[Spec],
    q0: np.ndarray,
    qd0: np.ndarray,
    trajectories: bool,
    progress: Callable[[int, int], None] | None,
) -> _Share:
    """One process's columns, on single-threaded Pinocchio."""
    share = _Share(setup, trajectories, len(specs))
    stepped = np.array([k for k, s in enumerate(specs) if not s.continuous], dtype=int)
    if stepped.size:
        share.evaluations = _fixed_step(share, specs, q0, qd0, stepped, progress)
    for k, spec in enumerate(specs):
        if spec.continuous:
            share.store(k, _continuous(setup, spec, q0[:, k], qd0[:, k]))
    return share


class _Share:
    """What one process computes for its k columns: errors (T, k), stop times (k,), runs."""

    def __init__(self, setup: Setup, trajectories: bool, n: int) -> None:
        self.setup, self.trajectories = setup, trajectories
        self.error = np.empty((len(setup.samples.t), n))
        self.blowup, self.violation = np.full(n, np.nan), np.full(n, np.nan)
        self.estimates: dict[str, np.ndarray] = {}
        self.runs: list | None = [None] * n if trajectories else None
        self.evaluations = 0

    def __getstate__(self) -> dict:
        """Pickled without the setup (the parent has it)."""
        return {k: v for k, v in vars(self).items() if k != "setup"}

    def store(self, k: int, sim: SimulationResult) -> None:
        """Column k's motion: its tip error (held after it stopped), its run if kept."""
        tips = tip_positions(self.setup, sim.q.T).T
        error = error_ratio(self.setup, tips, self.setup.samples.p[: len(tips)])
        self.error[: len(error), k], self.error[len(error) :, k] = error, error[-1]
        self.blowup[k] = np.nan if sim.completed else sim.end_time
        crossing = sim.limit_violation_time
        self.violation[k] = np.nan if crossing is None else crossing
        if self.runs is not None:
            self.runs[k] = (sim, tips)


def error_ratio(setup: Setup, p_world_ee: np.ndarray, p_planned: np.ndarray) -> np.ndarray:
    """‖p − p_d‖ / L (L the tip path's length) of tip positions (..., 3) against planned ones."""
    return np.sqrt(np.sum((p_world_ee - p_planned) ** 2, axis=-1)) / setup.plan.length


def _fixed_step(
    share: _Share,
    specs: list[Spec],
    q0: np.ndarray,
    qd0: np.ndarray,
    columns: np.ndarray,
    progress: Callable[[int, int], None] | None,
) -> int:
    """The share's ``columns`` (fixed-step), integrated together, into ``share``."""
    setup, specs = share.setup, [specs[k] for k in columns]
    q0, qd0 = q0[:, columns], qd0[:, columns]
    nominal = ParallelDynamics(setup.arm)
    gains = setup.config.control.gains
    names = np.array([s.controller for s in specs])
    controllers = []
    for name in dict.fromkeys(names.tolist()):
        cols = np.flatnonzero(names == name)
        controller = make_controller(str(name), nominal, setup.plan, gains)
        gammas = [specs[i].gamma for i in cols]
        if any(g is not None for g in gammas):  # a γ sweep: one instance, a γ per column
            controller.column_gains(np.array([gains.gamma if g is None else g for g in gammas]))
        controllers.append((controller, cols))
    t, m = setup.samples.t, len(specs)
    error = np.empty((len(t), m))
    kept = np.empty((3, len(t), m, 3)) if share.trajectories else None
    history: dict[str, np.ndarray] = {}
    estimating = [(c, cols, columns[cols]) for c, cols in controllers if c.estimates()]
    for estimator, _, _ in estimating:
        for name in estimator.estimates():
            share.estimates.setdefault(name, np.full(len(share.blowup), np.nan))
            if kept is not None:
                history[name] = np.full((len(t), m), np.nan)

    def observe(k: int, q: np.ndarray, v: np.ndarray, tau: np.ndarray, alive: np.ndarray) -> None:
        if kept is not None:
            kept[0, k], kept[1, k], kept[2, k] = q.T, v.T, tau.T
        else:  # a frozen column holds the error of its last sample
            e = error_ratio(setup, tip_positions(setup, q).T, setup.samples.p[k])
            error[k] = e if alive.all() else np.where(alive, e, error[k - 1])
        # An estimate as of the last sample at which its column moved, as a single run ends it.
        for c, cols, in_share in estimating:
            for name, value in c.estimates().items():
                held = share.estimates[name]
                held[in_share] = np.where(alive[cols], value, held[in_share])
                if kept is not None:
                    history[name][k, cols] = value

    sim = setup.config.sim
    friction = None
    if any(s.friction is not None for s in specs):
        friction = np.array(
            [setup.arm.friction if s.friction is None else s.friction for s in specs]
        )
    plant = PayloadPlant(
        setup.arm,
        [s.M for s in specs],
        saturate=sim.saturate,
        stops=sim.stops,
        restitution=sim.restitution,
        friction=friction,
    )
    period = setup.config.control.period
    result = integrate(plant, controllers, setup.plan, q0, qd0, t, period, observe, progress)
    share.blowup[columns], share.violation[columns] = (
        result.blowup_time,
        result.limit_violation_time,
    )
    if kept is None:
        share.error[:, columns] = error
        return result.evaluations
    h = step_counts(t, period)[0]
    for controller, cols in controllers:
        for c in cols:
            estimates = {name: history[name][:, c] for name in controller.estimates()}
            run = _stepped_run(setup, specs[c].M, result, int(c), h, kept[:, :, c], estimates)
            share.store(int(columns[c]), run)
    return result.evaluations


def _stepped_run(
    setup: Setup,
    M: float,
    result: FixedStepResult,
    c: int,
    h: float,
    kept: np.ndarray,
    estimates: dict[str, np.ndarray],
) -> SimulationResult:
    """Column c of a fixed-step batch as one motion (``kept``: its q, q̇, τ), until it stopped."""
    t = setup.samples.t
    q, qd, tau = kept
    end, stop, end_time, nfev = len(t), None, float(t[-1]), result.evaluations
    t_stop = float(result.blowup_time[c])
    if not np.isnan(t_stop):
        nfev = 4 * round((t_stop - float(t[0])) / h)  # the steps this column took
        end, end_time = max(int(np.searchsorted(t, t_stop - 1e-12)), 1), t_stop
        stop = blowup_status(t_stop)
        if bool(result.nonfinite[c]):
            stop = failure_status(with_payload(setup.arm, M).model, t_stop, q[end - 1])
    crossing, contacts = None, result.contacts[c]
    if contacts:
        crossing = (contacts[0].t, describe_contact(contacts[0]))
    elif not np.isnan(result.limit_violation_time[c]):
        time_out = float(result.limit_violation_time[c])
        described = limit_violation(q[0]) if time_out == 0.0 else None
        crossing = (time_out, described or describe_limit(int(result.limit_index[c])))
    return motion(
        t[:end],
        q[:end],
        qd[:end],
        tau[:end],
        stop_reason=stop,
        end_time=end_time,
        nfev=nfev,
        wall_s=result.wall_s / len(result.blowup_time),
        crossing=crossing,
        estimates={name: history[:end] for name, history in estimates.items()},
        contacts=contacts,
    )


def _continuous(setup: Setup, spec: Spec, q0: np.ndarray, qd0: np.ndarray) -> SimulationResult:
    """A column in continuous time: the open loop, or feedback evaluated at every solver time."""
    config, plan = setup.config, setup.plan
    nominal = ParallelDynamics(setup.arm)
    controller = make_controller(spec.controller, nominal, plan, config.control.gains)
    solver = config.solver
    arm = simulated_arm(setup, spec)
    t = setup.samples.t
    hardware = partial(
        simulate,
        effort_limit=arm.effort_limit if config.sim.saturate else None,
        stops=config.sim.stops,
        restitution=config.sim.restitution,
        breaks=plan.breaks,
    )
    if not controller.feedback and solver.torque_interp == "linear":
        tau = interpolated_efforts(t, setup.dynamics.tau)
        return hardware(arm, tau, q0, qd0, t, atol=solver.atol, **REPORT_METHOD)

    def efforts(time: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        ref = plan.reference(time)
        return checked_efforts(controller, time, q[:, None], qd[:, None], ref)[:, 0]

    return hardware(arm, efforts, q0, qd0, t, rtol=solver.rtol, atol=solver.atol)
