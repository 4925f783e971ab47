"""``python -m rrp_arm`` and the ``rrp-arm`` console script: the command line, Ctrl-C included.

Loading the libraries (Pinocchio, SciPy) takes about half a second before the command line's
signal handlers exist; a Ctrl-C then would print Python's traceback. This module imports
nothing heavy itself, so it can catch it.
"""

import signal
import sys


def main() -> int:
    """Run ``rrp_arm.app.cli.main``; a Ctrl-C while it loads ends in one line, exit 130."""
    try:
        from rrp_arm.app.cli import main as run

        return run()
    except KeyboardInterrupt:  # before the command line handles signals itself
        print("rrp-arm: interrupted by SIGINT", file=sys.stderr)
        return 128 + signal.SIGINT


if __name__ == "__main__":
    sys.exit(main())
