"""Pinocchio's dynamics on batches of states: one column per state, shape (3, n).

Controllers and integrators work on batches so that a single simulation (n = 1) and a sweep of
hundreds share one code path. A batch of one goes through the serial algorithms (no thread pool
to wake for three joints); larger ones through ``rneaInParallel`` / ``abaInParallel`` on a
``ModelPool``, which holds one model copy per thread, not per column. The simulated arms of a
batch may carry different payloads: :class:`PayloadPlant` keeps one model per payload.
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin

from rrp_arm._validation import as_count
from rrp_arm.arm.model import ArmModel, with_payload
from rrp_arm.exceptions import NonFiniteError, ParameterError, ShapeError

MAX_THREADS = 256
"""Most threads (or processes) a batch may ask for."""


def machine_threads() -> int:
    """The cores this process may run on: its CPU affinity, which ``taskset`` may narrow."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # platforms without affinity (macOS)
        return os.cpu_count() or 1


def resolve_threads(*choices: int | None) -> int:
    """The first of ``choices`` that is set and not 0, else :func:`machine_threads`.

    Example: ``resolve_threads(args.threads, config.sweep.threads)``.
    """
    for threads in choices:
        if threads:
            return check_threads(threads)
    return machine_threads()


def check_threads(threads: object) -> int:
    """Return ``threads`` if it is an integer in [1, :data:`MAX_THREADS`].

    Raises:
        ParameterError: It is not.
    """
    if as_count("threads", threads, 1) > MAX_THREADS:
        raise ParameterError("threads", threads, f"an integer in [1, {MAX_THREADS}]")
    return int(threads)  # type: ignore[call-overload]


class _Batched:
    """One Pinocchio model on batches of states.

    It keeps a ``Data`` for the serial algorithms, and a ``ModelPool`` built on first use
    (a single run never needs one).
    """

    def __init__(self, model: pin.Model, threads: int) -> None:
        self.model, self.data, self.threads = model, model.createData(), threads
        self._pool: pin.ModelPool | None = None

    def pool(self) -> pin.ModelPool:
        if self._pool is None:
            self._pool = pin.ModelPool(self.model, self.threads)
        return self._pool

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        if q.shape[1] == 1:
            return pin.rnea(self.model, self.data, q[:, 0], v[:, 0], a[:, 0]).reshape(3, 1)
        return pin.rneaInParallel(self.threads, self.pool(), q, v, a)  # (3, n), n >= 2

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, out: np.ndarray) -> None:
        """q̈ into ``out``, shape (3, n), column-major (Pinocchio writes it in place)."""
        if q.shape[1] == 1:  # the world convention: what abaInParallel runs, to the bit
            w = pin.Convention.WORLD
            out[:, 0] = pin.aba(self.model, self.data, q[:, 0], v[:, 0], tau[:, 0], w)
        else:
            pin.abaInParallel(self.threads, self.pool(), q, v, tau, out)


class ParallelDynamics:
    """RNEA, ABA and gravity of one arm on batches of states, each checked at the call.

    Args:
        arm: The arm (its payload is part of the model).
        threads: Threads of Pinocchio's parallel algorithms, in [1, :data:`MAX_THREADS`].

    Raises:
        ParameterError: ``threads`` is not such an integer.
    """

    def __init__(self, arm: ArmModel, threads: int = 1) -> None:
        self.arm = arm
        self.threads = check_threads(threads)
        self._arm = _Batched(arm.model, self.threads)
        self._twice_gravity: _Batched | None = None  # for passivity_terms, built on first use

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics τ = H(q) a + C(q, v) v + G(q) [N·m, N·m, N], shape (3, n).

        Raises:
            ShapeError: An argument is not of shape (3, n), n the columns of q.
            NonFiniteError: An argument holds NaN or infinite values.
        """
        return self._arm.rnea(*batches(q=q, v=v, a=a))

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics q̈ = H(q)⁻¹ (τ − C(q, v) v − G(q)), shape (3, n).

        Raises:
            ShapeError: An argument is not of shape (3, n), n the columns of q.
            NonFiniteError: An argument holds NaN or infinite values.
        """
        q, v, tau = batches(q=q, v=v, tau=tau)
        qdd = np.empty(q.shape, order="F")
        self._arm.aba(q, v, tau, qdd)
        return qdd

    def passivity_terms(
        self, q: np.ndarray, v: np.ndarray, v_ref: np.ndarray, a_ref: np.ndarray
    ) -> np.ndarray:
        """H(q) a_ref + C(q, v) v_ref + G(q), C with Christoffel symbols, shape (3, n).

        RNEA gives the quadratic form Q(x) = C(q, x) x only; with Christoffel symbols C(q, x) y
        is symmetric in x and y, so polarisation recovers the product:
        C(q, v) v_ref = Q((v + v_ref) / 2) − Q((v − v_ref) / 2). Two RNEA calls give the whole
        sum, the first on the arm under twice the gravity, so that one G remains:
        RNEA_2g(q, (v + v_ref) / 2, a_ref) − RNEA(q, (v − v_ref) / 2, 0).
        This C makes Ḣ − 2C skew-symmetric, which passivity-based control needs.

        Args:
            q: Joint positions, shape (3, n).
            v: Joint velocities (those C is taken at), shape (3, n).
            v_ref: Velocities C multiplies, shape (3, n).
            a_ref: Accelerations H multiplies, shape (3, n).

        Raises:
            ShapeError: An argument is not of shape (3, n).
            NonFiniteError: An argument holds NaN or infinite values.
        """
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
        if not np.isfinite(x).all():
            raise NonFiniteError(name, x)
        out.append(x)
    return out


class PayloadPlant:
    """ABA on a (3, n) batch whose columns carry their own payloads: one model per payload.

    Each column gets the same bits whatever batch it is in: its payload's model computes it,
    through the serial ABA in the world convention when alone (what ``abaInParallel`` runs).
    The columns are taken in payload order, so that each payload is one call on a contiguous
    block, which Pinocchio writes in place.

    Args:
        arm: The arm (its geometry and rods; each payload replaces its payload).
        payloads: Payload of each column [kg], shape (n,), each >= 0.
        threads: Threads of Pinocchio's parallel ABA.
    """

    def __init__(self, arm: ArmModel, payloads: np.ndarray | list[float], threads: int = 1):
        masses = np.asarray(payloads, dtype=float)
        self.n = len(masses)
        self._order = np.argsort(masses, kind="stable")
        self._sorted = bool(np.all(np.diff(masses) >= 0))
        self._back = np.argsort(self._order)
        values, starts = np.unique(masses[self._order], return_index=True)
        self._qdd = np.empty((self.n, 3))  # in payload order; its blocks are (3, k) column-major
        self._blocks = [
            (slice(int(a), int(b)), _Batched(with_payload(arm, M).model, threads))
            for M, a, b in zip(values, starts, [*starts[1:], self.n], strict=True)
        ]

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations q̈ of every column [rad/s², rad/s², m/s²], shape (3, n) (unchecked)."""
        if not self._sorted:
            q, v, tau = (x.take(self._order, axis=1) for x in (q, v, tau))
        for block, model in self._blocks:
            model.aba(q[:, block], v[:, block], tau[:, block], self._qdd[block].T)
        return self._qdd.T.copy() if self._sorted else self._qdd.take(self._back, axis=0).T
