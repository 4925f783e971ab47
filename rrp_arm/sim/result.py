"""The simulated motion of both integrators, and how a simulation ended."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from rrp_arm.arm.closed_form import QD_BLOWUP, UNITS
from rrp_arm.arm.parameters import JOINT_NAMES, Q_LOWER, Q_UPPER
from rrp_arm.sim.contact import Contact


@dataclass(frozen=True)
class SimulationResult:
    """A forward simulation sampled on the output grid, up to where it ended.

    Attributes:
        t: Times [s], shape (n,).
        q: Joint positions, shape (n, 3).
        qd: Joint velocities, shape (n, 3).
        tau: Efforts applied from those times on [N·m, N·m, N], shape (n, 3).
        stop_reason: Why it stopped before the end of the grid (with the time), or None.
        end_time: Time the integration reached [s].
        nfev: Right-hand-side (state-derivative) evaluations.
        wall_s: Wall time of the integration [s].
        limit_violation_time: First time the state left the joint limits [s] or, with stops,
            reached one; None if never.
        limit_violation: Which limit (``"theta2 went below its lower limit -1.5708 rad"``), or None.
        estimates: The controller's estimates per sample, (n,) each (adaptive: ``M_hat`` [kg]).
        contacts: The impacts on the joints' stops, in time order.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    stop_reason: str | None
    end_time: float
    nfev: int
    wall_s: float
    limit_violation_time: float | None
    limit_violation: str | None
    estimates: dict[str, np.ndarray] = field(default_factory=dict)
    contacts: tuple[Contact, ...] = ()

    @property
    def completed(self) -> bool:
        """Whether the integration reached the end of the grid."""
        return self.stop_reason is None


def motion(
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    *,
    stop_reason: str | None,
    end_time: float,
    nfev: int,
    wall_s: float,
    crossing: tuple[float, str] | None,
    estimates: dict[str, np.ndarray] | None = None,
    contacts: list[Contact] | tuple[Contact, ...] = (),
) -> SimulationResult:
    """A :class:`SimulationResult` of its fields, cut at the first non-finite sample (its status).

    ``crossing`` is the limit-violation time and limit, or None; it and the contacts after the
    last sample are dropped.
    """
    n = len(t)
    finite = np.all(np.isfinite(np.concatenate([q, qd, tau], axis=1)), axis=1)
    if not finite.all():
        first = int(np.argmin(finite))
        n, end_time = max(first, 1), float(t[first])
        state = np.concatenate([q[first], qd[first]])
        what = "efforts" if np.all(np.isfinite(state)) else "state"
        stop_reason = f"non-finite {what} at t = {end_time:.4f} s"
    if crossing is not None and crossing[0] > t[n - 1] + 1e-12:
        crossing = None
    contacts = tuple(c for c in contacts if c.t <= t[n - 1] + 1e-12)
    return SimulationResult(
        t=t[:n].copy(),
        q=q[:n].copy(),
        qd=qd[:n].copy(),
        tau=tau[:n].copy(),
        stop_reason=stop_reason,
        end_time=end_time,
        nfev=nfev,
        wall_s=wall_s,
        limit_violation_time=None if crossing is None else crossing[0],
        limit_violation=None if crossing is None else crossing[1],
        estimates={name: values[:n].copy() for name, values in (estimates or {}).items()},
        contacts=contacts,
    )


def blowup_status(t: float) -> str:
    """The status of a run stopped by the ‖q̇‖ guard at time t [s]."""
    return f"blow-up at t = {t:.4f} s: |qd| > {QD_BLOWUP:g}"


def failure_status(model: pin.Model, t: float, q: np.ndarray) -> str:
    """The status of a run whose accelerations became non-finite at t [s] and q: H singular?"""
    H = pin.crba(model, model.createData(), np.asarray(q, dtype=float))
    eigenvalues = np.linalg.eigvalsh(0.5 * (H + H.T)) if np.all(np.isfinite(H)) else [np.nan]
    if not eigenvalues[0] > 1e-12 * max(abs(eigenvalues[-1]), 1e-300):
        smallest = f"smallest eigenvalue {eigenvalues[0]:.3g}"
        return f"singular mass matrix at t = {t:.4f} s ({smallest})"
    return f"non-finite accelerations at t = {t:.4f} s"


def describe_limit(index: int) -> str:
    """Which limit a crossing index names: ``2 * joint + (1 if upper else 0)``."""
    joint, upper = divmod(int(index), 2)
    side, bound = (
        ("above its upper", Q_UPPER[joint]) if upper else ("below its lower", Q_LOWER[joint])
    )
    return f"{JOINT_NAMES[joint]} went {side} limit {bound:.6g} {UNITS[joint]}"


def describe_contact(contact: Contact) -> str:
    """Which stop a contact is at, as ``"d3 reached its lower stop 0 m"``."""
    i = contact.joint
    bound = (Q_LOWER if contact.limit == "lower" else Q_UPPER)[i]
    return f"{JOINT_NAMES[i]} reached its {contact.limit} stop {bound:.6g} {UNITS[i]}"
