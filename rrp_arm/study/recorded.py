"""Read recordings: for identification (a CSV file or a run folder), and a plan's motion."""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from pathlib import Path

import numpy as np

from rrp_arm._validation import read_input_text
from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.exceptions import DataError
from rrp_arm.study.recording import (
    MAX_EFFORT,
    MAX_GCV_SAMPLES,
    MAX_POSITION,
    MAX_STEP,
    MIN_STEP,
    Recording,
)

REQUIRED = ("t", "q1", "q2", "q3", "tau1", "tau2", "tau3")
OPTIONAL = (("dq1", "dq2", "dq3"), ("ddq1", "ddq2", "ddq3"))
ALIASES = {
    alias: f"{prefix}{k}"
    for k, joint in enumerate(JOINT_NAMES, start=1)
    for prefix, alias in zip(
        ("q", "tau", "dq", "ddq"),
        (joint, f"tau_{joint}", f"dq_{joint}", f"ddq_{joint}"),
        strict=True,
    )
}
"""A column may be named after its joint: theta1 for q1, tau_d3 for tau3, dq_theta2 for dq2."""
BOUNDS = {f"{p}{k}": b for k in (1, 2, 3) for p, b in (("q", MAX_POSITION), ("tau", MAX_EFFORT))}
UNITS = {"q": "rad or m", "tau": "N·m or N"}
MIN_MOTION_SAMPLES = 5  # a smoothing spline's fewest
MAX_ROWS = 1_000_000  # samples (1000 s at 1 kHz): a bound on memory and time
MAX_ROW_BYTES = 13 * 25  # t, q, τ, q̇, q̈: 13 values of up to 24 characters, each with its comma
MAX_BYTES = MAX_ROWS * MAX_ROW_BYTES  # largest recording read [bytes]: a million such rows


def _table(path: Path, needed: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The named columns of a CSV file as float arrays, every value checked."""
    try:
        text = read_input_text(path, MAX_BYTES)
    except UnicodeDecodeError:
        raise DataError(str(path), "not UTF-8 text: expected a CSV file") from None
    except ValueError as exc:  # a folder, or too large
        raise DataError(str(path), f"{exc}: expected a CSV file") from None
    except OSError as exc:
        raise DataError(str(path), f"cannot read it ({exc.strerror or exc})") from None
    try:
        # Quotes are data, not syntax: an unclosed one cannot swallow the rest of the file.
        rows = csv.reader(io.StringIO(text, newline=""), quoting=csv.QUOTE_NONE)
        named = [name.strip() for name in next(rows, [])]
        if len(named) == 1 and any(sep in named[0] for sep in ";\t|"):
            raise DataError(str(path), f"header {named[0][:40]!r}: expected comma-separated values")
        header = [ALIASES.get(name, name) for name in named]
        twice = sorted(name for name, n in Counter(header).items() if name and n > 1)
        if twice:
            listed = ", ".join(twice[:5]) + (
                f" and {len(twice) - 5} more" if len(twice) > 5 else ""
            )
            raise DataError(
                str(path),
                f"column(s) {listed} more than once (a joint's name counts as its "
                "number): expected each column once",
            )
        missing = [name for name in needed if name not in header]
        if missing:
            raise DataError(
                str(path),
                f"missing column(s) {', '.join(missing)}: "
                f"expected a header with {', '.join(needed)}",
            )
        optional = [name for group in OPTIONAL for name in group if name in header]
        index = {name: header.index(name) for name in (*needed, *optional)}
        columns: dict[str, list[float]] = {name: [] for name in index}
        for line, row in enumerate(rows, start=2):
            if line - 1 > MAX_ROWS:
                raise DataError(str(path), f"more than {MAX_ROWS} samples: expected fewer")
            if not row:
                continue
            if len(row) > len(named):  # a short row is named by the column it lacks, below
                expected = f"expected {len(named)}, as its header"
                raise DataError(str(path), f"row {line} has {len(row)} values: {expected}")
            for name in columns:
                columns[name].append(_number(path, line, named[index[name]], row, index[name]))
    except csv.Error as exc:
        raise DataError(str(path), f"not a CSV file ({exc})") from None
    return {name: np.array(values) for name, values in columns.items()}


def _number(path: Path, line: int, name: str, row: list[str], k: int) -> float:
    if k >= len(row):
        raise DataError(str(path), f"row {line} has no {name} value: expected {k + 1} columns")
    cell = row[k] if len(row[k]) <= 40 else row[k][:37] + "..."
    try:
        if "_" in row[k]:  # Python reads 1_0 as 10; no CSV writer means that
            raise ValueError
        value = float(row[k])
    except ValueError:
        raise DataError(str(path), f"row {line}, column {name}: {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise DataError(str(path), f"row {line}, column {name}: {cell}: expected a finite number")
    canonical = ALIASES.get(name, name)  # the user's name in the message, ours for the bound
    if abs(value) > BOUNDS.get(canonical, math.inf):  # the recording's bounds, named by the row
        expected = f"at most {BOUNDS[canonical]:g} {UNITS[canonical.rstrip('123')]} in magnitude"
        raise DataError(str(path), f"row {line}, column {name}: {cell}: expected {expected}")
    return value


def _stack(table: dict[str, np.ndarray], names: tuple[str, ...]) -> np.ndarray:
    return np.column_stack([table[name] for name in names])


def _optional(path: Path, table: dict[str, np.ndarray], names: tuple[str, ...]):
    present = [name for name in names if name in table]
    if not present:
        return None
    if len(present) != len(names):
        raise DataError(
            str(path),
            f"columns {', '.join(present)} without the others: "
            f"expected {', '.join(names)} together",
        )
    return _stack(table, names)


def read_recording(source: str | Path, min_samples: int) -> Recording:
    """Read a recording of at least ``min_samples`` samples from a CSV file or a run folder.

    Raises:
        DataError: The file or folder cannot be used.
    """
    path = Path(source)
    if path.is_dir():
        missing = [n for n in ("simulation.csv", "efforts.csv") if not (path / n).is_file()]
        if missing:
            raise DataError(
                str(path),
                f"no {' or '.join(missing)} in it: expected a run folder "
                "(<scenario>/<controller>/ of rrp-arm run or report)",
            )
        motion = _table(path / "simulation.csv", ("t", "q1", "q2", "q3", "dq1", "dq2", "dq3"))
        efforts = _table(path / "efforts.csv", ("t", "tau1", "tau2", "tau3"))
        if not np.array_equal(motion["t"], efforts["t"]):
            raise DataError(
                str(path),
                "simulation.csv and efforts.csv have different times: "
                "expected the two files of one run",
            )
        table = {**motion, **efforts}
        qd, qdd = _stack(table, OPTIONAL[0]), None
    else:
        table = _table(path, REQUIRED)
        qd, qdd = (_optional(path, table, names) for names in OPTIONAL)
    t = table["t"]
    if len(t) < min_samples:
        raise DataError(
            str(path),
            f"{len(t)} samples: expected at least {min_samples} "
            "(the differentiator's window, and its edges left out)",
        )
    _check_increasing(path, t)
    q, tau = _stack(table, REQUIRED[1:4]), _stack(table, REQUIRED[4:])
    try:
        return Recording(t=t, q=q, tau=tau, qd=qd, qdd=qdd)
    except DataError as exc:  # the times' unit, say: name the file
        raise DataError(str(path), exc.reason) from None


def read_motion(source: str | Path, cross_validated: bool) -> tuple[np.ndarray, np.ndarray]:
    """The times t (N,) [s] and joint positions q (N, 3) of a recorded motion's CSV file.

    A spline ``cross_validated`` takes at most :data:`MAX_GCV_SAMPLES` samples.

    Raises:
        DataError: The file cannot be used (columns t, q1, q2, q3 or the joints' names).
    """
    path = Path(source)
    if path.exists() and not path.is_file():  # a folder, a FIFO, a device: nothing to read
        raise DataError(str(path), "not a regular file: expected a CSV file")
    table = _table(path, REQUIRED[:4])
    t = table["t"]
    if len(t) > 1 and not MIN_STEP <= np.median(np.diff(t)) <= MAX_STEP:
        raise DataError(
            str(path),
            f"a median time step of {np.median(np.diff(t)):.3g} s: expected {MIN_STEP:g} to "
            f"{MAX_STEP:g} s (times in seconds, not ms, µs or ns)",
        )
    if len(t) < MIN_MOTION_SAMPLES or (cross_validated and len(t) > MAX_GCV_SAMPLES):
        most = (
            f"to {MAX_GCV_SAMPLES} (cross-validation takes 0.5 ms a sample; or a [plan] "
            "spline_lam > 0)"
            if cross_validated
            else "or more"
        )
        raise DataError(str(path), f"{len(t)} samples: expected {MIN_MOTION_SAMPLES} {most}")
    _check_increasing(path, t)
    return t, _stack(table, REQUIRED[1:4])


def _check_increasing(path: Path, t: np.ndarray) -> None:
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        where = f"t does not increase at row {k + 3} ({float(t[k + 1])!r} after {float(t[k])!r})"
        raise DataError(str(path), f"{where}: expected strictly increasing times")
