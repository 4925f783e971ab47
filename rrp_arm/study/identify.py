"""The payload mass, joint friction and base parameters from a recording (docs/adaptive.md)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from rrp_arm.arm.model import ArmModel, unit_payload, with_payload
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER
from rrp_arm.exceptions import DataError
from rrp_arm.study.base_parameters import fit_base
from rrp_arm.study.recording import Recording, derivatives, min_samples
from rrp_arm.study.schema import IdentifyConfig

JUMP_FACTOR = 50.0  # a velocity step this many times the usual one is an impact

__all__ = ["Identification", "Recording", "identify", "identify_payload", "min_samples"]

MIN_EXCITATION = 1e-6  # [N·m/kg, N/kg]: a smaller peak of y_M says nothing about M
Triple = tuple[float, float, float]


@dataclass(frozen=True)
class Identification:
    """What the data say about the arm.

    Attributes:
        M: Payload mass [kg].
        M_stderr: Its standard error [kg].
        coulomb: Coulomb friction F_c of each joint [N·m, N·m, N] (NaN: the joint never moves).
        coulomb_stderr: Their standard errors [N·m, N·m, N].
        viscous: Viscous friction b of each joint [N·m·s/rad, N·m·s/rad, N·s/m].
        viscous_stderr: Their standard errors [N·m·s/rad, N·m·s/rad, N·s/m].
        rms_residual: RMS of τ − Y π_free − M y_M − friction per joint [N·m, N·m, N].
        rank: Rank of the recording's base regressor (the combinations it determines).
        condition_number: Of the column-scaled base regressor [-].
        base_parameters: Name → (value, standard error, what it combines, unit); the names are
            the model's (random states), the value NaN when this motion does not determine it.
        unidentifiable: Parameters the motion does not excite at all.
        implausible: Base parameters no physical arm has (a negative mass or inertia).
        samples: Samples used (the differentiator's edges left out).
        differentiation: How q̇ and q̈ were obtained.
    """

    M: float
    M_stderr: float
    coulomb: Triple
    coulomb_stderr: Triple
    viscous: Triple
    viscous_stderr: Triple
    rms_residual: Triple
    rank: int
    condition_number: float
    base_parameters: dict[str, tuple[float, float, str, str]]
    unidentifiable: tuple[str, ...]
    implausible: tuple[str, ...]
    samples: int
    differentiation: str

    def to_document(self) -> dict[str, Any]:
        """The ``--json`` document."""
        return {
            "M": {"value": self.M, "stderr": self.M_stderr},
            "friction": {
                "coulomb": {"value": list(self.coulomb), "stderr": list(self.coulomb_stderr)},
                "viscous": {"value": list(self.viscous), "stderr": list(self.viscous_stderr)},
            },
            "base_parameters": {
                name: {"value": v, "stderr": e, "unit": u, "combination": c}
                for name, (v, e, c, u) in self.base_parameters.items()
            },
            "unidentifiable": list(self.unidentifiable),
            "implausible": list(self.implausible),
            "rank": self.rank,
            "condition_number": self.condition_number,
            "rms_residual": list(self.rms_residual),
            "samples": self.samples,
            "differentiation": self.differentiation,
        }


def identify(arm: ArmModel, rec: Recording, config: IdentifyConfig | None = None) -> Identification:
    """The payload mass of ``arm`` (its links known), its friction and base parameters.

    The efforts are modelled as τ = τ_rigid + F_c ⊙ sign(q̇) + b ⊙ q̇; a joint's equation at a
    sample where it moves slower than ``[identify] min_speed`` is left out (its friction force
    is anywhere in [−F_c, F_c] there). A UserWarning says when an estimate is physically
    impossible: M, or a mass or inertia combination, negative beyond twice its standard error.

    Raises:
        DataError: The recording is too short, overflows the model or does not excite it.
    """
    config = config or IdentifyConfig()
    Y, tau, qd, how = _regression(arm, rec, config)
    theta, stderr, residual, X, moving = _fit(arm, Y, tau, qd, config)
    M, M_stderr = float(theta[0]), float(stderr[0])
    if M < -2.0 * M_stderr:  # negative beyond its error bar: no payload explains these efforts
        warnings.warn(
            f"the payload estimate M = {M:.6g} kg is negative: the efforts are not those of this "
            "arm carrying a payload (check their units and signs, and the URDF or [arm])",
            stacklevel=2,
        )
    base = fit_base(arm.model, Y[moving], tau[moving], X[moving][:, 1:])
    implausible = base.pop("implausible")
    if implausible:
        warnings.warn(
            f"physically impossible estimates (a mass or inertia combination below zero): "
            f"{', '.join(implausible)}; check the efforts' units and signs, and the model",
            stacklevel=2,
        )
    rms = np.sqrt(np.sum(residual**2, axis=0) / np.maximum(moving.sum(axis=0), 1))
    return Identification(
        M=M,
        M_stderr=M_stderr,
        coulomb=_triple(theta[1:4]),
        coulomb_stderr=_triple(stderr[1:4]),
        viscous=_triple(theta[4:]),
        viscous_stderr=_triple(stderr[4:]),
        rms_residual=_triple(rms),
        implausible=implausible,
        samples=len(tau),
        differentiation=how,
        **base,
    )


def _triple(values: np.ndarray) -> Triple:
    return (float(values[0]), float(values[1]), float(values[2]))


def identify_payload(
    arm: ArmModel, rec: Recording, config: IdentifyConfig | None = None
) -> tuple[float, float]:
    """The payload mass alone, as :func:`identify` finds it: (M [kg], its standard error [kg])."""
    config = config or IdentifyConfig()
    theta, stderr, *_ = _fit(arm, *_regression(arm, rec, config)[:3], config)
    return float(theta[0]), float(stderr[0])


def _regression(
    arm: ArmModel, rec: Recording, config: IdentifyConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """The regressor (N, 3, 30), efforts (N, 3) and q̇ (N, 3) of the samples kept, and how."""
    if len(rec.t) < min_samples(config):
        expected = f"at least {min_samples(config)} (the differentiator's window and its edges)"
        raise DataError("recording", f"{len(rec.t)} samples: expected {expected}")
    qd, qdd, how = derivatives(rec, config)
    edge = 0 if how == "recorded" else config.window // 2  # the filters' edges are least sure
    keep = np.zeros(len(rec.t), dtype=bool)
    keep[edge : len(rec.t) - edge] = True
    # On a stop the stop's effort is not recorded, and an impact's velocity jump spoils the
    # rates a window around it: those samples are left out.
    on_stop = np.any(np.isclose(rec.q, Q_LOWER, rtol=0, atol=1e-9), axis=1)
    on_stop |= np.any(np.isclose(rec.q, Q_UPPER, rtol=0, atol=1e-9), axis=1)
    on_stop[1:] |= _velocity_jumps(rec)
    keep &= np.convolve(on_stop, np.ones(2 * edge + 1), mode="same") == 0
    if keep.sum() < 2 * config.window:
        raise DataError(
            "recording",
            f"{keep.sum()} samples off the joint stops: expected at least {2 * config.window}",
        )
    q, qd, qdd, tau = rec.q[keep], qd[keep], qdd[keep], rec.tau[keep]
    data = arm.model.createData()
    regressor = pin.computeJointTorqueRegressor  # of each sample, stacked: (N, 3, 30)
    with np.errstate(all="ignore"):
        Y = np.stack([regressor(arm.model, data, *x).copy() for x in zip(q, qd, qdd, strict=True)])
    if not np.all(np.isfinite(Y)):
        raise DataError("recording", "the regressor overflows: expected physical rates")
    return Y, tau, qd, how


def _velocity_jumps(rec: Recording) -> np.ndarray:
    """Which steps between samples (N − 1,) an impact makes: a velocity step far above the usual.

    A bounce off a stop never samples the stop, but its velocity jumps by the impact in one
    step, where a smooth motion's steps are a sample's worth of acceleration.
    """
    v = rec.qd if rec.qd is not None else np.gradient(rec.q, rec.t, axis=0)
    step = np.abs(np.diff(v, axis=0))
    usual = np.median(step, axis=0) + 1e-3 * np.abs(v).max(axis=0) + 1e-12
    return np.asarray((step > JUMP_FACTOR * usual).any(axis=1))


def _parameters(model: pin.Model) -> np.ndarray:
    return np.concatenate([inertia.toDynamicParameters() for inertia in list(model.inertias)[1:]])


@np.errstate(all="ignore")  # overflow is checked: a DataError, never a NaN passed on
def _fit(
    arm: ArmModel, Y: np.ndarray, tau: np.ndarray, qd: np.ndarray, config: IdentifyConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weighted least squares of r = τ − Y π_free ≈ M y_M + F_c ⊙ sign(q̇) + b ⊙ q̇.

    Returns:
        θ = (M, F_c, b) (7,), its standard errors (7,), the residual (N, 3) (zero where left
        out), the design (N, 3, 7) and which equations were kept (N, 3).
    """
    y = Y @ _parameters(unit_payload(arm).model)
    r = tau - Y @ _parameters(with_payload(arm, 0.0).model)
    if not np.isfinite(np.sum(y * y)) or not np.all(np.isfinite(r)):
        raise DataError(
            "recording",
            "the efforts or the motion overflow the model: expected physical values (SI units)",
        )
    moving = np.abs(qd) > config.min_speed
    if np.abs(y).max(initial=0.0) > MIN_EXCITATION and not moving.any():
        # At rest, friction is anywhere in [−F_c, F_c]: M would rest on a static misfit.
        raise DataError(
            "recording",
            f"no joint moves faster than [identify] min_speed = {config.min_speed:g} rad/s or "
            "m/s: expected a motion that excites the arm",
        )
    if np.abs(y * moving).max(initial=0.0) <= MIN_EXCITATION:
        raise DataError(
            "recording",
            "the motion does not move the payload against gravity or accelerate it: "
            "expected a motion that excites it",
        )
    eye = np.eye(3)
    X = np.concatenate([y[..., None], eye * np.sign(qd)[..., None], eye * qd[..., None]], axis=2)
    X, r = X * moving[..., None], r * moving
    cols = np.flatnonzero(np.any(X != 0.0, axis=(0, 1)))  # a joint at rest: no friction seen
    Xc = X[..., cols]
    first = _solve(Xc, r, np.ones(3))[1]
    count = np.maximum(moving.sum(axis=0), 1)
    sigma = np.sqrt(np.sum((r - Xc @ first) ** 2, axis=0) / count)  # first pass: joint noise
    w = 1.0 / np.maximum(sigma, 1e-12 * np.abs(r).max(initial=1.0)) ** 2
    information, theta_c = _solve(Xc, r, w)
    scale = np.sqrt(np.diag(information))
    if np.linalg.cond(information / np.outer(scale, scale)) > 1e12:
        raise DataError(
            "recording",
            "the motion does not separate the payload from each joint's Coulomb and viscous "
            "friction: expected speeds that vary, both ways",
        )
    inverse = np.linalg.inv(information)
    residual = r - Xc @ theta_c
    score = np.einsum("kji,kj,j->ki", Xc, residual, w)  # one per sample
    n_equations = int(moving.sum())
    # Newey–West for the correlation the differentiator brings; never below what the residual
    # allows (a misfit the same at every sample leaves every score zero).
    floor = np.sum(w * residual**2) / max(n_equations - len(cols), 1) * np.diag(inverse)
    variance = np.maximum(np.diag(inverse @ _newey_west(score, config.window) @ inverse), floor)
    theta, stderr = np.full(7, np.nan), np.full(7, np.nan)
    theta[cols], stderr[cols] = theta_c, np.sqrt(variance)
    if not (np.all(np.isfinite(theta_c)) and np.all(np.isfinite(variance))):
        raise DataError(
            "recording", "the least-squares fit is not finite: expected physical values (SI units)"
        )
    return theta, stderr, residual, X, moving


def _solve(X: np.ndarray, r: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The information matrix of equations X θ ≈ r, each joint weighted by w, and θ."""
    information = np.einsum("kji,kjl,j->il", X, X, w)
    rhs = np.einsum("kji,kj,j->i", X, r, w)
    return information, np.linalg.lstsq(information, rhs, rcond=None)[0]


def _newey_west(score: np.ndarray, lags: int) -> np.ndarray:
    """Long-run covariance of a series of scores (N, p) (Bartlett weights over ``lags``)."""
    score = score - score.mean(axis=0)
    total = score.T @ score
    for lag in range(1, min(lags, len(score) - 1) + 1):
        gamma = score[lag:].T @ score[:-lag]
        total += (1.0 - lag / (lags + 1)) * (gamma + gamma.T)
    return total
