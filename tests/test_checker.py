import json
import math

import numpy as np
import pytest

from rrp_arm.arm.model import render_urdf
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import ParameterError
from rrp_arm.verify.checker import CHECK_NAMES, run_check, sample_states


@pytest.fixture(scope="module")
def report():
    return run_check(samples=200, seed=0)


def test_every_check_passes_at_machine_precision(report):
    assert report.passed
    for check in (*report.checks, *report.skew):
        assert check.max_rel <= 1e-12, check
        assert check.tol == 1e-10


def test_json_has_exactly_the_documented_shape(report):
    doc = json.loads(json.dumps(report.to_document(), allow_nan=False))
    assert list(doc) == ["samples", "seed", "edge_states", "source", "checks", "skew", "passed"]
    assert (doc["samples"], doc["seed"], doc["edge_states"], doc["passed"]) == (200, 0, 12, True)
    assert list(doc["checks"]) == list(CHECK_NAMES) == ["H", "C_qd", "G", "tau", "qdd", "J"]
    # passed covers the skew-symmetry rows too, so the document carries them.
    assert list(doc["skew"]) == ["skew_cf", "skew_pin"]
    for entry in (*doc["checks"].values(), *doc["skew"].values()):
        assert list(entry) == ["max_abs", "max_rel", "tol", "passed"]


def test_table_lists_every_quantity(report):
    table = report.format_table()
    for label in ("H(q)", "C(q,qd) qd", "G(q)", "tau (RNEA, F_e)", "qdd (ABA, F_e)", "J_L (world)"):
        assert label in table
    assert "200 random states (seed 0) + 12 edge states" in table
    assert table.endswith("all checks passed")


def test_states_are_inside_the_limits_and_include_the_edges():
    states = sample_states(50, seed=3)
    assert states.q.shape == (62, 3)
    assert np.all(states.q >= Q_LOWER) and np.all(states.q <= Q_UPPER)
    edges = states.q[50:]
    assert set(edges[:, 1]) == {-math.pi / 2, 0.0, math.pi / 2}
    assert set(edges[:, 2]) == {0.0, 0.5}
    assert np.count_nonzero(np.all(states.qd[50:] == 0, axis=1)) == 6


def test_seed_makes_it_reproducible():
    a = sample_states(10, seed=5)
    b = sample_states(10, seed=5)
    c = sample_states(10, seed=6)
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, c.q)


def test_a_urdf_of_another_arm_fails_the_check(tmp_path):
    # Pinocchio loads a URDF with a 0.6 kg payload; the closed form keeps 0.5 kg.
    path = tmp_path / "heavier.urdf"
    path.write_text(render_urdf(ArmParameters(M=0.6)))
    report = run_check(urdf=path, samples=20, seed=0)
    assert not report.passed
    failed = {c.name for c in report.checks if not c.passed}
    assert {"H", "G", "tau", "qdd"} <= failed
    assert "J" not in failed  # the kinematics are the same
    assert report.format_table().endswith("SOME CHECKS FAILED")


def test_other_parameters_render_a_urdf_that_agrees():
    p = ArmParameters(l1=0.7, l2=0.3, l=0.9, l4=0.25, d=0.03, rho=2700.0, M=0.0, g=3.7)
    assert run_check(params=p, samples=50, seed=1).passed


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"samples": 0}, "invalid parameter samples=0: expected an integer >= 1"),
        ({"seed": -1}, "invalid parameter seed=-1: expected an integer >= 0"),
        ({"rtol": 0.0}, "invalid parameter rtol=0.0: expected a tolerance in (0, 1)"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(ParameterError) as info:
        run_check(**kwargs)
    assert str(info.value) == message


def test_an_arm_model_in_place_of_its_parameters_is_refused(arm):
    with pytest.raises(ParameterError, match=r"params='ArmModel': expected ArmParameters"):
        run_check(arm)
