"""Section 3 of the report: the reaction force at joint 2 along its axis.

Usage: ``python scripts/reaction_force.py [--out out-sections/reaction-force] [--force]
[--config FILE]``
"""

from _common import parse, write

from rrp_arm.io.plots import plot_reaction_force
from rrp_arm.study.scenarios import prepare

if __name__ == "__main__":
    config, args = parse(__doc__.splitlines()[0], "out-sections/reaction-force")
    setup = prepare(config)
    write(args, lambda folder: plot_reaction_force(setup, folder))
