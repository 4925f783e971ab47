"""Turn results into files: a study, the sweeps, and the report, each written atomically.

The layout is :mod:`rrp_arm.io.layout`'s. Each ``write_*`` function takes results (plain data
from :mod:`rrp_arm.study`) and a staging folder; :func:`write_output` stages a whole output
folder and moves it into place only when everything is written.
"""

from __future__ import annotations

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
from rrp_arm.study.sweep import NOISE_COLUMNS, NoiseStudy, SweepResults
from rrp_arm.verify.checker import CheckReport


def write_text(folder: Path, name: str | Path, text: str) -> Path:
    """Write a UTF-8 text file into a (staging) folder, creating sub-folders."""
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


Job = Callable[[], object]
"""A slow, independent piece of output (a figure, an animation page) that writes its files.

Matplotlib and the figure modules are imported by the functions that draw, so that a command
writing tables only does not pay their import (about a second)."""


def run_jobs(jobs: Sequence[Job], processes: int = 1) -> None:
    """Run the jobs on ``processes`` forked processes, each taking the next job when it is free.

    Jobs take from 0.1 s (an animation page) to 1 s (the noise study): taken as they come, the
    processes end together (callers put the longest first). A job that fails fails the call
    (:func:`rrp_arm._process.fork_map`), and the caller's staging folder is then discarded.
    """
    fork_map(_run, jobs, processes)


def _run(job: Job) -> None:
    job()


def write_study(
    results: StudyResults,
    folder: Path,
    *,
    plots: bool = True,
    animations: bool = True,
    processes: int = 1,
) -> Document:
    """Write the plan once, every simulation's files, and ``summary.json``.

    Args:
        results: The study.
        folder: Destination (a staging folder).
        plots: Write the figures.
        animations: Write ``animation.html`` (skipped with one warning if meshcat is missing).
        processes: Processes sharing the figures and animations.

    Returns:
        The study's document, as ``summary.json`` holds it.
    """
    document = results.to_document()
    write_text(folder, SUMMARY_FILE, json_text(document))
    run_jobs(study_jobs(results, folder, plots=plots, animations=animations), processes)
    return document


def study_jobs(
    results: StudyResults, folder: Path, *, plots: bool = True, animations: bool = True
) -> list[Job]:
    """Write the study's tables now; return its figures and animations as jobs."""
    if animations and not meshcat_available():
        warnings.warn(
            "meshcat is not installed (the 'viz' extra): animations skipped", stacklevel=2
        )
        animations = False
    plan = folder / PLAN_FOLDER
    write_text(plan, "plan.csv", csv_text(PLAN_COLUMNS, plan_table(results.setup)))
    jobs: list[Job] = []
    if plots:
        from rrp_arm.io.plots import plot_plan

        jobs.append(partial(plot_plan, results.setup, plan))
    for result in results.results():
        run = folder / run_folder(result.name, result.controller)
        jobs += simulation_jobs(result, run, plots=plots, animations=animations)
    return jobs


def simulation_jobs(
    result: ScenarioResult, folder: Path, *, plots: bool = True, animations: bool = True
) -> list[Job]:
    """Write one simulation's tables now; return its figures and animation page."""
    write_text(folder, "simulation.csv", csv_text(SIMULATION_COLUMNS, simulation_table(result)))
    write_text(folder, "efforts.csv", csv_text(effort_columns(result), efforts_table(result)))
    jobs: list[Job] = []
    if plots:
        from rrp_arm.io.plots import plot_ee_error, plot_joints, plot_payload_estimate

        jobs += [partial(plot_joints, result, folder), partial(plot_ee_error, result, folder)]
        if "M_hat" in result.simulation.estimates:
            jobs.append(partial(plot_payload_estimate, result, folder))
    if animations:
        jobs.append(lambda: write_text(folder, ANIMATION_FILE, scenario_animation(result)))
    return jobs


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
    """Write the sweeps' tables, figures and ``summary.json`` into a (staging) folder.

    Returns:
        The sweeps' document, as ``summary.json`` holds it.
    """
    for name, (columns, table) in results.tables().items():
        write_text(folder, name, csv_text(columns, table))
    document = results.to_document()
    write_text(folder, SUMMARY_FILE, json_text(document))
    if plots:
        from rrp_arm.io.sweep_plots import sweep_figure_jobs

        run_jobs(sweep_figure_jobs(results, folder), processes)
    return document


def write_noise_study(study: NoiseStudy, folder: Path) -> None:
    """Write the identification's noise study: ``noise.csv``, ``summary.json``, its figure."""
    from rrp_arm.io.identify_plots import noise_figure
    from rrp_arm.io.plots import save

    write_text(folder, "noise.csv", csv_text(NOISE_COLUMNS, study.rows))
    write_text(folder, SUMMARY_FILE, json_text(study.to_document()))
    save(noise_figure(study), folder, "noise")


def write_report(
    results: StudyResults,
    check: CheckReport,
    folder: Path,
    sweeps: SweepResults | Callable[[], SweepResults] | None = None,
    processes: int = 1,
) -> Document:
    """Write the study, its noise study, ``check.json``, the sweeps and ``report.md``.

    The noise study (:func:`rrp_arm.study.sweep.noise_study`) goes to ``identify/``,
    the sweeps to ``sweep/``.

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

    summary = results.to_document()
    write_text(folder, SUMMARY_FILE, json_text(summary))
    # The noise study first: the longest job (see run_jobs).
    identify = folder / IDENTIFY_FOLDER
    jobs = [lambda: write_noise_study(noise_study(results.setup), identify)]
    run_jobs(jobs + study_jobs(results, folder), processes)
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
    """Lock an output folder, fill its staging with ``write(stage)``, then commit it.

    Args:
        out: Output folder.
        write: Writes the outputs into the staging folder it is given.
        force: Replace what this writes in an existing folder.
        expected: Paths (relative, POSIX) it will write, checked before ``write`` runs.

    Returns:
        The output folder.

    Raises:
        OutputError: The folder cannot be used (checked before ``write``), an output's place is
            taken by a user's entry, or the storage refused the data (``storage`` set).
    """
    with OutputFolder(out, force=force, expected=expected) as folder:
        write(folder.stage)
        folder.commit()
    return Path(out)
