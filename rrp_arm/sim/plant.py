"""The simulated arms of a batch: each column's payload, and the motors' and joints' hardware."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from rrp_arm.arm.dynamics import BatchedModel
from rrp_arm.arm.model import ArmModel, with_payload
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.sim.contact import Joints

FOREST_TREES = 16  # arms per forest model at most


class PayloadPlant:
    """ABA on a (3, n) batch whose columns carry their own payloads [kg] (n,), each >= 0.

    ``friction`` (n, 3) gives each column's Coulomb friction [N·m, N·m, N] (None: the arm's).

    A column gets the bits of its payload's arm alone, whatever the batch (docs/control.md).
    """

    def __init__(
        self,
        arm: ArmModel,
        payloads: np.ndarray | list[float],
        threads: int = 1,
        saturate: bool = False,
        stops: bool = False,
        restitution: float = 0.0,
        friction: np.ndarray | None = None,
    ):
        masses = np.asarray(payloads, dtype=float)
        # The hardware: efforts clipped at the motors' limits, viscous friction −b q̇; the stops
        # and Coulomb friction (None: neither), which the integrator enforces.
        self.effort_limit = (arm.effort_limit if saturate else np.full(3, np.inf))[:, None]
        self.damping = arm.damping[:, None] if arm.damping.any() else None
        friction = arm.friction if friction is None else np.asarray(friction, dtype=float).T
        joints = Joints.of(Q_LOWER, Q_UPPER, friction, stops, restitution)
        self.joints = joints if joints.active else None
        self.n = n = len(masses)
        values, payload_of, counts = np.unique(masses, return_inverse=True, return_counts=True)
        self._groups = []
        for k in np.unique(counts):
            alike = np.flatnonzero(counts == k)
            # A forest's Data grows with the square of its joints: at most FOREST_TREES arms each.
            for members in np.array_split(alike, -(-len(alike) // FOREST_TREES)):
                columns = np.array([np.flatnonzero(payload_of == p) for p in members])
                # Entry (3 j + i, c) of the forest's batch is joint i of payload j's c-th column.
                flat = (np.arange(3)[None, :, None] * n + columns[:, None, :]).reshape(-1, k)
                trees = [with_payload(arm, values[p]).model for p in members]
                model = BatchedModel(_forest(trees), threads)
                self._groups.append((columns, flat, np.ascontiguousarray(flat.T), model))
        self._everything = [(flat, flat_t, model) for _, flat, flat_t, model in self._groups]
        self._selections: dict[tuple, list[tuple[np.ndarray, np.ndarray, Any]]] = {}

    def aba(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        """Accelerations q̈ of every column [rad/s², rad/s², m/s²], shape (3, n) (unchecked).

        ``tau`` are the motors' efforts, already within :attr:`effort_limit` (see :meth:`clip`).
        Given ``columns`` (n,) (a mask), only those columns' accelerations are computed (and a
        few others, that share a forest batch with them); the rest are left undefined.
        """
        if self.damping is not None:
            tau = tau - self.damping * v
        return self._each_group("aba", q, v, tau, columns)

    def rnea(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        """The motors' efforts that give the accelerations a [N·m, N·m, N], shape (3, n).

        ``columns`` as in :meth:`aba`.
        """
        tau = self._each_group("rnea", q, v, a, columns)
        return tau if self.damping is None else tau + self.damping * v

    def _each_group(
        self,
        algorithm: str,
        q: np.ndarray,
        v: np.ndarray,
        x: np.ndarray,
        columns: np.ndarray | None,
    ) -> np.ndarray:
        out = np.empty((3, self.n))
        for flat, flat_t, model in self._selection(columns):
            run = getattr(model, algorithm)
            out.put(flat, run(q.take(flat_t).T, v.take(flat_t).T, x.take(flat_t).T))
        return out

    def _selection(self, columns: np.ndarray | None) -> list[tuple[np.ndarray, np.ndarray, Any]]:
        """Each group's batch entries that hold the ``columns`` (a mask; None: all of them).

        The masks of a run are those of its held joints, which change at events only: each
        one's selection is made once (the last 64 are kept).
        """
        if columns is None:
            return self._everything
        key = (columns.dtype.str, columns.shape, columns.tobytes())
        if key not in self._selections:
            if len(self._selections) >= 64:
                self._selections.clear()
            selection = []
            for tree_columns, flat, flat_t, model in self._groups:
                wanted = np.flatnonzero(columns[tree_columns].any(axis=0))
                if len(wanted):
                    selection.append((flat[:, wanted], flat_t[wanted], model))
            self._selections[key] = selection
        return self._selections[key]

    def clip(self, tau: np.ndarray) -> np.ndarray:
        """The efforts (3, n) the motors apply when asked for ``tau``: clipped in place."""
        return np.clip(tau, -self.effort_limit, self.effort_limit, out=tau)


def _forest(trees: list[pin.Model]) -> pin.Model:
    """One model holding each of ``trees`` (chains of the same arm) as a tree of its own."""
    if len(trees) == 1:
        return trees[0]
    forest = pin.Model()
    forest.gravity = trees[0].gravity
    for j, tree in enumerate(trees):
        offset = forest.njoints - 1
        for i in range(1, tree.njoints):
            parent = tree.parents[i] + offset if tree.parents[i] else 0
            name = f"{j}/{tree.names[i]}"
            joint = forest.addJoint(parent, tree.joints[i], tree.jointPlacements[i], name)
            forest.inertias[joint] = tree.inertias[i]  # as it is: no sum to round
    return forest
