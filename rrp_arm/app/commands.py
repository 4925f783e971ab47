"""What each ``rrp-arm`` subcommand does with its parsed arguments; each returns the exit code."""

from __future__ import annotations

import argparse
import sys
import time
import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from tqdm import tqdm

from rrp_arm._process import Worker
from rrp_arm.arm.dynamics import resolve_threads
from rrp_arm.arm.model import render_urdf
from rrp_arm.arm.parameters import JOINT_NAMES
from rrp_arm.exceptions import DataError, ViewerError
from rrp_arm.io.layout import CHECK_FILE, PLAN_FOLDER, REPORT_FILE, SUMMARY_FILE, run_folder
from rrp_arm.io.output import OutputFolder
from rrp_arm.io.output_file import check_output_file, write_output_file
from rrp_arm.io.tables import json_text
from rrp_arm.study.config import RunConfig, dump_toml, load_config
from rrp_arm.verify.checker import run_check

if TYPE_CHECKING:
    from rrp_arm.study.sweep import SweepResults

# The simulating commands import SciPy's integrators and Matplotlib when they run (a second to
# load): --help, check, config, urdf and bad input answer without them.

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3
EXIT_STORAGE = 4


def _load_config(args: argparse.Namespace) -> RunConfig:
    config = load_config(args.config)
    if getattr(args, "torque_interp", None) is not None:
        config = config.with_changes(solver={"torque_interp": args.torque_interp})
    return config


def _print_results(summary: dict) -> None:
    """Print one line per run of a ``summary.json`` document (and a plan beyond the motors)."""
    peaks, limits = summary["plan"]["max_abs_tau"], summary["config"]["arm"]["effort_limit"]
    over = [
        f"{n} {tau:.4g} > {lim:g}"
        for n, tau, lim in zip(JOINT_NAMES, peaks, limits, strict=True)
        if tau > lim
    ]
    if over:
        print(f"the plan asks more than the motors give ({', '.join(over)}): they clip it")
    stops = summary["config"]["sim"]["stops"]
    for name, scenario in summary["scenarios"].items():
        for controller, s in scenario["controllers"].items():
            violation = s["limit_violation_time"]
            if s["contacts"]:
                limits = f"{len(s['contacts'])} contacts from {violation:.3f} s"
            elif stops:
                limits = "no contacts"
            else:
                limits = f"limits left at {'-' if violation is None else f'{violation:.3f} s'}"
            print(
                f"{name:<16} {controller:<16} {s['status']:<10} "
                f"max error ratio {s['max_ee_error_ratio']:.3e}  "
                f"final {s['final_ee_error_ratio']:.3e}  {limits}  "
                f"simulation {s['wall_s']:.3f} s ({s['nfev']} evaluations)"
            )


def cmd_run(args: argparse.Namespace) -> int:
    """``rrp-arm run``: simulate the scenarios under the controllers; write DIR."""
    from rrp_arm.io.writers import write_study
    from rrp_arm.study.scenarios import check_scenarios, resolve_controllers, run_study

    config = _load_config(args)
    names = tuple(args.scenarios) or tuple(config.scenarios)
    check_scenarios(config, names)
    controllers = resolve_controllers(args.controller, config.control.continuous)
    expected = [SUMMARY_FILE, f"{PLAN_FOLDER}/plan.csv"] + [
        (run_folder(n, c) / "simulation.csv").as_posix() for n in names for c in controllers
    ]
    with OutputFolder(args.out, force=args.force, expected=expected) as output:  # fail fast
        results = run_study(config, names, controllers, urdf=args.urdf)
        draw = not args.tables_only
        summary = write_study(results, output.stage, plots=draw, animations=draw)
        output.commit()
    _print_results(summary)
    print(f"wrote {args.out}")
    return EXIT_OK


def cmd_report(args: argparse.Namespace) -> int:
    """``rrp-arm report``: checker, scenarios, controllers and sweeps; write DIR and report.md."""
    from rrp_arm.io.layout import SWEEP_FOLDER
    from rrp_arm.io.writers import write_report
    from rrp_arm.study.scenarios import resolve_controllers, run_study

    config = _load_config(args)
    threads = resolve_threads(args.threads, config.sweep.threads)
    # [plan]'s own profile in the top folder, each other of [report] profiles in its own.
    profiles: list[str] = [
        p for p in dict.fromkeys(config.report.profiles) if p != config.plan.profile
    ]
    expected = [SUMMARY_FILE, CHECK_FILE, REPORT_FILE, f"{SWEEP_FOLDER}/{SUMMARY_FILE}"]
    expected += [f"{p}/{SUMMARY_FILE}" for p in profiles]
    with (
        OutputFolder(args.out, force=args.force, expected=expected) as output,
        # The sweeps overlap the rest, in a worker forked now: before this process starts any
        # OpenMP thread (GNU OpenMP does not survive a fork once its threads exist).
        Worker(_sweeps, (config, args.urdf, threads)) as sweeps,
    ):
        check = run_check(params=config.arm, urdf=args.urdf)
        print(check.format_table())
        controllers = resolve_controllers("all", config.control.continuous)
        results = run_study(config, None, controllers, urdf=args.urdf)
        others = {
            p: run_study(config.with_profile(p), None, controllers, args.urdf) for p in profiles
        }
        summary, timed = write_report(
            results, check, output.stage, sweeps.result, processes=threads, profiles=others
        )
        output.commit()
    _print_results(summary)
    for profile, document in timed.items():
        print(f"on the {profile} plan (T = {document['plan']['T']:g} s):")
        _print_results(document)
    print(f"wrote {args.out}")
    print(f"report: {args.out / 'report.md'}")
    return EXIT_OK if check.passed else EXIT_FAILED


def _sweeps(job: tuple[RunConfig, Path | None, int]) -> SweepResults:
    """Run the sweeps, drawing tqdm bars on stderr if it is a terminal (not in CI logs, pipes)."""
    from rrp_arm.study.scenarios import prepare
    from rrp_arm.study.sweep import run_sweeps

    config, urdf, threads = job
    bars: dict[str, tqdm] = {}

    def show(label: str, done: int, total: int) -> None:
        bar = bars.get(label)
        if bar is None:
            bar = bars[label] = tqdm(total=total, desc=f"{label:<13}", unit="step", leave=True)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    progress = show if sys.stderr.isatty() else None
    return run_sweeps(prepare(config, urdf), progress, threads=threads)


def cmd_view(args: argparse.Namespace) -> int:
    """``rrp-arm view``: the live meshcat viewer, until Ctrl-C."""
    from rrp_arm.app.live import LiveViewer, check_zmq_url
    from rrp_arm.io.animation import caption, meshcat_available
    from rrp_arm.study.scenarios import check_scenarios, prepare, run_scenario

    config = _load_config(args)
    if args.scenario is not None:
        check_scenarios(config, [args.scenario])
    if args.zmq_url is not None:
        check_zmq_url(args.zmq_url)
    if not meshcat_available():
        raise ViewerError("meshcat is not installed: install the 'viz' extra")
    setup = prepare(config, args.urdf)
    controller = args.controller or "open-loop"
    result = run_scenario(setup, args.scenario, controller) if args.scenario else None
    # A signal (Ctrl-C included) unwinds through the ``with``: the server stops.
    with LiveViewer(setup.arm, zmq_url=args.zmq_url, port=args.port) as viewer:
        print(f"meshcat viewer: {viewer.url}", flush=True)
        if not args.no_open:
            webbrowser.open(viewer.url)
        if result is None:
            viewer.display(setup.samples.q[0])
            print("showing the arm at the plan's start; Ctrl-C quits", flush=True)
            _wait_forever()
        while True:
            seconds = viewer.play(result, speed=args.speed or 1.0)
            print(
                f"playing {seconds:.1f} s of {caption(result)} Enter replays, Ctrl-C quits",
                flush=True,
            )
            try:
                input()
            except EOFError:  # no terminal to read Enter from
                _wait_forever()


def _wait_forever() -> NoReturn:
    while True:  # until Ctrl-C (or SIGINT from a parent process)
        time.sleep(3600)


def cmd_sweep(args: argparse.Namespace) -> int:
    """``rrp-arm sweep``: the sensitivity sweeps and the linearisation; write DIR."""
    from rrp_arm.io.writers import write_sweeps

    config = _load_config(args)
    threads = resolve_threads(args.threads, config.sweep.threads)
    with OutputFolder(args.out, force=args.force, expected=[SUMMARY_FILE]) as output:
        results = _sweeps((config, args.urdf, threads))
        s = write_sweeps(results, output.stage, plots=not args.tables_only, processes=threads)
        output.commit()
    lin = s["linearisation"]
    sims = s["simulations"]
    print(
        f"{sum(sims.values())} simulations in {s['wall_s']:.2f} s ({s['threads']} "
        f"process{'es' if s['threads'] > 1 else ''}): "
        f"start offset {sims['dz']}, payload {sims['M']}, map {sims['map']}, "
        f"adaptive gain {sims['gamma']}"
    )
    sigma = lin["sigma_max_position_block"]
    print(
        f"linearised open loop: largest singular value of Phi_qq(T) {sigma:.4g}, "
        f"tip amplification {lin['sigma_max_tip']:.4g} m/m"
    )
    print(f"wrote {args.out}")
    return EXIT_OK


def cmd_plan(args: argparse.Namespace) -> int:
    """``rrp-arm plan``: the path's checks and the shortest T of each time scaling."""
    from rrp_arm.arm.dynamics import check_consistent
    from rrp_arm.arm.model import load_arm
    from rrp_arm.study.planning import plan_timings

    config = _load_config(args)
    arm = load_arm(args.urdf, params=config.arm)
    if args.urdf is not None:
        check_consistent(arm, config.arm)
    timings = plan_timings(config, arm)
    print(
        json_text(timings.to_document(), indent=None).rstrip("\n")
        if args.json
        else timings.format_text()
    )
    return EXIT_OK


def cmd_config(args: argparse.Namespace) -> int:
    """``rrp-arm config``: print the complete configuration as TOML."""
    sys.stdout.write(dump_toml(_load_config(args)))
    return EXIT_OK


def cmd_check(args: argparse.Namespace) -> int:
    """``rrp-arm check``: Pinocchio against the closed form; exit 1 if a check fails."""
    params = _load_config(args).arm
    if args.json_out is not None:
        check_output_file(args.json_out, force=args.force)  # before the work: fail fast
    report = run_check(params=params, urdf=args.urdf, samples=args.samples, seed=args.seed)
    payload = json_text(report.to_document(), indent=None)
    if args.json_out is not None:
        write_output_file(args.json_out, payload, force=args.force)
    print(payload.rstrip("\n") if args.json else report.format_table())
    return EXIT_OK if report.passed else EXIT_FAILED


def cmd_urdf(args: argparse.Namespace) -> int:
    """``rrp-arm urdf``: render the URDF to stdout or a file."""
    text = render_urdf(_load_config(args).arm)
    if args.out is None:
        sys.stdout.write(text)
    else:
        write_output_file(args.out, text, force=args.force)
        print(f"wrote {args.out}", file=sys.stderr)
    return EXIT_OK


def cmd_identify(args: argparse.Namespace) -> int:
    """``rrp-arm identify``: the payload mass and base parameters from a recording."""
    from rrp_arm.arm.dynamics import check_consistent
    from rrp_arm.arm.model import load_arm
    from rrp_arm.arm.parameters import JOINT_NAMES
    from rrp_arm.study.identify import identify, min_samples
    from rrp_arm.study.recorded import read_recording

    config = _load_config(args)
    arm = load_arm(args.urdf, params=config.arm)
    if args.urdf is not None and args.config is not None:
        # Both describe the links: refuse an [arm] whose kinematics the URDF contradicts.
        check_consistent(arm, config.arm, payload=False)
    recording = read_recording(args.recording, min_samples(config.identify))
    try:
        result = identify(arm, recording, config.identify)
    except DataError as exc:  # name the file, not "recording"
        raise DataError(str(args.recording), exc.reason) from None
    if args.json:
        sys.stdout.write(json_text(result.to_document()))
        return EXIT_OK
    print(
        f"payload M = {result.M:.6g} kg, standard error {result.M_stderr:.2g} kg "
        f"({result.samples} samples; q rates: {result.differentiation})"
    )
    rms = result.rms_residual
    print(f"rms residual: tau1 {rms[0]:.3g} N·m, tau2 {rms[1]:.3g} N·m, f3 {rms[2]:.3g} N")
    for kind, values, errors, units in (
        ("Coulomb", result.coulomb, result.coulomb_stderr, ("N·m", "N·m", "N")),
        ("viscous", result.viscous, result.viscous_stderr, ("N·m·s/rad", "N·m·s/rad", "N·s/m")),
    ):
        terms = (
            f"{j} {v:.6g} ± {e:.2g} {u}"
            for j, v, e, u in zip(JOINT_NAMES, values, errors, units, strict=True)
        )
        print(f"{kind} friction: {', '.join(terms)}")
    print(
        f"base parameters: rank {result.rank} of 30 ({len(result.base_parameters)} for a motion "
        f"that excites them all), condition number {result.condition_number:.3g} "
        "(column-scaled regressor)"
    )
    print(f"  {'parameter':<10} {'value':>13} {'stderr':>10} {'unit':<6} combination")
    for name, (value, stderr, combination, unit) in result.base_parameters.items():
        print(f"  {name:<10} {value:>13.6g} {stderr:>10.2g} {unit:<6} {combination}")
    print(f"not seen by this motion: {', '.join(result.unidentifiable) or 'none'}")
    return EXIT_OK
