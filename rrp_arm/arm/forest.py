"""Forward dynamics of a batch whose columns carry different payloads, in few parallel calls.

Pinocchio's ``abaInParallel`` runs one model over many states; a payload sweep needs many
models (one per payload), and one call per payload costs its fixed overhead for a handful of
states. Here copies of the arm, each with its own payload, stand side by side in one
Pinocchio model (a *forest*: every copy hangs from the world, so ABA treats them as the
independent arms they are, at the cost of one arm per copy). A batch is packed into a grid:
a *row* is a copy of the arm with one payload, a *super-column* one state of a whole forest,
and every ``width`` rows make one forest model. One ``abaInParallel`` call per forest advances
``width × super-columns`` arms.

The grid's shape is chosen per batch (:func:`layout`): few cells left empty, enough
super-columns for every thread, few calls. The rows are dealt into forests of at most
:data:`WIDTH` arms, as even as they come (26 rows: 7, 7, 6, 6), so that no forest computes copies
nobody reads. Forests stay narrow because Pinocchio's ``Data`` grows with the cube of the degrees
of freedom (about 0.8 MB for 8 arms, 36 MB for 32).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rrp_arm._validation import as_count
from rrp_arm.arm.model import ArmModel, with_payload
from rrp_arm.exceptions import ParameterError

WIDTH = 8
"""Most arms per forest model: 24 degrees of freedom, ``Data`` of about 0.8 MB per thread."""

DATA_BYTES = 800_000
"""Memory of one forest's ``Data`` [bytes] (measured for :data:`WIDTH` arms)."""

MAX_POOL_BYTES = 2**30
"""Most memory the forests' model pools of one batch may take [bytes]."""

CALL_COST = 16.0
"""Fixed cost of one forest call, Python included, in arm evaluations (tuned with make bench)."""

OWN_MODEL_COLUMNS = 16
"""Columns from which a payload gets a one-arm model of its own rather than forest rows: one
super-column count serves the whole grid, so a payload with many columns beside payloads with
few would leave cells empty or make many calls (the four sweeps' batch takes 5 to 10 % longer
with every payload in forests)."""

MAX_SUPER_COLUMNS = 4096


@dataclass(frozen=True)
class Layout:
    """Where each column of a batch sits in the forests' grid.

    Attributes:
        payloads: Payload of each row [kg], shape (rows,).
        cell: Column of the batch in each cell, or -1 when empty, shape (rows, super_columns).
    """

    payloads: np.ndarray
    cell: np.ndarray

    @property
    def rows(self) -> int:
        """Copies of the arm in the grid."""
        return int(self.cell.shape[0])

    @property
    def forests(self) -> int:
        """Forest models (and parallel calls per evaluation)."""
        return math.ceil(self.rows / WIDTH)

    def forest_rows(self) -> list[np.ndarray]:
        """The rows of each forest: consecutive, as even as they come, at most :data:`WIDTH`."""
        return np.array_split(np.arange(self.rows), self.forests)

    def pool_bytes(self, threads: int) -> int:
        """Memory of the forests' model pools [bytes]."""
        return self.forests * threads * DATA_BYTES


def layout(payloads: Sequence[float] | np.ndarray, threads: int) -> Layout:
    """Pack columns into rows of one payload and super-columns, at the least modelled cost.

    A super-column count m gives payload k ``ceil(count_k / m)`` rows, in forests of at most
    :data:`WIDTH` rows; the wall time is about ``rows × ceil(m / threads)`` arm evaluations
    plus :data:`CALL_COST` per forest.

    Args:
        payloads: Payload of each column [kg], shape (n,).
        threads: Threads sharing the super-columns.

    Returns:
        The grid.
    """
    masses = np.asarray(payloads, dtype=float)
    values, inverse, counts = np.unique(masses, return_inverse=True, return_counts=True)
    best_m, best_cost = 1, math.inf
    for m in range(1, min(int(counts.max()), MAX_SUPER_COLUMNS) + 1):
        rows = int(np.sum(-(-counts // m)))
        # Every row is computed in every super-column, empty cell or not.
        cost = rows * math.ceil(m / threads) + math.ceil(rows / WIDTH) * CALL_COST
        if cost < best_cost:
            best_m, best_cost = m, cost
    m = best_m
    row_counts = -(-counts // m)
    first_row = np.concatenate([[0], np.cumsum(row_counts)[:-1]])
    cell = np.full((int(row_counts.sum()), m), -1)
    for k, start in enumerate(first_row):
        cols = np.flatnonzero(inverse == k)
        cell.ravel()[start * m : start * m + len(cols)] = cols
    return Layout(np.repeat(values, row_counts), cell)


def forest_model(arm: ArmModel, payloads: Sequence[float] | np.ndarray) -> pin.Model:
    """One Pinocchio model holding a copy of the arm per payload, each hanging from the world.

    Joint ``j`` of copy ``k`` is named ``<name of joint j>_<k>``; its configuration occupies
    ``q[3k : 3k + 3]``.
    """
    base = arm.model
    forest = pin.Model()
    forest.gravity = base.gravity
    for k, M in enumerate(payloads):
        inertias = with_payload(arm, float(M)).model.inertias
        parent = 0
        for j in range(1, base.njoints):
            parent = forest.addJoint(
                parent, base.joints[j], base.jointPlacements[j], f"{base.names[j]}_{k}"
            )
            forest.appendBodyToJoint(parent, inertias[j], pin.SE3.Identity())
    return forest


class PayloadForest:
    """ABA on a (3, n) batch whose columns carry their own payloads.

    A payload with at least :data:`OWN_MODEL_COLUMNS` columns gets a one-arm model of its own
    (one ``abaInParallel`` call over its columns); the others share forests (:func:`layout`).
    Every column gets the same bits whatever batch it is in (alone, beside other payloads, in
    any layout): each arm of a forest is computed by the same operations as that one-arm
    model, and a single state goes through the serial ABA in the world convention, which is
    what ``abaInParallel`` runs.

    Args:
        arm: The arm (its geometry and rods; the payloads replace its payload).
        payloads: Payload of each column [kg], shape (n,), each >= 0.
        threads: Threads of Pinocchio's parallel ABA, >= 1.

    Raises:
        ParameterError: A payload is negative or not finite, ``threads`` is not a count, or
            the model pools would take more than :data:`MAX_POOL_BYTES`.
    """

    def __init__(self, arm: ArmModel, payloads: Sequence[float], threads: int = 1) -> None:
        self.threads = as_count("threads", threads, 1)
        masses = np.asarray(payloads, dtype=float)
        self.n = len(masses)
        values, inverse, counts = np.unique(masses, return_inverse=True, return_counts=True)
        own = [np.flatnonzero(inverse == k) for k in np.flatnonzero(counts >= OWN_MODEL_COLUMNS)]
        shared = np.flatnonzero(counts[inverse] < OWN_MODEL_COLUMNS)
        self.layout = layout(masses[shared], self.threads) if shared.size else None
        needed = self.layout.pool_bytes(self.threads) if self.layout else 0
        if needed > MAX_POOL_BYTES:
            raise ParameterError(
                "payloads", f"{len(values)} distinct",
                f"a batch whose model pools fit in {MAX_POOL_BYTES // 2**30} GiB "
                f"({needed / 2**30:.3g} GiB needed: fewer distinct payloads in one process, e.g. "
                "smaller [sweep] M_count and map_M_count, or more processes)",
            )  # fmt: skip
        self._single: tuple[pin.Model, pin.Data] | None = None
        self._uniform: pin.ModelPool | None = None
        self._calls: list[tuple] = []
        if self.n == 0:
            self._gather, self._scatter = np.empty(0, int), np.empty(0, int)
            self._packed = np.empty((4, 0, 3))
            return
        if len(values) == 1:  # one payload: no packing, one small model
            model = forest_model(arm, values)
            if self.n == 1:  # one state: the serial algorithm, no pool to wake
                self._single = (model, model.createData())
            else:
                self._uniform = pin.ModelPool(model, self.threads)
            return
        # Packed as rows of (q, v or τ) per arm, C order: first the columns of the payloads
        # with a model of their own, one block each, then the forests' cells (forest,
        # super-column, arm). Each block is then a column-major (3 × arms, states) matrix,
        # which Pinocchio reads and writes in place. Empty cells read column 0 (any finite
        # state will do; their results are never read).
        gather = [np.concatenate(own)] if own else []
        blocks = [(forest_model(arm, masses[cols[:1]]), len(cols), 1) for cols in own]
        if self.layout is not None:
            m = self.layout.cell.shape[1]
            cell = np.where(self.layout.cell < 0, -1, shared[self.layout.cell])
            for rows in self.layout.forest_rows():
                gather.append(cell[rows].T.ravel())  # (super-column, arm)
                blocks.append((forest_model(arm, self.layout.payloads[rows]), m, len(rows)))
        order = np.concatenate(gather)
        self._gather = np.where(order < 0, 0, order)
        self._scatter = np.empty(self.n, dtype=int)
        self._scatter[order[order >= 0]] = np.flatnonzero(order >= 0)
        self._packed = np.empty((4, len(order), 3))  # q, v, τ in; q̈ out
        start = 0
        for model, states, arms in blocks:
            stop = start + states * arms
            views = (x[start:stop].reshape(states, 3 * arms).T for x in self._packed)
            self._calls.append((pin.ModelPool(model, self.threads), *views))
            start = stop

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations q̈ of every column, shape (3, n)."""
        if self._single is not None:
            model, data = self._single
            a = pin.aba(model, data, q[:, 0], v[:, 0], tau[:, 0], pin.Convention.WORLD)
            return a.reshape(3, 1)
        if self._uniform is not None:
            return pin.abaInParallel(self.threads, self._uniform, q, v, tau)
        # take, the method (no wrapper), with mode="clip": the indices are in range by
        # construction, and the default mode buffers its output.
        for k, x in enumerate((q, v, tau)):
            x.T.take(self._gather, axis=0, out=self._packed[k], mode="clip")
        for pool, q_b, v_b, tau_b, a_b in self._calls:
            pin.abaInParallel(self.threads, pool, q_b, v_b, tau_b, a_b)
        return self._packed[3].take(self._scatter, axis=0, mode="clip").T
