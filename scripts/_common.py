"""What the section scripts share: their arguments, and writing through the output contract."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from rrp_arm.exceptions import OutputError, RRPArmError
from rrp_arm.io.writers import write_output
from rrp_arm.study.config import RunConfig, load_config


@contextmanager
def one_line_errors() -> Iterator[None]:
    """End an error of the package in one line: exit 2, or 4 if the storage refused the data."""
    try:
        yield
    except RRPArmError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(4 if isinstance(exc, OutputError) and exc.storage else 2) from None


def parse(description: str, default_out: str) -> tuple[RunConfig, argparse.Namespace]:
    """Parse ``--out DIR``, ``--force`` and ``--config FILE``; exit 2 on a bad config."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=Path(default_out), help="figure folder")
    parser.add_argument("--force", action="store_true", help="replace what rrp-arm wrote in DIR")
    parser.add_argument("--config", type=Path, help="TOML configuration over the defaults")
    args = parser.parse_args()
    if args.out == Path(default_out):  # out-sections/ holds one folder per script
        args.out.parent.mkdir(exist_ok=True)
    with one_line_errors():
        return load_config(args.config), args


def write(args: argparse.Namespace, draw: Callable[[Path], Iterable[Path]]) -> None:
    """Write the figures ``draw(folder)`` returns into ``--out`` as the commands do; list them."""
    written: list[Path] = []

    def stage(folder: Path) -> None:
        written.extend(path.relative_to(folder) for path in draw(folder))

    with one_line_errors():
        write_output(args.out, stage, force=args.force)
    for path in written:
        print(f"wrote {args.out / path}")
