"""Load the arm's URDF into Pinocchio and make payload variants of it.

Nothing here knows a length or a mass; only gravity, which a URDF does not carry, is given.
"""

from __future__ import annotations

import math
import os
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from rrp_arm._validation import as_real, read_input_text
from rrp_arm.arm.parameters import JOINT_NAMES, ArmParameters
from rrp_arm.arm.urdf import EE_FRAME, PAYLOAD_LINK, render_urdf
from rrp_arm.exceptions import ModelError

PAYLOAD_JOINT = "payload_joint"
_JOINT_KINDS = ("JointModelRZ", "JointModelRevoluteUnaligned", "JointModelPZ")  # of JOINT_NAMES


@dataclass(frozen=True)
class ArmModel:
    """The arm as Pinocchio sees it.

    Attributes:
        model: Kinematic tree with inertias (3 joints: theta1, theta2, d3).
        visual_model: Visual geometry (cylinders and a sphere) from the URDF.
        ee_frame_id: Id of the end-effector frame ``ee``.
        payload_mass: Point mass at the tip currently in ``model`` [kg].
        source: Where the URDF came from (a path, or ``"<rendered>"``).
    """

    model: pin.Model
    visual_model: pin.GeometryModel = field(repr=False)
    ee_frame_id: int
    payload_mass: float
    source: str

    @property
    def gravity(self) -> float:
        """Magnitude of gravity along −z of the world [m/s²]."""
        return float(-self.model.gravity.linear[2])


def _validate(model: pin.Model, source: str) -> None:
    """Refuse a model that is not this arm: its joints, frames and inertias."""
    names = tuple(model.names)[1:]
    if model.nq != 3 or model.nv != 3 or names != JOINT_NAMES:
        got = ", ".join(names) or "none"
        raise ModelError(
            source,
            f"expected the joints {', '.join(JOINT_NAMES)} (nq = 3), got {got} (nq = {model.nq})",
        )
    for name, kind, joint in zip(JOINT_NAMES, _JOINT_KINDS, list(model.joints)[1:], strict=True):
        if joint.shortname() != kind:
            raise ModelError(source, f"joint {name!r} is a {joint.shortname()}, expected a {kind}")
    for frame in (EE_FRAME, PAYLOAD_LINK, PAYLOAD_JOINT):
        if not model.existFrame(frame):
            raise ModelError(source, f"no frame {frame!r}")
    # A negative or non-finite inertia makes ABA meaningless (and can make it run away).
    for name, inertia in zip(JOINT_NAMES, list(model.inertias)[1:], strict=True):
        mass, rotational = float(inertia.mass), np.asarray(inertia.inertia)
        body = f"the body of joint {name!r}"
        if not (math.isfinite(mass) and mass > 0 and np.all(np.isfinite(rotational))):
            expected = "expected a finite mass > 0 and a finite inertia"
            raise ModelError(source, f"{body} has mass {mass:g} kg: {expected}")
        if np.linalg.eigvalsh(0.5 * (rotational + rotational.T))[0] < -1e-12 * max(mass, 1.0):
            raise ModelError(
                source, f"{body} has a rotational inertia that is not positive semi-definite"
            )


def _read_urdf(path: Path) -> str:
    """The text of a URDF file, refused unless it is an XML document rooted at ``<robot>``."""
    try:
        xml = read_input_text(path)
    except UnicodeDecodeError:
        raise ModelError(str(path), "not a URDF: the file is not UTF-8 text") from None
    except (OSError, ValueError) as exc:  # ValueError: a folder, or too large
        reason = getattr(exc, "strerror", None) or exc
        raise ModelError(str(path), f"cannot read the URDF: {reason}") from None
    # Check the XML here: urdfdom would print its own multi-line parse errors on stderr.
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise ModelError(str(path), f"not a URDF: invalid XML ({exc})") from None
    if root.tag != "robot":
        raise ModelError(
            str(path), f"not a URDF: the root element is <{root.tag}>, expected <robot>"
        )
    return xml


def _parse(source: str, build, *args):
    """Call a Pinocchio URDF builder, its errors as a ModelError."""
    # Silence file descriptor 2 meanwhile: the C++ parser prints what it also raises.
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with Path(os.devnull).open("w") as devnull:
            os.dup2(devnull.fileno(), 2)
            return build(*args)
    except (ValueError, RuntimeError) as exc:
        # Pinocchio's and coal's messages say where they were thrown, then "message:" the reason.
        where = ("From file:", "in function:", "at line:")
        lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
        kept = [
            line.removeprefix("message:").strip() for line in lines if not line.startswith(where)
        ]
        reason = " ".join(kept) or "rejected by the parser"
        raise ModelError(source, f"not a valid URDF: {reason}") from None
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def load_arm(
    urdf: str | os.PathLike[str] | None = None,
    *,
    params: ArmParameters | None = None,
    gravity: float | None = None,
) -> ArmModel:
    """Load the arm into Pinocchio.

    Args:
        urdf: Path of a URDF file; if omitted, the URDF is rendered from ``params`` in memory.
        params: Parameters to render when ``urdf`` is omitted (defaults if omitted too).
        gravity: Magnitude of gravity along −z [m/s²]; defaults to ``params.g``.

    Raises:
        ModelError: The file is missing, is not a URDF, or is not this arm.
        ParameterError: ``gravity`` is negative or not finite.
    """
    p = params if params is not None else ArmParameters()
    g = as_real("g", p.g if gravity is None else gravity, "a gravity magnitude >= 0 [m/s²]", ge=0)
    source = "<rendered>" if urdf is None else str(urdf)
    xml = render_urdf(p) if urdf is None else _read_urdf(Path(urdf))
    model = _parse(source, pin.buildModelFromXML, xml)
    # Check the joints before the geometry, whose meshes another robot's URDF may not resolve.
    _validate(model, source)
    visual_model = _parse(source, pin.buildGeomFromUrdfString, model, xml, pin.GeometryType.VISUAL)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -float(g), 0.0, 0.0, 0.0]))
    return ArmModel(
        model=model,
        visual_model=visual_model,
        ee_frame_id=int(model.getFrameId(EE_FRAME)),
        # Pinocchio merges the fixed payload link into joint d3 and keeps the link's inertia on
        # the frame of the fixed joint, not on the body frame.
        payload_mass=float(model.frames[model.getFrameId(PAYLOAD_JOINT)].inertia.mass),
        source=source,
    )


def with_payload(arm: ArmModel, M: float) -> ArmModel:
    """A copy of the arm carrying a point-mass payload of ``M`` [kg] instead (``arm`` is kept).

    Raises:
        ParameterError: ``M`` is negative or not finite.
    """
    M = as_real("M", M, "a payload mass >= 0 [kg]", ge=0.0)
    return _payload_variant(arm, M, f"{arm.source} (payload {M!r} kg)")


def unit_payload(arm: ArmModel) -> ArmModel:
    """A copy of the arm with every body massless but a 1 kg payload at the tip.

    The dynamics are linear in the payload mass, so this model's efforts are the payload's
    regressor column. Only inverse dynamics make sense on it (its mass matrix is singular).
    """
    return _payload_variant(arm, 1.0, f"{arm.source} (1 kg payload alone)", alone=True)


def _payload_variant(arm: ArmModel, mass: float, source: str, alone: bool = False) -> ArmModel:
    """A copy of the arm with a tip point mass of ``mass`` [kg], the only mass if ``alone``."""
    model = arm.model.copy()
    frame_id = model.getFrameId(PAYLOAD_JOINT)
    frame = model.frames[frame_id]
    joint_id = frame.parentJoint
    payload = pin.Inertia(mass, frame.inertia.lever.copy(), np.zeros((3, 3)))
    # Frame inertias are expressed in the frame; the joint's inertia in the joint frame.
    if alone:
        for body in range(1, model.njoints):
            model.inertias[body] = pin.Inertia.Zero()
        model.inertias[joint_id] = frame.placement.act(payload)
    else:
        model.inertias[joint_id] = (
            model.inertias[joint_id]
            - frame.placement.act(frame.inertia)
            + frame.placement.act(payload)
        )
    model.frames[frame_id].inertia = payload
    return replace(arm, model=model, payload_mass=mass, source=source)
