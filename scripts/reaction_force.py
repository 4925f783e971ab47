"""Section 3 of the report: the reaction force at joint 2 along its axis.

Usage: ``python scripts/reaction_force.py [--out out/sections] [--config FILE]``
"""

from _common import parse

from rrp_arm.io.pipeline import run
from rrp_arm.io.plots import plot_reaction_force

if __name__ == "__main__":
    config, out = parse(__doc__.splitlines()[0], "out/sections")
    (nominal,) = run(config, ["nominal"]).scenarios
    for path in plot_reaction_force(nominal, out):
        print(f"wrote {path}")
