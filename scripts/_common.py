"""Argument parsing shared by the section scripts (output folder and configuration file)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rrp_arm.exceptions import RRPArmError
from rrp_arm.study.config import RunConfig
from rrp_arm.study.config_file import load_config


def parse(description: str, default_out: str) -> tuple[RunConfig, Path]:
    """Parse ``--out DIR`` and ``--config FILE``; exit 2 with one line on a bad config."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=Path(default_out), help="figure folder")
    parser.add_argument("--config", type=Path, help="TOML configuration over the defaults")
    args = parser.parse_args()
    try:
        config = load_config(args.config)
    except RRPArmError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    return config, args.out
