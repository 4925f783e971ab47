"""Joint stops and Coulomb friction in both engines, against exact references."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.arm.model import load_arm
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.control.base import Controller, Gains
from rrp_arm.sim.fixed_step import integrate
from rrp_arm.sim.plant import PayloadPlant
from rrp_arm.sim.simulate import simulate
from rrp_arm.study.batch import run_batch
from rrp_arm.study.config import RunConfig
from rrp_arm.study.engine import Spec
from rrp_arm.study.scenarios import prepare, run_scenario, run_scenarios

CONTROLLERS = ("open-loop", "pd", "computed-torque", "adaptive")
SCENARIOS = ("nominal", "perturbed-start", "heavy-payload", "friction")
T = np.linspace(0.0, 2.0, 2001)


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def runs(setup):
    pairs = [(name, c) for name in SCENARIOS for c in CONTROLLERS]
    return dict(zip(pairs, run_scenarios(setup, pairs), strict=True))


def test_nominal_runs_are_the_same_to_the_bit_with_or_without_stops(runs):
    free = prepare(RunConfig().with_changes(sim={"stops": False}))
    for controller in CONTROLLERS:
        alone = run_scenario(free, "nominal", controller)
        with_stops = runs[("nominal", controller)]
        assert np.array_equal(alone.simulation.q, with_stops.simulation.q)
        assert np.array_equal(alone.ee_error_ratio, with_stops.ee_error_ratio)
        assert with_stops.simulation.contacts == ()
    assert runs[("nominal", "open-loop")].ee_error_ratio[-1] == pytest.approx(2.07e-8, rel=1e-2)


def test_no_sample_is_beyond_a_joint_limit(runs, setup):
    for result in runs.values():
        assert np.all(result.simulation.q >= Q_LOWER - 1e-6), result.name
        assert np.all(result.simulation.q <= Q_UPPER + 1e-6), result.name
    # A start-offset sweep's open-loop columns, stepped: most of them run onto the stops.
    specs = [Spec("open-loop", dz, 0.5) for dz in np.linspace(-0.04, 0.04, 9)]
    batch = run_batch(setup, specs, trajectories=True)
    hit = 0
    for sim in batch.runs:
        assert np.all(sim.q >= Q_LOWER - 1e-6) and np.all(sim.q <= Q_UPPER + 1e-6)
        hit += bool(sim.contacts)
    assert hit >= 6


def _reference(p: ArmParameters, efforts, q0, qd0, t_grid):
    """An independent event-located simulation: closed-form dynamics, inelastic stops."""
    held: dict[int, str] = {}  # joint -> "lower" | "upper"

    def solve(q, qd, tau):
        rhs = tau - cf.coriolis_matrix(p, q, qd) @ qd - cf.gravity_vector(p, q)
        H = cf.mass_matrix(p, q)
        free = [i for i in range(3) if i not in held]
        qdd = np.zeros(3)
        qdd[free] = np.linalg.solve(H[np.ix_(free, free)], rhs[free])
        return qdd, H @ qdd - rhs  # the second: efforts the stops apply

    def rhs(t, x):
        return np.concatenate([x[3:], solve(x[:3], x[3:], efforts(t))[0]])

    contacts, t0, x, ts, ys = [], 0.0, np.concatenate([q0, qd0]), [], []
    while True:
        events, meaning = [], []
        for i in range(3):
            if i in held:
                sign = 1.0 if held[i] == "lower" else -1.0
                events.append(lambda t, x, i=i, s=sign: s * solve(x[:3], x[3:], efforts(t))[1][i])
                meaning.append((i, "release"))
            else:
                events.append(lambda t, x, i=i: x[i] - Q_LOWER[i] + 1e-12)
                events.append(lambda t, x, i=i: Q_UPPER[i] - x[i] + 1e-12)
                meaning += [(i, "lower"), (i, "upper")]
        for e in events:
            e.terminal, e.direction = True, -1
        grid = t_grid[t_grid > t0] if ts else t_grid
        span = (t0, t_grid[-1])
        sol = solve_ivp(rhs, span, x, "DOP853", grid, events=events, rtol=1e-11, atol=1e-13)
        ts.append(sol.t)
        ys.append(sol.y.T)
        if sol.status != 1:
            break
        k = next(k for k, times in enumerate(sol.t_events) if len(times))
        t0, x = sol.t_events[k][0], sol.y_events[k][0].copy()
        i, side = meaning[k]
        if side == "release":  # a stop's effort reached zero: it lets go
            del held[i]
        else:
            x[i] = (Q_LOWER if side == "lower" else Q_UPPER)[i]
            Hinv = np.linalg.inv(cf.mass_matrix(p, x[:3]))
            rows = sorted([*held, i])
            impulse = np.linalg.solve(Hinv[np.ix_(rows, rows)], -x[3:][rows])
            x[3:] += Hinv[:, rows] @ impulse
            x[3 + np.array(rows)] = 0.0
            held[i] = side
            contacts.append((t0, i, side))
    return contacts, np.concatenate(ts), np.concatenate(ys)


def test_the_perturbed_start_meets_its_stops_as_an_independent_reference(setup, runs):
    p, plan = setup.config.arm, setup.plan

    def efforts(t):  # the open loop's feed-forward, by the closed form
        q, qd, qdd = plan.reference(t)[..., 0]
        return (
            cf.mass_matrix(p, q) @ qdd + cf.coriolis_matrix(p, q, qd) @ qd + cf.gravity_vector(p, q)
        )

    sim = runs[("perturbed-start", "open-loop")].simulation
    contacts, t, y = _reference(p, efforts, sim.q[0], sim.qd[0], setup.samples.t)
    assert [(c.joint, c.limit) for c in sim.contacts] == [(i, side) for _, i, side in contacts]
    assert [(2, "lower"), (1, "upper"), (2, "upper")] == [(i, s) for _, i, s in contacts]
    for c, (t_ref, _, _) in zip(sim.contacts, contacts, strict=True):
        assert c.t == pytest.approx(t_ref, abs=1e-6)
    assert len(t) == len(sim.t)
    assert np.abs(sim.q - y[:, :3]).max() < 1e-6
    assert np.abs(sim.qd[-1] - y[-1, 3:]).max() < 1e-6


def _energy(arm, q, qd):
    model, data = arm.model, arm.model.createData()
    kinetic = [pin.computeKineticEnergy(model, data, a, b) for a, b in zip(q, qd, strict=True)]
    potential = [pin.computePotentialEnergy(model, data, a) for a in q]
    return np.array(kinetic) + np.array(potential)


class _Zero(Controller):
    name = "zero"

    def efforts(self, t, q, qd, ref):
        return np.zeros_like(q)


@pytest.mark.parametrize("engine", ["continuous", "fixed-step"])
def test_energy_never_rises_and_drops_at_each_impact(engine, setup):
    arm = load_arm(None, params=ArmParameters())
    q0, qd0 = np.array([0.0, 0.3, 0.25]), np.array([1.0, -2.0, -1.5])
    if engine == "continuous":
        sim = simulate(arm, lambda t, q, qd: np.zeros(3), q0, qd0, T, stops=True)
        t, q, qd, contacts = sim.t, sim.q, sim.qd, sim.contacts
    else:
        plant = PayloadPlant(arm, [arm.payload_mass], stops=True)
        zero = _Zero(ParallelDynamics(arm), setup.plan, Gains())
        kept = []

        def observe(k, q, v, tau, alive):
            kept.append((q[:, 0].copy(), v[:, 0].copy()))

        start = (q0[:, None], qd0[:, None])
        result = integrate(plant, [(zero, np.arange(1))], setup.plan, *start, T, 0.001, observe)
        t, contacts = T, result.contacts[0]
        q, qd = (np.array(a) for a in zip(*kept, strict=True))
    E = _energy(arm, q, qd)
    assert len(contacts) >= 2  # θ2 and d3 fall onto their lower stops
    assert np.diff(E).max() < 1e-9 * np.abs(E).max()
    for c in contacts:
        k = np.searchsorted(t, c.t)
        assert E[k] < E[k - 1] - 1e-4  # the impact takes kinetic energy away [J]


def test_restitution_scales_the_impulse_and_bounces():
    arm = load_arm(None, params=ArmParameters())
    q0, qd0 = np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, -1.0])
    zero = lambda t, q, qd: np.zeros(3)  # noqa: E731
    inelastic = simulate(arm, zero, q0, qd0, T[:1001], stops=True)
    bouncy = simulate(arm, zero, q0, qd0, T[:1001], stops=True, restitution=0.5)
    first, again = inelastic.contacts[0], bouncy.contacts[0]
    assert (first.joint, first.limit) == (again.joint, again.limit) == (2, "lower")
    assert first.t == again.t
    assert again.impulse == pytest.approx(1.5 * first.impulse, rel=1e-9)
    assert len(bouncy.contacts) > len(inelastic.contacts)


def test_stiction_holds_the_arm_while_its_load_stays_below_friction(setup):
    # Friction above every effort the plan asks for: the open loop cannot move the arm.
    stuck = prepare(RunConfig().with_changes(arm={"friction": [1.0, 8.0, 30.0]}))
    for continuous in (True, False):
        spec = Spec("open-loop", 0.0, 0.5, continuous=continuous)
        batch = run_batch(stuck, [spec], trajectories=True)
        sim = batch.runs[0]
        assert np.abs(sim.q - sim.q[0]).max() < 1e-9
        assert sim.contacts == ()


def test_a_sliding_joint_stops_where_friction_brings_it_to_rest():
    # θ1 spins at 1 rad/s; the two other joints are stuck (their friction holds gravity): θ1
    # decelerates at F1 / H11 and rests from t* = q̇0 H11 / F1 on, after q̇0 t* / 2.
    params = ArmParameters(friction=(0.05, 20.0, 50.0))
    arm = load_arm(None, params=params)
    q0 = np.array([0.0, 0.0, 0.2])
    sim = simulate(arm, lambda t, q, qd: np.zeros(3), q0, [1.0, 0.0, 0.0], T[:1001])
    H11 = cf.mass_matrix(params, q0)[0, 0]
    t_rest = H11 / 0.05
    assert 0.1 < t_rest < 0.9
    assert sim.q[-1, 0] == pytest.approx(0.5 * t_rest, rel=1e-8)
    assert np.abs(sim.q[:, 1:] - q0[1:]).max() < 1e-9
    assert np.all(sim.qd[sim.t > t_rest + 1e-6, 0] == 0.0)


def test_unmodelled_friction_costs_the_controllers_but_they_still_track(runs):
    # The friction scenario's arm has Coulomb friction the controllers do not model.
    for controller in ("pd", "computed-torque", "adaptive"):
        rough, smooth = runs[("friction", controller)], runs[("nominal", controller)]
        assert rough.status == "tracked"
        assert rough.ee_error_ratio[-1] > 3 * smooth.ee_error_ratio[-1]
    assert (
        runs[("friction", "computed-torque")].ee_error_ratio[-1]
        > 100 * (runs[("nominal", "computed-torque")].ee_error_ratio[-1])
    )
    # The open loop cannot push through it along the plan: it ends on its stops.
    assert runs[("friction", "open-loop")].status == "diverged"
    assert runs[("friction", "open-loop")].simulation.contacts


def test_a_joint_held_at_the_start_lets_go_when_its_load_exceeds_its_friction():
    # θ1 at rest with F1 = 0.1 N·m under 0.2 N·m from t = 0 (θ2 and d3 stuck by friction far
    # above their loads): it accelerates at (0.2 − 0.1) / H11 from the start.
    params = ArmParameters(friction=(0.1, 20.0, 50.0))
    arm, q0 = load_arm(None, params=params), np.array([0.0, 0.0, 0.2])
    sim = simulate(arm, lambda t, q, qd: np.array([0.2, 0.0, 0.0]), q0, np.zeros(3), T[:1001])
    H11 = cf.mass_matrix(params, q0)[0, 0]
    assert sim.q[-1, 0] == pytest.approx(0.5 * 0.1 / H11, rel=1e-8)  # after 1 s
    assert np.abs(sim.q[:, 1:] - q0[1:]).max() < 1e-9


def test_a_start_on_a_stop_moving_into_it_is_an_impact_at_t0():
    arm = load_arm(None, params=ArmParameters())
    zero = lambda t, q, qd: np.zeros(3)  # noqa: E731
    sim = simulate(arm, zero, [0.0, 0.0, 0.0], [0.0, 0.0, -0.5], T[:501], stops=True)
    assert sim.contacts[0].t == 0.0 and (sim.contacts[0].joint, sim.contacts[0].limit) == (
        2,
        "lower",
    )
    assert sim.qd[0, 2] == 0.0 and sim.q[:, 2].min() >= 0.0


@pytest.mark.parametrize("seed", range(6))
def test_friction_follows_a_velocity_that_an_impact_reverses(seed):
    # No efforts, stops and friction: after each impact every sliding joint's friction opposes
    # its new velocity, so the energy never rises (it rose by F |q̇| when friction kept the
    # direction of before).
    rng = np.random.default_rng(seed)
    arm = load_arm(None, params=ArmParameters(friction=tuple(rng.uniform(0.0, 0.1, 3))))
    q0 = rng.uniform(Q_LOWER + [2.0, 0.3, 0.05], Q_UPPER - [2.0, 0.3, 0.05])
    zero = lambda t, q, qd: np.zeros(3)  # noqa: E731
    sim = simulate(arm, zero, q0, rng.uniform(-2.0, 2.0, 3), T[:1001], stops=True)
    E = _energy(arm, sim.q, sim.qd)
    assert np.diff(E).max() < 1e-9 * np.abs(E).max()


def test_a_stop_met_and_left_inside_one_solver_step_is_caught():
    # Fast efforts: DOP853's steps are longer than the excursion onto θ2's lower stop, which no
    # event at a step's end sees; the samples show it, and the stretch is integrated again.
    arm = load_arm(
        None, params=ArmParameters(friction=(0.03826551543838488, 0.0, 3.919592804775298))
    )
    amplitude = np.array([-0.03192670678964682, 1.6143009251487783, 3.7230192263701833])
    omega = np.array([11.439083564595215, 13.44298908801487, 17.590402609625546])
    efforts = lambda t, q, qd: amplitude * np.sin(omega * t)  # noqa: E731
    q0 = [0.10078920483037823, -1.0342276856875432, 0.22747912967949058]
    sim = simulate(arm, efforts, q0, np.zeros(3), T, stops=True, effort_limit=[1.0, 8.0, 30.0])
    assert sim.q[:, 1].min() >= Q_LOWER[1] - 1e-6
    assert sum(c.joint == 1 for c in sim.contacts) >= 2


@pytest.mark.parametrize("restitution", [0.05, 0.5])
def test_a_bouncing_stepped_run_comes_to_rest_not_to_a_chatter(restitution):
    # Sampled feedback too weak to hold 4 kg: the arm falls onto its stops; a rebound that one
    # step cannot resolve is a rest, so the contacts are few, not one a millisecond.
    config = RunConfig().with_changes(
        sim={"restitution": restitution},
        control={"omega_n": 3.0},
        scenarios={"drop": {"M": 4.0}},
    )
    result = run_scenario(prepare(config), "drop", "pd")
    assert 1 <= len(result.simulation.contacts) <= 20


def test_a_urdf_whose_joint_limits_differ_from_the_stops_is_refused(tmp_path):
    from rrp_arm.arm.model import render_urdf
    from rrp_arm.exceptions import ModelError

    path = tmp_path / "short.urdf"
    path.write_text(render_urdf().replace('upper="0.5"', 'upper="0.4"'))
    with pytest.raises(ModelError, match=r"its upper joint limits are .*0\.4\], expected"):
        prepare(RunConfig(), urdf=path)
