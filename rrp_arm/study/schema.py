"""The configuration's schema: every TOML key once, with its type, bounds, unit and meaning."""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal

from annotated_types import Ge, Le, Len
from pydantic import BaseModel, ConfigDict, Strict, field_validator, model_validator

from rrp_arm._validation import declared, key
from rrp_arm.arm.dynamics import MAX_THREADS
from rrp_arm.arm.parameters import MAX_M, ArmParameters, NonNegative, Number
from rrp_arm.control import Gains, check_controller, controller_names
from rrp_arm.exceptions import RRPArmError
from rrp_arm.motion.timing import POLYNOMIALS, PROFILES

Count = Annotated[int, Strict()]
Flag = Annotated[bool, Strict()]
Point = tuple[Number, Number, Number]

MAX_COUNT = 100_000  # most values a sweep's axis takes
SCENARIO_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
RESERVED_NAMES = ("plan", "sweep", "identify", "summary.json", "report.md", "check.json", *PROFILES)
"""Folder names of a run's output that a scenario cannot take."""

DEFAULT_SCENARIOS: dict[str, dict[str, Any]] = {
    "nominal": {},
    "perturbed-start": {"start_offset": (0.0, 0.0, 0.01)},
    "heavy-payload": {"M": 0.6},
    "friction": {"friction": (0.02, 0.3, 1.0)},
}
"""The report's three scenarios (sections 4–6) and the arm with unmodelled Coulomb friction
(about a tenth of the plan's peak efforts), present unless a file redefines them."""


class Table(BaseModel):
    """A TOML table: unknown keys refused, values immutable, numbers finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


MAX_JOINT = 1e3  # largest joint state of a path [rad, m]: beyond it, not this arm's
Joint = Annotated[Number, Ge(-MAX_JOINT), Le(MAX_JOINT)]
JointState = tuple[Joint, Joint, Joint]
MAX_POINTS = 100  # waypoints of a path at most (each a segment of its own)
MAX_STATES = 1000  # joint states of a path at most
PATH_KEYS = {
    "line": ("A", "B"),
    "waypoints": ("points",),
    "joints": ("joints",),
    "csv": ("file", "spline_lam"),
}
"""The keys each kind of path reads (docs/plans.md)."""


class PlanConfig(Table):
    """``[plan]``: the path q(s) and its time scaling s(t) (docs/plans.md)."""

    path: Literal["line", "waypoints", "joints", "csv"] = key(
        "line",
        'the path: "line" (A to B), "waypoints" (straight through points, at rest at each), '
        '"joints" (a spline through joint states) or "csv" (a recorded motion, file)',
    )
    A: Point = key((0.35, 0.0, 0.50), "line: start point, world frame", "m")
    B: Point = key((0.0, 0.35, 0.70), "line: end point, world frame", "m")
    points: Annotated[list[Point], Len(max_length=MAX_POINTS)] = key(
        list, "waypoints: the points, first to last, world frame", "m"
    )
    joints: Annotated[list[JointState], Len(max_length=MAX_STATES)] = key(
        list, "joints: joint states [rad, rad, m], first to last"
    )
    file: str = key("", "csv: the recorded motion, columns t, q1, q2, q3 (or the joint names)")
    spline_lam: Number = key(
        0.0,
        "csv: smoothing of the motion's spline over normalised time (0: by generalised "
        "cross-validation; a noise-free log of ours wants 1e-12)",
        ge=0,
        le=1e6,
    )
    profile: Literal["quintic", "cubic", "time-optimal", "recorded"] = key(
        "quintic",
        'time scaling: "quintic" or "cubic" in T, "time-optimal" (TOPP-RA within the limits), '
        'or "recorded" (a csv path\'s own timing, its default)',
    )
    T: Number = key(2.0, "duration of a quintic or cubic profile", "s", gt=0)
    margin: Number = key(
        0.9, "share of each velocity and effort limit a time-optimal plan uses", "-", gt=0, le=1
    )
    dt: Number = key(0.001, "output sample step (T must be a whole number of steps)", "s", gt=0)

    @model_validator(mode="before")
    @classmethod
    def _recorded_by_default(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("path") == "csv" and "profile" not in data:
            return {**data, "profile": "recorded"}
        return data

    @model_validator(mode="after")
    def _keys_of_the_path(self) -> PlanConfig:
        # A key given a value of its own (copies of a table pass every key: not model_fields_set).
        defaults = PlanConfig.model_construct()
        given = {
            name for name in declared(PlanConfig) if getattr(self, name) != getattr(defaults, name)
        }
        for kind, names in PATH_KEYS.items():
            for name in names:
                if kind != self.path and name in given:
                    raise ValueError(
                        f"{name} is for path = {kind!r}: expected it left out with "
                        f"path = {self.path!r}"
                    )
        if (needed := {"waypoints": self.points, "joints": self.joints}.get(self.path)) is not None:
            if len(needed) < 2:
                name = PATH_KEYS[self.path][0]
                raise ValueError(f"{name}: {len(needed)} given, expected at least 2")
        if self.path == "csv" and not self.file:
            raise ValueError('file: expected the recorded motion\'s CSV file with path = "csv"')
        if self.profile == "recorded" and self.path != "csv":
            raise ValueError(f"profile = 'recorded' is for path = 'csv', not {self.path!r}")
        if "T" in given and self.profile not in POLYNOMIALS:
            raise ValueError(f"T: the {self.profile} profile finds T itself: expected T left out")
        return self


class SolverConfig(Table):
    """``[solver]``: the continuous integration (open loop, or ``[control] continuous``)."""

    # solve_ivp raises a smaller rtol to 100 ε (with a warning): refuse it instead.
    rtol: Number = key(1e-10, "relative tolerance of solve_ivp", ge=1e-13, lt=1)
    atol: Number = key(1e-12, "absolute tolerance of solve_ivp", gt=0, lt=1)
    torque_interp: Literal["exact", "linear"] = key(
        "exact",
        'open loop: "exact" (tau from the plan at each solver time, DOP853) or "linear" (the '
        "report's method: efforts sampled on the [plan] dt grid and interpolated, RK45, rtol "
        "1e-8, max step 1e-4 s)",
    )


class SimConfig(Table):
    """``[sim]``: what the simulated plant enforces of the hardware (docs/hardware.md)."""

    saturate: Flag = key(True, "clip each joint's effort at [arm] effort_limit, as a motor does")
    stops: Flag = key(True, "stop each joint at its limits (the URDF's lower and upper)")
    restitution: Number = key(
        0.0, "rebound speed over impact speed at a stop (0: the joint stays on it)", "-", ge=0, le=1
    )


class ControlConfig(Table):
    """``[control]``: the feedback controllers' design and sampling."""

    # Bounded far above any loop the 1 kHz hold keeps stable (ω_n T < 2), so that a continuous
    # run cannot turn stiff enough to integrate for hours.
    omega_n: Number = key(50.0, "natural frequency of the error dynamics", "rad/s", gt=0, le=1e4)
    zeta: Number = key(1.0, "damping ratio of the error dynamics", "-", gt=0, le=1e3)
    period: Number = key(
        0.001,
        "sample period of the feedback, efforts held in between (a "
        "multiple or divisor of [plan] dt)",
        "s",
        gt=0,
    )
    continuous: Flag = key(False, "evaluate the feedback continuously (DOP853) instead")
    gamma: Number = key(
        10.0,
        "adaptation gain of the adaptive controller's payload estimate",
        "kg^2/J",
        ge=0,
        le=1e6,
    )

    @property
    def gains(self) -> Gains:
        """The controllers' error-dynamics design."""
        return Gains(omega_n=self.omega_n, zeta=self.zeta, gamma=self.gamma)


def _controllers(names: list[str]) -> list[str]:
    if not names:
        raise ValueError("expected at least one controller")
    if len(set(names)) != len(names):
        raise ValueError(f"expected each controller once, got {names}")
    for name in names:
        try:
            check_controller(name)
        except RRPArmError as exc:
            raise ValueError(str(exc)) from None
    return names


class SweepConfig(Table):
    """``[sweep]``: the sensitivity sweeps' grids (δz and M ranges, the map) and controllers."""

    dz_min: Number = key(
        -0.02, "start offset along z of the dz sweep and the map, lowest", "m", ge=-1, le=1
    )
    dz_max: Number = key(0.02, "start offset along z, highest", "m", ge=-1, le=1)
    dz_count: Count = key(41, "start offsets in the dz sweep", ge=1, le=MAX_COUNT)
    M_min: Number = key(0.3, "payload of the M sweep and the map, lowest", "kg", ge=0, le=MAX_M)
    M_max: Number = key(0.8, "payload, highest", "kg", ge=0, le=MAX_M)
    M_count: Count = key(51, "payloads in the M sweep", ge=1, le=MAX_COUNT)
    map_dz_count: Count = key(21, "start offsets of the (dz, M) map", ge=1, le=MAX_COUNT)
    map_M_count: Count = key(21, "payloads of the (dz, M) map", ge=1, le=MAX_COUNT)
    controllers: list[str] = key(lambda: list(controller_names()), "controllers of the sweeps")
    map_controllers: list[str] = key(
        lambda: ["open-loop", "computed-torque"], "controllers of the (dz, M) map"
    )
    gamma_min: Number = key(
        0.1,
        "adaptation gain of the adaptive controller's gamma sweep "
        "(log-spaced; run when controllers has adaptive), lowest",
        "kg^2/J",
        gt=0,
        le=1e6,
    )
    gamma_max: Number = key(1e4, "adaptation gain, highest", "kg^2/J", gt=0, le=1e6)
    gamma_count: Count = key(21, "adaptation gains in the gamma sweep (0: none)", ge=0, le=1000)
    gamma_M: Number = key(
        0.6,
        "simulated payload of the gamma sweep (the controller assumes [arm] M)",
        "kg",
        ge=0,
        le=MAX_M,
    )
    threads: Count = key(
        0,
        "processes sharing the sweeps (and a report's figures); 0: the cores this process "
        "may run on",
        ge=0,
        le=MAX_THREADS,
    )

    _check_controllers = field_validator("controllers", "map_controllers")(_controllers)

    @model_validator(mode="after")
    def _ranges(self) -> SweepConfig:
        for axis in ("dz", "M", "gamma"):
            low, high = getattr(self, f"{axis}_min"), getattr(self, f"{axis}_max")
            if low > high:
                raise ValueError(f"{axis}_min = {low!r} is above {axis}_max = {high!r}")
        return self


class IdentifyConfig(Table):
    """``[identify]``: how ``rrp-arm identify`` derives rates and which samples it fits."""

    method: Literal["auto", "savgol", "spline"] = key(
        "auto",
        'differentiator of q: "savgol" (uniform samples), "spline" (a smoothing spline, '
        'any samples), or "auto" (savgol when the samples are uniform, else spline)',
    )
    window: Count = key(
        51,
        "Savitzky-Golay window, an odd number of samples (its half is left out at each end)",
        ge=5,
        le=10001,
    )
    polyorder: Count = key(
        4, "Savitzky-Golay polynomial order (at least 2, below the window)", ge=2, le=10
    )
    spline_lam: Number = key(
        0.0, "smoothing spline's lambda; 0: chosen by generalised cross-validation", ge=0
    )
    min_speed: Number = key(
        0.01,
        "a joint slower than this is left out of the fit at that sample (friction unknown there)",
        "rad/s or m/s",
        ge=0,
        le=1e3,
    )

    @model_validator(mode="after")
    def _window(self) -> IdentifyConfig:
        if self.window % 2 == 0:
            raise ValueError(f"window = {self.window}: expected an odd number of samples")
        if self.polyorder >= self.window:
            raise ValueError(f"polyorder = {self.polyorder}: expected below window = {self.window}")
        return self


class ScenarioConfig(Table):
    """``[scenarios.NAME]``: how a scenario departs from the plan."""

    start_offset: Point = key(
        (0.0, 0.0, 0.0),
        "start point offset from A, world frame; "
        "non-zero: start at rest at the inverse kinematics of A + offset",
        "m",
    )
    M: Number | None = key(
        None,
        "payload of the simulated arm (default [arm] M; the controllers keep the nominal model)",
        "kg",
        ge=0,
        le=MAX_M,
    )
    friction: tuple[NonNegative, NonNegative, NonNegative] | None = key(
        None,
        "Coulomb friction of the simulated arm's joints (default [arm] friction; the "
        "controllers keep the nominal model)",
        "N*m, N*m, N",
    )


class ReportConfig(Table):
    """``[report]``: what ``rrp-arm report`` runs beside the checks and the sweeps."""

    profiles: list[Literal["quintic", "cubic", "time-optimal"]] = key(
        lambda: ["quintic", "time-optimal"],
        "time scalings of [plan]'s path the scenarios run on: [plan]'s own in the report's "
        "folder, each other in a folder of its name",
    )


TABLES: dict[str, type[Table] | type[ArmParameters]] = {
    "arm": ArmParameters,
    "plan": PlanConfig,
    "solver": SolverConfig,
    "sim": SimConfig,
    "control": ControlConfig,
    "sweep": SweepConfig,
    "identify": IdentifyConfig,
    "report": ReportConfig,
    "scenarios.NAME": ScenarioConfig,
}
"""Every table of the schema, in file order (``[arm]``: the arm's own declaration)."""
