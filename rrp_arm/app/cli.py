"""The ``rrp-arm`` command line: argument parsing, and every error as one line and an exit code."""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import traceback
import warnings
from pathlib import Path
from typing import NoReturn, get_args

from rrp_arm._process import signals_raise
from rrp_arm._version import __version__
from rrp_arm.app import commands
from rrp_arm.app.commands import EXIT_INTERNAL, EXIT_STORAGE, EXIT_USAGE
from rrp_arm.control import controller_names
from rrp_arm.exceptions import Interrupted, OutputError, RRPArmError
from rrp_arm.study.schema import DEFAULT_SCENARIOS, MAX_THREADS, SolverConfig
from rrp_arm.verify.checker import DEFAULT_SAMPLES, DEFAULT_SEED


class _Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line, without the usage."""

    def error(self, message: str) -> NoReturn:
        """Print ``rrp-arm: error: [SUBCOMMAND: ]...`` on one line and exit 2."""
        command = self.prog.removeprefix("rrp-arm").strip()
        where = f"{command}: " if command else ""
        self.exit(EXIT_USAGE, f"rrp-arm: error: {where}{one_line(message)}\n")


def _build_parser() -> argparse.ArgumentParser:
    scenarios = ", ".join(DEFAULT_SCENARIOS)
    controllers = controller_names()
    parser = _Parser(prog="rrp-arm", description="Dynamics of a 3-DoF RRP arm with Pinocchio.")
    parser.add_argument("--version", action="version", version=f"rrp-arm {__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an internal error"
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    check = sub.add_parser(
        "check",
        help="compare Pinocchio with the report's closed-form dynamics",
        description="Compare Pinocchio (from the URDF) with the report's closed form (from the "
        "parameters) at random and edge states. Exit 0 if every check passes, 1 otherwise.",
    )
    check.add_argument(
        "--samples",
        type=int_at_least(1),
        default=DEFAULT_SAMPLES,
        help=f"number of random states (default {DEFAULT_SAMPLES})",
    )
    check.add_argument(
        "--seed", type=int_at_least(0), default=DEFAULT_SEED, help="random seed (default 0)"
    )
    check.add_argument("--json", action="store_true", help="print the results as JSON")
    _add_file(check, "--json-out", "also write the JSON results to FILE")
    _add_force(check, "FILE")
    _add_file(check, "--urdf", "URDF for Pinocchio (default: rendered)")
    _add_file(check, "--config", "TOML file whose [arm] is checked")

    urdf = sub.add_parser(
        "urdf",
        help="render the arm's URDF",
        description="Render the URDF of the arm from the default parameters (or a config's [arm]).",
    )
    _add_file(urdf, "--out", "write to FILE (default: stdout)")
    _add_file(urdf, "--config", "TOML file with an [arm] table")
    _add_force(urdf, "FILE")

    run = sub.add_parser(
        "run",
        help="plan, compute the efforts and simulate the scenarios",
        description="Plan the straight line, compute the feed-forward efforts and the joint-2 "
        "reaction, and simulate each scenario (default: all of them). Writes CSV files, figures "
        "and summary.json into DIR.",
    )
    run.add_argument(
        "scenarios",
        nargs="*",
        metavar="SCENARIO",
        help=f"scenarios of the configuration (default: all; built in: {scenarios}; more "
        "from [scenarios.NAME] tables)",
    )
    _add_output(run, "out-run", torque_interp=True)
    run.add_argument(
        "--controller",
        choices=(*controllers, "all"),
        default="open-loop",
        help="controller of the simulated arm (default open-loop; all: every one)",
    )
    _add_tables_only(run, "figures, no animation pages")

    report = sub.add_parser(
        "report",
        help="the main job: checker, all scenarios and controllers, sweeps, and report.md",
        description="Run the checker, every scenario under every controller, the sweeps and the "
        "identification's noise study; write their outputs, check.json and report.md into DIR.",
    )
    _add_output(report, "out", torque_interp=True, threads=True)

    view = sub.add_parser(
        "view",
        help="watch a scenario in meshcat (live, in the browser)",
        description="Start a meshcat viewer (or connect to one), show the arm, and play the "
        "scenario's simulated motion beside the plan's translucent ghost. Without a scenario, "
        "show the arm at the plan's start. Enter replays; Ctrl-C quits.",
    )
    view.add_argument(
        "scenario",
        nargs="?",
        metavar="SCENARIO",
        help=f"a scenario of the configuration ({scenarios}, ...)",
    )
    view.add_argument(
        "--controller", choices=controllers, help="controller to run (default open-loop)"
    )
    view.add_argument("--zmq-url", metavar="URL", help="use the meshcat server at URL")
    view.add_argument("--port", type=int_at_least(1), help="web port of the server to start")
    view.add_argument("--no-open", action="store_true", help="do not open a browser")
    view.add_argument("--speed", type=positive_float, help="playback speed (default 1: real time)")
    _add_inputs(view)

    sweep = sub.add_parser(
        "sweep",
        help="sensitivity sweeps over the start offset and the payload, per controller",
        description="Sweep the start offset and the payload for the [sweep] controllers (by "
        "default every one: δz in 41 values over ±2 cm, M in 51 over 0.3 to 0.8 kg), map (δz, M) "
        "(21 × 21, open loop and computed torque), sweep the adaptive controller's gain γ (21 "
        "values from 0.1 to 1e4 kg²/J, when [sweep] controllers has adaptive), and linearise the "
        "open loop along the plan. Writes CSV files, figures and summary.json into DIR.",
    )
    _add_output(sweep, "out-sweep", threads=True)
    _add_tables_only(sweep, "figures")

    identify = sub.add_parser(
        "identify",
        help="identify the payload mass, joint friction (and base parameters) from recorded data",
        description="Least-squares identification from a recording: a CSV with columns t, q1, "
        "q2, q3, tau1, tau2, tau3 (or theta1, theta2, d3, tau_theta1, ...; optionally dq1..3, "
        "ddq1..3), or a run folder "
        "<scenario>/<controller>/. Rates not recorded come from a smoothing differentiator "
        "([identify] table).",
    )
    identify.add_argument(
        "recording",
        type=Path,
        metavar="FILE.csv|RUN_FOLDER",
        help="a CSV recording, or a run folder <scenario>/<controller>/ of rrp-arm run",
    )
    identify.add_argument("--json", action="store_true", help="print the results as JSON")
    _add_inputs(
        identify,
        urdf="URDF of the arm whose links are known (default: rendered from [arm]; with "
        "--config, its [arm] must agree with the URDF's kinematics)",
    )

    plan = sub.add_parser(
        "plan",
        help="check the path and find how fast the arm can follow it",
        description="Check [plan]'s path (inside the joint limits, reachable, no singular "
        "point) and print T for the time-optimal scaling (TOPP-RA) and the shortest quintic "
        "and cubic ones within [plan] margin of the velocity and effort limits, with the "
        "constraints active along the time-optimal one.",
    )
    plan.add_argument("--json", action="store_true", help="print the results as JSON")
    _add_inputs(plan)

    config = sub.add_parser(
        "config",
        help="print the complete default configuration as TOML",
        description="Print the complete configuration (the defaults, or FILE applied to them) as "
        "TOML, every key with its unit.",
    )
    _add_file(config, "--config", "apply FILE to the defaults")
    return parser


def _add_file(parser: _Parser, flag: str, text: str) -> None:
    parser.add_argument(flag, type=Path, metavar="FILE", help=text)


def _add_inputs(parser: _Parser, urdf: str = "URDF to use (default: rendered from [arm])") -> None:
    _add_file(parser, "--config", "TOML file over the defaults")
    _add_file(parser, "--urdf", urdf)


def _add_output(
    parser: _Parser, out: str, torque_interp: bool = False, threads: bool = False
) -> None:
    """Add ``--out DIR``, the inputs and ``--force`` (and ``--torque-interp``, ``--threads``)."""
    text = f"output folder (default: {out})"
    parser.add_argument("--out", type=Path, default=Path(out), metavar="DIR", help=text)
    _add_inputs(parser)
    _add_force(parser, "DIR")
    if torque_interp:
        parser.add_argument(
            "--torque-interp",
            choices=get_args(SolverConfig.model_fields["torque_interp"].annotation),
            help="override [solver] torque_interp: exact, or linear (the report's method)",
        )
    if threads:
        parser.add_argument(
            "--threads",
            type=int_at_least(0, MAX_THREADS),
            metavar="N",
            help="processes sharing the sweeps and the figures (0: the cores this process may "
            "run on; default: [sweep] threads)",
        )


def _add_force(parser: _Parser, what: str) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help=f"write into an existing {what} (replaces what rrp-arm wrote there)",
    )


def _add_tables_only(parser: _Parser, what: str) -> None:
    parser.add_argument(
        "--tables-only",
        action="store_true",
        help=f"write the CSV tables and summary.json only: no {what} (for scripts that read the "
        "numbers; much faster)",
    )


def int_at_least(minimum: int, maximum: int | None = None):
    """A parser of integers in ``[minimum, maximum]`` (no upper bound if ``maximum`` is None)."""
    expected = f"an integer in [{minimum}, {maximum}]"
    if maximum is None:
        expected = f"an integer >= {minimum}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    return parse


def positive_float(text: str) -> float:
    """Parse a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text}")
    return value


def not_applying(args: argparse.Namespace) -> str | None:
    """Why a flag given means nothing with the rest of the command line, if it does not."""
    if args.command == "run" and args.torque_interp and args.controller not in ("open-loop", "all"):
        return "argument --torque-interp: applies to the open loop only, not to --controller " + (
            args.controller
        )
    file = {"check": "json_out", "urdf": "out"}.get(args.command)
    if file is not None and args.force and getattr(args, file) is None:
        return f"argument --force: applies to --{file.replace('_', '-')} FILE, not given"
    if args.command == "view":
        if args.zmq_url is not None and args.port is not None:
            return "argument --port: the server at --zmq-url has its own port"
        for flag in ("controller", "speed"):
            if args.scenario is None and getattr(args, flag) is not None:
                return f"argument --{flag}: applies to a scenario's motion: name a SCENARIO"
    return None


def one_line(text: str) -> str:
    """Escape control characters (a newline in a path or a name must not break the line)."""
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in text)


def main(argv: list[str] | None = None) -> int:
    """Run the command line on ``argv`` (default: ``sys.argv[1:]``); return the exit code."""
    parser = _build_parser()
    args = parser.parse_args(argv)
    reason = not_applying(args)
    if reason is not None:
        parser.exit(EXIT_USAGE, f"rrp-arm: error: {args.command}: {one_line(reason)}\n")
    try:
        with warnings.catch_warnings(), signals_raise():
            # numpy's floating-point warnings are not the user's business: results say what failed.
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.formatwarning = lambda message, *_, **__: (
                f"rrp-arm: warning: {one_line(str(message))}\n"
            )
            return getattr(commands, f"cmd_{args.command}")(args)
    except RRPArmError as exc:
        print(f"rrp-arm: error: {one_line(str(exc))}", file=sys.stderr)
        storage = isinstance(exc, OutputError) and exc.storage
        return EXIT_STORAGE if storage else EXIT_USAGE
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        print(f"rrp-arm: interrupted by {signal.Signals(signum).name}", file=sys.stderr)
        return 128 + signum
    except BrokenPipeError:
        # stdout's reader is gone (``| head``): end quietly, and let the last flush not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except Exception as exc:
        from rrp_arm.io.output_file import STORAGE_ERRNOS

        if isinstance(exc, OSError) and exc.errno in STORAGE_ERRNOS:  # stdout on a full disk
            where = exc.filename or "the standard output"
            print(f"rrp-arm: error: cannot write {where}: {exc.strerror}", file=sys.stderr)
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second failure
            return EXIT_STORAGE
        if args.debug or os.environ.get("RRP_ARM_DEBUG", "") not in ("", "0"):
            traceback.print_exc()  # a worker's error: its own traceback is the note
        print(
            f"rrp-arm: internal error: {one_line(f'{type(exc).__name__}: {exc}')} (please "
            "report it; --debug or RRP_ARM_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL
