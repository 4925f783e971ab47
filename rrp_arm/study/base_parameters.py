"""The arm's base parameters: the combinations of inertial parameters its dynamics can show."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from scipy.linalg import qr, svd

from rrp_arm.arm.parameters import JOINT_NAMES

# Pinocchio's dynamic parameters of one body, in order (inertia at the joint frame)
PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
UNITS = ("kg", *["kg·m"] * 3, *["kg·m²"] * 6)
NAMES = tuple(f"{p}_{joint}" for joint in JOINT_NAMES for p in PARAMETER_NAMES)
RANK_TOL = 1e-8  # relative tolerance on the singular values of a column-scaled regressor
STATES = 100  # random states whose regressor shows the model's structure
BODIES = 2000  # random physical arms (sums of point masses) that tell a combination's sign


class Structure(NamedTuple):
    """Base parameters of a model: β_i = π[independent[i]] + Σ_j K[i, j] π[dependent[j]]."""

    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray
    positive: np.ndarray  # β_i > 0 for every physical arm: a negative estimate is impossible


def structure(model: pin.Model) -> Structure:
    """The base parameters of ``model``, from its regressor at random states (seeded).

    They depend on the kinematics alone, so their names do not change from one recording (or
    its noise) to the next.
    """
    rng = np.random.default_rng(0)
    data = model.createData()
    W = np.vstack(
        [
            pin.computeJointTorqueRegressor(model, data, *rng.uniform(-1.0, 1.0, (3, model.nv)))
            for _ in range(STATES)
        ]
    )
    norms = np.linalg.norm(W, axis=0)
    seen = np.flatnonzero(norms > RANK_TOL * norms.max())
    _, R, order = qr(W[:, seen] / norms[seen], mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    rank = int(np.sum(diag > RANK_TOL * diag[0]))
    independent, dependent = seen[np.sort(order[:rank])], seen[order[rank:]]
    K = np.linalg.lstsq(W[:, independent], W[:, dependent], rcond=None)[0]
    K[np.abs(K) < 1e-9] = 0.0  # round-off, not a term of the combination
    P = np.zeros((rank, W.shape[1]))
    P[np.arange(rank), independent] = 1.0
    P[:, dependent] = K
    return Structure(independent, dependent, K, np.all(P @ _physical(rng).T > 0.0, axis=1))


def _physical(rng: np.random.Generator) -> np.ndarray:
    """Dynamic parameters (BODIES, 30) of random arms, each body four point masses [kg, m]."""
    m = rng.uniform(0.1, 1.0, (BODIES, len(JOINT_NAMES), 4))
    x, y, z = np.moveaxis(rng.normal(0.0, 0.5, (*m.shape, 3)), -1, 0)
    columns = (1, x, y, z, y * y + z * z, -x * y, x * x + z * z, -x * z, -y * z, x * x + y * y)
    return np.stack([np.sum(m * c, axis=-1) for c in columns], axis=-1).reshape(BODIES, -1)


def fit_base(model: pin.Model, W: np.ndarray, tau: np.ndarray, F: np.ndarray) -> dict[str, Any]:
    """The base parameters of ``model`` that equations τ = W π + F φ (friction φ) determine.

    Args:
        model: The arm.
        W: The regressor of each equation (one per sample and joint), shape (n, 30).
        tau: The efforts [N·m or N], shape (n,).
        F: The friction columns, shape (n, k): fitted alongside, so that π does not absorb them.

    Returns:
        The fields ``rank``, ``condition_number``, ``base_parameters`` (name → value, standard
        error, combination, unit; NaN when the motion does not determine it), ``unidentifiable``
        (parameters this motion never excites) and ``implausible`` of an Identification.
    """
    s = structure(model)
    X = np.column_stack([W[:, s.independent], F])
    norms = np.linalg.norm(X, axis=0)
    norms[norms == 0.0] = 1.0
    # Q never formed: R of [X τ] holds Qᵀτ and the residual, whatever the number of rows.
    R = qr(np.column_stack([X / norms, tau]), mode="r")[0]
    p = X.shape[1]
    U, S, Vt = svd(R[:p, :p])
    rank = int(np.sum(S > RANK_TOL * S[0]))
    theta = Vt[:rank].T @ ((U[:, :rank].T @ R[:p, p]) / S[:rank]) / norms
    dof = max(len(tau) - rank, 1)
    scale = (Vt[:rank].T / S[:rank]) / norms[:, None]
    variance = np.sum(scale**2, axis=1) * R[p, p] ** 2 / dof
    determined = np.all(np.abs(Vt[rank:]) < 1e-6, axis=0)
    nb = len(s.independent)
    S_base = svd(R[:nb, :nb], compute_uv=False)
    base_rank = int(np.sum(S_base > RANK_TOL * S_base[0]))
    base, implausible = {}, []
    for i, col in enumerate(s.independent):
        terms = [f"{k:+.6g} {NAMES[d]}" for k, d in zip(s.K[i], s.dependent, strict=True) if k]
        value, stderr = (theta[i], np.sqrt(variance[i])) if determined[i] else (np.nan, np.nan)
        unit = UNITS[col % len(PARAMETER_NAMES)]
        base[NAMES[col]] = (float(value), float(stderr), " ".join([NAMES[col], *terms]), unit)
        if s.positive[i] and value < -2.0 * stderr:
            implausible.append(f"{NAMES[col]} = {value:.3g} {unit}")
    excited = np.linalg.norm(W, axis=0)
    seen = excited > RANK_TOL * excited.max()
    return {
        "rank": base_rank,
        "condition_number": float(S_base[0] / S_base[base_rank - 1]),
        "base_parameters": base,
        "unidentifiable": tuple(NAMES[c] for c in np.flatnonzero(~seen)),
        "implausible": tuple(implausible),
    }
