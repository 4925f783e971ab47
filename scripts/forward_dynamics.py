"""Sections 4 to 6 of the report: forward dynamics of the three scenarios.

Usage: ``python scripts/forward_dynamics.py [--out out-sections/forward-dynamics] [--force]
[--config FILE]``
"""

from pathlib import Path

from _common import parse, write

from rrp_arm.io.plots import plot_ee_error, plot_joints
from rrp_arm.study.scenarios import run_study


def draw(folder: Path) -> list[Path]:
    """Each scenario's joint and tip-error figures, in ``folder/<scenario>/``."""
    figures = (plot_joints, plot_ee_error)
    return [
        path
        for result in results
        for plot in figures
        for path in plot(result, folder / result.name)
    ]


if __name__ == "__main__":
    config, args = parse(__doc__.splitlines()[0], "out-sections/forward-dynamics")
    results = run_study(config).results()
    write(args, draw)
    for result in results:
        print(f"{result.name}: {result.status}, max error ratio {result.ee_error_ratio.max():.3e}")
