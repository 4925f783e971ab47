"""Run scenarios and write their outputs: the library behind ``rrp-arm run`` and ``rrp-arm report``.

Output layout (a contract other tools read)::

    DIR/summary.json
    DIR/<scenario>/plan.csv          t, q, q̇, q̈, τ, f2_axis, joint-2 wrench
    DIR/<scenario>/simulation.csv    t, q, q̇, tip position, ee_error_ratio
    DIR/<scenario>/{torques,reaction_force,joints,ee_error}.{png,svg}
    DIR/<scenario>/efforts.csv       t, tau1, tau2, tau3 as applied
    DIR/<scenario>/animation.html    the motion in meshcat, offline (needs the viz extra)
    DIR/<scenario>/<controller>/     the same simulation files for each further controller

``rrp-arm report`` adds ``DIR/check.json``, ``DIR/sweep/`` and ``DIR/report.md`` (written by
:mod:`rrp_arm.report`).
"""

from __future__ import annotations

import multiprocessing
import os
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import Any

from rrp_arm import __version__
from rrp_arm.atomic import staged_folder
from rrp_arm.checker import CheckReport
from rrp_arm.config import CONTROLLER_NAMES, SCENARIO_NAMES, RunConfig
from rrp_arm.exceptions import RRPArmError, UnknownNameError
from rrp_arm.outputs import (
    ANIMATION_FILE,
    EFFORT_COLUMNS,
    PLAN_COLUMNS,
    SIMULATION_COLUMNS,
    SWEEP_FOLDER,
    csv_text,
    efforts_table,
    json_text,
    plan_table,
    simulation_table,
    write_text,
)
from rrp_arm.plots import plot_plan, plot_simulation, plot_sweeps
from rrp_arm.progress import terminal_progress
from rrp_arm.report import report_markdown
from rrp_arm.scenarios import ScenarioResult, check_names, prepare, run_scenario
from rrp_arm.sweep import Progress, SweepResults, run_sweeps, sweep_tables
from rrp_arm.viewer import animation_html, meshcat_available

TIMING_FIELDS = ("wall_s",)
"""Keys, at any depth of ``summary.json`` and ``sweep/summary.json``, whose values are wall
times and change from run to run. Every other CSV and JSON byte is reproducible."""


@dataclass(frozen=True)
class RunResults:
    """The scenarios of one run, with what they were run from.

    Attributes:
        config: The configuration.
        scenarios: Results, scenario by scenario and, within one, controller by controller, in
            the order they were asked for.
    """

    config: RunConfig
    scenarios: tuple[ScenarioResult, ...]

    def by_scenario(self) -> dict[str, list[ScenarioResult]]:
        """Results grouped by scenario, each list in controller order."""
        groups: dict[str, list[ScenarioResult]] = {}
        for r in self.scenarios:
            groups.setdefault(r.name, []).append(r)
        return groups

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` document.

        Each scenario's record holds the first controller's figures (the open loop by default),
        then ``controllers``: every controller's, with the peak efforts ``max_abs_tau``.
        """
        plan = self.config.plan
        scenarios = {}
        for name, group in self.by_scenario().items():
            scenarios[name] = group[0].summary() | {
                "controllers": {r.controller: r.summary(effort=True) for r in group}
            }
        return {
            "parameters": self.config.arm.as_dict(),
            "plan": {"A": list(plan.A), "B": list(plan.B), "T": plan.T, "profile": plan.profile},
            "scenarios": scenarios,
            "config": self.config.as_dict(),
            "versions": package_versions(),
        }


def run(
    config: RunConfig,
    names: list[str] | tuple[str, ...] = SCENARIO_NAMES,
    urdf: str | os.PathLike[str] | None = None,
    controllers: list[str] | tuple[str, ...] = ("open-loop",),
) -> RunResults:
    """Prepare the plan and efforts once, then simulate each scenario under each controller.

    Args:
        config: The configuration.
        names: Scenarios to run (default: all three).
        urdf: A URDF to use instead of rendering ``config.arm`` (it must agree with it).
        controllers: Controllers to run (default: the open loop).

    Returns:
        The results.

    Raises:
        UnknownNameError: A scenario or controller name is unknown.
        PlanError: The plan or a start point is infeasible.
        ModelError: The URDF is unusable.
    """
    check_names(names)
    for controller in controllers:
        if controller not in CONTROLLER_NAMES:
            raise UnknownNameError("controller", controller, CONTROLLER_NAMES)
    setup = prepare(config, urdf)
    return RunResults(
        config,
        tuple(run_scenario(setup, name, c) for name in names for c in controllers),
    )


def write_scenarios(
    results: RunResults, folder: Path, *, plots: bool = True, animations: bool = True
) -> None:
    """Write every scenario's CSV files, figures and animation, and ``summary.json``.

    Args:
        results: The run.
        folder: Destination (a staging folder).
        plots: Write the figures.
        animations: Write ``animation.html`` (skipped with one warning if meshcat is missing).
    """
    if animations and not meshcat_available():
        warnings.warn(
            "meshcat is not installed (the 'viz' extra): animations skipped", stacklevel=2
        )
        animations = False
    for name, group in results.by_scenario().items():
        first = group[0]
        write_text(folder / name, "plan.csv", csv_text(PLAN_COLUMNS, plan_table(first)))
        if plots:
            plot_plan(first, folder / name)
        for i, result in enumerate(group):
            sub = folder / name if i == 0 else folder / name / result.controller
            write_text(
                sub, "simulation.csv", csv_text(SIMULATION_COLUMNS, simulation_table(result))
            )
            write_text(sub, "efforts.csv", csv_text(EFFORT_COLUMNS, efforts_table(result)))
            if plots:
                plot_simulation(result, sub)
            if animations:
                write_text(sub, ANIMATION_FILE, scenario_animation(result))
    write_text(folder, "summary.json", json_text(results.summary()))


def scenario_animation(result: ScenarioResult) -> str:
    """The self-contained animation page of a scenario (simulated arm against the plan)."""
    return animation_html(
        result.arm,
        result.simulation.q,
        result.samples.q,
        result.p_world_ee,
        result.samples.p,
        dt=float(result.samples.t[1] - result.samples.t[0]),
    )


def write_run(
    results: RunResults,
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    plots: bool = True,
    animations: bool = True,
) -> Path:
    """Write a run's outputs into ``out`` atomically (see :func:`rrp_arm.atomic.staged_folder`).

    Args:
        results: From :func:`run`.
        out: Output folder.
        force: Replace what this run writes in an existing folder.
        plots: Also write the figures.
        animations: Also write the animation pages.

    Returns:
        The output folder.
    """
    with staged_folder(out, force=force) as stage:
        write_scenarios(results, stage, plots=plots, animations=animations)
    return Path(out)


def write_report(
    results: RunResults,
    check: CheckReport,
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    sweeps: SweepResults | SweepsInBackground | None = None,
) -> Path:
    """Write the run, ``check.json``, the sweeps (``sweep/``) and ``report.md`` atomically.

    Args:
        results: From :func:`run`.
        check: From :func:`rrp_arm.checker.run_check`.
        out: Output folder.
        force: Replace what this writes in an existing folder.
        sweeps: From :func:`rrp_arm.sweep.run_sweeps`, or still running in the background
            (waited for once the scenarios are written), or None.

    Returns:
        The output folder.
    """
    with staged_folder(out, force=force) as stage:
        write_scenarios(results, stage)
        if isinstance(sweeps, SweepsInBackground):
            sweeps = sweeps.result()
        if sweeps is not None:
            write_sweeps(sweeps, stage / SWEEP_FOLDER)
        write_text(stage, "check.json", json_text(check.as_json_dict()))
        write_text(stage, "report.md", report_markdown(results, check, sweeps))
    return Path(out)


def write_sweeps(results: SweepResults, folder: Path, *, plots: bool = True) -> None:
    """Write the sweeps' tables, figures and ``summary.json`` into a (staging) folder."""
    for name, (columns, table) in sweep_tables(results).items():
        write_text(folder, name, csv_text(columns, table))
    write_text(folder, "summary.json", json_text(results.summary()))
    if plots:
        plot_sweeps(results, folder)


def run_sweep(
    config: RunConfig,
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    urdf: str | os.PathLike[str] | None = None,
    progress: Progress | None = None,
) -> SweepResults:
    """Run the sweeps and write them into ``out`` atomically.

    Args:
        config: The configuration.
        out: Output folder.
        force: Replace what this writes in an existing folder.
        urdf: A URDF to use instead of rendering ``config.arm``.
        progress: Progress callback.

    Returns:
        The sweeps' results.
    """
    results = run_sweeps(prepare(config, urdf), progress)
    with staged_folder(out, force=force) as stage:
        write_sweeps(results, stage)
    return results


class SweepsInBackground:
    """Run the sweeps in a forked child process while the caller writes the rest of a report.

    The sweeps spend their time in Pinocchio's parallel ABA, the scenarios' figures in Python:
    on two cores the two overlap and ``make report`` takes the longer of them, not the sum. The
    child is forked on entry, before this process has started any OpenMP thread (GNU OpenMP
    does not survive a fork once its threads exist).

    Args:
        config: The configuration.
        urdf: A URDF to use instead of rendering ``config.arm``.
    """

    def __init__(self, config: RunConfig, urdf: str | os.PathLike[str] | None = None) -> None:
        self.config = config
        self.urdf = urdf

    def __enter__(self) -> SweepsInBackground:
        """Fork the child and start the sweeps."""
        context = multiprocessing.get_context("fork")
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=context)
        self._future = self._pool.submit(_sweeps_in_child, self.config, self.urdf)
        return self

    def result(self) -> SweepResults:
        """Wait for the sweeps.

        Raises:
            RRPArmError: The sweeps failed for a reason of the input (its message).
        """
        outcome = self._future.result()
        if isinstance(outcome, str):
            raise RRPArmError(outcome)
        return outcome

    def __exit__(self, *exc) -> None:
        """Stop the child (waiting for it, or cancelling it when the caller failed)."""
        self._pool.shutdown(wait=True, cancel_futures=exc[0] is not None)


def _sweeps_in_child(config: RunConfig, urdf) -> SweepResults | str:
    # Exceptions with their own constructors do not survive pickling; send the message.
    # One thread: the other core is the parent's, writing figures.
    try:
        return run_sweeps(prepare(config, urdf), terminal_progress(), num_threads=1)
    except RRPArmError as exc:
        return str(exc)


def package_versions() -> dict[str, str]:
    """Versions of rrp_arm and of the packages its numbers depend on (for the record)."""
    return {"rrp_arm": __version__} | {
        name: version(name) for name in ("pin", "numpy", "scipy", "matplotlib")
    }
