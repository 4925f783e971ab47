"""Start meshcat's server (the ZeroMQ-to-WebSocket bridge) on loopback, on a chosen web port."""

from __future__ import annotations

import argparse
import sys


def main() -> None:
    """Run the bridge until killed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--port", type=int, default=None, help="web port (default: first free)")
    parser.add_argument("--parent", type=int, default=None, help="die with this process")
    args = parser.parse_args()
    if args.parent is not None:
        from rrp_arm._process import die_with_parent

        die_with_parent(args.parent)

    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        """meshcat's bridge with its web server on loopback only, not on all interfaces."""

        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kwargs: listen(port, address="127.0.0.1", **kwargs)
            return app

    try:
        bridge = LoopbackBridge(host="127.0.0.1", port=args.port)
    except OSError as exc:
        print(f"error: web port {args.port}: {exc.strerror or exc}", file=sys.stderr, flush=True)
        sys.exit(2)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        sys.exit(0)


if __name__ == "__main__":
    main()
