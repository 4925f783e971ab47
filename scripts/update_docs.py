"""Copy a report's results (tables and figures) into README.md and docs/.

Usage: ``python scripts/update_docs.py [OUT]`` (default ``out``, as ``make report`` writes it).

Each table goes between ``<!-- NAME:start -->`` and ``<!-- NAME:end -->`` markers, without wall
times, so that the committed docs change only when the results do. Every table is rendered from
the run's JSON documents (``summary.json``, ``sweep/summary.json``, ``identify/summary.json``)
or from the configuration's schema, by the same functions that write ``report.md``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from rrp_arm.arm.model import load_arm
from rrp_arm.io.plots import plot_ee_error
from rrp_arm.io.report import (
    controllers_table,
    gamma_sentence,
    noise_table,
    results_table,
    sweep_markdown,
)
from rrp_arm.study.config import RunConfig, config_markdown
from rrp_arm.study.planning import plan_timings
from rrp_arm.study.scenarios import prepare, run_scenario

DOCS_FIGURES = (
    ("plan", "torques"),
    ("plan", "reaction_force"),
    ("nominal/open-loop", "joints"),
    ("nominal/open-loop", "ee_error"),
    ("perturbed-start/open-loop", "joints"),
    ("perturbed-start/open-loop", "ee_error"),
    ("heavy-payload/open-loop", "joints"),
    ("heavy-payload/open-loop", "ee_error"),
    ("perturbed-start/computed-torque", "ee_error"),
    ("heavy-payload/computed-torque", "ee_error"),
    ("friction/computed-torque", "ee_error"),
    ("sweep", "dz"),
    ("sweep", "M"),
    ("sweep", "map_open-loop"),
    ("sweep", "map_computed-torque"),
    ("sweep", "linearisation"),
    ("sweep", "gamma_adaptive"),
    ("heavy-payload/adaptive", "payload_estimate"),
    ("heavy-payload/adaptive", "ee_error"),
    ("identify", "noise"),
    ("time-optimal/plan", "path"),
    ("time-optimal/plan", "phase_plane"),
    ("time-optimal/plan", "limits"),
)


def timings_table() -> list[str]:
    """``rrp-arm plan``'s durations of the default line, as Markdown table lines."""
    config = RunConfig()
    doc = plan_timings(config, load_arm(None, params=config.arm)).to_document()
    phases = "; ".join(
        f"{p['start']:.3f}–{p['end']:.3f} s: {', '.join(p['active']) or 'none'}"
        for p in doc["time_optimal"]["active"]
    )
    return [
        "| profile | T [s] | active constraints |",
        "|---|---|---|",
        f"| time-optimal | {doc['time_optimal']['T']:.3f} | {phases} |",
        *(
            f"| {k} | {doc[k]['T']:.3f} | the shortest within the limits |"
            for k in ("quintic", "cubic")
        ),
    ]


def replace_block(path: Path, name: str, block: str) -> None:
    """Replace the text between the ``name`` markers in a file."""
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    text = path.read_text(encoding="utf-8")
    head, sep, rest = text.partition(start)
    _, sep2, tail = rest.partition(end)
    if not (sep and sep2):
        raise SystemExit(f"error: {path} has no {start} ... {end} block")
    path.write_text(f"{head}{start}\n{block}\n{end}{tail}", encoding="utf-8")


def main() -> None:
    """Update the docs from a run folder."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "out", nargs="?", type=Path, default=Path("out"), help="the folder rrp-arm report wrote"
    )
    out = parser.parse_args().out
    if not (out / "summary.json").is_file():
        parser.error(f"{out}: no summary.json in it: expected the folder rrp-arm report wrote")
    repo = Path(__file__).resolve().parent.parent
    summary, sweep, identify = (
        json.loads((out / folder / "summary.json").read_text(encoding="utf-8"))
        for folder in (".", "sweep", "identify")
    )
    table = "\n".join(results_table(summary))
    for doc in (repo / "README.md", repo / "docs" / "scenarios.md"):
        replace_block(doc, "results", table)
    controllers = "\n".join(controllers_table(summary))
    for doc in (repo / "README.md", repo / "docs" / "control.md"):
        replace_block(doc, "controllers", controllers)
    replace_block(repo / "docs" / "control.md", "sweep", "\n".join(sweep_markdown(sweep)))
    replace_block(repo / "README.md", "config", "\n".join(config_markdown()))
    plans = repo / "docs" / "plans.md"
    fast = out / "time-optimal" / "summary.json"
    if fast.is_file():
        table = "\n".join(controllers_table(json.loads(fast.read_text(encoding="utf-8"))))
        for doc in (repo / "README.md", plans):
            replace_block(doc, "fast", table)
    replace_block(plans, "timings", "\n".join(timings_table()))
    adaptive = repo / "docs" / "adaptive.md"
    replace_block(adaptive, "gamma", gamma_sentence(sweep["gamma"], sweep["grids"]))
    replace_block(adaptive, "identify", "\n".join(noise_table(identify)))
    figures = repo / "docs" / "img" / "scenarios"
    figures.mkdir(parents=True, exist_ok=True)
    for folder, name in DOCS_FIGURES:
        target = f"{folder.replace('/', '_')}_{name}.png"
        shutil.copyfile(out / folder / f"{name}.png", figures / target)
    if fast.is_file():  # the report keeps another profile's runs as tables: draw this one here
        config = RunConfig.model_validate(json.loads(fast.read_text(encoding="utf-8"))["config"])
        result = run_scenario(prepare(config), "nominal", "computed-torque")
        with tempfile.TemporaryDirectory() as tmp:
            plot_ee_error(result, Path(tmp))
            target = figures / "time-optimal_nominal_computed-torque_ee_error.png"
            shutil.copyfile(Path(tmp) / "ee_error.png", target)
    print(f"updated the docs' tables and {figures.relative_to(repo)} from {out}")


if __name__ == "__main__":
    main()
