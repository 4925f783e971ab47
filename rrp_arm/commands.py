"""What each ``rrp-arm`` subcommand does, once :mod:`rrp_arm.cli` has parsed its arguments.

Each handler takes the parsed arguments, calls the library, writes files and prints a summary;
it returns the exit code. Errors are raised as :class:`~rrp_arm.exceptions.RRPArmError` and
turned into one line by :func:`rrp_arm.cli.main`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
import webbrowser
from pathlib import Path

from rrp_arm.atomic import write_text_atomic
from rrp_arm.checker import run_check
from rrp_arm.config import CONTROLLER_NAMES, SCENARIO_NAMES, RunConfig, dump_toml, load_config
from rrp_arm.exceptions import OutputError
from rrp_arm.pipeline import (
    RunResults,
    SweepsInBackground,
    run,
    run_sweep,
    write_report,
    write_run,
)
from rrp_arm.progress import terminal_progress
from rrp_arm.scenarios import check_names, prepare, run_scenario
from rrp_arm.urdf import render_urdf

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


def _load_run_config(args: argparse.Namespace) -> RunConfig:
    config = load_config(args.config)
    if args.torque_interp is not None:
        config = dataclasses.replace(
            config, solver=dataclasses.replace(config.solver, torque_interp=args.torque_interp)
        )
    return config


def _print_results(results: RunResults, out: Path) -> None:
    for r in results.scenarios:
        s = r.summary()
        violation = s["limit_violation_time"]
        print(
            f"{r.name:<16} {r.controller:<16} {s['status']:<10} "
            f"max error ratio {s['max_ee_error_ratio']:.3e}  "
            f"final {s['final_ee_error_ratio']:.3e}  "
            f"limits left at {'-' if violation is None else f'{violation:.3f} s'}  "
            f"simulation {s['wall_s']:.3f} s ({s['nfev']} evaluations)"
        )
    print(f"wrote {out}")


def cmd_run(args: argparse.Namespace) -> int:
    """``rrp-arm run``: simulate the scenarios under the controllers; write DIR."""
    names = tuple(args.scenarios) or SCENARIO_NAMES
    check_names(names)
    config = _load_run_config(args)
    _refuse_existing(args.out, args.force)
    controllers = CONTROLLER_NAMES if args.controller == "all" else (args.controller,)
    results = run(config, names, urdf=args.urdf, controllers=controllers)
    write_run(results, args.out, force=args.force)
    _print_results(results, args.out)
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    """``rrp-arm report``: checker, scenarios, controllers and sweeps; write DIR and report.md."""
    config = _load_run_config(args)
    _refuse_existing(args.out, args.force)
    with SweepsInBackground(config, args.urdf) as sweeps:
        check = run_check(params=config.arm, urdf=args.urdf)
        print(check.format_table())
        results = run(config, SCENARIO_NAMES, urdf=args.urdf, controllers=CONTROLLER_NAMES)
        write_report(results, check, args.out, force=args.force, sweeps=sweeps)
    _print_results(results, args.out)
    print(f"report: {args.out / 'report.md'}")
    return EXIT_OK if check.passed else EXIT_FAILED


def cmd_view(args: argparse.Namespace) -> int:
    """``rrp-arm view``: the live meshcat viewer, until Ctrl-C."""
    from rrp_arm.live import LiveViewer, ViewerError
    from rrp_arm.viewer import meshcat_available

    if args.scenario is not None:
        check_names([args.scenario])
    if not meshcat_available():
        raise ViewerError("meshcat is not installed: install the 'viz' extra")
    config = _load_run_config(args)
    setup = prepare(config, args.urdf)
    result = run_scenario(setup, args.scenario, args.controller) if args.scenario else None
    with LiveViewer(setup.arm, zmq_url=args.zmq_url, port=args.port) as viewer:
        print(f"meshcat viewer: {viewer.url}", flush=True)
        if not args.no_open:
            webbrowser.open(viewer.url)
        try:
            if result is None:
                viewer.display(setup.samples.q[0])
                print("showing the arm at the plan's start; Ctrl-C quits", flush=True)
                _wait_forever()
            while True:
                seconds = viewer.play(result, speed=args.speed)
                print(
                    f"playing {result.name} ({result.status}, {seconds:.1f} s); "
                    "Enter replays, Ctrl-C quits",
                    flush=True,
                )
                if not _wait_for_enter():
                    _wait_forever()
        except KeyboardInterrupt:
            print("viewer closed", file=sys.stderr)
    return EXIT_OK


def _wait_for_enter() -> bool:
    """Wait for Enter on stdin; False when there is no terminal to read (EOF)."""
    try:
        input()
    except EOFError:
        return False
    return True


def _wait_forever() -> None:
    while True:  # until Ctrl-C (or SIGINT from a parent process)
        time.sleep(3600)


def _print_sweep(results, out: Path) -> None:
    s = results.summary()
    lin = s["linearisation"]
    sims = s["simulations"]
    print(
        f"{sum(sims.values())} simulations: start offset {sims['dz']} "
        f"({s['wall_s']['dz']:.2f} s), payload {sims['M']} ({s['wall_s']['M']:.2f} s), "
        f"map {sims['map']} ({s['wall_s']['map']:.2f} s)"
    )
    sigma = lin["sigma_max_position_block"]
    print(
        f"linearised open loop: largest singular value of Phi_qq(T) {sigma:.4g}, "
        f"tip amplification {lin['sigma_max_tip']:.4g} m/m"
    )
    print(f"wrote {out}")


def cmd_sweep(args: argparse.Namespace) -> int:
    """``rrp-arm sweep``: the sensitivity sweeps and the linearisation; write DIR."""
    config = _load_run_config(args)
    _refuse_existing(args.out, args.force)
    results = run_sweep(
        config, args.out, force=args.force, urdf=args.urdf, progress=terminal_progress()
    )
    _print_sweep(results, args.out)
    return EXIT_OK


def cmd_config(args: argparse.Namespace) -> int:
    """``rrp-arm config``: print the complete configuration as TOML."""
    sys.stdout.write(dump_toml(load_config(args.config)))
    return EXIT_OK


def _refuse_existing(out: Path, force: bool) -> None:
    # Checked before the work starts, and again (atomically) when the outputs are moved in.
    if out.exists() and not force:
        raise OutputError(out, "the folder exists (use --force to replace what a run writes)")


def cmd_check(args: argparse.Namespace) -> int:
    """``rrp-arm check``: Pinocchio against the closed form; exit 1 if a check fails."""
    params = load_config(args.config).arm
    report = run_check(params=params, urdf=args.urdf, samples=args.samples, seed=args.seed)
    payload = json.dumps(report.as_json_dict())
    if args.json_out is not None:
        _write(args.json_out, payload + "\n")
    print(payload if args.json else report.format_table())
    return EXIT_OK if report.passed else EXIT_FAILED


def cmd_urdf(args: argparse.Namespace) -> int:
    """``rrp-arm urdf``: render the URDF to stdout or a file."""
    text = render_urdf(load_config(args.config).arm)
    if args.out is None:
        sys.stdout.write(text)
    else:
        _write(args.out, text)
        print(f"wrote {args.out}", file=sys.stderr)
    return EXIT_OK


def _write(path: Path, text: str) -> None:
    if not path.parent.is_dir():
        raise OutputError(path, f"the folder {path.parent} does not exist")
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise OutputError(path, exc.strerror or str(exc)) from None
