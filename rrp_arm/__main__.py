"""``python -m rrp_arm`` and the ``rrp-arm`` console script: the command line, Ctrl-C included."""

import signal
import sys


def main() -> int:
    """Run ``rrp_arm.app.cli.main``; a Ctrl-C while it loads ends in one line, exit 130."""
    # A Ctrl-C inside an extension's import would come out as that library's ImportError, with a
    # traceback: while the libraries load, it is only noted.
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
