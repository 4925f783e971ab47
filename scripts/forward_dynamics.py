"""Sections 4 to 6 of the report: forward dynamics of the three scenarios.

Usage: ``python scripts/forward_dynamics.py [--out out/sections] [--config FILE]``
"""

from _common import parse

from rrp_arm.io.plots import plot_ee_error, plot_joints
from rrp_arm.study.run import run_study

if __name__ == "__main__":
    config, out = parse(__doc__.splitlines()[0], "out/sections")
    for result in run_study(config).results():
        for plot in (plot_joints, plot_ee_error):
            for path in plot(result, out / result.name):
                print(f"wrote {path}")
        print(f"{result.name}: {result.status}, max error ratio {result.ee_error_ratio.max():.3e}")
