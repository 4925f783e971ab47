"""Controllers: their laws, the registry, and one interface for single and batched runs."""

import itertools
import json

import numpy as np
import pinocchio as pin
import pytest

from rrp_arm.app.cli import main
from rrp_arm.arm.parallel import ParallelDynamics
from rrp_arm.control import Controller, Gains, controller_names, make_controller, register
from rrp_arm.control.base import plan_table
from rrp_arm.control.registry import unregister
from rrp_arm.exceptions import ParameterError, UnknownNameError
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
    pairs = [(name, c) for name in ("perturbed-start", "heavy-payload")
             for c in ("pd", "computed-torque")]  # fmt: skip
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
    np.testing.assert_allclose(
        sim.tau[k], ct.efforts(sim.t[k], sim.q[k][:, None], sim.qd[k][:, None])[:, 0],
        rtol=1e-12, atol=1e-12,
    )  # fmt: skip


def test_controllers_work_on_batches(setup, nominal):
    rng = np.random.default_rng(0)
    q = setup.samples.q[300][:, None] + rng.normal(0, 0.01, (3, 5))
    qd = rng.normal(0, 0.1, (3, 5))
    for name in controller_names():
        ctl = make_controller(name, nominal, setup.plan)
        ctl.reset(5)  # a controller with an estimate keeps one per column
        batch = ctl.efforts(0.3, q, qd)
        assert batch.shape == (3, 5)
        for j in range(5):
            ctl.reset(1)
            single = ctl.efforts(0.3, q[:, j : j + 1], qd[:, j : j + 1])
            np.testing.assert_allclose(batch[:, j : j + 1], single, rtol=1e-13, atol=1e-12)


def test_tabulated_references_and_feed_forward_are_the_computed_ones(setup, nominal):
    # What the fixed-step integrator announces comes from one numpy pass and one batched RNEA;
    # it must be what each call would compute (to numpy's rounding), other times unchanged.
    times = np.linspace(0.0, 2.0, 801)
    table = plan_table(setup.plan, times)
    for (q, qd), name in itertools.product(
        [(np.zeros((3, 1)), np.zeros((3, 1))), (np.full((3, 4), 0.2), np.full((3, 4), -0.1))],
        ("open-loop", "computed-torque"),
    ):
        tabulated, fresh = (make_controller(name, nominal, setup.plan) for _ in range(2))
        tabulated.tabulate(times)
        for t in times[::40]:
            for a, b in zip(tabulated.reference(t), fresh.reference(t), strict=True):
                assert np.shares_memory(a, table.states)  # from the table, not recomputed
                assert not a.flags.writeable
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
            efforts = tabulated.efforts(t, q, qd)
            assert efforts.shape == q.shape
            np.testing.assert_allclose(efforts, fresh.efforts(t, q, qd), rtol=1e-13, atol=1e-12)
        off_grid = 0.3712
        for a, b in zip(tabulated.reference(off_grid), fresh.reference(off_grid), strict=True):
            assert not np.shares_memory(a, table.states)
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(
            tabulated.efforts(off_grid, q, qd), fresh.efforts(off_grid, q, qd)
        )


def test_time_may_be_a_numpy_scalar_and_init_need_not_call_the_base(setup, nominal):
    q = np.zeros((3, 2))
    for name in ("open-loop", "pd"):
        ctl = make_controller(name, nominal, setup.plan)
        expected = ctl.efforts(0.5, q, q)
        np.testing.assert_array_equal(ctl.efforts(np.float64(0.5), q, q), expected)
        np.testing.assert_array_equal(ctl.efforts(np.array(0.5), q, q), expected)
        ctl.tabulate(np.array([0.0, 0.5]))
        tabulated = ctl.efforts(0.5, q, q)  # the table's (numpy's rounding)
        np.testing.assert_array_equal(ctl.efforts(np.array(0.5), q, q), tabulated)

    class OwnInit(Controller):
        name = "toy-own-init"

        def __init__(self, nominal, plan):  # sets what it needs itself
            self.nominal, self.plan = nominal, plan

        def efforts(self, t, q, qd):
            return self.nominal.gravity(np.repeat(self.reference(t)[0], q.shape[1], axis=1))

    own = OwnInit(nominal, setup.plan)
    np.testing.assert_array_equal(own.efforts(0.5, q, q)[:, 0], nominal.gravity(
        np.array(setup.plan.state(0.5)[0])[:, None])[:, 0])  # fmt: skip


def test_pd_gains_follow_the_inertia_at_the_start(setup, nominal):
    pd = make_controller("pd", nominal, setup.plan, Gains(omega_n=10.0, zeta=0.5))
    H = pin.crba(setup.arm.model, setup.arm.model.createData(), setup.samples.q[0])
    np.testing.assert_allclose(pd.kp, 100.0 * np.diag(H), rtol=1e-14)
    np.testing.assert_allclose(pd.kd, 10.0 * np.diag(H), rtol=1e-14)


def test_open_loop_ignores_the_state(setup, nominal):
    ol = make_controller("open-loop", nominal, setup.plan)
    a = ol.efforts(0.8, np.zeros((3, 1)), np.zeros((3, 1)))
    b = ol.efforts(0.8, np.ones((3, 2)), -np.ones((3, 2)))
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

        def efforts(self, t, q, qd):
            return np.zeros_like(q)

    with pytest.raises(ParameterError, match="a controller name not registered yet"):
        register(Impostor)


class Hold(Controller):
    """A toy controller: gravity compensation at the plan's position, nothing else."""

    name = "toy-hold"

    def efforts(self, t, q, qd):
        q_d, _, _ = self.reference(t)
        return self.nominal.gravity(np.repeat(q_d, q.shape[1], axis=1))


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
