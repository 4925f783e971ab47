"""Turn results (plain data from :mod:`rrp_arm.study`) into files in a staging folder."""

from __future__ import annotations

import operator
import os
import warnings
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

from rrp_arm._process import fork_map
from rrp_arm.io import layout
from rrp_arm.io.animation import meshcat_available, scenario_animation
from rrp_arm.io.output import OutputFolder
from rrp_arm.io.report import Document, report_markdown
from rrp_arm.io.tables import csv_text, efforts_csv, json_text, plan_csv, simulation_csv
from rrp_arm.study.scenarios import ScenarioResult, StudyResults
from rrp_arm.study.sweep import NOISE_COLUMNS, SweepResults
from rrp_arm.verify.checker import CheckReport


def write_text(folder: Path, name: str | Path, text: str) -> None:
    """Write a UTF-8 text file into a (staging) folder, creating sub-folders."""
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def run_jobs(jobs: Sequence[Callable[[], object]], processes: int = 1) -> None:
    """Run the jobs (the longest first) on ``processes`` forked processes; one failing fails all."""
    fork_map(operator.call, jobs, processes)


def write_study(
    results: StudyResults,
    folder: Path,
    *,
    plots: bool = True,
    animations: bool = True,
    run_figures: bool = True,
    processes: int = 1,
    first: Sequence[Callable[[], object]] = (),
) -> Document:
    """Write ``summary.json``, the plan, every simulation's files; return the study's document.

    ``plots`` draws the plan's figures, and each run's unless ``run_figures`` is false. The jobs
    ``first``, then the figures and animations, share ``processes`` processes; without meshcat
    the animations are skipped with one warning.
    """
    if animations and not meshcat_available():
        warnings.warn(
            "meshcat is not installed (the 'viz' extra): animations skipped", stacklevel=2
        )
        animations = False
    document = results.to_document()
    write_text(folder, layout.SUMMARY_FILE, json_text(document))
    plan = folder / layout.PLAN_FOLDER
    write_text(plan, "plan.csv", plan_csv(results.setup))
    jobs = list(first)
    if plots:  # imported here: writing tables only does not pay matplotlib's import
        from rrp_arm.io import plots as figures
        from rrp_arm.io.plan_plots import plot_plan_figures

        jobs.append(partial(figures.plot_plan, results.setup, plan))
        jobs.append(partial(plot_plan_figures, results.setup, plan))
    for result in results.results():
        run = folder / layout.run_folder(result.name, result.controller)
        write_text(run, "simulation.csv", simulation_csv(result))
        write_text(run, "efforts.csv", efforts_csv(result))
        if plots and run_figures:
            jobs += [
                partial(figures.plot_joints, result, run),
                partial(figures.plot_ee_error, result, run),
                partial(figures.plot_efforts, result, run),
            ]
            if "M_hat" in result.simulation.estimates:
                jobs.append(partial(figures.plot_payload_estimate, result, run))
        if animations:
            jobs.append(partial(_write_animation, result, run))
    run_jobs(jobs, processes)
    return document


def _write_animation(result: ScenarioResult, folder: Path) -> None:
    write_text(folder, layout.ANIMATION_FILE, scenario_animation(result))


def write_sweeps(
    results: SweepResults, folder: Path, *, plots: bool = True, processes: int = 1
) -> Document:
    """Write the sweeps' tables, figures and ``summary.json``; return the sweeps' document."""
    for name, (columns, table) in results.tables().items():
        write_text(folder, name, csv_text(columns, table))
    document = results.to_document()
    write_text(folder, layout.SUMMARY_FILE, json_text(document))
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
    profiles: dict[str, StudyResults] | None = None,
) -> tuple[Document, dict[str, Document]]:
    """Write the study and noise study, the sweeps, check.json, report.md; return the summaries.

    ``sweeps`` may be a function that waits for them, still running while the study is drawn;
    the studies of other ``profiles`` go in folders of their names.
    """
    from rrp_arm.study.sweep import noise_study

    def write_noise_study() -> None:
        from rrp_arm.io.plots import noise_figure, save

        study = noise_study(results.setup)
        identify = folder / layout.IDENTIFY_FOLDER
        write_text(identify, "noise.csv", csv_text(NOISE_COLUMNS, study.rows))
        write_text(identify, layout.SUMMARY_FILE, json_text(study.to_document()))
        save(noise_figure(study), identify, "noise")

    # The noise study first: the longest job.
    summary = write_study(results, folder, processes=processes, first=[write_noise_study])
    # The report shows another profile's tables and efforts; its runs' figures would double
    # the report's time (``rrp-arm run`` on that profile draws them).
    others = {
        name: write_study(
            study, folder / name, animations=False, run_figures=False, processes=processes
        )
        for name, study in (profiles or {}).items()
    }
    sweeps = sweeps() if callable(sweeps) else sweeps
    sweep = None
    if sweeps is not None:
        sweep = write_sweeps(sweeps, folder / layout.SWEEP_FOLDER, processes=processes)
    check_document = check.to_document()
    write_text(folder, layout.CHECK_FILE, json_text(check_document))
    write_text(folder, layout.REPORT_FILE, report_markdown(summary, check_document, sweep, others))
    return summary, others


def write_output(
    out: str | os.PathLike[str],
    write: Callable[[Path], None],
    *,
    force: bool = False,
) -> Path:
    """Lock the output folder ``out``, fill its staging with ``write(stage)``, commit; return it.

    Raises:
        OutputError: The folder cannot be used, or a user's entry stands where an output goes.
    """
    with OutputFolder(out, force=force) as folder:
        write(folder.stage)
        folder.commit()
    return Path(out)
