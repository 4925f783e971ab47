"""Copies of the arm side by side in one model: the same accelerations as one model per payload."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rrp_arm.arm.forest import WIDTH, PayloadForest, layout
from rrp_arm.arm.model import with_payload
from rrp_arm.exceptions import ParameterError


def per_payload_aba(arm, payloads, q, v, tau) -> np.ndarray:
    columns = []
    for i, M in enumerate(payloads):
        model = with_payload(arm, float(M)).model
        columns.append(pin.aba(model, model.createData(), q[:, i], v[:, i], tau[:, i]))
    return np.array(columns).T


@pytest.mark.parametrize(
    "payloads",
    [
        [0.5],  # one column: the serial algorithm
        [0.5] * 7,  # one payload
        [0.3, 0.4, 0.5] * 9,  # a few payloads, many columns each
        list(np.linspace(0.3, 0.8, 51)) * 3,  # the payload sweep: more rows than one forest
        [0.0, 1e-9, 2.0, 50.0],  # no payload, a tiny and a heavy one
        [0.5] * 20 + [0.3, 0.6] * 3 + [0.7] * 16,  # two payloads with models of their own
    ],
    ids=["single", "one-payload", "three-payloads", "payload-sweep", "extremes", "own-models"],
)
@pytest.mark.parametrize("threads", [1, 2])
def test_forest_equals_one_model_per_payload(arm, payloads, threads):
    rng = np.random.default_rng(7)
    n = len(payloads)
    q = rng.uniform([-3, -1.5, 0.0], [3, 1.5, 0.5], (n, 3)).T
    v, tau = rng.uniform(-2, 2, (3, n)), rng.uniform(-20, 20, (3, n))
    expected = per_payload_aba(arm, payloads, q, v, tau)
    got = PayloadForest(arm, payloads, threads).aba(q, v, tau)
    np.testing.assert_allclose(got, expected, rtol=1e-11, atol=1e-11 * np.abs(expected).max())


def test_layout_places_every_column_once_with_its_payload():
    rng = np.random.default_rng(3)
    payloads = rng.choice([0.3, 0.5, 0.7, 0.9], 101)
    grid = layout(payloads, threads=2)
    cells = grid.cell[grid.cell >= 0]
    assert sorted(cells.tolist()) == list(range(101))
    rows = np.nonzero(grid.cell >= 0)[0]
    np.testing.assert_array_equal(grid.payloads[rows], payloads[grid.cell[grid.cell >= 0]])
    assert grid.forests == -(-grid.rows // WIDTH)
    assert (grid.cell < 0).sum() < 0.25 * grid.cell.size  # few empty cells


@pytest.mark.parametrize("payloads", [1, 7, 8, 9, 26, 64])
def test_forests_share_the_rows_evenly_and_compute_no_spare_arm(payloads):
    grid = layout(np.repeat(np.linspace(0.1, 1.0, payloads), 3), threads=1)
    rows = grid.rows
    widths = [len(r) for r in grid.forest_rows()]
    assert sum(widths) == rows and len(widths) == grid.forests
    assert max(widths) <= WIDTH and max(widths) - min(widths) <= 1
    assert np.array_equal(np.concatenate(grid.forest_rows()), np.arange(rows))


def test_a_batch_whose_pools_would_not_fit_is_refused(arm, monkeypatch):
    monkeypatch.setattr("rrp_arm.arm.forest.MAX_POOL_BYTES", 10_000_000)
    with pytest.raises(
        ParameterError, match=r"payloads='200 distinct': expected a batch whose model pools fit"
    ):
        PayloadForest(arm, np.linspace(0.1, 1.0, 200), threads=2)


def test_a_column_gets_the_same_bits_alone_or_in_any_batch(arm):
    # What lets a scenario run alone, with other controllers, or as a sweep column give the
    # same motion to the bit: every batch shape computes each arm by the same operations.
    rng = np.random.default_rng(11)
    payloads = rng.permutation(np.r_[rng.choice([0.3, 0.6], 20), [0.5] * 20])  # 0.5: own model
    q = rng.uniform([-3, -1.5, 0.0], [3, 1.5, 0.5], (40, 3)).T
    v, tau = rng.uniform(-2, 2, (3, 40)), rng.uniform(-20, 20, (3, 40))
    alone = np.column_stack([
        PayloadForest(arm, [M]).aba(q[:, [k]], v[:, [k]], tau[:, [k]])[:, 0]
        for k, M in enumerate(payloads)
    ])  # fmt: skip
    np.testing.assert_array_equal(PayloadForest(arm, payloads, 2).aba(q, v, tau), alone)
    same = payloads == 0.5  # one payload: the batch skips the forest's packing
    got = PayloadForest(arm, payloads[same], 2).aba(q[:, same], v[:, same], tau[:, same])
    np.testing.assert_array_equal(got, alone[:, same])
