"""``python -m rrp_arm`` and the ``rrp-arm`` console script: the command line, Ctrl-C included.

Loading the libraries (Pinocchio, SciPy) takes about half a second before the command line's
signal handlers exist. A Ctrl-C then is only noted, not raised: raised inside an extension's
import it would come out as that library's ImportError with Python's traceback.
"""

import signal
import sys


def main() -> int:
    """Run ``rrp_arm.app.cli.main``; a Ctrl-C while it loads ends in one line, exit 130."""
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        from rrp_arm.app.cli import main as run
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        if not received:
            return run()
    except KeyboardInterrupt:  # before the command line handles signals itself
        pass
    print("rrp-arm: interrupted by SIGINT", file=sys.stderr)
    return 128 + signal.SIGINT


if __name__ == "__main__":
    sys.exit(main())
