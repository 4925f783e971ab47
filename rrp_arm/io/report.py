"""The Markdown of ``report.md`` and of the docs' tables, from a run's JSON documents only."""

from __future__ import annotations

from typing import Any

from rrp_arm.io import layout
from rrp_arm.study.scenarios import STATUS_MEANINGS

Document = dict[str, Any]


def _or_inf(x: float | None) -> float:
    return float("inf") if x is None else x


def _or_dash(x: float | None, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def _offset(record: Document) -> str:
    return ", ".join(f"{v:g}" for v in record["start_offset"])


def results_table(summary: Document) -> list[str]:
    """The open loop's results over the scenarios (``summary.json``), as Markdown table lines."""
    lines = [
        "| scenario | start offset [m] | simulated payload [kg] | status | max error ratio "
        "| final error ratio | first contact or limit left at [s] | solver evaluations |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, s in summary["scenarios"].items():
        c = s["controllers"].get("open-loop")
        if c is None:
            continue
        lines.append(
            f"| {name} | ({_offset(s)}) | {s['M']:g} | {c['status']} "
            f"| {c['max_ee_error_ratio']:.3e} | {c['final_ee_error_ratio']:.3e} "
            f"| {_or_dash(c['limit_violation_time'], '.3f')} "
            f"| {c['nfev']} |"
        )
    return lines


def controllers_table(summary: Document) -> list[str]:
    """Scenario × controller results as Markdown table lines."""
    lines = [
        "| scenario | controller | status | max error ratio | error ratio after 0.5 s "
        "| final error ratio | peak \\|τ1\\| [N·m] | peak \\|τ2\\| [N·m] | peak \\|f3\\| [N] "
        "| at the effort limit [s] (τ1, τ2, f3) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, record in summary["scenarios"].items():
        for controller, c in record["controllers"].items():
            tau = c["max_abs_tau"]
            lines.append(
                f"| {name} | {controller} | {c['status']} | {c['max_ee_error_ratio']:.3e} "
                f"| {_or_dash(c['max_ee_error_ratio_after_0_5_s'], '.3e')} "
                f"| {c['final_ee_error_ratio']:.3e} "
                f"| {tau[0]:.3f} | {tau[1]:.3f} | {tau[2]:.3f} "
                f"| {', '.join(f'{s:.3f}' for s in c['saturated_s'])} |"
            )
    return lines


def sweep_markdown(sweep: Document) -> list[str]:
    """The sweeps' worst cases and the linearisation, as Markdown lines (no figures)."""
    g = sweep["grids"]
    lines = [
        f"| controller | worst final error ratio, δz ∈ [{100 * g['dz_min']:g}, "
        f"{100 * g['dz_max']:g}] cm | worst final error ratio, M ∈ [{g['M_min']:g}, "
        f"{g['M_max']:g}] kg |",
        "|---|---|---|",
    ]
    for controller, worst in sweep["controllers"].items():
        lines.append(
            f"| {controller} | {worst['worst_final_ee_error_ratio_dz']:.3e} "
            f"| {worst['worst_final_ee_error_ratio_M']:.3e} |"
        )
    lin = sweep["linearisation"]
    direction = ", ".join(f"{round(v, 3) + 0.0:.3f}" for v in lin["direction_q"])  # no "-0.000"
    tip = ", ".join(f"{round(v, 3) + 0.0:.3f}" for v in lin["direction_tip"])
    sims = sweep["simulations"]
    lines += [
        "",
        f"Linearised open loop along the plan: the largest singular value of the position block "
        f"of Φ(T) is {lin['sigma_max_position_block']:.4g}, along δq(0) ∝ ({direction}); a "
        f"start offset of the tip grows at most {lin['sigma_max_tip']:.4g} times, along "
        f"({tip}). A 1 cm offset along z is predicted to end at an error ratio of "
        f"{lin['predicted_final_error_ratio_per_cm']:.4g}; over the last second of the motion "
        f"‖Φ‖ grows {lin['phi_growth_last_second']:.4g} times.",
        "",
        f"({sims['dz']} + {sims['M']} + {sims['map']} + {sims['gamma']} simulations of the whole "
        "motion, in one batch.)",
    ]
    if "gamma" in sweep:
        lines += ["", gamma_sentence(sweep["gamma"], g)]
    return lines


def gamma_sentence(m: Document, g: Document) -> str:
    """What the adaptive controller's γ sweep found, in one paragraph."""
    if m["meets_targets_from"] is None:
        return f"Adaptive control, {g['gamma_M']:g} kg payload: no γ swept meets the targets."
    after = m["fails_again_at"]
    lost = ""
    if after is not None:
        lost = f"; from γ = {after:g} the update, held over each sample period, overshoots and the "
        lost += "targets are lost"
    return (
        f"Adaptive control of a {g['gamma_M']:g} kg payload (the model assumes the nominal one): "
        f"the final error ratio is at most {m['targets']['final_ee_error_ratio']:g} and the "
        f"estimate within {100 * m['targets']['M_hat_relative_error']:g} % for γ from "
        f"{m['meets_targets_from']:g} to {m['meets_targets_up_to']:g} kg²/J{lost}. "
        f"[control] gamma = {m['default']:g} kg²/J."
    )


def noise_table(identify: Document) -> list[str]:
    """The identification's accuracy against noise (``identify/summary.json``), as table lines."""
    lines = [
        "| σ_q [rad, m] | σ_τ [N·m, N] | mean \\|M̂ − M\\| / M | max \\|M̂ − M\\| / M "
        "| mean standard error / M | 2σ covers M |",
        "|---|---|---|---|---|---|",
    ]
    for level in identify["levels"]:
        lines.append(
            f"| {level['sigma_q']:g} | {level['sigma_tau']:g} "
            f"| {level['mean_relative_error']:.2e} | {level['max_relative_error']:.2e} "
            f"| {level['mean_relative_stderr']:.2e} | {level['coverage_2sigma']:.0%} |"
        )
    return lines


def _sweep_figures(sweep: Document) -> list[str]:
    g = sweep["grids"]
    figures = [
        ("dz", "error ratio against the start offset"),
        ("M", "error ratio against the payload"),
    ]
    figures += [(f"map_{c}", f"{c} over (δz, M)") for c in g["map_controllers"]]
    if "open-loop" in g["controllers"]:
        figures.append(("linearisation", "linearised prediction against simulation"))
    if "gamma" in sweep:
        figures.append(("gamma_adaptive", "adaptive control against its gain γ"))
    return [f"![{caption}]({layout.SWEEP_FOLDER}/{name}.png)" for name, caption in figures]


def _scenario_section(name: str, record: Document, modelled: list[float]) -> list[str]:
    moved = any(record["start_offset"])
    lines = [
        f"### {name}",
        "",
        f"Starts {'at rest at A + (' + _offset(record) + ') m' if moved else 'on the plan'}; the "
        f"simulated arm carries {record['M']:g} kg{_friction(record['friction'], modelled)}.",
        "",
    ]
    for controller, c in record["controllers"].items():
        folder = layout.run_folder(name, controller).as_posix()
        if c["contacts"]:
            limits = _contacts(c)
        elif c["limit_violation_time"] is None:
            limits = "stays within the joint limits"
        else:
            limits = f"{c['limit_violation']} at t = {c['limit_violation_time']:.3f} s"
        estimate = ""
        if "M_hat_final" in c:
            error = (c["M_hat_final"] - record["M"]) / record["M"] if record["M"] else None
            relative = "" if error is None else f" ({error:+.2e} relative)"
            estimate = f"; payload estimate at the end {c['M_hat_final']:.6g} kg{relative}"
        lines += [
            f"**{controller}**: {c['status']}; final error ratio "
            f"{c['final_ee_error_ratio']:.3e}{estimate}; {limits}. Animation, offline in a "
            f"browser: [{folder}/{layout.ANIMATION_FILE}]({folder}/{layout.ANIMATION_FILE})",
            "",
            f"![{name}, {controller}: joints against the plan]({folder}/joints.png)",
            f"![{name}, {controller}: end-effector error ratio]({folder}/ee_error.png)",
            f"![{name}, {controller}: efforts against the motors' limits]({folder}/efforts.png)",
        ]
        if "M_hat_final" in c:
            lines.append(
                f"![{name}, {controller}: payload estimate]({folder}/payload_estimate.png)"
            )
        lines.append("")
    return lines


def plan_sentence(summary: Document) -> str:
    """What the plan of a ``summary.json`` is, in one sentence."""
    plan, made = summary["config"]["plan"], summary["plan"]
    path = {
        "line": f"A straight line from A = {tuple(plan['A'])} m to B = {tuple(plan['B'])} m",
        "waypoints": f"Straight segments through {len(plan['points'])} points, at rest at each",
        "joints": f"A spline through {len(plan['joints'])} joint states",
        "csv": f"The recorded motion of `{plan['file']}`",
    }[plan["path"]]
    timing = f"{plan['profile']} time scaling,"
    if plan["profile"] == "time-optimal":
        limits = f"{plan['margin']:g} of each velocity and effort limit"
        timing = f"time-optimal by TOPP-RA within {limits};"
    return f"{path} in T = {made['T']:g} s ({timing} {made['length']:.4f} m)."


def _profile_section(name: str, doc: Document) -> list[str]:
    """The scenarios on another time scaling of the path: what speed costs."""
    return [
        f"## The scenarios on the {name} plan",
        "",
        f"{plan_sentence(doc)} Its files are in `{name}/`: [{name}/{layout.SUMMARY_FILE}]"
        f"({name}/{layout.SUMMARY_FILE}), the plan and each run's tables.",
        "",
        *results_table(doc),
        "",
        *controllers_table(doc),
        "",
        f"![efforts along the {name} plan]({name}/{layout.PLAN_FOLDER}/torques.png)",
        "",
    ]


def report_markdown(
    summary: Document,
    check: Document,
    sweep: Document | None = None,
    profiles: dict[str, Document] | None = None,
) -> str:
    """``report.md`` from ``summary.json``, ``check.json`` and ``sweep/summary.json`` (if run).

    ``profiles`` holds the ``summary.json`` of the study on each other time scaling.
    """
    rows = {**check["checks"], **check["skew"]}
    worst_name = max(rows, key=lambda k: _or_inf(rows[k]["max_rel"]))
    worst = rows[worst_name]
    config = summary["config"]
    control, solver = config["control"], config["solver"]
    sampling = "evaluated continuously"
    if not control["continuous"]:
        sampling = f"sampled every {control['period']:g} s and held (zero-order hold)"
    versions = ", ".join(f"{name} {v}" for name, v in summary["versions"].items())
    lines = [
        "# rrp_arm report",
        "",
        f"Written by `rrp-arm report` with {versions}; every number below comes from this run, "
        "whose configuration and wall times are in "
        f"[{layout.SUMMARY_FILE}]({layout.SUMMARY_FILE}).",
        "",
        "## Pinocchio against the report's closed form",
        "",
        f"`rrp-arm check`: {check['samples']} random states (seed {check['seed']}) and "
        f"{check['edge_states']} edge states; "
        f"{'every check passed' if check['passed'] else 'SOME CHECKS FAILED'}. Largest relative "
        f"error: {_or_inf(worst['max_rel']):.2e} ({worst_name}), tolerance {worst['tol']:.0e}. "
        f"Details: [{layout.CHECK_FILE}]({layout.CHECK_FILE}).",
        "",
        "## The plan",
        "",
        f"{plan_sentence(summary)} The "
        "feed-forward efforts are the nominal model's RNEA along it; every controller uses that "
        f"nominal model ({config['arm']['M']:g} kg payload), whatever the simulated arm carries.",
        "",
        f"![feed-forward efforts]({layout.PLAN_FOLDER}/torques.png)",
        f"![reaction force at joint 2]({layout.PLAN_FOLDER}/reaction_force.png)",
        "",
        "## Scenarios",
        "",
        "The error ratio is e(t) = ‖p(t) − p_d(t)‖ / L, L the planned tip path's length "
        "(‖B − A‖ for a line). A run is "
        + "; ".join(f"**{k}** when {v}" for k, v in STATUS_MEANINGS.items())
        + ". The open loop is what the report did in sections 4–6: the feed-forward alone.",
        "",
        *results_table(summary),
        "",
        f"Open loop: `solve_ivp`, torque_interp = {solver['torque_interp']}, rtol "
        f"{solver['rtol']:g}, atol {solver['atol']:g}.",
        "",
        "## Controllers",
        "",
        *controllers_table(summary),
        "",
        f"Feedback: ω_n = {control['omega_n']:g} rad/s, ζ = {control['zeta']:g}, {sampling}; "
        f"the adaptive controller's gain γ = {control['gamma']:g} kg²/J.",
        "",
    ]
    for name, record in summary["scenarios"].items():
        lines += _scenario_section(name, record, config["arm"]["friction"])
    for name, doc in (profiles or {}).items():
        lines += _profile_section(name, doc)
    if sweep is not None:
        lines += ["## Sensitivity sweeps", "", *sweep_markdown(sweep), "", *_sweep_figures(sweep)]
        lines.append("")
    lines += [
        "## Identification",
        "",
        "`rrp-arm identify` on the planned motion carrying 0.6 kg, its efforts from the inverse "
        "dynamics, with seeded noise on q and τ: the estimate's error and standard error "
        "([identify/noise.csv](identify/noise.csv)).",
        "",
        "![payload identification against noise](identify/noise.png)",
        "",
    ]
    return "\n".join(lines)


def _contacts(record: dict[str, Any], shown: int = 4) -> str:
    """Which stops a run hit, when, and where the arm ended."""
    hits = [f"{c['joint']}'s {c['limit']} stop at t = {c['t']:.3f} s" for c in record["contacts"]]
    more = len(hits) - shown
    told = ", then ".join(hits[:shown]) + (f" and {more} more" if more > 0 else "")
    q = record["final_q"]
    return f"hits {told}; ends at (θ1, θ2, d3) = ({q[0]:.4f} rad, {q[1]:.4f} rad, {q[2]:.4f} m)"


def _friction(friction: list[float], modelled: list[float]) -> str:
    """A scenario's joint friction, if any, in words: the nominal arm's (``modelled``) or not."""
    if not any(friction):
        return ""
    units = ("N·m", "N·m", "N")
    values = ", ".join(f"{f:g} {u}" for f, u in zip(friction, units, strict=True))
    whose = "the [arm] friction, which the controllers model"
    if friction != modelled:
        whose = "which the controllers do not model"
    return f", and its joints have Coulomb friction ({values}), {whose}"
