"""The plan of ``[plan]``: its paths and time scaling, and how fast the arm can follow them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import ArmParameters
from rrp_arm.exceptions import DataError, ParameterError, PlanError
from rrp_arm.motion.paths import CHECK_POINTS, JointSplinePath, Path
from rrp_arm.motion.plan import Plan, checked_line, grid_steps, line_plan, timed_plan
from rrp_arm.motion.timing import (
    CONSTRAINTS,
    POLYNOMIALS,
    TOPP_GRIDPOINTS,
    Limits,
    active_phases,
    limit_ratios,
    ratios_along,
    shortest_polynomial,
)
from rrp_arm.study.config import RunConfig
from rrp_arm.study.recorded import read_motion

MAX_STRAY = 1e-3  # [rad, m]: the most a recording's spline may stray from its samples
RESAMPLED = 200  # states a retimed recording is followed through, evenly along its path


def plan_paths(config: RunConfig) -> tuple[list[Path], float]:
    """The paths of ``[plan]``, one per rest-to-rest segment, and the plan's T [s] if known.

    Raises:
        PlanError: A point is unreachable, or two successive points or joint states coincide.
        DataError: A csv path's file cannot be used.
    """
    p, params = config.plan, config.arm
    if p.path == "line":
        return [checked_line(params, p.A, p.B)], p.T
    if p.path == "waypoints":
        pairs = zip(p.points[:-1], p.points[1:], strict=True)
        names = [(f"point {k + 1}", f"point {k + 2}") for k in range(len(p.points) - 1)]
        return [checked_line(params, a, b, n) for (a, b), n in zip(pairs, names, strict=True)], p.T
    if p.path == "joints":
        return [_joint_path(params, np.array(p.joints, dtype=float))], p.T
    t, q = read_motion(p.file, cross_validated=not p.spline_lam)
    T = float(t[-1] - t[0])
    try:  # a recording's own clock must fit the grid
        grid_steps(T, p.dt)
    except ParameterError as exc:  # not a whole number of steps, or too many
        raise DataError(p.file, f"lasts {T:g} s: expected {exc.expected} ([plan] dt)") from None
    recorded = JointSplinePath(params, (t - t[0]) / T, q, p.spline_lam)
    # Cross-validation can smooth an exact recording out of shape: refuse a spline that strays.
    stray = np.abs(recorded.derivatives(recorded.knots)[0].T - q)
    if stray.max() > MAX_STRAY:
        k, j = np.unravel_index(int(np.argmax(stray)), stray.shape)
        raise DataError(
            p.file,
            f"its spline strays {stray[k, j]:.3g} from q{j + 1} at t = {t[k]:g} s: expected at "
            f"most {MAX_STRAY:g} rad or m (set [plan] spline_lam; 1e-12 for a noise-free log)",
        )
    if p.profile == "recorded":
        return [recorded], T
    # Retimed, the recording's path through states picked evenly along its length, not by its
    # clock: on its clock q' = 0 where it rests, and a tremor at rest (an arm settling) turns
    # back on itself; no time scaling passes either.
    clock = np.linspace(0.0, 1.0, CHECK_POINTS)
    dense = recorded.derivatives(clock)[0].T
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    if not length[-1] > 1e-9:
        raise PlanError(f"[plan] file {p.file}: the recorded motion does not move")
    _, picked = np.unique(np.floor(length / length[-1] * RESAMPLED), return_index=True)
    picked = np.append(picked[:-1] if len(picked) > 1 else picked, len(clock) - 1)
    return [_joint_path(params, dense[picked])], T


def _joint_path(params: ArmParameters, q: np.ndarray) -> JointSplinePath:
    """The spline through joint states q (m, 3), its knots spaced by the steps between them.

    Raises:
        PlanError: Two successive states are the same.
    """
    step = np.linalg.norm(np.diff(q, axis=0), axis=1)
    if not (step > 1e-9).all():
        k = int(np.argmin(step > 1e-9))
        raise PlanError(f"[plan] joints {k + 1} and {k + 2} are the same joint state")
    return JointSplinePath(params, np.concatenate([[0.0], np.cumsum(step)]) / step.sum(), q)


def make_plan(config: RunConfig, arm: ArmModel) -> Plan:
    """The plan of ``[plan]`` for the nominal ``arm`` (docs/plans.md).

    Raises:
        PlanError: The path is unreachable, leaves the joint limits, meets a singularity, or
            cannot be followed within the limits.
        DataError: A csv path's file cannot be used.
    """
    p = config.plan
    if p.path == "line" and p.profile in POLYNOMIALS:  # today's plan, to the bit
        return line_plan(config.arm, p.A, p.B, p.T, p.profile)
    paths, T = plan_paths(config)
    return timed_plan(paths, p.profile, T, arm, p.margin, p.dt)


@dataclass(frozen=True)
class PlanTimings:
    """How fast the arm can follow a path within ``margin`` of its velocity and effort limits.

    Attributes:
        path: The kind of path (``[plan] path``).
        length: Length of the tip's path [m].
        segments: Rest-to-rest segments.
        time_optimal: The time-optimal plan (TOPP-RA).
        phases: Its runs of samples with the same active constraints, ``{start, end, active}``.
        shortest: The shortest T [s] of each polynomial profile within the same limits.
        configured: The configured plan's profile, T [s], and its busiest limit: ``constraint``,
            ``ratio`` (of the limit itself, not the margin) and ``t`` [s].
    """

    path: str
    length: float
    segments: int
    margin: float
    time_optimal: Plan
    phases: list[dict[str, Any]]
    shortest: dict[str, float]
    configured: dict[str, Any]

    def to_document(self) -> dict[str, Any]:
        """Plain data, as ``rrp-arm plan --json`` prints it."""
        return {
            "path": {"kind": self.path, "length": self.length, "segments": self.segments},
            "margin": self.margin,
            "time_optimal": {"T": self.time_optimal.T, "active": self.phases},
            **{profile: {"T": T} for profile, T in self.shortest.items()},
            "configured": self.configured,
        }

    def format_text(self) -> str:
        """The timings as lines for a terminal."""
        lines = [
            f"path: {self.path}, {self.length:.4f} m in {self.segments} segment(s): inside the "
            "joint limits, reachable, no singular point",
            f"time-optimal  T = {self.time_optimal.T:.3f} s  (TOPP-RA, {TOPP_GRIDPOINTS} stages "
            f"a segment or more; {self.margin:g} of each limit)",
        ]
        for phase in self.phases:
            active = ", ".join(phase["active"]) or "none (a switch)"
            lines.append(f"    {phase['start']:7.3f} s to {phase['end']:7.3f} s  {active}")
        for profile, T in self.shortest.items():
            lines.append(f"{profile:<13} T = {T:.3f} s  (the shortest within the same limits)")
        c, peak = self.configured, self.configured["peak"]
        verdict = "within the limits" if peak["ratio"] <= 1.0 else "BEYOND THE LIMITS"
        lines.append(
            f"configured: {c['profile']}, T = {c['T']:.3f} s, {verdict}: its busiest is "
            f"{peak['constraint']} at {peak['ratio']:.3f} of its limit (t = {peak['t']:.3f} s)"
        )
        return "\n".join(lines)


def plan_timings(config: RunConfig, arm: ArmModel) -> PlanTimings:
    """The time-optimal plan of ``[plan]``'s path and the shortest polynomial ones.

    Raises:
        PlanError: The path is not feasible, or no speed can follow it within the limits.
        DataError: A csv path's file cannot be used.
    """
    p = config.plan
    paths, _ = plan_paths(config.with_profile("time-optimal"))  # a recording: retimable
    fastest = timed_plan(paths, "time-optimal", 0.0, arm, p.margin, p.dt)
    limits = Limits.of(arm, p.margin)
    ratios = np.hstack(
        [ratios_along(seg.path, seg.timing, arm, limits, p.dt) for seg in fastest.segments]
    )
    t = np.concatenate(
        [
            seg.start + np.linspace(0.0, seg.timing.T, round(seg.timing.T / p.dt) + 1)
            for seg in fastest.segments
        ]
    )
    length = sum(path.length for path in paths)
    shortest = {}
    for profile in POLYNOMIALS:  # each segment its share of T, by length: the most demanding
        shortest[profile] = max(
            shortest_polynomial(path, profile, arm, limits) * length / path.length for path in paths
        )
    plan = make_plan(config, arm)  # as run and report make it
    samples = plan.sample(p.dt)
    own = limit_ratios(arm, Limits.of(arm, 1.0), *samples[4:])
    row, k = np.unravel_index(int(np.argmax(own)), own.shape)
    peak = {"constraint": CONSTRAINTS[row], "ratio": float(own[row, k]), "t": float(samples.t[k])}
    configured = {"profile": plan.profile, "T": plan.T, "peak": peak}
    phases = active_phases(t, ratios)
    return PlanTimings(p.path, length, len(paths), p.margin, fastest, phases, shortest, configured)
