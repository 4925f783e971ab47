"""The base parameters a motion identifies: the regressor's rank, combinations and their values.

A QR factorisation with column pivoting of the 30 columns (10 per body) finds them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import qr

from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.exceptions import DataError

PARAMETER_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Pinocchio's dynamic parameters of one body, in order (inertia at the joint frame)."""

RANK_TOL = 1e-8  # relative tolerance of the pivoted QR (of the column-scaled regressor) on the rank


def base_parameters(W: np.ndarray, tau: np.ndarray) -> dict[str, Any]:
    """Rank, base combinations and their least-squares values, unseen parameters.

    Args:
        W: The regressor of every sample and joint stacked, shape (3N, 30).
        tau: The efforts stacked the same way [N·m, N], shape (3N,).

    Returns:
        ``rank``, ``condition_number`` (of the column-scaled base regressor), ``base_parameters``
        (name: (value, standard error, combination)) and ``unidentifiable`` (zero columns).
    """
    names = [f"{p}_{joint}" for joint in JOINT_NAMES for p in PARAMETER_NAMES]
    norms = np.linalg.norm(W, axis=0)
    seen = norms > RANK_TOL * norms.max()
    if not seen.any():  # nothing moves: the payload fit has refused this already
        raise DataError("recording", "the regressor is zero: expected a motion")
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
