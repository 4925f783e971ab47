"""A recording of motion and efforts, checked, and its rates (docs/adaptive.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.interpolate import make_smoothing_spline

from rrp_arm.exceptions import DataError, NonFiniteError, ShapeError
from rrp_arm.study.schema import IdentifyConfig

MIN_STEP = 1e-7  # [s] (10 MHz): a shorter step means the times are not in seconds
MAX_STEP = 0.1  # largest median step [s] (10 Hz): a longer one, times in ms, µs or ns read as s
MAX_SPAN = 1e6  # longest recording [s]
MAX_POSITION = 1e3  # largest joint position of a recording [rad, m]: beyond it, not this arm's
MAX_EFFORT = 1e6  # largest effort of a recording [N·m, N]: far beyond any arm of this size
MAX_GCV_SAMPLES = 5000  # SciPy's cross-validation of the spline loops in Python, 0.5 ms a sample


@dataclass(frozen=True)
class Recording:
    """Recorded motion and efforts, one row per sample.

    Attributes:
        t: Times [s], strictly increasing, shape (N,).
        q: Joint positions [rad, rad, m], shape (N, 3).
        tau: Efforts [N·m, N·m, N], shape (N, 3).
        qd: Velocities, shape (N, 3), or None (then differentiated).
        qdd: Accelerations, shape (N, 3), or None (then differentiated).
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    qd: np.ndarray | None = None
    qdd: np.ndarray | None = None

    def __post_init__(self) -> None:
        """Refuse bad shapes (ShapeError), NaN (NonFiniteError) and implausible data (DataError)."""
        t = _real("t", self.t)
        if t.ndim != 1:
            raise ShapeError("t", (-1,), t.shape)
        object.__setattr__(self, "t", t)
        for name in ("q", "tau", "qd", "qdd"):
            if getattr(self, name) is None and name in ("qd", "qdd"):
                continue
            value = _real(name, getattr(self, name))
            if value.shape != (len(t), 3):
                raise ShapeError(name, (len(t), 3), value.shape)
            object.__setattr__(self, name, value)
        for name in ("t", "q", "tau", "qd", "qdd"):
            value = getattr(self, name)
            if value is not None and not np.all(np.isfinite(value)):
                raise NonFiniteError(name, "NaN or infinite entries")
        steps = np.diff(t)
        if np.any(steps <= 0.0):
            raise DataError("recording", "t does not increase: expected strictly increasing times")
        if len(steps) and (
            steps.min() < MIN_STEP or np.median(steps) > MAX_STEP or t[-1] - t[0] > MAX_SPAN
        ):
            span = f"time steps from {steps.min():.3g} s, median {np.median(steps):.3g} s"
            raise DataError(
                "recording",
                f"{span}, over {t[-1] - t[0]:.3g} s: expected steps of at least {MIN_STEP:g} s, "
                f"a median one of at most {MAX_STEP:g} s, over at most {MAX_SPAN:g} s "
                "(times in seconds, not ms, µs or ns)",
            )
        # Not the joint limits: a simulated arm may run past them (nothing stops it there).
        outside = np.abs(self.q) > MAX_POSITION
        if outside.any():
            k, j = np.argwhere(outside)[0]
            where = f"sample {k}: q{j + 1} = {self.q[k, j]:.6g}"
            raise DataError("recording", f"{where}: expected at most {MAX_POSITION:g} rad or m")
        if np.abs(self.tau).max(initial=0.0) > MAX_EFFORT:
            peak = f"efforts up to {np.abs(self.tau).max():.3g}"
            raise DataError("recording", f"{peak}: expected at most {MAX_EFFORT:g} N·m or N")


def _real(name: str, value: npt.ArrayLike) -> np.ndarray:
    try:
        if np.iscomplexobj(value):
            raise TypeError("complex")
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise DataError("recording", f"{name}: expected an array of real numbers") from None


def min_samples(config: IdentifyConfig) -> int:
    """Fewest samples a recording needs: a differentiator window beyond the edges it drops."""
    return 2 * (config.window // 2) + config.window


def derivatives(rec: Recording, config: IdentifyConfig) -> tuple[np.ndarray, np.ndarray, str]:
    """(q̇ [rad/s, rad/s, m/s], q̈ [rad/s², rad/s², m/s²]) of the recording, and how obtained.

    Raises:
        DataError: The differentiator does not apply to these samples, or fails.
    """
    if rec.qd is not None and rec.qdd is not None:
        return rec.qd, rec.qdd, "recorded"
    dt = np.diff(rec.t)
    uniform = bool(np.allclose(dt, dt.mean(), rtol=1e-6, atol=0.0))
    method = config.method if config.method != "auto" else ("savgol" if uniform else "spline")
    if method == "savgol":
        if not uniform:
            raise DataError(
                "recording",
                "samples not uniform in time: expected uniform ones for "
                '[identify] method = "savgol" (or "spline", "auto")',
            )
        from scipy.signal import savgol_filter  # half a second to import: only when used

        w, p, h = config.window, config.polyorder, float(dt.mean())
        qd = savgol_filter(rec.q, w, p, deriv=1, delta=h, axis=0)
        qdd = savgol_filter(rec.q, w, p, deriv=2, delta=h, axis=0)
        how = f"Savitzky-Golay, window {w} samples, polynomial order {p}"
    else:
        qd, qdd, how = _spline(rec, config.spline_lam)
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        raise DataError(
            "recording",
            "the rates it differentiates are not finite: expected physical values (SI units)",
        )
    if rec.qd is not None:  # a run folder records velocities: only accelerations are derived
        return rec.qd, qdd, f"velocities recorded, accelerations by {how}"
    return qd, (rec.qdd if rec.qdd is not None else qdd), how


def _spline(rec: Recording, lam: float) -> tuple[np.ndarray, np.ndarray, str]:
    """A smoothing spline's rates: linear in the samples for a given lambda, not otherwise."""
    if not lam and len(rec.t) > MAX_GCV_SAMPLES:
        raise DataError(
            "recording",
            f"{len(rec.t)} uneven samples: expected at most {MAX_GCV_SAMPLES} for the smoothing "
            "spline's cross-validation (or an [identify] spline_lam > 0, or uniform samples)",
        )
    # An overflow (a huge lambda) is a failure, refused below: no warning on the way.
    with np.errstate(all="ignore"):
        try:
            splines = [make_smoothing_spline(rec.t, rec.q[:, j], lam=lam or None) for j in range(3)]
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise DataError(
                "recording",
                f"the smoothing spline fails ({exc}): expected another [identify] spline_lam "
                "(a smaller one, or 0 to choose it by generalised cross-validation)",
            ) from None
        qd = np.column_stack([s.derivative(1)(rec.t) for s in splines])
        qdd = np.column_stack([s.derivative(2)(rec.t) for s in splines])
    return qd, qdd, f"smoothing spline, lambda {lam or 'by generalised cross-validation'}"
