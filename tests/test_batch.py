"""The batched RK4 integrator against per-simulation solve_ivp runs, and the sweeps around it."""

import dataclasses
import json

import numpy as np
import pytest

from rrp_arm.exceptions import ParameterError, UnknownNameError
from rrp_arm.motion.feedforward import FeedForward
from rrp_arm.motion.plan import PlanError
from rrp_arm.sim.batch import BatchSimulator, Spec
from rrp_arm.sim.linearise import linearise
from rrp_arm.sim.simulate import simulate
from rrp_arm.study.config import ControlConfig, RunConfig
from rrp_arm.study.scenarios import prepare, run_scenario

CASES = {(0.0, 0.5): "nominal", (0.01, 0.5): "perturbed-start", (0.0, 0.6): "heavy-payload"}


@pytest.fixture(scope="module")
def setup():
    return prepare(RunConfig())


@pytest.fixture(scope="module")
def batch(setup):
    specs = [Spec(c, dz, M) for c in ("open-loop", "pd", "computed-torque") for (dz, M) in CASES]
    return BatchSimulator(setup).run(specs, keep_states=True)


@pytest.mark.parametrize("k", range(9))
def test_batch_matches_solve_ivp(setup, batch, k):
    spec = batch.specs[k]
    reference = run_scenario(setup, CASES[(spec.dz, spec.M)], spec.controller)
    dq = np.abs(batch.q[:, k] - reference.simulation.q).max()
    de = np.abs(batch.ee_error_ratio[:, k] - reference.ee_error_ratio).max()
    if spec.controller == "open-loop":
        # RK4's O(h⁴) error, amplified by the unstable open loop: ~1e-7 rad by t = 2 s.
        assert dq < 2e-7 and de < 2e-7
    else:
        # Feedback damps it: the two integrations agree to round-off.
        assert dq < 1e-11 and de < 1e-11


def test_blow_up_is_frozen_and_reported():
    # ω_n T = 3 at 1 kHz: the sampled computed torque is unstable (the hold needs ω_n T < 2)
    # and blows up within milliseconds; the open-loop column beside it must not be disturbed.
    unstable = dataclasses.replace(RunConfig(), control=ControlConfig(omega_n=3000.0))
    setup = prepare(unstable)
    result = BatchSimulator(setup).run(
        [Spec("computed-torque", 0.01, 0.5), Spec("open-loop", 0.0, 0.5)]
    )
    assert 0 < result.blowup_time[0] < 0.05
    assert np.isnan(result.blowup_time[1])
    assert np.all(np.isfinite(result.ee_error_ratio))
    assert result.final_error[1] < 1e-6


def test_bad_specs(setup):
    sim = BatchSimulator(setup)
    with pytest.raises(UnknownNameError, match="unknown controller 'pid'"):
        sim.run([Spec("pid", 0.0, 0.5)])
    with pytest.raises(PlanError, match="the start offset dz = 0.5 m"):
        sim.run([Spec("open-loop", 0.5, 0.5)])
    with pytest.raises(ParameterError, match="num_threads"):
        BatchSimulator(setup, num_threads=0)


def test_state_transition_matrix_matches_finite_differences(setup):
    lin = linearise(setup)
    ff = FeedForward(setup.arm, setup.plan)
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
    lin = linearise(setup)
    sim = BatchSimulator(setup)
    result = sim.run([Spec("open-loop", 0.001, 0.5), Spec("open-loop", 0.02, 0.5)])
    for k, dz in enumerate((0.001, 0.02)):
        predicted = lin.predicted_error_ratio(dz, setup.plan.length)
        early = slice(1, 201)  # the first 0.2 s
        np.testing.assert_allclose(result.ee_error_ratio[early, k], predicted[early], rtol=0.05)
        assert predicted[-1] > 10 * result.ee_error_ratio[-1, k]  # nonlinearity took over
    assert lin.sigma_max > 1e4
    np.testing.assert_allclose(np.linalg.norm(lin.direction), 1.0, rtol=1e-12)


def test_sweep_command_writes_tables_figures_and_summary(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "sweep"
    result = subprocess.run(
        [sys.executable, "-m", "rrp_arm", "sweep", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # no progress bar when stderr is not a terminal
    summary = json.loads((out / "summary.json").read_text())
    assert summary["simulations"] == {"dz": 123, "M": 153, "map": 882}
    names = {p.name for p in out.iterdir()}
    for controller in ("open-loop", "pd", "computed-torque"):
        assert {f"dz_{controller}.csv", f"M_{controller}.csv"} <= names
    assert {"map_open-loop.png", "map_computed-torque.png", "linearisation.png"} <= names
    rows = (out / "dz_computed-torque.csv").read_text().splitlines()
    assert rows[0] == "dz,final_ee_error_ratio,max_ee_error_ratio,limit_violation_time"
    assert len(rows) == 42
    final = np.array([float(r.split(",")[1]) for r in rows[1:]])
    assert final.max() < 1e-3  # computed torque recovers from every start offset
    open_loop = np.loadtxt(out / "map_open-loop.csv", delimiter=",", skiprows=1)
    assert open_loop.shape == (441, 4) and open_loop[:, 2].max() > 1.0
