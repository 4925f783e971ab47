"""Pinocchio's dynamics on batches of states: one column per state, shape (3, n).

Controllers and integrators work on batches so that a single simulation (n = 1) and a sweep of
hundreds share one code path. A batch of one goes through the serial algorithms (no thread pool
to wake for three joints); larger ones through ``rneaInParallel`` / ``abaInParallel`` on a
``ModelPool``, which holds one model copy per thread, not per column.
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin

from rrp_arm._validation import as_count
from rrp_arm.arm.model import ArmModel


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
            return as_count("threads", threads, 1)
    return machine_threads()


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

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        if q.shape[1] == 1:  # the world convention: what abaInParallel runs, to the bit
            a = pin.aba(self.model, self.data, q[:, 0], v[:, 0], tau[:, 0], pin.Convention.WORLD)
            return a.reshape(3, 1)
        return pin.abaInParallel(self.threads, self.pool(), q, v, tau)  # (3, n), n >= 2


class ParallelDynamics:
    """RNEA, ABA and gravity of one arm on batches of states.

    Args:
        arm: The arm (its payload is part of the model).
        threads: Threads of Pinocchio's parallel algorithms, >= 1.

    Raises:
        ParameterError: ``threads`` is not an integer >= 1.
    """

    def __init__(self, arm: ArmModel, threads: int = 1) -> None:
        self.arm = arm
        self.threads = as_count("threads", threads, 1)
        self._arm = _Batched(arm.model, self.threads)
        self._twice_gravity: _Batched | None = None  # for passivity_terms, built on first use
        self._zeros: dict[tuple[int, ...], np.ndarray] = {}

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics τ = H(q) a + C(q, v) v + G(q) [N·m, N·m, N], shape (3, n)."""
        return self._arm.rnea(q, v, a)

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics q̈ = H(q)⁻¹ (τ − C(q, v) v − G(q)), shape (3, n)."""
        return self._arm.aba(q, v, tau)

    def passivity_terms(
        self,
        q: np.ndarray,
        v: np.ndarray,
        v_ref: np.ndarray,
        a_ref: np.ndarray,
        halves: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """H(q) a_ref + C(q, v) v_ref + G(q), C with Christoffel symbols, shape (3, n).

        RNEA gives the quadratic form Q(x) = C(q, x) x only; with Christoffel symbols C(q, x) y
        is symmetric in x and y, so polarisation recovers the product:
        C(q, v) v_ref = Q((v + v_ref) / 2) − Q((v − v_ref) / 2). Two RNEA calls give the whole
        sum, the first on the arm under twice the gravity, so that one G remains:
        RNEA_2g(q, (v + v_ref) / 2, a_ref) − RNEA(q, (v − v_ref) / 2, 0). (With H a_ref + G
        apart it takes three; the adaptive controller makes two such sums per sample.)
        This C makes Ḣ − 2C skew-symmetric, which passivity-based control needs.

        Args:
            q: Joint positions, shape (3, n).
            v: Joint velocities (those C is taken at), shape (3, n).
            v_ref: Velocities C multiplies, shape (3, n).
            a_ref: Accelerations H multiplies, shape (3, n).
            halves: ((v + v_ref) / 2, (v − v_ref) / 2) when the caller has them (the adaptive
                controller takes these terms for two models at the same velocities).
        """
        if self._twice_gravity is None:
            model = pin.Model(self.arm.model)
            model.gravity = pin.Motion(2.0 * model.gravity.vector)
            self._twice_gravity = _Batched(model, self.threads)
        half_sum, half_difference = halves or (0.5 * (v + v_ref), 0.5 * (v - v_ref))
        plus = self._twice_gravity.rnea(q, half_sum, a_ref)
        return plus - self._arm.rnea(q, half_difference, self._zero(q.shape))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity G(q), shape (3, n)."""
        zero = self._zero(q.shape)
        return self.rnea(q, zero, zero)

    def _zero(self, shape: tuple[int, ...]) -> np.ndarray:
        # A read-only zero velocity or acceleration per batch shape: controllers ask every step.
        zero = self._zeros.get(shape)
        if zero is None:
            if len(self._zeros) >= 8:  # a few batch sizes at a time, not one per size ever seen
                self._zeros.clear()
            zero = self._zeros[shape] = np.zeros(shape)
            zero.setflags(write=False)
        return zero
