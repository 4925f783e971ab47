"""Section 2 of the report: feed-forward joint efforts along the plan.

Usage: ``python scripts/inverse_dynamics.py [--out out-sections/inverse-dynamics] [--force]
[--config FILE]``
"""

from _common import parse, write

from rrp_arm.io.plots import plot_torques
from rrp_arm.study.scenarios import prepare

if __name__ == "__main__":
    config, args = parse(__doc__.splitlines()[0], "out-sections/inverse-dynamics")
    setup = prepare(config)
    write(args, lambda folder: plot_torques(setup, folder))
