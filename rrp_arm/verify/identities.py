"""Identities any rigid-body model satisfies, checked with Pinocchio (a failure: a broken model)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from rrp_arm._validation import as_count
from rrp_arm.exceptions import ParameterError

EXACT_RTOL = 1e-10  # relative tolerance of the identities computed without finite differences
FD_RTOL = 1e-6  # relative tolerance of the two identities that use central differences
_TOLERANCES = dict.fromkeys(("symmetry", "aba_inverts_rnea", "nle_equals_rnea"), EXACT_RTOL)
_TOLERANCES |= dict.fromkeys(("skew", "energy_balance"), FD_RTOL)
FD_STEP = 1e-5  # [s] of the central differences: truncation error ~ step², round-off ~ 1e-16/step


@dataclass(frozen=True)
class IdentityReport:
    """Worst cases of the identities over the sampled states, each residual relative."""

    model_name: str
    states: int
    symmetry: float  #: ‖H − Hᵀ‖ / ‖H‖
    min_eigenvalue: float  #: of H over the states (must be > 0) [model units]
    aba_inverts_rnea: float  #: ‖aba(q, v, rnea(q, v, a)) − a‖ / ‖a‖
    nle_equals_rnea: float  #: ‖nle(q, v) − rnea(q, v, 0)‖ / ‖rnea(q, v, 0)‖
    skew: float  #: ‖S + Sᵀ‖ / (‖Ḣ‖ + 2‖C‖) with S = Ḣ − 2C
    energy_balance: float  #: |dE/dt − q̇ᵀτ| / (‖q̇‖ ‖τ‖)

    def failures(self) -> list[str]:
        """The identities that do not hold, one line each (empty if all hold)."""
        out = [
            f"{name}: {getattr(self, name):.3e} > {tol:.0e}"
            for name, tol in _TOLERANCES.items()
            if not getattr(self, name) <= tol  # NaN fails
        ]
        if not self.min_eigenvalue > 0:
            out.append(f"min_eigenvalue: {self.min_eigenvalue:.3e} <= 0 (H not positive definite)")
        return out

    @property
    def passed(self) -> bool:
        """Whether every identity holds within its tolerance."""
        return not self.failures()


def _relative(residual: ArrayLike, reference: ArrayLike) -> float:
    """‖residual‖ / ‖reference‖, 0 when both are 0."""
    num, den = float(np.linalg.norm(residual)), float(np.linalg.norm(reference))
    if den > 0:
        return num / den
    return 0.0 if num == 0 else float("inf")


def _energy_along(model: pin.Model, data: pin.Data, q, v, qdd, t: float) -> float:
    """Energy at time t on q(t) = q ⊕ (t v + t²/2 q̈), v(t) = v + t q̈."""
    q_t = pin.integrate(model, q, t * v + 0.5 * t**2 * qdd)
    kinetic = pin.computeKineticEnergy(model, data, q_t, v + t * qdd)
    return kinetic + pin.computePotentialEnergy(model, data, q_t)


def check_identities(model: pin.Model, *, samples: int = 20, seed: int = 0) -> IdentityReport:
    """Check any Pinocchio model at ``samples`` >= 1 random states (else ParameterError)."""
    if not isinstance(model, pin.Model):
        raise ParameterError("model", model, "a pinocchio.Model")
    as_count("samples", samples, 1)
    rng = np.random.default_rng(seed)
    data = model.createData()
    worst = dict.fromkeys(_TOLERANCES, 0.0)
    min_eig = np.inf
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    span = upper - lower
    bounded = np.all(np.isfinite(span)) and np.all((span > 0) & (span < 1e3))
    for _ in range(samples):
        if model.nq == model.nv and bounded:
            q = rng.uniform(lower, upper)
        else:  # continuous, free-flyer, ... joints or no limits: from neutral, in the tangent space
            q = pin.integrate(model, pin.neutral(model), rng.uniform(-1.0, 1.0, model.nv))
        v = rng.uniform(-1.0, 1.0, model.nv)
        a = rng.uniform(-1.0, 1.0, model.nv)
        # The matrix as the binding returns it: symmetry is part of what is checked.
        H = pin.crba(model, data, q).copy()
        min_eig = min(min_eig, float(np.linalg.eigvalsh(0.5 * (H + H.T))[0]))
        tau = pin.rnea(model, data, q, v, a).copy()
        a_back = pin.aba(model, data, q, v, tau).copy()
        nle = pin.nonLinearEffects(model, data, q, v).copy()
        rnea0 = pin.rnea(model, data, q, v, np.zeros(model.nv)).copy()
        C = pin.computeCoriolisMatrix(model, data, q, v).copy()
        Hdot = (
            pin.crba(model, data, pin.integrate(model, q, FD_STEP * v)).copy()
            - pin.crba(model, data, pin.integrate(model, q, -FD_STEP * v)).copy()
        ) / (2 * FD_STEP)
        S = Hdot - 2 * C
        # On the motion τ gives, to O(t³) in q and O(t²) in v: the central difference cancels both.
        tau_any = rng.uniform(-1.0, 1.0, model.nv)
        qdd = pin.aba(model, data, q, v, tau_any).copy()
        e_plus, e_minus = (_energy_along(model, data, q, v, qdd, t) for t in (FD_STEP, -FD_STEP))
        dE_dt_error = abs((e_plus - e_minus) / (2 * FD_STEP) - float(v @ tau_any))
        residuals = {
            "symmetry": _relative(H - H.T, H),
            "aba_inverts_rnea": _relative(a_back - a, a),
            "nle_equals_rnea": _relative(nle - rnea0, rnea0),
            "skew": _relative(S + S.T, np.linalg.norm(Hdot) + 2 * np.linalg.norm(C)),
            "energy_balance": _relative(dE_dt_error, np.linalg.norm(v) * np.linalg.norm(tau_any)),
        }
        worst = {name: max(worst[name], r) for name, r in residuals.items()}
    return IdentityReport(model_name=model.name, states=samples, min_eigenvalue=min_eig, **worst)
