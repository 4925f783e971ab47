"""``rrp-arm check``: Pinocchio (from the URDF) against the closed form, at seeded states."""

from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rrp_arm._validation import as_count, as_real
from rrp_arm.arm import closed_form as cf
from rrp_arm.arm.dynamics import ArmDynamics
from rrp_arm.arm.model import load_arm
from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters
from rrp_arm.exceptions import ParameterError

DEFAULT_SAMPLES = 1000
DEFAULT_SEED = 0
DEFAULT_RTOL = 1e-10
MAX_SAMPLES = 1_000_000  # most random states one check compares (all are held in memory)

CHECK_NAMES: tuple[str, ...] = ("H", "C_qd", "G", "tau", "qdd", "J")  #: in the table's order
SKEW_NAMES: tuple[str, ...] = ("skew_cf", "skew_pin")  #: of Ḣ − 2C, closed form and Pinocchio

LABELS: dict[str, str] = {
    "H": "H(q)",
    "C_qd": "C(q,qd) qd",
    "G": "G(q)",
    "tau": "tau (RNEA, F_e)",
    "qdd": "qdd (ABA, F_e)",
    "J": "J_L (world)",
    "skew_cf": "Hdot-2C skew, closed form",
    "skew_pin": "Hdot-2C skew, Pinocchio",
}

# Ranges of the random q̇, q̈, τ, F_e [SI]: wide enough that every term of the dynamics matters.
QD_RANGE = np.array([2.0, 2.0, 1.0])
QDD_RANGE = np.array([5.0, 5.0, 2.0])
TAU_RANGE = np.array([5.0, 10.0, 20.0])
F_RANGE = 20.0


class States(NamedTuple):
    """States, (n, 3) each: RNEA is compared at ``qdd``, ABA at ``tau``, with tip forces [N]."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    f_world_ee: np.ndarray


def sample_states(samples: int, seed: int) -> States:
    """``samples`` seeded random states inside the joint limits, then 12 edge states."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(Q_LOWER, Q_UPPER, size=(samples, 3))
    qd = rng.uniform(-QD_RANGE, QD_RANGE, size=(samples, 3))
    q_edge = [
        [Q_UPPER[0] if moving else Q_LOWER[0], theta2, d3]
        for theta2, d3, moving in itertools.product(
            (-math.pi / 2, 0.0, math.pi / 2), (Q_LOWER[2], Q_UPPER[2]), (False, True)
        )
    ]
    qd_edge = rng.uniform(-QD_RANGE, QD_RANGE, size=(len(q_edge), 3))
    qd_edge[::2] = 0.0  # the states at rest
    total = samples + len(q_edge)
    return States(
        q=np.vstack([q, q_edge]),
        qd=np.vstack([qd, qd_edge]),
        qdd=rng.uniform(-QDD_RANGE, QDD_RANGE, size=(total, 3)),
        tau=rng.uniform(-TAU_RANGE, TAU_RANGE, size=(total, 3)),
        f_world_ee=rng.uniform(-F_RANGE, F_RANGE, size=(total, 3)),
    )


@dataclass(frozen=True)
class CheckResult:
    """A quantity's worst ‖x_pin − x_cf‖ (2-norm, Frobenius) and ratio to ‖x_cf‖ over the states."""

    name: str
    max_abs: float
    max_rel: float
    tol: float

    @property
    def passed(self) -> bool:
        """Whether the largest relative error is within tolerance (NaN fails)."""
        return bool(self.max_rel <= self.tol)

    def to_document(self) -> dict[str, float | bool | None]:
        """Plain data: max_abs, max_rel (None where not finite), tol, passed."""
        return {
            "max_abs": _finite_or_none(self.max_abs),
            "max_rel": _finite_or_none(self.max_rel),
            "tol": self.tol,
            "passed": self.passed,
        }


@dataclass(frozen=True)
class CheckReport:
    """Everything the checker found; ``n_states`` counts the random and the edge states."""

    samples: int
    seed: int
    n_states: int
    checks: tuple[CheckResult, ...]
    skew: tuple[CheckResult, ...]
    max_coriolis_matrix_diff: float
    source: str = "<rendered>"

    @property
    def passed(self) -> bool:
        """Whether every comparison and both skew checks pass."""
        return all(c.passed for c in (*self.checks, *self.skew))

    def to_document(self) -> dict:
        """Plain data, as ``check.json`` holds it (strict: no NaN, None instead)."""
        return {
            "samples": self.samples,
            "seed": self.seed,
            "edge_states": self.n_states - self.samples,
            "source": self.source,
            "checks": {c.name: c.to_document() for c in self.checks},
            "skew": {c.name: c.to_document() for c in self.skew},
            "passed": self.passed,
        }

    def format_table(self) -> str:
        """A plain-text table: quantity, max abs error, max rel error, tolerance, pass."""
        header = (
            f"{'quantity':<26} {'max abs error':>14} {'max rel error':>14} {'tolerance':>10}  pass"
        )
        rule = "-" * len(header)
        rows = [
            f"{LABELS[c.name]:<26} {c.max_abs:>14.3e} {c.max_rel:>14.3e} {c.tol:>10.0e}  "
            f"{'yes' if c.passed else 'NO'}"
            for c in (*self.checks, *self.skew)
        ]
        title = (
            f"Pinocchio ({self.source}) vs closed form: {self.samples} random states "
            f"(seed {self.seed}) + {self.n_states - self.samples} edge states"
        )
        information = (
            f"information: max |C_cf - C_pin|_F = {self.max_coriolis_matrix_diff:.3e} "
            "(C is not unique; C(q,qd) qd is what must agree)"
        )
        verdict = "all checks passed" if self.passed else "SOME CHECKS FAILED"
        return "\n".join([title, header, rule, *rows, rule, information, verdict])


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _norms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(x**2, axis=tuple(range(1, x.ndim))))


def _worst(name: str, diff: np.ndarray, ref: np.ndarray, tol: float) -> CheckResult:
    """The largest of the norms ``diff`` (n,), and of their ratios to the norms ``ref`` (n,)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(ref > 0, diff / ref, np.where(diff == 0, 0.0, np.inf))
    return CheckResult(name, float(diff.max()), float(rel.max()), tol)


def run_check(
    params: ArmParameters | None = None,
    urdf: str | os.PathLike[str] | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = DEFAULT_SEED,
    rtol: float = DEFAULT_RTOL,
) -> CheckReport:
    """Compare Pinocchio on ``urdf`` (rendered from ``params`` if None) with the closed form.

    Raises:
        ParameterError: An argument is of a wrong type or out of range (``samples`` <= 10⁶).
        ModelError: The URDF cannot be loaded as the arm.
    """
    if params is not None and not isinstance(params, ArmParameters):
        raise ParameterError(
            "params", type(params).__name__, "ArmParameters (e.g. load_config(None).arm)"
        )
    if as_count("samples", samples, 1) > MAX_SAMPLES:
        raise ParameterError("samples", samples, f"at most {MAX_SAMPLES} random states")
    as_count("seed", seed, 0)
    as_real("rtol", rtol, "a tolerance in (0, 1)", gt=0.0, lt=1.0)
    p = params if params is not None else ArmParameters()
    arm = load_arm(urdf, params=p)
    dyn = ArmDynamics(arm)
    states = sample_states(samples, seed)

    def compare(q, qd, qdd, tau, f):  # (Pinocchio's, the closed form's) at one state
        C = (dyn.coriolis_matrix(q, qd), cf.coriolis_matrix(p, q, qd))
        return {
            "H": (dyn.mass_matrix(q), cf.mass_matrix(p, q)),
            "C_qd": (C[0] @ qd, C[1] @ qd),
            "G": (dyn.gravity(q), cf.gravity_vector(p, q)),
            "tau": (dyn.inverse_dynamics(q, qd, qdd, f), cf.inverse_dynamics(p, q, qd, qdd, f)),
            "qdd": (dyn.forward_dynamics(q, qd, tau, f), cf.forward_dynamics(p, q, qd, tau, f)),
            "J": (dyn.ee_jacobian(q), cf.ee_jacobian(p, q)),
            "C": C,
            "Hdot": (dyn.mass_matrix_derivative(q, qd), cf.mass_matrix_derivative(p, q, qd)),
        }

    rows = [compare(*state) for state in zip(*states, strict=True)]
    pin_arr = {name: np.array([row[name][0] for row in rows]) for name in rows[0]}
    cf_arr = {name: np.array([row[name][1] for row in rows]) for name in rows[0]}

    checks = [
        _worst(name, _norms(pin_arr[name] - cf_arr[name]), _norms(cf_arr[name]), rtol)
        for name in CHECK_NAMES
    ]
    skew = []
    for name, arrays in zip(SKEW_NAMES, (cf_arr, pin_arr), strict=True):
        # ‖S + Sᵀ‖ for S = Ḣ − 2C, relative to ‖Ḣ‖ + 2‖C‖.
        Hdot, C = arrays["Hdot"], arrays["C"]
        S = Hdot - 2.0 * C
        residual = _norms(S + np.swapaxes(S, 1, 2))
        skew.append(_worst(name, residual, _norms(Hdot) + 2.0 * _norms(C), rtol))
    return CheckReport(
        samples=samples,
        seed=seed,
        n_states=len(rows),
        checks=tuple(checks),
        skew=tuple(skew),
        max_coriolis_matrix_diff=float(_norms(pin_arr["C"] - cf_arr["C"]).max()),
        source=arm.source,
    )
