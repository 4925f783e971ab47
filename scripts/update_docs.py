"""Copy a run's results into the docs: the results table (README, docs/scenarios.md) and figures.

Usage: ``python scripts/update_docs.py [OUT]`` (default ``out``, as ``make report`` writes it).

The table goes between the ``<!-- results:start -->`` and ``<!-- results:end -->`` markers,
without the wall times, so that the committed docs change only when the results do.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from rrp_arm.pipeline import results_table

DOCS_FIGURES = (
    ("nominal", "torques"),
    ("nominal", "reaction_force"),
    ("nominal", "joints"),
    ("nominal", "ee_error"),
    ("perturbed-start", "joints"),
    ("perturbed-start", "ee_error"),
    ("heavy-payload", "joints"),
    ("heavy-payload", "ee_error"),
)
START, END = "<!-- results:start -->", "<!-- results:end -->"


def replace_block(path: Path, block: str) -> None:
    """Replace the text between the markers in a file."""
    text = path.read_text(encoding="utf-8")
    head, sep, rest = text.partition(START)
    _, sep2, tail = rest.partition(END)
    if not (sep and sep2):
        raise SystemExit(f"error: {path} has no {START} ... {END} block")
    path.write_text(f"{head}{START}\n{block}\n{END}{tail}", encoding="utf-8")


def main() -> None:
    """Update the docs from a run folder."""
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "out")
    repo = Path(__file__).resolve().parent.parent
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    table = "\n".join(results_table(summary, timing=False))
    for doc in (repo / "README.md", repo / "docs" / "scenarios.md"):
        replace_block(doc, table)
    figures = repo / "docs" / "img" / "scenarios"
    figures.mkdir(parents=True, exist_ok=True)
    for scenario, name in DOCS_FIGURES:
        shutil.copyfile(out / scenario / f"{name}.png", figures / f"{scenario}_{name}.png")
    print(f"updated README.md, docs/scenarios.md and {figures.relative_to(repo)} from {out}")


if __name__ == "__main__":
    main()
