"""A study: the plan once, then every asked scenario under every asked controller.

:meth:`StudyResults.to_document` is ``summary.json``; nothing here writes a file.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from importlib.metadata import version
from typing import Any

from rrp_arm._version import __version__
from rrp_arm.control import check_controller, controller_class, controller_names
from rrp_arm.study.config import RunConfig
from rrp_arm.study.scenarios import ScenarioResult, Setup, check_scenarios, prepare, run_scenarios

TIMING_FIELDS = ("wall_s",)
"""Keys, at any depth of ``summary.json`` and ``sweep/summary.json``, whose values are wall
times and change from run to run. Every other CSV and JSON byte is reproducible."""


@dataclass(frozen=True)
class StudyResults:
    """The scenarios of one study, with what they were run from.

    Attributes:
        setup: The configuration, the nominal arm, the plan and its efforts.
        runs: Results by scenario, then by controller, in the order asked.
    """

    setup: Setup
    runs: dict[str, dict[str, ScenarioResult]]

    def results(self) -> list[ScenarioResult]:
        """Every run, scenario-major."""
        return [r for by_controller in self.runs.values() for r in by_controller.values()]

    def to_document(self) -> dict[str, Any]:
        """The ``summary.json`` document: ``config``, ``plan``, ``scenarios`` and ``versions``.

        ``scenarios.<name>`` holds the scenario's ``start_offset`` and simulated ``M``, and
        ``controllers.<controller>`` its records (:meth:`ScenarioResult.to_document`).
        """
        config = self.setup.config.as_dict()
        packages = ("pin", "numpy", "scipy", "matplotlib")
        return {
            "config": config,
            "plan": self.setup.to_document(),
            "scenarios": {
                name: config["scenarios"][name]
                | {"controllers": {c: r.to_document() for c, r in by_controller.items()}}
                for name, by_controller in self.runs.items()
            },
            "versions": {"rrp_arm": __version__} | {name: version(name) for name in packages},
        }


def resolve_controllers(
    choice: str | tuple[str, ...] | list[str], continuous: bool = False
) -> tuple[str, ...]:
    """Controller names from a CLI choice: ``"all"`` (every registered one), a name or names.

    Args:
        choice: ``"all"``, a name, or names.
        continuous: ``[control] continuous``: then ``"all"`` leaves out, with a warning, the
            controllers that run sampled only (adaptive); naming one is an error when it runs.

    Raises:
        UnknownNameError: A name is not registered.
    """
    if choice == "all":
        names = controller_names()
        if not continuous:
            return names
        skipped = [name for name in names if controller_class(name).stateful]
        if skipped:
            warnings.warn(
                f"[control] continuous = true: {', '.join(skipped)} left out (sampled only)",
                stacklevel=2,
            )
        return tuple(name for name in names if name not in skipped)
    names = (choice,) if isinstance(choice, str) else tuple(choice)
    return tuple(check_controller(name) for name in names)


def run_study(
    config: RunConfig,
    names: tuple[str, ...] | list[str] | None = None,
    controllers: tuple[str, ...] | list[str] = ("open-loop",),
    urdf: str | os.PathLike[str] | None = None,
) -> StudyResults:
    """Prepare the plan and efforts once, then simulate each scenario under each controller.

    Args:
        config: The configuration.
        names: Scenarios to run (default: every scenario of the configuration).
        controllers: Registered controllers to run.
        urdf: A URDF to use instead of rendering ``config.arm`` (it must agree with it).

    Raises:
        UnknownNameError: A scenario or controller name is unknown.
        PlanError: The plan or a start point is infeasible.
        ModelError: The URDF is unusable.
    """
    names = check_scenarios(config, tuple(config.scenarios) if names is None else names)
    controllers = resolve_controllers(tuple(controllers))
    setup = prepare(config, urdf)
    pairs = [(name, c) for name in names for c in controllers]
    runs: dict[str, dict[str, ScenarioResult]] = {name: {} for name in names}
    for (name, c), result in zip(pairs, run_scenarios(setup, pairs), strict=True):
        runs[name][c] = result
    return StudyResults(setup, runs)
