"""Section 3 of the report: the reaction force at joint 2 along its axis.

Usage: ``python scripts/reaction_force.py [--out out/sections] [--config FILE]``
"""

from _common import parse

from rrp_arm.io.plots import plot_reaction_force
from rrp_arm.study.scenarios import prepare

if __name__ == "__main__":
    config, out = parse(__doc__.splitlines()[0], "out/sections")
    for path in plot_reaction_force(prepare(config), out):
        print(f"wrote {path}")
