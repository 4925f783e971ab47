"""Inverse dynamics along the plan: the feed-forward efforts and the reaction at joint 2."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from rrp_arm.arm.model import ArmModel
from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.motion.plan import PlanSamples

JOINT2 = JOINT_NAMES[1]


def joint_axis(arm: ArmModel, name: str) -> np.ndarray:
    """Unit axis (3,) of the joint ``name`` in its own frame, as the URDF declares it."""
    model = arm.model
    joint_id = model.getJointId(name)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    S = np.asarray(data.joints[joint_id].S).reshape(6)
    axis = S[3:] if np.linalg.norm(S[3:]) > 0 else S[:3]
    return axis / np.linalg.norm(axis)


class PlanDynamics(NamedTuple):
    """Efforts and the joint-2 reaction along the plan, per sample.

    Attributes:
        tau: Feed-forward efforts (τ1 [N·m], τ2 [N·m], f3 [N]), shape (n, 3).
        wrench2: Wrench of link 1 on link 2 in link 2's frame at joint 2 [N, N·m], shape (n, 6).
        f2_axis: Its force along joint 2's axis (0, −1, 0) [N], (n,); the report's f2(2) = −f2_axis.
    """

    tau: np.ndarray
    wrench2: np.ndarray
    f2_axis: np.ndarray


def plan_dynamics(arm: ArmModel, samples: PlanSamples) -> PlanDynamics:
    """RNEA at every plan sample of ``arm`` (the nominal payload): efforts and joint-2 wrench."""
    model = arm.model
    data = model.createData()
    j2 = model.getJointId(JOINT2)
    n = len(samples.t)
    tau = np.empty((n, 3))
    wrench2 = np.empty((n, 6))
    for k in range(n):
        tau[k] = pin.rnea(model, data, samples.q[k], samples.qd[k], samples.qdd[k])
        wrench2[k] = data.f[j2].vector  # (linear, angular)
    f2_axis = wrench2[:, :3] @ joint_axis(arm, JOINT2)
    return PlanDynamics(tau=tau, wrench2=wrench2, f2_axis=f2_axis)
