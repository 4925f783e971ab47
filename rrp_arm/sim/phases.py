"""The continuous integrator's phases: the events that end one, and what happens at each.

A phase is a stretch of motion with a fixed set of held joints and friction directions. It ends
at the first of its terminal events (``solve_ivp`` locates it): a moving joint reaching a stop,
a joint that slips with friction coming to rest, a held joint's effort leaving its interval, or
the blow-up guard. :func:`transition` then applies the impact and sets the next phase.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from rrp_arm.arm.closed_form import LIMIT_TOL, QD_BLOWUP
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.sim.contact import Contact, Dynamics, HeldState, Joints, settled_accelerations

Event = Callable[[float, np.ndarray], float]
"""A ``solve_ivp`` event of (t [s], x = (q, q̇)); its attributes say where it stops the solver."""

Kind = tuple[Any, ...]
"""What an event means: ``("blowup",)``, ``("crossing", 2 * joint + upper)``, ``("stop", joint,
"lower" | "upper")``, ``("stick", joint)`` or ``("release", joint, "lo" | "hi")``."""

Accelerations = Callable[[float, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""q̈ (3,) at (t, x) and the efforts (3,) holding the held joints."""


def _blowup(t: float, x: np.ndarray) -> float:
    return QD_BLOWUP - math.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])


def _crossing(i: int, upper: bool) -> Event:
    def event(t: float, x: np.ndarray) -> float:
        return Q_UPPER[i] - x[i] if upper else x[i] - Q_LOWER[i]

    event.direction = -1.0  # type: ignore[attr-defined]  # solve_ivp: only on the way out
    return event


def _terminal(g: Event) -> Event:
    g.terminal, g.direction = True, -1.0  # type: ignore[attr-defined]
    return g


_terminal(_blowup)
# The guard, then a pair per joint (below lower, above upper): describe_limit's indices.
FREE_EVENTS: list[Event] = [_blowup, *(_crossing(i, u) for i in range(3) for u in (False, True))]
FREE_KINDS: list[Kind] = [("blowup",), *(("crossing", k) for k in range(6))]


def phase_events(
    joints: Joints, held: HeldState | None, accelerations: Accelerations
) -> tuple[list[Event], list[Kind]]:
    """The events of the phase that starts now, and what each means."""
    if held is None:
        return FREE_EVENTS, FREE_KINDS
    stops = bool(np.isfinite(joints.lower).any())
    events: list[Event] = list(FREE_EVENTS) if not stops else [_blowup]
    kinds: list[Kind] = list(FREE_KINDS) if not stops else [("blowup",)]
    for i in range(3):
        if held.held[i, 0]:
            for side, bound in (("lo", held.lo[i, 0]), ("hi", held.hi[i, 0])):
                if np.isfinite(bound):
                    events.append(_terminal(_release(accelerations, i, side, bound)))
                    kinds.append(("release", i, side))
            continue
        if stops:
            for side, bound in (("lower", joints.lower[i, 0]), ("upper", joints.upper[i, 0])):
                events.append(_terminal(_stop(i, side, bound)))
                kinds.append(("stop", i, side))
        if joints.friction[i, 0] > 0 and held.slip[i, 0] != 0:
            events.append(_terminal(_speed(i, held.slip[i, 0])))
            kinds.append(("stick", i))
    return events, kinds


def _stop(i: int, side: str, bound: float) -> Event:
    # Positive inside; its zero lies LIMIT_TOL beyond the stop, so that a joint leaving the stop
    # does not meet it again by rounding.
    if side == "lower":
        return lambda t, x: x[i] - bound + LIMIT_TOL
    return lambda t, x: bound - x[i] + LIMIT_TOL


def _speed(i: int, slip: float) -> Event:
    return lambda t, x: slip * x[3 + i] + 1e-12  # positive while it moves the way it slips


def _release(accelerations: Accelerations, i: int, side: str, bound: float) -> Event:
    if side == "lo":
        return lambda t, x: accelerations(t, x)[1][i] - bound
    return lambda t, x: bound - accelerations(t, x)[1][i]


def transition(
    held: HeldState,
    kind: Kind,
    t: float,
    x: np.ndarray,
    net: Callable[[float, np.ndarray], np.ndarray],
    arm: Dynamics,
) -> Contact | None:
    """Change the phase at an event of ``kind`` at (t, x), in place; the contact, if at a stop.

    ``net`` gives the efforts (3,) on the joints other than the stops' and the holding ones.
    """
    q, v = x[:3, None], x[3:, None]  # views: the impact changes x
    what, i = kind[0], kind[1]
    one = np.arange(3)[:, None] == i
    contact = None
    if what == "release":  # the holding effort reached its bound: let go that way
        f = np.where(one, -np.inf if kind[2] == "lo" else np.inf, 0.0)
        held.release(np.where(held.held & ~one, 0.0, f))
    else:
        side = kind[2] if what == "stop" else None
        stuck = one & (what == "stick")
        impulse = held.meet(arm, q, v, one & (side == "lower"), one & (side == "upper"), stuck)
        if side is not None:
            contact = Contact(t, int(i), side, float(impulse[i, 0]))
    settled_accelerations(arm, q, v, lambda: net(t, x)[:, None], held)
    return contact


def first_phase(
    held: HeldState,
    t: float,
    x: np.ndarray,
    net: Callable[[float, np.ndarray], np.ndarray],
    arm: Dynamics,
) -> list[Contact]:
    """Set the first phase at (t, x), in place: what the start holds, and its impacts."""
    q, v = x[:3, None], x[3:, None]  # views
    below, above, impulse = held.begin(arm, q, v)
    contacts = [
        Contact(t, int(i), "lower" if below[i, 0] else "upper", float(impulse[i, 0]))
        for i in np.flatnonzero(((below | above) & (impulse != 0))[:, 0])
    ]
    settled_accelerations(arm, q, v, lambda: net(t, x)[:, None], held)
    return contacts
