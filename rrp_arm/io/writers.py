"""Turn results (plain data from :mod:`rrp_arm.study`) into files in a staging folder."""

from __future__ import annotations

import operator
import os
import warnings
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

from rrp_arm._process import fork_map
from rrp_arm.io.animation import animation_html, meshcat_available
from rrp_arm.io.layout import (
    ANIMATION_FILE,
    CHECK_FILE,
    IDENTIFY_FOLDER,
    PLAN_FOLDER,
    REPORT_FILE,
    SUMMARY_FILE,
    SWEEP_FOLDER,
    run_folder,
)
from rrp_arm.io.output import OutputFolder
from rrp_arm.io.report import Document, report_markdown
from rrp_arm.io.tables import (
    PLAN_COLUMNS,
    SIMULATION_COLUMNS,
    csv_text,
    effort_columns,
    efforts_table,
    json_text,
    plan_table,
    simulation_table,
)
from rrp_arm.study.scenarios import ScenarioResult, StudyResults
from rrp_arm.study.sweep import NOISE_COLUMNS, SweepResults
from rrp_arm.verify.checker import CheckReport

# A slow, independent piece of output (a figure, an animation page) that writes its files. The
# figure modules are imported where they draw: writing tables only does not pay matplotlib's import.
Job = Callable[[], object]


def write_text(folder: Path, name: str | Path, text: str) -> Path:
    """Write a UTF-8 text file into a (staging) folder, creating sub-folders."""
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def run_jobs(jobs: Sequence[Job], processes: int = 1) -> None:
    """Run the jobs on ``processes`` forked processes, the longest first; one failing fails all."""
    fork_map(operator.call, jobs, processes)


def write_study(
    results: StudyResults,
    folder: Path,
    *,
    plots: bool = True,
    animations: bool = True,
    processes: int = 1,
    first: Sequence[Job] = (),
) -> Document:
    """Write ``summary.json``, the plan, every simulation's files; return the study's document.

    Args:
        results: The study.
        folder: Destination (a staging folder).
        plots: Write the figures.
        animations: Write ``animation.html`` (skipped with one warning if meshcat is missing).
        processes: Processes sharing the jobs: ``first``, then the figures and animations.
        first: More jobs, run first.
    """
    if animations and not meshcat_available():
        warnings.warn(
            "meshcat is not installed (the 'viz' extra): animations skipped", stacklevel=2
        )
        animations = False
    document = results.to_document()
    write_text(folder, SUMMARY_FILE, json_text(document))
    plan = folder / PLAN_FOLDER
    write_text(plan, "plan.csv", csv_text(PLAN_COLUMNS, plan_table(results.setup)))
    jobs = list(first)
    if plots:
        from rrp_arm.io import plots as figures

        jobs.append(partial(figures.plot_plan, results.setup, plan))
    for result in results.results():
        run = folder / run_folder(result.name, result.controller)
        simulation = csv_text(SIMULATION_COLUMNS, simulation_table(result))
        write_text(run, "simulation.csv", simulation)
        write_text(run, "efforts.csv", csv_text(effort_columns(result), efforts_table(result)))
        if plots:
            jobs += [
                partial(figures.plot_joints, result, run),
                partial(figures.plot_ee_error, result, run),
            ]
            if "M_hat" in result.simulation.estimates:
                jobs.append(partial(figures.plot_payload_estimate, result, run))
        if animations:
            jobs.append(partial(_write_animation, result, run))
    run_jobs(jobs, processes)
    return document


def _write_animation(result: ScenarioResult, folder: Path) -> None:
    write_text(folder, ANIMATION_FILE, scenario_animation(result))


def scenario_animation(result: ScenarioResult) -> str:
    """The self-contained animation page of a simulation (the arm against the plan's ghost)."""
    return animation_html(
        result.arm,
        result.simulation.q,
        result.samples.q,
        result.p_world_ee,
        result.samples.p,
        dt=float(result.samples.t[1] - result.samples.t[0]),
    )


def write_sweeps(
    results: SweepResults, folder: Path, *, plots: bool = True, processes: int = 1
) -> Document:
    """Write the sweeps' tables, figures and ``summary.json``; return the sweeps' document."""
    for name, (columns, table) in results.tables().items():
        write_text(folder, name, csv_text(columns, table))
    document = results.to_document()
    write_text(folder, SUMMARY_FILE, json_text(document))
    if plots:
        from rrp_arm.io.sweep_plots import sweep_figure_jobs

        run_jobs(sweep_figure_jobs(results, folder), processes)
    return document


def write_report(
    results: StudyResults,
    check: CheckReport,
    folder: Path,
    sweeps: SweepResults | Callable[[], SweepResults] | None = None,
    processes: int = 1,
) -> Document:
    """Write the study, its noise study, the sweeps, ``check.json`` and ``report.md``.

    Args:
        results: The study.
        check: The checker's report.
        folder: Destination (a staging folder).
        sweeps: The sweeps, or a function that waits for them (they may still be running while
            the study's figures are drawn), or None.
        processes: Processes sharing the noise study, the figures and the animations.

    Returns:
        The study's document, as ``summary.json`` holds it.
    """
    from rrp_arm.study.sweep import noise_study

    def write_noise_study() -> None:  # in identify/: noise.csv, summary.json, its figure
        from rrp_arm.io.plots import noise_figure, save

        study = noise_study(results.setup)
        identify = folder / IDENTIFY_FOLDER
        write_text(identify, "noise.csv", csv_text(NOISE_COLUMNS, study.rows))
        write_text(identify, SUMMARY_FILE, json_text(study.to_document()))
        save(noise_figure(study), identify, "noise")

    # The noise study first: the longest job.
    summary = write_study(results, folder, processes=processes, first=[write_noise_study])
    sweeps = sweeps() if callable(sweeps) else sweeps
    sweep = None
    if sweeps is not None:
        sweep = write_sweeps(sweeps, folder / SWEEP_FOLDER, processes=processes)
    check_document = check.to_document()
    write_text(folder, CHECK_FILE, json_text(check_document))
    write_text(folder, REPORT_FILE, report_markdown(summary, check_document, sweep))
    return summary


def write_output(
    out: str | os.PathLike[str],
    write: Callable[[Path], None],
    *,
    force: bool = False,
    expected: Sequence[str] = (),
) -> Path:
    """Lock the output folder ``out``, fill its staging with ``write(stage)``, commit; return it.

    ``force`` and ``expected`` are :class:`~rrp_arm.io.output.OutputFolder`'s.

    Raises:
        OutputError: As :class:`~rrp_arm.io.output.OutputFolder` and its ``commit`` raise it.
    """
    with OutputFolder(out, force=force, expected=expected) as folder:
        write(folder.stage)
        folder.commit()
    return Path(out)
