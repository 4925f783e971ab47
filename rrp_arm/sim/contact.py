"""The joints' stops and Coulomb friction: held joints, the efforts that hold them, and impacts.

A joint is *held* while it rests on a stop or is stuck by friction: its acceleration is zero and
the effort ``f`` that keeps it so must stay within the joint's interval (``[-F, inf)`` on the
lower stop, ``(-inf, F]`` on the upper one, ``[-F, F]`` stuck; F its Coulomb friction). A held
joint whose ``f`` leaves the interval slips away, friction against it. Every function takes
batches: arrays (3, n), one column per simulation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rrp_arm.arm.parameters import JOINT_NAMES


class Dynamics(Protocol):
    """The arm's forward and inverse dynamics on batches: arrays (3, n), one column each.

    Given ``columns`` (n,) (a mask), only those columns' results need be right.
    """

    def aba(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        """Accelerations q̈ (3, n) [rad/s², rad/s², m/s²] under the motors' efforts ``tau``."""

    def rnea(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray, columns: np.ndarray | None = None
    ) -> np.ndarray:
        """The motors' efforts (3, n) [N·m, N·m, N] that give the accelerations ``a``."""


# [rad/s, m/s]: a joint rebounding slower than this stays on its stop (its event lies LIMIT_TOL
# beyond the stop: a joint falling that far under gravity comes back at ~5e-6 m/s, for ever).
REST_SPEED = 1e-4
MAX_CONTACTS = 10_000  # events of one simulation at most: more is chatter, and the run stops


@dataclass(frozen=True)
class Contact:
    """A joint reaching one of its stops.

    Attributes:
        t: Time of the impact [s].
        joint: Index of the joint (0, 1, 2: theta1, theta2, d3).
        limit: ``"lower"`` or ``"upper"``.
        impulse: Impulse of the stop on the joint [N·m·s, N·m·s, N·s]; positive pushes q up.
    """

    t: float
    joint: int
    limit: str
    impulse: float

    def as_dict(self) -> dict[str, float | str]:
        """``{t, joint (its name), limit, impulse}``, for summary.json."""
        return {
            "t": self.t,
            "joint": JOINT_NAMES[self.joint],
            "limit": self.limit,
            "impulse": self.impulse,
        }


@dataclass(frozen=True)
class Joints:
    """What the plant enforces at the joints, beside the effort limits.

    Attributes:
        lower: Lower stops [rad, rad, m], shape (3, 1) (-inf: none).
        upper: Upper stops, shape (3, 1) (inf: none).
        friction: Coulomb friction [N·m, N·m, N], shape (3, 1), or (3, n) per column.
        restitution: Rebound speed over impact speed at a stop, in [0, 1].
    """

    lower: np.ndarray
    upper: np.ndarray
    friction: np.ndarray
    restitution: float = 0.0

    @classmethod
    def of(
        cls, lower: np.ndarray, upper: np.ndarray, friction: np.ndarray, stops: bool, e: float
    ) -> Joints:
        """The joints with these limits (ignored unless ``stops``), friction and restitution e.

        ``friction`` is (3,), or (3, n) for columns of their own.
        """
        far = np.full(3, np.inf)
        lower, upper = (lower, upper) if stops else (-far, far)
        lower, upper, friction = (
            np.asarray(a, dtype=float).reshape(3, -1) for a in (lower, upper, friction)
        )
        return cls(lower, upper, friction, float(e))

    @property
    def active(self) -> bool:
        """Whether any joint has a stop or friction (else the plant is today's)."""
        stops = np.isfinite(self.lower).any() or np.isfinite(self.upper).any()
        return bool(stops or self.friction.any())


class HeldState:
    """Which joints of each column are held, their intervals, and friction's direction (3, n)."""

    def __init__(self, joints: Joints, q: np.ndarray, v: np.ndarray) -> None:
        self.joints = joints
        n = q.shape[1]
        self.held = np.zeros((3, n), dtype=bool)
        self.lo, self.hi = np.full((3, n), -np.inf), np.full((3, n), np.inf)
        self.slip: np.ndarray = np.where(joints.friction > 0, np.sign(v), 0.0)

    def begin(
        self, arm: Dynamics, q: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hold what the start (q, v) (3, n) holds; q and v change in place.

        That is a joint on a stop, at rest or moving into it (an impact at the start), and a
        joint at rest with friction. Returns the masks (3, n) of the joints on their lower and
        upper stops and the impulses (3, n).
        """
        joints = self.joints
        below = np.isclose(q, joints.lower, rtol=0, atol=1e-12) & (v <= 0)
        above = np.isclose(q, joints.upper, rtol=0, atol=1e-12) & (v >= 0)
        stuck = (v == 0) & (joints.friction > 0) & ~below & ~above
        return below, above, self.meet(arm, q, v, below, above, stuck)

    def hold(self, where: np.ndarray, how: str) -> None:
        """Hold the joints ``where`` (3, n) on their ``"lower"`` or ``"upper"`` stop or stuck."""
        F = np.broadcast_to(self.joints.friction, where.shape)
        self.held |= where
        self.slip[where] = 0.0
        self.lo[where] = -F[where] if how != "upper" else -np.inf
        self.hi[where] = F[where] if how != "lower" else np.inf

    def release(self, f: np.ndarray) -> np.ndarray:
        """Let go of the held joints whose effort f (3, n) left its interval; which columns did."""
        below, above = self.held & (f < self.lo), self.held & (f > self.hi)
        gone = below | above
        self._let_go(gone)
        self.slip[below], self.slip[above] = 1.0, -1.0  # it moves up (down), friction against
        return np.asarray(gone.any(axis=0))

    def meet(
        self,
        arm: Dynamics,
        q: np.ndarray,
        v: np.ndarray,
        below: np.ndarray,
        above: np.ndarray,
        stuck: np.ndarray,
        rest_speed: np.ndarray | float = REST_SPEED,
    ) -> np.ndarray:
        """Put the ``below`` (``above``) joints on their stops, hold the ``stuck``; the impulses.

        The masks and the impulses are (3, n); q and v (3, n) change in place. A joint that
        rebounds slower than ``rest_speed`` [rad/s, m/s] stays on its stop. The impulses are
        those of the stops (each can only push) and of the joints coming to rest: a joint stuck
        by friction takes none (a Coulomb force is finite) and slides if the impact moves it.
        """
        joints, hit = self.joints, below | above
        F = np.broadcast_to(joints.friction, q.shape)
        q[below] = np.broadcast_to(joints.lower, q.shape)[below]
        q[above] = np.broadcast_to(joints.upper, q.shape)[above]
        target = np.where(hit, -joints.restitution * v, 0.0)
        on_lower = below | (self.held & np.isinf(self.hi))  # a lower stop pushes up, only
        on_upper = above | (self.held & np.isinf(self.lo))
        cols = (hit | stuck).any(axis=0)  # the columns with an event: the others are unchanged
        self._let_go(self.held & ~(on_lower | on_upper) & cols)  # stuck ones slide for the impact
        impulse = np.zeros_like(v)
        if cols.any():
            H, full = inertia(arm, q, cols), (self.held | hit | stuck)[:, cols]
            v_full, impulse_full = impact(H, v[:, cols], full, target[:, cols])
            hold, v_cols, impulse_cols = full.copy(), v_full, impulse_full
            pushing_up, pushing_down = on_lower[:, cols], on_upper[:, cols]
            while (
                pulls := hold
                & ((pushing_up & (impulse_cols < 0)) | (pushing_down & (impulse_cols > 0)))
            ).any():
                hold &= ~pulls  # a stop that would have to pull lets go (one joint a pass at least)
                v_cols, impulse_cols = impact(H, v[:, cols], hold, target[:, cols])
            # Letting go stands where a joint then leaves its stop faster than it would rest:
            # elsewhere the stop keeps it (a tiny pull, not a chatter of tiny bounces).
            slow = np.broadcast_to(rest_speed, q.shape)[:, cols]
            leaves = (full & ~hold & (np.abs(v_cols) > slow)).any(axis=0)
            hold = np.where(leaves, hold, full)
            v_cols = np.where(leaves, v_cols, v_full)
            impulse_cols = np.where(leaves, impulse_cols, impulse_full)
            v[:, cols], impulse[:, cols] = v_cols, impulse_cols
            off = np.zeros_like(hit)
            off[:, cols] = ~hold & (self.held | hit)[:, cols]
            self._let_go(off)
            hit &= ~off
        rest = hit & (np.abs(v) <= rest_speed)
        v[rest] = 0.0
        self.hold(stuck, "stuck")
        self.hold(rest & below, "lower")
        self.hold(rest & above, "upper")
        # Friction follows each moving joint's new velocity; one the impact stopped is stuck.
        moving = ~self.held & (F > 0)
        self.slip[moving] = np.sign(v)[moving]
        self.hold(moving & (v == 0), "stuck")
        return impulse

    def _let_go(self, where: np.ndarray) -> None:
        self.held &= ~where
        self.lo[where], self.hi[where] = -np.inf, np.inf

    def friction_effort(self) -> np.ndarray | None:
        """The friction efforts −F sign(q̇) on the moving joints (3, n), or None if no friction."""
        return None if not self.joints.friction.any() else -self.joints.friction * self.slip


def held_accelerations(
    arm: Dynamics, q: np.ndarray, v: np.ndarray, tau: np.ndarray, held: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """q̈ (3, n) with the ``held`` joints kept still, and the efforts f (3, n) holding them."""
    some = np.asarray(held.any(axis=0))
    if not some.any():
        qdd = arm.aba(q, v, tau)
        return qdd, np.zeros_like(qdd)
    qdd = np.zeros_like(q)
    if not some.all():
        qdd[:, ~some] = arm.aba(q, v, tau, ~some)[:, ~some]
    # A column holding the joints S solves H a + b = τ + f, a zero on S and f off it: RNEA
    # gives the bias b (at a = 0) and the columns of H on the free joints, all that it needs.
    bias = arm.rnea(q, v, np.zeros_like(q), some)
    H = _inertia_columns(arm, q, v, bias, some, ~held & some)
    tau_free = tau[:, some] - bias[:, some]
    qdd[:, some], f = _constrained(H, held[:, some], np.zeros_like(tau_free), tau_free)
    qdd[held] = 0.0  # exactly: a held joint does not creep by rounding
    f_all = np.zeros_like(qdd)
    f_all[:, some] = f
    return qdd, f_all


def settled_accelerations(
    arm: Dynamics, q: np.ndarray, v: np.ndarray, net: Callable[[], np.ndarray], held: HeldState
) -> np.ndarray:
    """q̈ (3, n) once every held joint that its load pulls away is let go (in ``held``).

    ``net()`` gives the efforts on the joints but the holding ones (friction follows the slip).
    """
    qdd, f = held_accelerations(arm, q, v, net(), held.held)
    while held.release(f).any():  # each pass lets go of one joint at least
        qdd, f = held_accelerations(arm, q, v, net(), held.held)
    return qdd


def impact(
    H: np.ndarray, v: np.ndarray, hold: np.ndarray, target: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Velocities (3, n) after the impulses that bring the ``hold`` joints to ``target`` speeds.

    ``H`` is the joint-space inertia of each column (n, 3, 3); returns the new velocities and
    the impulses (3, n) [N·m·s, N·m·s, N·s] (zero on joints not in ``hold``).
    """
    momentum = np.einsum("cij,jc->ic", H, v)
    return _constrained(H, hold, target, momentum)


def inertia(arm: Dynamics, q: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """H(q) (k, 3, 3) of the k ``columns`` (a mask (n,)) of q (3, n), for an impact.

    Taken at rest, where the velocity terms, which can be huge at an impact, do not drown it.
    """
    rest = np.zeros_like(q)
    wanted = np.broadcast_to(columns, q.shape)
    return _inertia_columns(arm, q, rest, arm.rnea(q, rest, rest, columns), columns, wanted)


def _inertia_columns(
    arm: Dynamics,
    q: np.ndarray,
    v: np.ndarray,
    bias: np.ndarray,
    columns: np.ndarray,
    wanted: np.ndarray,
) -> np.ndarray:
    """H(q) (k, 3, 3) of the k ``columns`` (a mask (n,)): its column j where ``wanted[j]``.

    Column j is RNEA's response to a unit acceleration of joint j at (q, v), less ``bias``
    (RNEA at zero acceleration); the columns not wanted are zero.
    """
    H = np.zeros((int(columns.sum()), 3, 3))
    for j in np.flatnonzero(wanted.any(axis=1)):
        unit = np.zeros_like(q)
        unit[j] = 1.0
        cols = wanted[j]
        H[cols[columns], :, j] = (arm.rnea(q, v, unit, cols)[:, cols] - bias[:, cols]).T
    return H


def _constrained(
    H: np.ndarray, fixed: np.ndarray, x_fixed: np.ndarray, rhs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The x and p (3, n) with H x = rhs + p, x = ``x_fixed`` on the ``fixed`` joints, p zero off.

    ``H`` (n, 3, 3) is needed on the free joints' columns, and on the fixed ones' where
    ``x_fixed`` is not zero.
    """
    free = ~fixed.T
    K = np.where(free[:, :, None] & free[:, None, :], H, np.eye(3))
    b = np.where(free, (rhs - np.einsum("cij,jc->ic", H, np.where(fixed, x_fixed, 0.0))).T, 0.0)
    try:
        x_free = np.linalg.solve(K, b[..., None])[..., 0].T
    except np.linalg.LinAlgError:  # a column whose state overflowed: it is frozen anyway
        x_free = (np.linalg.pinv(K) @ b[..., None])[..., 0].T
    x = np.where(fixed, x_fixed, x_free)
    p = np.where(fixed, np.einsum("cij,jc->ic", H, x) - rhs, 0.0)
    return x, p
