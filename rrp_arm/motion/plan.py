"""A plan: a path q(s) and a time scaling s(t), in one or more rest-to-rest segments."""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from rrp_arm._validation import as_real
from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import JOINT_NAMES, ArmParameters
from rrp_arm.exceptions import NonFiniteError, ParameterError, PlanError, UnknownNameError
from rrp_arm.motion.paths import MATH, NUMPY, Path, checked_line
from rrp_arm.motion.timing import (
    MAX_GRID_STEPS,
    POLYNOMIALS,
    PROFILES,
    Limits,
    Polynomial,
    Tabulated,
    time_optimal,
    time_scaling,
)


class PlanSamples(NamedTuple):
    """The plan at times t (n,) [s], read-only: tip p, ṗ, p̈ [m, m/s, m/s²], joint q, q̇, q̈ (n, 3)."""

    t: np.ndarray
    p: np.ndarray
    pd: np.ndarray
    pdd: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def grid_steps(T: float, dt: float) -> int:
    """How many steps of dt [s] make T [s].

    Raises:
        ParameterError: dt is not positive or does not divide T (to 1e-9).
    """
    dt = as_real("dt", dt, "a time step > 0 [s]", gt=0.0)
    ratio = T / dt
    if ratio > MAX_GRID_STEPS:
        raise ParameterError(
            "dt", dt, f"a time step giving at most {MAX_GRID_STEPS} steps (T / dt = {ratio:.3g})"
        )
    n = round(ratio)
    if n < 1 or abs(n * dt - T) > 1e-9 * T:
        raise ParameterError("dt", dt, f"a time step that divides T = {T} s")
    return n


@dataclass(frozen=True)
class Segment:
    """A path timed by a time scaling from ``start`` [s] on."""

    path: Path
    timing: Polynomial | Tabulated
    start: float = 0.0


@dataclass(frozen=True)
class Plan:
    """Segments of paths, one after the other, each with its own time scaling.

    Attributes:
        params: The arm the paths are for.
        segments: In time order; each starts where the one before ends.
        profile: The time scaling's name (:data:`~rrp_arm.motion.timing.PROFILES`).
    """

    params: ArmParameters
    segments: tuple[Segment, ...]
    profile: str

    @functools.cached_property
    def T(self) -> float:
        """Duration [s]."""
        last = self.segments[-1]
        return last.start + last.timing.T

    @functools.cached_property
    def A(self) -> tuple[float, float, float]:
        """Where the tip starts [m, world]."""
        zero = np.zeros(1)
        x, y, z = (float(c) for c in self.segments[0].path.tip(zero, zero, zero)[0][0])
        return x, y, z

    @functools.cached_property  # read at every output sample of every run
    def length(self) -> float:
        """Length of the tip's path [m]."""
        return sum(seg.path.length for seg in self.segments)

    @functools.cached_property
    def breaks(self) -> np.ndarray:
        """Times [s] inside (0, T) at which the plan's accelerations may jump."""
        times = [seg.start + seg.timing.breaks for seg in self.segments]
        return np.unique(np.concatenate([np.array(self._starts), *times]))

    @functools.cached_property
    def _starts(self) -> list[float]:
        return [seg.start for seg in self.segments[1:]]

    def joint(self, t: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint (q [rad, rad, m], q̇, q̈) at times t [s], each ``t.shape + (3,)``.

        Raises:
            NonFiniteError: A time is NaN or infinite.
        """
        q, qd, qdd = (np.moveaxis(x, 0, -1) for x in self._states(t))
        return q, qd, qdd

    def reference(self, t: npt.ArrayLike) -> np.ndarray:
        """The plan's (q_d, q̇_d, q̈_d) at times t [s] as (3, 1) columns, ``t.shape + (3, 3, 1)``."""
        states = self._states(t)
        if states.ndim > 2:
            states = np.ascontiguousarray(np.moveaxis(states, (0, 1), (-2, -1)))
        states = states[..., None]
        states.setflags(write=False)
        return states

    def _states(self, t: npt.ArrayLike) -> np.ndarray:
        """(q, q̇, q̈) at times t, shape ``(3, 3) + t.shape``."""
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            if not math.isfinite(t):
                raise NonFiniteError("t", t)
            seg = self.segments[bisect.bisect_right(self._starts, float(t))]
            return np.array(seg.path.joint(*seg.timing.at(float(t) - seg.start), MATH))
        if not np.isfinite(t).all():
            raise NonFiniteError("t", t)
        if len(self.segments) == 1:
            seg = self.segments[0]
            return np.array(seg.path.joint(*seg.timing.at(t - seg.start), NUMPY))
        out = np.empty((3, 3) + t.shape)
        which = np.searchsorted(self._starts, t, side="right")
        for k, seg in enumerate(self.segments):
            mask = which == k
            out[:, :, mask] = np.array(seg.path.joint(*seg.timing.at(t[mask] - seg.start)))
        return out

    def sample(self, dt: float) -> PlanSamples:
        """The plan on the grid 0, dt, ..., T [s], read-only.

        Raises:
            ParameterError: dt is not positive or does not divide T (to 1e-9).
        """
        n = grid_steps(self.T, dt)
        t = np.arange(n + 1) * (self.T / n)  # multiples, not sums: each time to one rounding
        tip = np.empty((3, n + 1, 3))
        which = np.searchsorted(self._starts, t, side="right")
        for k, seg in enumerate(self.segments):
            mask = which == k
            tip[:, mask] = seg.path.tip(
                *(np.asarray(x) for x in seg.timing.at(t[mask] - seg.start))
            )
        arrays = [t, *tip, *self.joint(t)]
        for a in arrays:
            a.setflags(write=False)
        return PlanSamples(*arrays)


def line_plan(
    params: ArmParameters,
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    T: float = 2.0,
    profile: str = "quintic",
) -> Plan:
    """The straight line from A to B [m, world] in T [s] with a polynomial profile.

    Raises:
        ParameterError: A or B is not three finite numbers, or T is not a positive finite number.
        UnknownNameError: The profile is not one of :data:`~rrp_arm.motion.timing.POLYNOMIALS`.
        PlanError: A or B is unreachable, or the path between them leaves the joint limits.
    """
    T = as_real("T", T, "a duration > 0 [s]", gt=0.0)
    if profile not in POLYNOMIALS:
        raise UnknownNameError("profile", profile, POLYNOMIALS)
    path = checked_line(params, A, B)
    timing = Polynomial(profile, T)
    if (fault := path.first_fault()) is not None:
        raise PlanError(
            f"the path from A to B is not feasible at t = {_time_of(timing, fault[0]):.4f} s, "
            f"{fault[1]}"
        )
    return Plan(params, (Segment(path, timing),), profile)


def _time_of(timing: Polynomial, s: float) -> float:
    """The time [s] at which a polynomial scaling reaches s (it is monotonic: bisection)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if time_scaling(timing.profile, mid)[0] < s:
            lo = mid
        else:
            hi = mid
    return hi * timing.T


def timed_plan(
    paths: list[Path],
    profile: str,
    T: float,
    arm: ArmModel,
    margin: float,
    dt: float,
) -> Plan:
    """Rest-to-rest segments along ``paths``, timed by ``profile``.

    A polynomial gives each segment a share of T [s] proportional to its length; the
    time-optimal profile finds each segment's own within ``margin`` of the arm's limits, on
    whole steps of dt [s]; ``"recorded"`` keeps T (one path).

    Raises:
        PlanError: A path leaves the joint limits or meets a singularity, or no speed can follow it.
    """
    params = paths[0].params
    for k, path in enumerate(paths):
        if (fault := path.first_fault()) is not None:
            where = f" (segment {k + 1})" if len(paths) > 1 else ""
            raise PlanError(f"the path is not feasible at s = {fault[0]:.4f}{where}, {fault[1]}")
    if profile == "time-optimal":
        limits = Limits.of(arm, margin)
        timings: list[Any] = [time_optimal(path, arm, limits, dt) for path in paths]
    elif profile in PROFILES:
        total = sum(path.length for path in paths)
        shares = [T * path.length / total for path in paths] if len(paths) > 1 else [T]
        timings = [Polynomial(profile, share) for share in shares]
    else:
        raise UnknownNameError("profile", profile, PROFILES)
    total = sum(timing.T for timing in timings)
    if total / dt > MAX_GRID_STEPS:
        raise PlanError(
            f"the plan takes {total:.4g} s, more than {MAX_GRID_STEPS} steps of [plan] dt = "
            f"{dt:g} s: expected higher limits, a larger margin, or a shorter path"
        )
    starts = np.concatenate([[0.0], np.cumsum([timing.T for timing in timings])[:-1]])
    segments = tuple(
        Segment(p, t, float(s)) for p, t, s in zip(paths, timings, starts, strict=True)
    )
    return Plan(params, segments, profile)


def joint_axis(arm: ArmModel, name: str) -> np.ndarray:
    """Unit axis (3,) of the joint ``name`` in its own frame, as the URDF declares it."""
    model = arm.model
    joint_id = model.getJointId(name)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    S = np.asarray(data.joints[joint_id].S).reshape(6)
    axis = S[3:] if np.linalg.norm(S[3:]) > 0 else S[:3]
    return axis / np.linalg.norm(axis)


class PlanDynamics(NamedTuple):
    """Efforts and the joint-2 reaction along the plan, per sample.

    Attributes:
        tau: Feed-forward efforts (τ1 [N·m], τ2 [N·m], f3 [N]), shape (n, 3).
        wrench2: Wrench of link 1 on link 2 in link 2's frame at joint 2 [N, N·m], shape (n, 6).
        f2_axis: Its force along joint 2's axis (0, −1, 0) [N], (n,); the report's f2(2) = −f2_axis.
    """

    tau: np.ndarray
    wrench2: np.ndarray
    f2_axis: np.ndarray


def plan_dynamics(arm: ArmModel, samples: PlanSamples) -> PlanDynamics:
    """RNEA at every plan sample of ``arm`` (the nominal payload): efforts and joint-2 wrench."""
    model = arm.model
    data = model.createData()
    j2 = model.getJointId(JOINT_NAMES[1])
    n = len(samples.t)
    tau = np.empty((n, 3))
    wrench2 = np.empty((n, 6))
    for k in range(n):
        tau[k] = pin.rnea(model, data, samples.q[k], samples.qd[k], samples.qdd[k])
        wrench2[k] = data.f[j2].vector  # (linear, angular)
    f2_axis = wrench2[:, :3] @ joint_axis(arm, JOINT_NAMES[1])
    return PlanDynamics(tau=tau, wrench2=wrench2, f2_axis=f2_axis)
