"""The text of a run's files: CSV tables and JSON, numbers in their shortest round-trip form."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # annotations only: JSON and CSV text need no simulation code
    from rrp_arm.study.scenarios import ScenarioResult, Setup

PLAN_COLUMNS = (
    "t", "q1", "q2", "q3", "dq1", "dq2", "dq3", "ddq1", "ddq2", "ddq3",
    "tau1", "tau2", "tau3", "f2_axis",
    "f2_fx", "f2_fy", "f2_fz", "f2_mx", "f2_my", "f2_mz",
)  # fmt: skip
EFFORT_COLUMNS = ("t", "tau1", "tau2", "tau3")
SIMULATION_COLUMNS = (
    "t", "q1", "q2", "q3", "dq1", "dq2", "dq3", "x", "y", "z", "ee_error_ratio",
)  # fmt: skip


def _number(x: float) -> str:
    x = float(x)
    return "0.0" if x == 0.0 else repr(x)  # no "-0.0"


def csv_text(columns: Sequence[str], table: np.ndarray) -> str:
    """A CSV table: a header row of ``columns``, then ``table``'s rows."""
    lines = [",".join(columns)]
    lines.extend(",".join(_number(v) for v in row) for row in table)
    return "\n".join(lines) + "\n"


def plan_csv(setup: Setup) -> str:
    """The text of ``plan.csv`` (see :data:`PLAN_COLUMNS`)."""
    s, d = setup.samples, setup.dynamics
    table = np.column_stack([s.t, s.q, s.qd, s.qdd, d.tau, d.f2_axis, d.wrench2])
    return csv_text(PLAN_COLUMNS, table)


def simulation_csv(result: ScenarioResult) -> str:
    """The text of a simulation's ``simulation.csv`` (see :data:`SIMULATION_COLUMNS`)."""
    sim = result.simulation
    table = np.column_stack([sim.t, sim.q, sim.qd, result.p_world_ee, result.ee_error_ratio])
    return csv_text(SIMULATION_COLUMNS, table)


def efforts_csv(result: ScenarioResult) -> str:
    """The text of ``efforts.csv``: t, the efforts applied, then the controller's estimates."""
    sim = result.simulation
    columns = EFFORT_COLUMNS + tuple(sim.estimates)
    return csv_text(columns, np.column_stack([sim.t, sim.tau, *sim.estimates.values()]))


def json_text(document: Any, indent: int | None = 2) -> str:
    """Strict JSON with a stable layout (keys in insertion order); NaN and ±inf become null."""
    return json.dumps(_strict(document), indent=indent, allow_nan=False) + "\n"


def _strict(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_strict(v) for v in value]
    return value
