"""The payload mass and the base parameters from recorded motion and efforts (docs/adaptive.md)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
from scipy.interpolate import make_smoothing_spline
from scipy.linalg import qr

from rrp_arm.arm.model import ArmModel, unit_payload, with_payload
from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.exceptions import DataError, NonFiniteError, ShapeError
from rrp_arm.study.schema import IdentifyConfig

MIN_STEP = 1e-7  # [s] (10 MHz): a shorter step means the times are not in seconds
MAX_SPAN = 1e6  # longest recording [s]
MAX_POSITION = 1e3  # largest joint position of a recording [rad, m]: beyond it, not this arm's
MAX_EFFORT = 1e6  # largest effort of a recording [N·m, N]: far beyond any arm of this size
MIN_EXCITATION = 1e-6  # [N·m/kg, N/kg]: a smaller peak of y_M says nothing about M
RANK_TOL = 1e-8  # relative tolerance of the pivoted QR (of the column-scaled regressor) on the rank
# Pinocchio's dynamic parameters of one body, in order (inertia at the joint frame)
PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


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
        if len(steps) and (steps.min() < MIN_STEP or t[-1] - t[0] > MAX_SPAN):
            span = f"time steps from {steps.min():.3g} s over {t[-1] - t[0]:.3g} s"
            expected = f"steps of at least {MIN_STEP:g} s over at most {MAX_SPAN:g} s"
            raise DataError("recording", f"{span}: expected {expected} (times in seconds)")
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


@dataclass(frozen=True)
class Identification:
    """What the data say about the arm.

    Attributes:
        M: Payload mass [kg].
        M_stderr: Its standard error [kg].
        rms_residual: RMS of τ − Y π_free − M y_M per joint [N·m, N·m, N].
        rank: Rank of the full regressor (identifiable combinations).
        condition_number: Of the column-scaled base regressor [-].
        base_parameters: Name → (value, standard error, what it combines).
        unidentifiable: Parameters the motion does not excite at all.
        samples: Samples used (the differentiator's edges left out).
        differentiation: How q̇ and q̈ were obtained.
    """

    M: float
    M_stderr: float
    rms_residual: tuple[float, float, float]
    rank: int
    condition_number: float
    base_parameters: dict[str, tuple[float, float, str]]
    unidentifiable: tuple[str, ...]
    samples: int
    differentiation: str

    def to_document(self) -> dict[str, Any]:
        """The ``--json`` document."""
        return {
            "M": {"value": self.M, "stderr": self.M_stderr},
            "base_parameters": {
                name: {"value": v, "stderr": e, "combination": c}
                for name, (v, e, c) in self.base_parameters.items()
            },
            "unidentifiable": list(self.unidentifiable),
            "rank": self.rank,
            "condition_number": self.condition_number,
            "rms_residual": list(self.rms_residual),
            "samples": self.samples,
            "differentiation": self.differentiation,
        }


def min_samples(config: IdentifyConfig) -> int:
    """Fewest samples a recording needs: a differentiator window beyond the edges it drops."""
    return 2 * (config.window // 2) + config.window


def _derivatives(rec: Recording, config: IdentifyConfig) -> tuple[np.ndarray, np.ndarray, str]:
    """(q̇, q̈) of the recording, recorded or differentiated, and how."""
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
        lam = config.spline_lam or None  # 0: generalised cross-validation
        # An overflow (a huge lambda) is a failure, refused below: no warning on the way.
        with np.errstate(all="ignore"):
            try:
                splines = [make_smoothing_spline(rec.t, rec.q[:, j], lam=lam) for j in range(3)]
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise DataError(
                    "recording",
                    f"the smoothing spline fails ({exc}): expected another [identify] spline_lam "
                    "(a smaller one, or 0 to choose it by generalised cross-validation)",
                ) from None
            qd = np.column_stack([s.derivative(1)(rec.t) for s in splines])
            qdd = np.column_stack([s.derivative(2)(rec.t) for s in splines])
        how = f"smoothing spline, lambda {lam or 'by generalised cross-validation'}"
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        raise DataError(
            "recording",
            "the rates it differentiates are not finite: expected physical values (SI units)",
        )
    if rec.qd is not None:  # a run folder records velocities: only accelerations are derived
        return rec.qd, qdd, f"velocities recorded, accelerations by {how}"
    return qd, (rec.qdd if rec.qdd is not None else qdd), how


def _newey_west(score: np.ndarray, lags: int) -> float:
    """Long-run variance of a series of scores (Bartlett weights over ``lags``)."""
    score = score - score.mean()
    total = float(score @ score)
    for lag in range(1, min(lags, len(score) - 1) + 1):
        total += 2.0 * (1.0 - lag / (lags + 1)) * float(score[lag:] @ score[:-lag])
    return max(total, 0.0)


def identify(arm: ArmModel, rec: Recording, config: IdentifyConfig | None = None) -> Identification:
    """The payload mass of ``arm`` (its links known) and the base parameters, from a recording.

    A UserWarning says when M comes out negative beyond its error bar.

    Raises:
        DataError: The recording is too short, overflows the model or does not excite the payload.
    """
    config = config or IdentifyConfig()
    Y, tau, how = _regression(arm, rec, config)
    M, stderr, residual = _fit_payload(arm, Y, tau, config.window)
    if M < -2.0 * stderr:  # negative beyond its error bar: no payload explains these efforts
        warnings.warn(
            f"the payload estimate M = {M:.6g} kg is negative: the efforts are not those of this "
            "arm carrying a payload (check their units and signs, and the URDF or [arm])",
            stacklevel=2,
        )
    base = _base_parameters(Y.reshape(-1, Y.shape[2]), tau.reshape(-1))
    return Identification(
        M=M,
        M_stderr=stderr,
        rms_residual=tuple(float(v) for v in np.sqrt(np.mean(residual**2, axis=0))),  # type: ignore[arg-type]
        samples=len(tau),
        differentiation=how,
        **base,
    )


def identify_payload(
    arm: ArmModel, rec: Recording, config: IdentifyConfig | None = None
) -> tuple[float, float]:
    """The payload mass alone, as :func:`identify` finds it: (M [kg], its standard error [kg])."""
    config = config or IdentifyConfig()
    M, stderr, _ = _fit_payload(arm, *_regression(arm, rec, config)[:2], config.window)
    return M, stderr


def _regression(
    arm: ArmModel, rec: Recording, config: IdentifyConfig
) -> tuple[np.ndarray, np.ndarray, str]:
    """The regressor (N, 3, 30) and efforts (N, 3) of the samples kept, and how q was derived."""
    if len(rec.t) < min_samples(config):
        expected = f"at least {min_samples(config)} (the differentiator's window and its edges)"
        raise DataError("recording", f"{len(rec.t)} samples: expected {expected}")
    qd, qdd, how = _derivatives(rec, config)
    edge = 0 if how == "recorded" else config.window // 2  # the filters' edges are least sure
    keep = slice(edge, len(rec.t) - edge)
    q, qd, qdd, tau = rec.q[keep], qd[keep], qdd[keep], rec.tau[keep]
    data = arm.model.createData()
    regressor = pin.computeJointTorqueRegressor  # of each sample, stacked: (N, 3, 30)
    with np.errstate(all="ignore"):
        Y = np.stack([regressor(arm.model, data, *x).copy() for x in zip(q, qd, qdd, strict=True)])
    if not np.all(np.isfinite(Y)):
        raise DataError("recording", "the regressor overflows: expected physical rates")
    return Y, tau, how


def _parameters(model: pin.Model) -> np.ndarray:
    return np.concatenate([inertia.toDynamicParameters() for inertia in list(model.inertias)[1:]])


@np.errstate(all="ignore")  # overflow is checked: a DataError, never a NaN passed on
def _fit_payload(
    arm: ArmModel, Y: np.ndarray, tau: np.ndarray, lags: int
) -> tuple[float, float, np.ndarray]:
    """Weighted least squares of r = τ − Y π_free ≈ M y_M: M, its Newey–West error, r − M y_M."""
    y = Y @ _parameters(unit_payload(arm).model)
    r = tau - Y @ _parameters(with_payload(arm, 0.0).model)
    excitation = float(np.sum(y * y))
    if not np.isfinite(excitation) or not np.all(np.isfinite(r)):
        raise DataError(
            "recording",
            "the efforts or the motion overflow the model: expected physical values (SI units)",
        )
    if np.abs(y).max(initial=0.0) <= MIN_EXCITATION:
        raise DataError(
            "recording",
            "the motion does not move the payload against gravity or accelerate it: "
            "expected a motion that excites it",
        )
    M = float(np.sum(y * r) / excitation)
    sigma = np.sqrt(np.mean((r - M * y) ** 2, axis=0))  # first pass: each joint's noise
    w = 1.0 / np.maximum(sigma, 1e-12 * np.abs(r).max(initial=1.0)) ** 2
    information = float(np.sum(w * y * y))
    M = float(np.sum(w * y * r) / information)
    residual = r - M * y
    score = np.sum(w * y * residual, axis=1)  # one per sample
    stderr = float(np.sqrt(_newey_west(score, lags)) / information)
    if not (np.isfinite(M) and np.isfinite(stderr)):
        raise DataError(
            "recording", "the least-squares fit is not finite: expected physical values (SI units)"
        )
    return M, stderr, residual


def _base_parameters(W: np.ndarray, tau: np.ndarray) -> dict[str, Any]:
    """The fields of :class:`Identification` that the stacked regressor (3N, 30) gives."""
    names = [f"{p}_{joint}" for joint in JOINT_NAMES for p in PARAMETER_NAMES]
    norms = np.linalg.norm(W, axis=0)
    seen = norms > RANK_TOL * norms.max()  # not empty: the payload fit refuses a zero regressor
    Ws = W[:, seen] / norms[seen]
    _, R, order = qr(Ws, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > RANK_TOL * diag[0]))
    cols = np.flatnonzero(seen)
    independent, dependent = cols[order[:rank]], cols[order[rank:]]
    # W_dep = W_ind K: each base parameter is π_ind + K π_dep.
    W_base = W[:, independent]
    K = np.linalg.lstsq(W_base, W[:, dependent], rcond=None)[0]
    values, *_ = np.linalg.lstsq(W_base, tau, rcond=None)
    residual = tau - W_base @ values
    dof = max(len(tau) - rank, 1)
    covariance = np.linalg.pinv(W_base.T @ W_base) * float(residual @ residual) / dof
    base = {}
    for i, col in enumerate(independent):
        terms = [
            f"{K[i, j]:+.6g} {names[d]}" for j, d in enumerate(dependent) if abs(K[i, j]) > 1e-9
        ]
        combination = " ".join([names[col], *terms])
        base[names[col]] = (float(values[i]), float(np.sqrt(covariance[i, i])), combination)
    return {
        "rank": rank,
        "condition_number": float(np.linalg.cond(W_base / np.linalg.norm(W_base, axis=0))),
        "base_parameters": base,
        "unidentifiable": tuple(names[c] for c in np.flatnonzero(~seen)),
    }
