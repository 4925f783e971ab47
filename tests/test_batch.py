"""The fixed-step engine on batches: against single runs and solve_ivp, blow-ups, the sweeps."""

import json
import warnings

import numpy as np
import pytest
from conftest import in_process
from scipy.integrate import solve_ivp

from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.control import Controller, make_controller
from rrp_arm.exceptions import ParameterError, PlanError, UnknownNameError
from rrp_arm.sim.fixed_step import CHUNK_STEPS, integrate
from rrp_arm.sim.linearise import linearise
from rrp_arm.sim.plant import PayloadPlant
from rrp_arm.sim.simulate import simulate
from rrp_arm.study.batch import Spec, run_batch, start_state
from rrp_arm.study.config import RunConfig, from_dict
from rrp_arm.study.scenarios import prepare, run_scenario
from rrp_arm.study.sweep import run_sweeps

CASES = {(0.0, 0.5): "nominal", (0.01, 0.5): "perturbed-start", (0.0, 0.6): "heavy-payload"}
SMALL_SWEEP = {"dz_count": 3, "M_count": 3, "map_dz_count": 3, "map_M_count": 3, "gamma_count": 3}


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def free_setup():
    # Without stops: the open loop from the perturbed start runs through d3's, and the batch
    # follows the single run to RK4's accuracy (with stops, test_stops compares the engines).
    return prepare(RunConfig().with_changes(sim={"stops": False}))


@pytest.fixture(scope="module")
def batch(free_setup):
    specs = [Spec(c, dz, M) for c in ("open-loop", "pd", "computed-torque") for (dz, M) in CASES]
    return run_batch(free_setup, specs, threads=2)


@pytest.mark.parametrize("k", range(9))
def test_batch_matches_the_single_runs(free_setup, batch, k):
    spec = batch.specs[k]
    reference = run_scenario(free_setup, CASES[(spec.dz, spec.M)], spec.controller)
    de = np.abs(batch.ee_error_ratio[:, k] - reference.ee_error_ratio).max()
    if spec.controller == "open-loop":
        # The single open-loop run is DOP853; RK4's O(h⁴) error, amplified by the unstable open
        # loop, reaches ~1e-7 by t = 2 s.
        assert de < 2e-7
    else:
        # Sampled feedback: the same engine at n = 1 and the same motion to the bit
        # (test_forest); the tip is the closed form's here, Pinocchio's kinematics there.
        assert de < 1e-15


def zoh_reference(setup, controller, q0, qd0, t, period):
    """Sampled feedback the way the first release integrated it: solve_ivp between instants."""
    model = setup.arm.model
    data = model.createData()
    x = np.r_[q0, qd0]
    out = [x.copy()]
    for a, b in zip(t[:-1], t[1:], strict=True):
        tau = controller.efforts(a, x[:3, None], x[3:, None], setup.plan.reference(a))[:, 0]

        def rhs(_, s, tau=tau):
            import pinocchio as pin

            return np.r_[s[3:], pin.aba(model, data, s[:3], s[3:], tau)]

        x = solve_ivp(rhs, (a, b), x, method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        out.append(x.copy())
    return np.array(out)


@pytest.mark.parametrize("name", ["computed-torque", "pd"])
def test_sampled_runs_match_the_previous_integrator(setup, name):
    t = setup.samples.t[:501]  # 0.5 s: the transient of the perturbed start
    spec = Spec(name, 0.01, 0.5)
    q0, qd0 = start_state(setup, spec)
    ctl = make_controller(name, ParallelDynamics(setup.arm), setup.plan)
    reference = zoh_reference(setup, ctl, q0, qd0, t, 1e-3)
    (sim,) = run_batch(setup, [spec], trajectories=True).runs
    np.testing.assert_allclose(sim.q[:501], reference[:, :3], rtol=0, atol=1e-11)
    np.testing.assert_allclose(sim.qd[:501], reference[:, 3:], rtol=0, atol=1e-9)


def test_blow_up_is_frozen_and_reported():
    # ω_n T = 3 at 1 kHz: the sampled computed torque is unstable (the hold needs ω_n T < 2)
    # and blows up within milliseconds; the open-loop column beside it must not be disturbed.
    setup = prepare(
        from_dict({"control": {"omega_n": 3000.0}, "sim": {"saturate": False}})
    )  # unlimited motors
    result = run_batch(setup, [Spec("computed-torque", 0.01, 0.5), Spec("open-loop", 0.0, 0.5)])
    assert 0 < result.blowup_time[0] < 0.05
    assert np.isnan(result.blowup_time[1])
    assert np.all(np.isfinite(result.ee_error_ratio))
    assert result.final_error[1] < 1e-6
    # From the freeze on, the column holds the error of its last sample (errors are computed
    # in chunks of samples; the freeze falls inside the first one).
    last = int(np.searchsorted(result.t, result.blowup_time[0])) - 1
    assert 0 < last < 50
    held = result.ee_error_ratio[last:, 0]
    assert np.all(held == held[0]) and held[0] != result.ee_error_ratio[last - 1, 0]
    # The column beside it gets the same bits as alone.
    alone = run_batch(setup, [Spec("open-loop", 0.0, 0.5)])
    assert np.array_equal(alone.ee_error_ratio[:, 0], result.ee_error_ratio[:, 1])


def test_huge_finite_positions_run_without_a_warning(setup):
    # q of 1e308 is finite: the step's checks must not overflow with a warning, and the run go
    # on from where it is.
    ctl = make_controller("open-loop", ParallelDynamics(setup.arm), setup.plan)
    q0 = setup.samples.q[0][:, None] + np.array([[1e308], [1e308], [0.0]])
    t = setup.samples.t[:11]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = integrate(
            PayloadPlant(setup.arm, [0.5]),
            [(ctl, np.array([0]))],
            setup.plan,
            q0,
            np.zeros((3, 1)),
            t,
            1e-3,
            lambda k, q, *_: None,
        )
    assert np.isnan(result.blowup_time[0])


def test_each_column_leaves_its_limits_when_it_would_alone(setup):
    # Open loops leave the joint limits at times that depend on the payload; once one is out,
    # the others must still be watched.
    specs = [Spec("open-loop", 0.0, M) for M in (0.3, 0.45, 0.8)] + [Spec("pd", 0.0, 0.5)]
    together = run_batch(setup, specs, threads=1)
    alone = [run_batch(setup, [s], threads=1).limit_violation_time[0] for s in specs]
    assert np.all(np.isfinite(alone[:3])) and len(set(alone[:3])) == 3 and np.isnan(alone[3])
    np.testing.assert_array_equal(together.limit_violation_time, alone)


class _Recorder(Controller):
    """Zero efforts, a function of time only; records the times and references it is given."""

    name = "toy-recorder"
    feedback = False

    def __init__(self, *args):
        super().__init__(*args)
        self.asked = []

    def efforts(self, t, q, qd, ref):
        self.asked.append((t, ref))
        return np.zeros_like(q)


def test_feed_forward_is_asked_once_per_stage_time_with_the_plan_there(setup):
    # RK4 evaluates at t_j, t_j + h/2 (twice) and t_j + h, which is t_(j+1) to the bit: a
    # controller without feedback is asked each distinct time once, and handed the plan's
    # state there, across the integrator's chunks of steps.
    recorder = _Recorder(ParallelDynamics(setup.arm), setup.plan, setup.config.control.gains)
    t = setup.samples.t[: CHUNK_STEPS + 301]  # two chunks
    open_loop = make_controller("open-loop", recorder.nominal, setup.plan)
    plant = PayloadPlant(setup.arm, [0.5, 0.5])
    q0, qd0 = np.repeat(setup.samples.q[0][:, None], 2, axis=1), np.zeros((3, 2))
    controllers = [(recorder, np.array([0])), (open_loop, np.array([1]))]
    integrate(plant, controllers, setup.plan, q0, qd0, t, 1e-3)
    steps = len(t) - 1
    times = [time for time, _ in recorder.asked]
    # Each stage time once (the first of a chunk is the last of the one before, asked again).
    distinct = np.arange(2 * steps + 1) * 0.5e-3
    assert len(times) == len(distinct) + 1 and len(set(times)) == len(distinct)
    np.testing.assert_allclose(sorted(set(times)), distinct, rtol=0, atol=1e-15)
    for time, ref in recorder.asked[::97]:
        np.testing.assert_array_equal(ref, setup.plan.reference(time))


def test_bad_specs(setup):
    with pytest.raises(UnknownNameError, match="unknown controller 'pid'"):
        run_batch(setup, [Spec("pid", 0.0, 0.5)])
    with pytest.raises(PlanError, match="the start of dz = 0.5 m"):
        run_batch(setup, [Spec("open-loop", 0.5, 0.5)])
    with pytest.raises(ParameterError, match="threads"):
        run_batch(setup, [Spec("open-loop", 0.0, 0.5)], threads=0)


def test_state_transition_matrix_matches_finite_differences(setup):
    lin = linearise(setup.arm, setup.plan, setup.samples)
    ol = make_controller("open-loop", ParallelDynamics(setup.arm), setup.plan)

    def ff(t, q, qd):
        return ol.efforts(t, q[:, None], qd[:, None], setup.plan.reference(t))[:, 0]

    q0 = setup.samples.q[0]
    t = setup.samples.t[:501]  # to 0.5 s, where the growth (×280) keeps differences linear
    eps = 1e-6
    columns = []
    for i in range(6):
        e = np.zeros(6)
        e[i] = eps
        plus = simulate(setup.arm, ff, q0 + e[:3], e[3:], t, rtol=1e-12, atol=1e-14)
        minus = simulate(setup.arm, ff, q0 - e[:3], -e[3:], t, rtol=1e-12, atol=1e-14)
        diff = np.r_[plus.q[-1], plus.qd[-1]] - np.r_[minus.q[-1], minus.qd[-1]]
        columns.append(diff / (2 * eps))
    fd = np.array(columns).T
    np.testing.assert_allclose(lin.phi[500], fd, rtol=0, atol=1e-8 * np.abs(fd).max())


def test_linear_prediction_holds_early_and_fails_late(setup):
    lin = linearise(setup.arm, setup.plan, setup.samples)
    result = run_batch(setup, [Spec("open-loop", 0.001, 0.5), Spec("open-loop", 0.02, 0.5)])
    for k, dz in enumerate((0.001, 0.02)):
        predicted = lin.predicted_error_ratio(dz, setup.plan.length)
        early = slice(1, 201)  # the first 0.2 s
        np.testing.assert_allclose(result.ee_error_ratio[early, k], predicted[early], rtol=0.05)
        assert predicted[-1] > 10 * result.ee_error_ratio[-1, k]  # nonlinearity took over
    assert lin.sigma_max > 1e4
    np.testing.assert_allclose(np.linalg.norm(lin.direction), 1.0, rtol=1e-12)


def test_sweeps_are_the_same_on_one_or_several_processes():
    # A 0.5 s plan: the bits must agree whatever the motion's length.
    grids = {"dz_count": 4, "M_count": 5, "map_dz_count": 2, "map_M_count": 3, "gamma_count": 3}
    setup = prepare(from_dict({"plan": {"T": 0.5}, "sweep": grids}))
    one, three = run_sweeps(setup, threads=1), run_sweeps(setup, threads=3)
    assert three.threads == 3
    assert one.gamma is not None and three.gamma is not None
    np.testing.assert_array_equal(
        one.gamma.final_estimates["M_hat"], three.gamma.final_estimates["M_hat"]
    )
    for key in ("dz", "M", "map", "gamma"):
        a, b = getattr(one, key), getattr(three, key)
        assert a.specs == b.specs
        np.testing.assert_array_equal(a.ee_error_ratio, b.ee_error_ratio)
        np.testing.assert_array_equal(a.limit_violation_time, b.limit_violation_time)


def test_sweep_grids_come_from_the_configuration():
    config = from_dict({"sweep": SMALL_SWEEP | {"controllers": ["open-loop", "computed-torque"]}})
    sweeps = run_sweeps(prepare(config), threads=1)
    doc = sweeps.to_document()
    assert doc["simulations"] == {"dz": 6, "M": 6, "map": 18, "gamma": 0}  # no adaptive
    assert [s.dz for s in sweeps.dz.specs[:3]] == [-0.02, 0.0, 0.02]
    assert [s.M for s in sweeps.M.specs[:3]] == [0.3, 0.55, 0.8]
    assert list(doc["controllers"]) == ["open-loop", "computed-torque"]
    assert doc["controllers"]["computed-torque"]["worst_final_ee_error_ratio_M"] < 3e-3
    assert doc["controllers"]["open-loop"]["worst_final_ee_error_ratio_dz"] > 1.0
    assert set(sweeps.tables()) == {
        "dz_open-loop.csv",
        "M_open-loop.csv",
        "dz_computed-torque.csv",
        "M_computed-torque.csv",
        "map_open-loop.csv",
        "map_computed-torque.csv",
        "linearisation.csv",
    }


def test_sweep_command_writes_tables_and_summary(tmp_path, capsys):
    # Tables only: the report's test reads the sweep figures that its sweeps draw.
    (tmp_path / "small.toml").write_text(
        "[sweep]\n" + "".join(f"{k} = {v}\n" for k, v in SMALL_SWEEP.items())
    )
    out = tmp_path / "sweep"
    argv = ["sweep", "--out", str(out), "--config", str(tmp_path / "small.toml"), "--tables-only"]
    code, _, err = in_process(capsys, argv)
    assert code == 0, err
    assert err == ""  # no progress bar when stderr is not a terminal
    summary = json.loads((out / "summary.json").read_text())
    assert summary["simulations"] == {"dz": 12, "M": 12, "map": 18, "gamma": 3}
    names = {p.name for p in out.iterdir()}
    for controller in ("open-loop", "pd", "computed-torque", "adaptive"):
        assert {f"dz_{controller}.csv", f"M_{controller}.csv"} <= names
    assert "gamma_adaptive.csv" in names
    assert {"map_open-loop.csv", "map_computed-torque.csv", "linearisation.csv"} <= names
    assert not any(name.endswith((".png", ".svg")) for name in names)
    rows = (out / "dz_computed-torque.csv").read_text().splitlines()
    assert rows[0] == "dz,final_ee_error_ratio,max_ee_error_ratio,limit_violation_time"
    assert len(rows) == 4
    final = np.array([float(r.split(",")[1]) for r in rows[1:]])
    assert final.max() < 1e-3  # computed torque recovers from every start offset
    open_loop = np.loadtxt(out / "map_open-loop.csv", delimiter=",", skiprows=1)
    assert open_loop.shape == (9, 4) and open_loop[:, 2].max() > 1.0


def _same_run(together, alone) -> None:
    a, b = together.simulation, alone.simulation
    for name in ("t", "q", "qd", "tau"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.estimates.keys() == b.estimates.keys()
    for name, history in a.estimates.items():
        np.testing.assert_array_equal(history, b.estimates[name])
    assert (a.stop_reason, a.nfev, a.limit_violation_time, a.limit_violation) == (
        b.stop_reason,
        b.nfev,
        b.limit_violation_time,
        b.limit_violation,
    )
    assert together.status == alone.status


@pytest.mark.parametrize(
    "changes",
    [
        {"plan": {"T": 0.5}},
        {"plan": {"T": 0.5}, "control": {"omega_n": 3000.0}, "sim": {"saturate": False}},
    ],
    ids=["tracking", "blowing-up"],
)
def test_scenarios_run_together_move_as_each_alone(changes):
    # run_study integrates its sampled runs in one batch: each must be the run alone, to the
    # bit, including where and after how many evaluations it stopped (ω_n T = 3 blows up).
    from rrp_arm.study.scenarios import run_scenarios

    setup = prepare(from_dict(changes))
    controllers = ("pd", "open-loop", "computed-torque", "adaptive")
    pairs = [(name, c) for name in ("perturbed-start", "heavy-payload") for c in controllers]
    together = run_scenarios(setup, pairs)
    assert [(r.name, r.controller) for r in together] == pairs
    for (name, controller), result in zip(pairs, together, strict=True):
        _same_run(result, run_scenario(setup, name, controller))
    if "control" in changes:
        assert all(r.status.startswith("blow-up") for r in together if r.controller == "pd")


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"offset": np.nan}, "expected finite values in offset"),
        ({"offset": (0.1, 0.2)}, r"expected offset of shape \(3,\), got \(2,\)"),
        ({"M": -1.0}, r"invalid parameter M=-1.0: expected a payload mass in \[0, 1e\+06\]"),
        ({"M": np.inf}, "invalid parameter M=inf"),
        ({"gamma": np.nan}, "invalid parameter gamma=nan: expected an adaptation gain >= 0"),
    ],
)
def test_a_spec_is_checked_where_it_is_made(changes, message):
    from rrp_arm.exceptions import RRPArmError

    with pytest.raises(RRPArmError, match=message):
        Spec(**({"controller": "pd", "offset": 0.0, "M": 0.5} | changes))
