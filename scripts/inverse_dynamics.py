"""Section 2 of the report: feed-forward joint efforts along the plan.

Usage: ``python scripts/inverse_dynamics.py [--out out/sections] [--config FILE]``
"""

from _common import parse

from rrp_arm.io.plots import plot_torques
from rrp_arm.study.scenarios import prepare

if __name__ == "__main__":
    config, out = parse(__doc__.splitlines()[0], "out/sections")
    for path in plot_torques(prepare(config), out):
        print(f"wrote {path}")
