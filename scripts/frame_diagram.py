"""Draw the arm and its joint frames at one pose, from the URDF through Pinocchio.

The rods are the URDF's visual cylinders, placed by Pinocchio's forward kinematics, so the picture
shows what the model holds, not a sketch of it.

Usage: ``python scripts/frame_diagram.py [--out docs/img/frames.png]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin

from rrp_arm.arm.model import COLORS, load_arm

Q_SHOWN = np.array([0.5, 0.35, 0.25])  # [rad, rad, m]: a pose where every frame is visible
AXIS_LENGTH = 0.1  # [m]
AXIS_LABELS = {"theta1": "about +z", "theta2": "about -y", "d3": "along +z"}


def main() -> None:
    """Render the diagram."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/frames.png"))
    args = parser.parse_args()

    arm = load_arm()
    model, data = arm.model, arm.model.createData()
    geom_data = arm.visual_model.createData()
    pin.framesForwardKinematics(model, data, Q_SHOWN)
    pin.updateGeometryPlacements(model, data, arm.visual_model, geom_data)

    fig = plt.figure(figsize=(7.5, 7))
    ax = fig.add_subplot(projection="3d")
    for obj, placement in zip(arm.visual_model.geometryObjects, geom_data.oMg, strict=True):
        link = obj.name.rsplit("_", 1)[0]
        if hasattr(obj.geometry, "halfLength"):  # a rod: draw its axis
            half = obj.geometry.halfLength * placement.rotation[:, 2]
            ends = np.array([placement.translation - half, placement.translation + half])
            ax.plot(*ends.T, color=COLORS[link][:3], lw=5, solid_capstyle="round", label=link)
        else:  # the payload sphere
            ax.scatter(
                *placement.translation, color=COLORS[link][:3], s=150, label="payload M / ee"
            )
    for j, name in enumerate(model.names[1:], start=1):
        M = data.oMi[j]
        for k, color in enumerate(("red", "green", "blue")):
            tip = M.translation + AXIS_LENGTH * M.rotation[:, k]
            ax.plot(*zip(M.translation, tip, strict=True), color=color, lw=1)
        ax.text(*(M.translation + [0.015, -0.05, 0.0]), f"{name} ({AXIS_LABELS[name]})", fontsize=9)
    ax.scatter(0, 0, 0, color="k", s=20)
    # Left of the base: joint 1's label is right of it, at the same point.
    ax.text(-0.03, 0.0, 0.0, "world", fontsize=9, ha="right")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(
        f"RRP arm at q = ({Q_SHOWN[0]} rad, {Q_SHOWN[1]} rad, {Q_SHOWN[2]} m), from the URDF\n"
        "frames of the joints' child links: x red, y green, z blue"
    )
    ax.set_xlim(-0.3, 0.3)
    ax.set_ylim(-0.3, 0.3)
    # Few ticks on the floor's axes: their labels meet at its near corner.
    ax.set_xticks([-0.2, 0.0, 0.2])
    ax.set_yticks([-0.2, 0.0, 0.2])
    ax.set_zlim(0.0, 0.8)
    ax.set_box_aspect((0.6, 0.6, 0.8))
    ax.view_init(elev=15, azim=-100)
    fig.legend(loc="lower center", ncol=4, frameon=False)  # outside the box: it hid a tick
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=100, bbox_inches="tight")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
