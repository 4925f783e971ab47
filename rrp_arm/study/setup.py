"""What every simulation of a run shares: the nominal arm, the plan and the efforts along it."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from rrp_arm.arm.dynamics import check_consistent
from rrp_arm.arm.model import ArmModel, load_arm
from rrp_arm.motion.plan import PlanDynamics, PlanSamples, StraightLinePlan, plan_dynamics
from rrp_arm.study.config import RunConfig


@dataclass(frozen=True)
class Setup:
    """What a run's simulations share.

    Attributes:
        config: The configuration.
        arm: The nominal arm (payload ``[arm] M``).
        plan: The plan.
        samples: The plan on the output grid.
        dynamics: Efforts and joint-2 reaction along the plan, for the nominal arm.
    """

    config: RunConfig
    arm: ArmModel
    plan: StraightLinePlan
    samples: PlanSamples
    dynamics: PlanDynamics

    def to_document(self) -> dict[str, Any]:
        """The plan's facts for ``summary.json`` (its definition is in the configuration)."""
        return {
            "length": self.plan.length,
            "samples": len(self.samples.t),
            "max_abs_tau": [float(v) for v in np.abs(self.dynamics.tau).max(axis=0)],
            "max_abs_f2_axis": float(np.abs(self.dynamics.f2_axis).max()),
        }


def prepare(config: RunConfig, urdf: str | os.PathLike[str] | None = None) -> Setup:
    """Load the arm, build and sample the plan, and compute the efforts along it.

    Args:
        config: The configuration.
        urdf: A URDF to load instead of rendering ``config.arm``; it must agree with it.

    Raises:
        PlanError: A or B is unreachable, or the path crosses a joint limit.
        ModelError: The URDF cannot be loaded, or disagrees with the parameters.
    """
    arm = load_arm(urdf, params=config.arm)
    if urdf is not None:
        check_consistent(arm, config.arm)
    p = config.plan
    plan = StraightLinePlan(config.arm, p.A, p.B, p.T, p.profile)
    samples = plan.sample(p.dt)
    return Setup(config, arm, plan, samples, plan_dynamics(arm, samples))
