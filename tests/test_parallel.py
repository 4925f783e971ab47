"""Batched dynamics: one model per payload, the same bits in any batch, checked arguments."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rrp_arm.arm.dynamics import ParallelDynamics
from rrp_arm.arm.model import with_payload
from rrp_arm.exceptions import NonFiniteError, ParameterError, ShapeError
from rrp_arm.sim.plant import PayloadPlant


def per_payload_aba(arm, payloads, q, v, tau) -> np.ndarray:
    columns = []
    for i, M in enumerate(payloads):
        model = with_payload(arm, float(M)).model
        columns.append(pin.aba(model, model.createData(), q[:, i], v[:, i], tau[:, i]))
    return np.array(columns).T


def random_batch(seed: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.uniform([-3, -1.5, 0.0], [3, 1.5, 0.5], (n, 3)).T
    return q, rng.uniform(-2, 2, (3, n)), rng.uniform(-20, 20, (3, n))


@pytest.mark.parametrize(
    "payloads",
    [
        [0.5],  # one column: the serial algorithm
        [0.5] * 7,  # one payload
        [0.3, 0.4, 0.5] * 9,  # a few payloads, many columns each
        list(np.linspace(0.3, 0.8, 51)) * 3,  # the payload sweep
        [0.0, 1e-9, 2.0, 50.0],  # no payload, a tiny and a heavy one
    ],
    ids=["single", "one-payload", "three-payloads", "payload-sweep", "extremes"],
)
@pytest.mark.parametrize("threads", [1, 2])
def test_plant_equals_one_model_per_payload(arm, payloads, threads):
    q, v, tau = random_batch(7, len(payloads))
    expected = per_payload_aba(arm, payloads, q, v, tau)
    got = PayloadPlant(arm, payloads, threads).aba(q, v, tau)
    np.testing.assert_allclose(got, expected, rtol=1e-11, atol=1e-11 * np.abs(expected).max())


def test_a_column_gets_the_same_bits_alone_or_in_any_batch(arm):
    # What lets a scenario run alone, with other controllers, or as a sweep column give the
    # same motion to the bit: each column is computed by its payload's model alone.
    rng = np.random.default_rng(11)
    payloads = rng.permutation(np.r_[rng.choice([0.3, 0.6], 20), [0.5] * 20])
    q, v, tau = random_batch(11, 40)
    alone = np.column_stack(
        [
            PayloadPlant(arm, [M]).aba(q[:, [k]], v[:, [k]], tau[:, [k]])[:, 0]
            for k, M in enumerate(payloads)
        ]
    )
    np.testing.assert_array_equal(PayloadPlant(arm, payloads, 2).aba(q, v, tau), alone)


def test_a_mask_computes_its_columns_as_the_whole_batch_does_whatever_came_before(arm):
    # Masks are the held joints' columns: each one's selection is kept, the last 64 of them.
    rng = np.random.default_rng(5)
    payloads = rng.choice([0.3, 0.5, 0.6], 30)
    q, v, tau = random_batch(5, 30)
    plant = PayloadPlant(arm, payloads)
    whole = plant.aba(q, v, tau), plant.rnea(q, v, tau)
    for columns in [rng.random(30) < 0.3 for _ in range(80)] * 2:
        np.testing.assert_array_equal(
            plant.aba(q, v, tau, columns)[:, columns], whole[0][:, columns]
        )
        np.testing.assert_array_equal(
            plant.rnea(q, v, tau, columns)[:, columns], whole[1][:, columns]
        )
    # A mask is known by its values, not its bytes: two with the same bytes are two masks.
    one = np.zeros(60, dtype=bool)
    one[1] = True
    plant.aba(q, v, tau, one)
    other = one.view(np.int16)  # the same 60 bytes: 256 in entry 0, a mask of column 0
    assert other.shape == (30,) and other[0] and not other[1:].any()
    np.testing.assert_array_equal(plant.aba(q, v, tau, other)[:, 0], whole[0][:, 0])


@pytest.mark.parametrize(
    ("args", "error", "message"),
    [
        ((np.zeros(3), np.zeros(3), np.zeros(3)), ShapeError, r"expected q of shape \(3, 1\)"),
        ((np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3))), ShapeError, "shape \\(3, 3\\)"),
        ((np.zeros((3, 2)), np.zeros((3, 1)), np.zeros((3, 2))), ShapeError, "expected v of"),
        ((np.zeros((3, 2)), np.zeros((3, 2)), [["a"] * 2] * 3), ShapeError, "non-numeric"),
        ((np.full((3, 1), np.nan), np.zeros((3, 1)), np.zeros((3, 1))), NonFiniteError, "in q"),
        ((np.zeros((3, 1)), np.zeros((3, 1)), np.full((3, 1), np.inf)), NonFiniteError, "tau"),
    ],
    ids=["vector", "rows-first", "columns-differ", "strings", "nan", "overflow"],
)
def test_public_api_lets_no_foreign_error_or_nan_through(arm, args, error, message):
    with pytest.raises(error, match=message):
        ParallelDynamics(arm).aba(*args)


def test_threads_are_bounded(arm):
    with pytest.raises(ParameterError, match=r"threads=1000000000: expected an integer in \[1"):
        ParallelDynamics(arm, threads=10**9)
    with pytest.raises(ParameterError, match="threads"):
        ParallelDynamics(arm, threads=0)


def test_a_model_argument_of_another_type_is_refused_in_the_packages_words():
    from rrp_arm.arm.model import load_arm
    from rrp_arm.verify.identities import check_identities

    with pytest.raises(ParameterError, match="urdf=5: expected a path to a URDF file"):
        load_arm(5)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="model='x': expected a pinocchio.Model"):
        check_identities("x")  # type: ignore[arg-type]
