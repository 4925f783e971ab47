"""Controllers: their laws, the registry, and one interface for single and batched runs."""

import json

import numpy as np
import pinocchio as pin
import pytest

from rrp_arm.app.cli import main
from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.control import Controller, Gains, controller_names, make_controller, register
from rrp_arm.control.registry import unregister
from rrp_arm.exceptions import ParameterError, ShapeError, UnknownNameError
from rrp_arm.sim.simulate import simulate
from rrp_arm.study.batch import Spec, run_batch
from rrp_arm.study.config import RunConfig, from_dict
from rrp_arm.study.scenarios import prepare, run_scenario, run_scenarios


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def nominal(setup):
    return ParallelDynamics(setup.arm)


@pytest.fixture(scope="module")
def runs(setup):
    pairs = [
        (name, c)
        for name in ("perturbed-start", "heavy-payload")
        for c in ("pd", "computed-torque")
    ]
    return dict(zip(pairs, run_scenarios(setup, pairs), strict=True))  # together, as run does


def test_builtin_controllers_in_registration_order():
    assert controller_names()[:3] == ("open-loop", "pd", "computed-torque")


@pytest.mark.parametrize("controller", ["pd", "computed-torque"])
def test_feedback_pulls_a_perturbed_start_back_onto_the_plan(runs, controller):
    r = runs[("perturbed-start", controller)]
    assert r.ee_error_ratio[0] == pytest.approx(0.01 / np.linalg.norm([0.35, 0.35, 0.2]))
    assert r.error_after(0.5) < 0.1 * r.ee_error_ratio[0]
    assert r.ee_error_ratio[-1] < 0.02 * r.ee_error_ratio[0]
    assert r.status == "converged"


@pytest.mark.parametrize(
    ("scenario", "final"),
    # The figures of the first release (solve_ivp between samples), to 1 %.
    [("perturbed-start", 1.29e-6), ("heavy-payload", 7.06e-4)],
)
def test_computed_torque_meets_the_target(runs, scenario, final):
    r = runs[(scenario, "computed-torque")]
    assert r.ee_error_ratio[-1] == pytest.approx(final, rel=0.01)
    assert r.ee_error_ratio[-1] < 1e-3


def test_computed_torque_with_a_perfect_model_tracks_the_plan(setup):
    continuous = setup.config.with_changes(control={"continuous": True})
    r = run_scenario(prepare(continuous), "nominal", "computed-torque")
    assert r.ee_error_ratio.max() <= 1e-6  # sampled at 1 kHz it is 3.9e-6: the hold


def test_sampled_feedback_holds_the_efforts_between_instants(setup, nominal):
    ct = make_controller("computed-torque", nominal, setup.plan)
    r = run_scenario(setup, "nominal", "computed-torque")
    # On the 1 ms grid each sample is an instant: the recorded effort is the controller's output
    # for the recorded state at that time.
    k = 700
    sim = r.simulation
    ref = setup.plan.reference(sim.t[k])
    tau = ct.efforts(sim.t[k], sim.q[k][:, None], sim.qd[k][:, None], ref)[:, 0]
    np.testing.assert_allclose(sim.tau[k], tau, rtol=1e-12, atol=1e-12)


def test_controllers_work_on_batches(setup, nominal):
    rng = np.random.default_rng(0)
    q = setup.samples.q[300][:, None] + rng.normal(0, 0.01, (3, 5))
    qd = rng.normal(0, 0.1, (3, 5))
    ref = setup.plan.reference(0.3)
    for name in controller_names():
        ctl = make_controller(name, nominal, setup.plan)
        ctl.reset(5)  # a controller with an estimate keeps one per column
        batch = ctl.efforts(0.3, q, qd, ref)
        assert batch.shape == (3, 5)
        for j in range(5):
            ctl.reset(1)
            single = ctl.efforts(0.3, q[:, j : j + 1], qd[:, j : j + 1], ref)
            np.testing.assert_allclose(batch[:, j : j + 1], single, rtol=1e-13, atol=1e-12)


def test_time_may_be_a_numpy_scalar(setup, nominal):
    q = np.zeros((3, 2))
    ref = setup.plan.reference(0.5)
    for name in ("open-loop", "pd", "adaptive"):
        ctl = make_controller(name, nominal, setup.plan)
        ctl.reset(2)
        expected = ctl.efforts(0.5, q, q, ref)
        for t in (np.float64(0.5), np.array(0.5)):
            ctl.reset(2)
            np.testing.assert_array_equal(ctl.efforts(t, q, q, ref), expected)


def test_pd_gains_follow_the_inertia_at_the_start(setup, nominal):
    pd = make_controller("pd", nominal, setup.plan, Gains(omega_n=10.0, zeta=0.5))
    H = pin.crba(setup.arm.model, setup.arm.model.createData(), setup.samples.q[0])
    np.testing.assert_allclose(pd.kp, 100.0 * np.diag(H), rtol=1e-14)
    np.testing.assert_allclose(pd.kd, 10.0 * np.diag(H), rtol=1e-14)


def test_open_loop_ignores_the_state(setup, nominal):
    ol = make_controller("open-loop", nominal, setup.plan)
    ref = setup.plan.reference(0.8)
    a = ol.efforts(0.8, np.zeros((3, 1)), np.zeros((3, 1)), ref)
    b = ol.efforts(0.8, np.ones((3, 2)), -np.ones((3, 2)), ref)
    np.testing.assert_array_equal(np.repeat(a, 2, axis=1), b)
    assert not ol.feedback


def test_unknown_controller_lists_the_valid_ones(setup, nominal):
    with pytest.raises(UnknownNameError) as info:
        make_controller("pid", nominal, setup.plan)
    valid = ", ".join(controller_names())
    assert str(info.value) == f"unknown controller 'pid': expected one of {valid}"


def test_a_name_is_registered_once():
    class Impostor(Controller):
        name = "pd"

        def efforts(self, t, q, qd, ref):
            return np.zeros_like(q)

    with pytest.raises(ParameterError, match="a controller name not registered yet"):
        register(Impostor)


class Hold(Controller):
    """A toy controller: gravity compensation at the plan's position, nothing else."""

    name = "toy-hold"

    def efforts(self, t, q, qd, ref):
        return self.nominal.gravity(np.repeat(ref[0], q.shape[1], axis=1))


@pytest.fixture()
def toy():
    register(Hold)
    yield Hold.name
    unregister(Hold.name)


def test_a_registered_toy_controller_runs_single_and_batched(setup, toy, tmp_path, capsys):
    assert toy in controller_names()
    single = run_scenario(setup, "nominal", toy)
    batch = run_batch(setup, [Spec(toy, 0.0, 0.5), Spec("open-loop", 0.0, 0.5)], threads=2)
    np.testing.assert_allclose(batch.ee_error_ratio[:, 0], single.ee_error_ratio, atol=1e-12)
    assert single.ee_error_ratio[-1] > 1e-3  # it is a poor controller, and a real one
    # Through the command line: rrp-arm run, and a sweep whose [sweep] names it.
    out = tmp_path / "run"
    assert main(["run", "nominal", "--controller", toy, "--tables-only", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    record = summary["scenarios"]["nominal"]["controllers"][toy]
    assert record["final_ee_error_ratio"] == pytest.approx(single.ee_error_ratio[-1], rel=1e-12)
    (tmp_path / "sweep.toml").write_text(
        f'[sweep]\ncontrollers = ["{toy}"]\nmap_controllers = ["{toy}"]\ndz_count = 3\n'
        "M_count = 2\nmap_dz_count = 2\nmap_M_count = 2\n"
    )
    sweep = tmp_path / "sweep"
    argv = ["sweep", "--out", str(sweep), "--config", str(tmp_path / "sweep.toml"), "--tables-only"]
    assert main(argv) == 0
    doc = json.loads((sweep / "summary.json").read_text())
    assert doc["simulations"] == {"dz": 3, "M": 2, "map": 4, "gamma": 0}
    assert list(doc["controllers"]) == [toy]
    assert (sweep / f"dz_{toy}.csv").exists() and (sweep / f"map_{toy}.csv").exists()
    capsys.readouterr()


def test_an_unregistered_controller_is_an_error_not_zero_effort(setup):
    with pytest.raises(UnknownNameError):
        run_batch(setup, [Spec("toy-hold", 0.0, 0.5)])
    with pytest.raises(Exception, match="unknown controller 'toy-hold'"):
        from_dict({"sweep": {"controllers": ["toy-hold"]}})


class WrongShape(Controller):
    """A broken controller: efforts for two joints."""

    name = "toy-wrong-shape"

    def efforts(self, t, q, qd, ref):
        return np.zeros((2, q.shape[1]))


@pytest.mark.parametrize("continuous", [False, True], ids=["sampled", "continuous"])
def test_efforts_of_the_wrong_shape_are_the_packages_error(setup, continuous):
    register(WrongShape)
    try:
        with pytest.raises(ShapeError, match="efforts of controller 'toy-wrong-shape'"):
            run_batch(setup, [Spec(WrongShape.name, 0.0, 0.5, continuous=continuous)])
    finally:
        unregister(WrongShape.name)
    with pytest.raises(ShapeError, match=r"expected the efforts of shape \(3,\), got \(2,\)"):
        simulate(setup.arm, lambda t, q, qd: np.zeros(2), np.zeros(3), np.zeros(3), [0.0, 0.1])
