"""Pinocchio's dynamics on batches of states, one column per state: shape (3, n)."""

from __future__ import annotations

import functools
import math
import os

import numpy as np
import pinocchio as pin

from rrp_arm._validation import as_count
from rrp_arm.arm.model import ArmModel, with_payload
from rrp_arm.exceptions import NonFiniteError, ParameterError, ShapeError

MAX_THREADS = 256  #: most threads (or processes) a batch may ask for


def resolve_threads(*choices: int | None) -> int:
    """The first of ``choices`` that is set and not 0, else the cores this process may run on."""
    for threads in choices:
        if threads:
            return check_threads(threads)
    try:
        return max(len(os.sched_getaffinity(0)), 1)  # the CPU affinity, which taskset may narrow
    except AttributeError:  # platforms without affinity (macOS)
        return os.cpu_count() or 1


def check_threads(threads: object) -> int:
    """Return ``threads`` if it is an integer in [1, :data:`MAX_THREADS`], else ParameterError."""
    if as_count("threads", threads, 1) > MAX_THREADS:
        raise ParameterError("threads", threads, f"an integer in [1, {MAX_THREADS}]")
    return int(threads)  # type: ignore[call-overload]


class _Batched:
    """One Pinocchio model on batches of states (its ``ModelPool`` built on first use)."""

    def __init__(self, model: pin.Model, threads: int) -> None:
        self.model, self.data, self.threads = model, model.createData(), threads

    @functools.cached_property
    def pool(self) -> pin.ModelPool:
        return pin.ModelPool(self.model, self.threads)

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        if q.shape[1] == 1:
            return pin.rnea(self.model, self.data, q[:, 0], v[:, 0], a[:, 0]).reshape(3, 1)
        return pin.rneaInParallel(self.threads, self.pool, q, v, a)  # (3, n), n >= 2

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> None:
        """q̈ into ``out`` (3, n), column-major."""
        if q.shape[1] == 1:  # the world convention: what abaInParallel runs, to the bit
            w = pin.Convention.WORLD
            out[:, 0] = pin.aba(self.model, self.data, q[:, 0], v[:, 0], tau[:, 0], w)
        else:
            pin.abaInParallel(self.threads, self.pool, q, v, tau, out)


class ParallelDynamics:
    """RNEA, ABA and gravity of one arm on :func:`batches`, on :func:`check_threads` threads."""

    def __init__(self, arm: ArmModel, threads: int = 1) -> None:
        self.arm = arm
        self.threads = check_threads(threads)
        self._arm = _Batched(arm.model, self.threads)
        self._twice_gravity: _Batched | None = None  # built on first use

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics τ = H(q) a + C(q, v) v + G(q) [N·m, N·m, N], shape (3, n)."""
        return self._arm.rnea(*batches(q=q, v=v, a=a))

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics q̈ = H(q)⁻¹ (τ − C(q, v) v − G(q)), shape (3, n)."""
        q, v, tau = batches(q=q, v=v, tau=tau)
        qdd = np.empty(q.shape, order="F")
        self._arm.aba(q, v, tau, qdd)
        return qdd

    def passivity_terms(
        self, q: np.ndarray, v: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray
    ) -> np.ndarray:
        """H(q) a_ref + C(q, v) v_ref + G(q), Christoffel C, shape (3, n) (docs/adaptive.md)."""
        q, v, v_ref, a_ref = batches(q=q, v=v, v_ref=v_ref, a_ref=a_ref)
        if self._twice_gravity is None:
            model = pin.Model(self.arm.model)
            model.gravity = pin.Motion(2.0 * model.gravity.vector)
            self._twice_gravity = _Batched(model, self.threads)
        plus = self._twice_gravity.rnea(q, 0.5 * (v + v_ref), a_ref)
        return plus - self._arm.rnea(q, 0.5 * (v - v_ref), np.zeros_like(q))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity G(q), shape (3, n)."""
        (q,) = batches(q=q)
        return self._arm.rnea(q, np.zeros_like(q), np.zeros_like(q))


def batches(**arrays: np.ndarray) -> list[np.ndarray]:
    """The arrays as float batches of one shape (3, n), n the first one's columns.

    Raises:
        ShapeError: One is not numeric or not of that shape.
        NonFiniteError: One holds NaN or infinite values.
    """
    out: list[np.ndarray] = []
    for name, value in arrays.items():
        try:
            x = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError(name, (3, -1), f"a non-numeric {type(value).__name__}") from None
        n = out[0].shape[1] if out else (x.shape[1] if x.ndim == 2 and x.shape[1] else 1)
        if x.shape != (3, n):
            raise ShapeError(name, (3, n), x.shape)
        out.append(x)
    if not math.isfinite(sum(x.sum() for x in out)):  # one cheap test; which one only then
        for name, x in zip(arrays, out, strict=True):
            if not np.isfinite(x).all():
                raise NonFiniteError(name, x)
    return out


class PayloadPlant:
    """ABA on a (3, n) batch whose columns carry their own payloads [kg] (n,), each >= 0.

    A column gets the bits of its payload's arm alone, whatever the batch (docs/control.md).
    """

    def __init__(self, arm: ArmModel, payloads: np.ndarray | list[float], threads: int = 1):
        masses = np.asarray(payloads, dtype=float)
        self.n = n = len(masses)
        values, payload_of, counts = np.unique(masses, return_inverse=True, return_counts=True)
        self._groups = []
        for k in np.unique(counts):
            members = np.flatnonzero(counts == k)
            columns = np.array([np.flatnonzero(payload_of == p) for p in members])
            # Entry (3 j + i, c) of the forest's batch is joint i of payload j's c-th column.
            flat = (np.arange(3)[None, :, None] * n + columns[:, None, :]).reshape(-1, k)
            trees = [with_payload(arm, values[p]).model for p in members]
            self._groups.append(
                (flat, np.ascontiguousarray(flat.T), _Batched(_forest(trees), threads))
            )

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations q̈ of every column [rad/s², rad/s², m/s²], shape (3, n) (unchecked)."""
        qdd = np.empty((3, self.n))
        for flat, flat_t, model in self._groups:
            out = np.empty(flat.shape, order="F")
            model.aba(q.take(flat_t).T, v.take(flat_t).T, tau.take(flat_t).T, out)
            qdd.put(flat, out)
        return qdd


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
