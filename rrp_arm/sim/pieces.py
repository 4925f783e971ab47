"""``solve_ivp`` over an output grid, in pieces between the efforts' breaks.

After a non-finite state, the grid ends at the sample before it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp


def solve(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    t0: float,
    x0: np.ndarray,
    grid: np.ndarray,
    events: list[Callable[[float, np.ndarray], float]],
    options: dict[str, Any],
    breaks: np.ndarray,
) -> tuple[Any, _NonFinite | None]:
    """``solve_ivp`` from (t0, x0) over the grid (after a failure: up to the sample before it).

    Returns the solution (None if none) and the first non-finite state met, with ``t`` and ``x``.
    """

    def checked(t: float, x: np.ndarray) -> np.ndarray:
        dx = rhs(t, x)
        if not np.isfinite(dx).all():
            raise _NonFinite(t, x.copy())
        return dx

    failure = None
    for _ in range(3):
        if not len(grid) or grid[-1] <= t0:
            return None, failure
        try:
            # Its error norms overflow at extreme tolerances: it fails, with a message.
            with np.errstate(all="ignore"):
                return _pieces(checked, t0, x0, grid, events, options, breaks), failure
        except _NonFinite as exc:
            failure = failure or exc
            grid = grid[grid < exc.t]
    return None, failure


def _pieces(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    t0: float,
    x0: np.ndarray,
    grid: np.ndarray,
    events: list[Callable[[float, np.ndarray], float]],
    options: dict[str, Any],
    breaks: np.ndarray,
) -> SimpleNamespace:
    """``solve_ivp`` over the grid, restarted at each of ``breaks`` [s] (where τ may jump).

    A step across a jump in the efforts would be rejected until it is tiny; from a break on,
    the solver meets a smooth right-hand side. Returns what ``solve_ivp`` does, pieces joined.
    """
    ends = [*breaks[(breaks > t0) & (breaks < grid[-1])], grid[-1]]
    t_out: list[np.ndarray] = []
    y_out: list[np.ndarray] = []
    t_events: list[list[float]] = [[] for _ in events]
    y_events: list[list[np.ndarray]] = [[] for _ in events]
    t, x, nfev = t0, x0, 0
    for end in ends:
        # Each piece one ulp inside its breaks, so that the right-hand side the solver meets at
        # its ends is the piece's own (a break belongs to the piece after it).
        start = t if t == t0 else np.nextafter(t, math.inf)
        stop = end if end == grid[-1] else np.nextafter(end, -math.inf)
        samples = grid[(grid >= t) & (grid <= end)] if t == t0 else grid[(grid > t) & (grid <= end)]
        extra = not len(samples) or samples[-1] < end  # the state at the break, to go on from
        t_eval = np.clip(np.append(samples, end) if extra else samples, start, stop)
        # A step across the whole piece first: the solver's own first step is tiny, and it
        # would grow it again from there at every break.
        first = (
            {} if t == t0 else {"first_step": min(stop - start, options.get("max_step", math.inf))}
        )
        sol = solve_ivp(rhs, (start, stop), x, t_eval=t_eval, events=events, **options, **first)
        nfev += int(sol.nfev)
        done = len(sol.t)
        keep = done - (extra and done == len(t_eval))
        y = np.asarray(sol.y, dtype=float).reshape(len(x0), -1)  # a list if it failed at once
        t_out.append(samples[:keep])
        y_out.append(y[:, :keep])
        for k in range(len(events)):
            if sol.t_events is not None and len(sol.t_events) > k:
                t_events[k].extend(np.asarray(sol.t_events[k]).ravel())
                y_events[k].extend(sol.y_events[k])
        if sol.status != 0 or not done:
            break
        t, x = end, y[:, -1]
    return SimpleNamespace(
        t=np.concatenate(t_out),
        y=np.concatenate(y_out, axis=1),
        t_events=[np.array(e) for e in t_events],
        y_events=[np.array(e) for e in y_events],
        status=sol.status,
        message=sol.message,
        nfev=nfev,
    )


@dataclass
class _NonFinite(Exception):
    """ABA returned NaN or infinite accelerations at time t and state x."""

    t: float
    x: np.ndarray
