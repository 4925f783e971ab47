"""The adaptive (Slotine–Li) controller: its model terms, its targets, its estimate's guards."""

import json

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_states

from rrp_arm.app.cli import main
from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.arm.model import unit_payload, with_payload
from rrp_arm.control import make_controller
from rrp_arm.exceptions import ParameterError, ShapeError
from rrp_arm.study.batch import Spec, run_batch
from rrp_arm.study.config import RunConfig, from_dict
from rrp_arm.study.scenarios import prepare, run_scenario
from rrp_arm.study.sweep import grid


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def heavy(setup):
    return run_scenario(setup, "heavy-payload", "adaptive")


def _columns(states):
    q, qd, qdd, _ = (np.array(x).T for x in zip(*states, strict=True))
    return q, qd, qdd


def test_passivity_terms_are_the_closed_form_with_christoffel_C(arm, params):
    q, v, a = _columns(random_states(7, 6))
    v_ref = np.random.default_rng(8).uniform(-2.0, 2.0, q.shape)
    got = ParallelDynamics(arm).passivity_terms(q, v, v_ref, a)
    want = np.column_stack([
        cf.mass_matrix(params, q[:, k]) @ a[:, k]
        + cf.coriolis_matrix(params, q[:, k], v[:, k]) @ v_ref[:, k]
        + cf.gravity_vector(params, q[:, k])
        for k in range(q.shape[1])
    ])  # fmt: skip
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_the_payload_regressor_is_linear_and_the_tip_jacobians(arm, params):
    q, v, a = _columns(random_states(9, 5))
    v_ref = np.random.default_rng(10).uniform(-2.0, 2.0, q.shape)
    unit = unit_payload(arm)
    y_M = ParallelDynamics(unit).passivity_terms(q, v, v_ref, a)
    free = ParallelDynamics(with_payload(arm, 0.0)).passivity_terms(q, v, v_ref, a)
    full = ParallelDynamics(arm).passivity_terms(q, v, v_ref, a)
    np.testing.assert_allclose(free + params.M * y_M, full, rtol=1e-12, atol=1e-12)
    # A point mass: y_M = Jᵀ (J a + J̇(q, v) v_ref + g e_z), from Pinocchio's frame Jacobians.
    model, data = unit.model, unit.model.createData()
    for k in range(q.shape[1]):
        pin.computeJointJacobiansTimeVariation(model, data, q[:, k], v[:, k])
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, arm.ee_frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        Jd = pin.getFrameJacobianTimeVariation(
            model, data, arm.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
        )[:3]
        expected = J.T @ (J @ a[:, k] + Jd @ v_ref[:, k] + np.array([0.0, 0.0, params.g]))
        np.testing.assert_allclose(y_M[:, k], expected, rtol=1e-12, atol=1e-12)


def test_heavy_payload_is_learnt_and_tracked(heavy):
    # Targets of the issue: final error ratio <= 1e-5, M_hat(T) within 1 % of 0.6 kg.
    assert heavy.status == "tracked"
    assert heavy.ee_error_ratio[-1] <= 1e-5
    M_hat = heavy.simulation.estimates["M_hat"]
    assert M_hat[0] == 0.5  # it starts from the nominal model
    assert abs(M_hat[-1] - 0.6) <= 0.01 * 0.6
    assert heavy.to_document()["M_hat_final"] == M_hat[-1]


def test_it_beats_computed_torque_on_every_payload_of_the_sweep(setup):
    M = grid(0.3, 0.8, 51)
    batch = run_batch(setup, [Spec("adaptive", 0.0, float(m)) for m in M], threads=2)
    assert batch.final_error.max() <= 1e-5
    np.testing.assert_allclose(batch.final_estimates["M_hat"], M, rtol=1e-3)


def test_without_adaptation_it_keeps_the_nominal_payload(setup):
    frozen = run_batch(setup, [Spec("adaptive", 0.0, 0.6, gamma=0.0)])
    assert frozen.final_estimates["M_hat"][0] == 0.5
    assert frozen.final_error[0] > 1e-4  # the model error shows, as for computed torque


def test_the_estimate_never_goes_negative(setup):
    # Far past the hold's margin the update overshoots: the projection stops it at 0.
    (sim,) = run_batch(setup, [Spec("adaptive", 0.0, 0.6, gamma=2e3)], trajectories=True).runs
    M_hat = sim.estimates["M_hat"]
    assert M_hat.min() == 0.0 and np.all(M_hat >= 0.0)


def test_the_estimates_are_sized_by_reset(setup):
    ctl = make_controller("adaptive", ParallelDynamics(setup.arm), setup.plan)
    q = np.tile(setup.samples.q[0][:, None], (1, 3))
    with pytest.raises(ShapeError, match="reset"):
        ctl.efforts(0.0, q, np.zeros_like(q), setup.plan.reference(0.0))
    ctl.reset(3)
    assert ctl.efforts(0.0, q, np.zeros_like(q), setup.plan.reference(0.0)).shape == (3, 3)
    with pytest.raises(ParameterError, match="do not go back"):
        ctl.efforts(-1.0, q, np.zeros_like(q), setup.plan.reference(-1.0))


def test_continuous_feedback_is_refused(setup):
    config = setup.config.with_changes(control={"continuous": True})
    with pytest.raises(
        ParameterError,
        match=r"\[control\] continuous='true': expected false for controller .adaptive.",
    ):
        run_scenario(prepare(config), "nominal", "adaptive")


def test_run_writes_the_estimate(tmp_path, capsys, heavy):
    out = tmp_path / "out"
    argv = ["run", "heavy-payload", "--controller", "adaptive", "--tables-only", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    rows = (out / "heavy-payload" / "adaptive" / "efforts.csv").read_text().splitlines()
    assert rows[0] == "t,tau1,tau2,tau3,M_hat"
    assert [float(r.split(",")[-1]) for r in rows[1:]] == list(heavy.simulation.estimates["M_hat"])
    record = json.loads((out / "summary.json").read_text())["scenarios"]["heavy-payload"]
    assert record["controllers"]["adaptive"]["M_hat_final"] == pytest.approx(0.6, rel=0.01)


def test_the_report_finds_the_gain_margin(report_dir):
    sweep = json.loads((report_dir / "sweep" / "summary.json").read_text())
    margin = sweep["gamma"]
    # The default gain meets the targets, with room either side, and a large one does not.
    assert (
        margin["meets_targets_from"] * 3 <= margin["default"] <= margin["meets_targets_up_to"] / 30
    )
    assert margin["fails_again_at"] is not None
    assert sweep["controllers"]["adaptive"]["worst_final_ee_error_ratio_M"] <= 1e-5
    rows = (report_dir / "sweep" / "gamma_adaptive.csv").read_text().splitlines()
    assert (
        rows[0] == "gamma,final_ee_error_ratio,max_ee_error_ratio,M_hat_final,M_hat_relative_error"
    )
    assert len(rows) == 1 + 21


def test_all_leaves_adaptive_out_of_a_continuous_run_with_a_warning(tmp_path, capsys):
    # A 0.2 s plan: what is asserted is which controllers run, not how they track.
    (tmp_path / "c.toml").write_text("[control]\ncontinuous = true\n[plan]\nT = 0.2\n")
    out = tmp_path / "out"
    argv = ["run", "nominal", "--controller", "all", "--config", str(tmp_path / "c.toml"),
            "--tables-only", "--out", str(out)]  # fmt: skip
    with pytest.warns(UserWarning, match=r"^\[control\] continuous = true: adaptive left out"):
        assert main(argv) == 0  # the command line prints it as one "rrp-arm: warning:" line
    capsys.readouterr()
    assert sorted(p.name for p in (out / "nominal").iterdir()) == [
        "computed-torque", "open-loop", "pd",
    ]  # fmt: skip


def test_a_sweep_column_that_blows_up_keeps_the_estimate_it_stopped_with():
    # A frozen column's controller goes on updating from the frozen state: the sweep reports
    # the estimate of the last sample before the freeze, as the run alone ends its history.
    limitless = {"sim": {"saturate": False, "stops": False}}  # nothing holds it: it can blow up
    setup = prepare(from_dict({"plan": {"T": 0.2}, "control": {"gamma": 1e6}, **limitless}))
    alone = run_scenario(setup, "heavy-payload", "adaptive")
    assert alone.status.startswith("blow-up")
    batch = run_batch(setup, [Spec("adaptive", 0.0, 0.6), Spec("pd", 0.0, 0.6)])
    assert np.isfinite(batch.blowup_time[0])
    assert batch.final_estimates["M_hat"][0] == alone.simulation.estimates["M_hat"][-1]
    assert np.isnan(batch.final_estimates["M_hat"][1])  # PD estimates nothing
