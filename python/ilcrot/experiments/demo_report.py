"""What the demo's report says: its comparison rows and its sections, read from results.json.

Every number in the report comes from the results the demo wrote, so the report, results.json
and the README's generated table cannot disagree. Rows put three columns side by side: the
paper's figure, the paper's algorithm on the simulated rig, and ilcrot on the same rig; a row's
bar judges ilcrot's number.
"""

from __future__ import annotations

import math
from typing import Any

from ilcrot.experiments.report import Comparison
from ilcrot.kinematic.safety import describe_safety

__all__ = ["PAPER_BAND", "comparisons", "paper_band", "report_sections"]

#: The paper's band the paper's algorithm must land in on the honest rig: (value, low, high).
PAPER_BAND = {
    "kinematic measured RMS after 4 iterations [µm]": (15.0, 40.0),
    "dynamic q4 max error at iteration 6 [deg]": (0.4, 3.0),
    "dynamic q1 max error at iteration 6 [deg]": (0.0, 0.15),
    "dynamic q2 max error at iteration 6 [deg]": (0.0, 0.15),
}


def _at(series: list[Any] | None, k: int) -> float | None:
    if not series or k >= len(series) or series[k] is None:
        return None
    return float(series[k])


def _joint(dyn: dict[str, Any], name: str) -> list[float]:
    return next(j["max_error"] for j in dyn["joints"] if j["name"] == name)


def _floor_ratio(dyn: dict[str, Any], name: str) -> float | None:
    j = next(j for j in dyn["joints"] if j["name"] == name)
    names = [x["name"] for x in dyn["joints"]]
    te = dyn.get("tracking_error_6_to_last")
    floor = j.get("noise_floor")
    if te is None or not floor:
        return None
    return float(te[names.index(name)]) / float(floor)


def paper_band(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Does the paper's algorithm land in the paper's band on the rig? value, band, verdict."""
    kp, dp = results["kinematic"]["paper_algorithm"], results["dynamic"]["paper_algorithm"]
    values = {
        "kinematic measured RMS after 4 iterations [µm]": _at(kp["rms_um"], 4),
        "dynamic q4 max error at iteration 6 [deg]": _at(_joint(dp, "q4"), 6),
        "dynamic q1 max error at iteration 6 [deg]": _at(_joint(dp, "q1"), 6),
        "dynamic q2 max error at iteration 6 [deg]": _at(_joint(dp, "q2"), 6),
    }
    out = {}
    for key, (lo, hi) in PAPER_BAND.items():
        v = values[key]
        out[key] = {"value": v, "band": [lo, hi], "in_band": v is not None and lo <= v <= hi}
    return out


def _kinematic_rows(kp: dict[str, Any], ki: dict[str, Any]) -> list[Comparison]:
    pt, it = _at(kp["true_rms_um"], -1), _at(ki["true_rms_um"], -1)
    return [
        Comparison("kinematic ILC: peak tip excursion over the roll, before learning", "~850 µm",
                   float(ki["max_um"][0]), "µm", paper_algorithm=float(kp["max_um"][0])),
        Comparison("kinematic ILC: measured RMS tip error after 4 iterations", "~25 µm",
                   _at(ki["rms_um"], 4) or math.nan, "µm", paper_algorithm=_at(kp["rms_um"], 4)),
        Comparison("kinematic ILC: measured RMS tip error at the end", "< 30 µm in 4-5 iterations",
                   float(ki["rms_um"][-1]), "µm", target=30.0, paper_algorithm=float(kp["rms_um"][-1])),
        Comparison("kinematic ILC: true table error at the end (simulation only), bar 0.5x the paper's algorithm", "—",
                   it if it is not None else math.nan, "µm", target=None if pt is None else 0.5 * pt, paper_algorithm=pt),
        Comparison("kinematic ILC: volume scans, bar 2x the paper's algorithm", "105 points x 5 rounds",
                   float(ki["scans"]), "scans", target=2.0 * kp["scans"], paper_algorithm=float(kp["scans"])),
        Comparison("kinematic ILC: updates, by each algorithm's own stopping rule", "4-5",
                   float(ki["iterations"]), "", paper_algorithm=float(kp["iterations"])),
    ]


def _scan_rows(scan: dict[str, Any] | None) -> list[Comparison]:
    if not scan:
        return []
    g, off = scan["goals"], scan["offgrid_rms_um"]
    reach = g["scans_to_paper_error"]
    return [
        Comparison("scan-efficient: scans to reach the paper's algorithm's true table error, bar 0.25x its scans",
                   "slow volume scans", float(reach) if reach is not None else math.nan, "scans",
                   target=0.25 * g["paper_scans"], paper_algorithm=float(g["paper_scans"])),
        Comparison("scan-efficient: true table error with the paper's scan count, bar 0.5x the paper's algorithm", "—",
                   float(g["error_at_paper_scans_um"]), "µm", target=0.5 * g["paper_true_rms_um"],
                   paper_algorithm=float(g["paper_true_rms_um"])),
        Comparison("true tip error between the grid's roll nodes: the identified model (ilcrot column) vs the learned table interpolated C1 (paper's-algorithm column)", "—",
                   float(off["model"]), "µm", paper_algorithm=float(off["hermite"])),
    ]


def _dynamic_rows(dp: dict[str, Any], di: dict[str, Any]) -> list[Comparison]:
    rows = [Comparison("dynamic ILC: q4 max error before", "~50°", _joint(di, "q4")[0], "deg",
                       paper_algorithm=_joint(dp, "q4")[0])]
    for name, paper, bar in (("q4", "~1°", 1.0), ("q1", "< 0.1°", 0.1), ("q2", "< 0.1°", 0.1)):
        rows.append(Comparison(f"dynamic ILC: {name} max error after 6 iterations", paper,
                               _at(_joint(di, name), 6) or math.nan, "deg", target=bar,
                               paper_algorithm=_at(_joint(dp, name), 6)))
    for name in ("q1", "q4"):
        ratio = _floor_ratio(di, name)
        rows.append(Comparison(f"dynamic ILC: {name} error over iterations 6-10 / the servo's non-repeatable floor", "—",
                               ratio if ratio is not None else math.nan, "x", target=1.5,
                               paper_algorithm=_floor_ratio(dp, name)))
    return rows


def _trial_rows(trials: dict[str, Any] | None) -> list[Comparison]:
    if not trials:
        return []
    arms = {a["name"]: a for a in trials["arms"]}
    rows = []
    for name, paper in (("rotation", "9/10 (90 %)"), ("straight", "5/10 (50 %)")):
        if name in arms:
            a = arms[name]
            rows.append(Comparison(f"insertion trials: immediate success, {name} ({a['eyes']} simulated eyes)", paper,
                                   100.0 * a["successes"] / a["eyes"], "%"))
    return rows


def comparisons(results: dict[str, Any]) -> list[Comparison]:
    """The report's rows from a demo's results (see the module docs)."""
    kp, ki = results["kinematic"]["paper_algorithm"], results["kinematic"]["ilcrot"]
    dp, di = results["dynamic"]["paper_algorithm"], results["dynamic"]["ilcrot"]
    fast = results["fast_trajectory"]
    rows = _kinematic_rows(kp, ki) + _scan_rows(results.get("scan_efficiency"))
    rows.append(Comparison("fast trajectory: tip off the insertion line (kinematics + interpolation)", "≈ 20 µm",
                           fast["hold_um_max"]["ilcrot"], "µm", target=20.0,
                           paper_algorithm=fast["hold_um_max"]["paper_algorithm"]))
    rows += _dynamic_rows(dp, di)
    rows.append(Comparison("fast trajectory: tip trajectory error after the dynamic ILC (ilcrot)", "≈ 20 µm",
                           fast["trajectory_error_um_max"]["after"], "µm", target=20.0))
    rows += _trial_rows(results.get("trials"))
    rows.append(Comparison("the whole demo: wall time", "—", float(results["elapsed_s"]), "s", target=180.0))
    return [r for r in rows if math.isfinite(r.ours)]


def _per_iteration(kin: dict[str, Any]) -> str:
    true = kin.get("true_rms_um") or []
    return "\n".join(
        f"- iteration {k}: measured RMS {r:.1f} µm, max {m:.1f} µm" + (f", true {true[k]:.1f} µm" if k < len(true) else "")
        for k, (r, m) in enumerate(zip(kin["rms_um"], kin["max_um"]))
    )


def _dynamic_lines(dyn: dict[str, Any]) -> str:
    n = len(dyn["joints"][0]["max_error"])
    return "\n".join(f"- iteration {k}: " + ", ".join(f"{j['name']} {j['max_error'][k]:.3g}" for j in dyn["joints"])
                     for k in range(n))


def _band_section(results: dict[str, Any]) -> str:
    band = paper_band(results)
    lines = [f"- {k}: {v['value']:.3g} (band {v['band'][0]:g}-{v['band'][1]:g}): {'in the band' if v['in_band'] else 'OUTSIDE the band'}"
             if v["value"] is not None else f"- {k}: not measured" for k, v in band.items()]
    return ("The paper's own algorithm, run on the simulated rig with every error source at its sourced (or, where "
            "marked, fitted) value, should land where the paper's system did:\n" + "\n".join(lines))


def _budget_section(results: dict[str, Any]) -> str:
    rows, summary = results.get("budget") or [], results.get("budget_summary")
    if not rows or summary is None:
        return "The budget was not run (`ilcrot demo` runs it unless told not to; `ilcrot budget` runs it alone)."
    table = ["| source | stage | paper's algorithm, kinematic µm | ilcrot, kinematic µm | paper's algorithm, q4 deg | ilcrot, q4 deg |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        table.append(f"| {r['source']} | {r['stage']} | {r['kinematic_um']} | {r['ilcrot']['kinematic_um']} | "
                     f"{r['dynamic_q4_deg']} | {r['ilcrot']['dynamic_q4_deg']} |")
    q = summary["quadrature"]
    checks = "\n".join(f"- {k}: quadrature sum {v['quadrature']} against the all-on {v['all']}: {v['ratio']}x" for k, v in q.items())
    means = "\n".join(f"- without {m['mean']} ({m['stage']}): {m['residual']} {m['unit']}" for m in summary["means"])
    notes = "\n".join(f"- {n}" for n in summary["notes"]) or "- every quadrature sum is within 0.7-1.3x of the all-on residual"
    return ("Each row runs both algorithms with one error source of the rig on (kinematic: the true table error at the "
            "end; dynamic: q4's max error averaged over iterations 6 to the last).\n\n" + "\n".join(table)
            + "\n\nQuadrature sums above the ideal rig's floor:\n" + checks + "\n\nWhy not, where it is not:\n" + notes
            + "\n\nilcrot on the full rig with one of its means switched off:\n" + means)


def _sources_section(results: dict[str, Any]) -> str:
    srcs = results.get("sources") or []
    fitted = [s for s in srcs if s["kind"] == "fitted"]
    counts = {k: sum(1 for s in srcs if s["kind"] == k) for k in ("sourced", "estimate", "fitted", "none")}
    lines = [f"- {s['key']}: {s['source']}" for s in fitted]
    return (f"Of the {len(srcs)} documented parameters of the rig, {counts['sourced']} come from a publication or "
            f"datasheet, {counts['estimate']} are estimates with their reason, and {counts['fitted']} are fitted to one of "
            "the paper's observations (docs/RIG.md lists them all):\n" + "\n".join(lines))


def report_sections(results: dict[str, Any], trials: Any = None) -> list[tuple[str, str]]:
    """The report's sections after its table, in the paper's order."""
    kp, ki = results["kinematic"]["paper_algorithm"], results["kinematic"]["ilcrot"]
    sc = results["scenario"]
    sections = [
        ("What ran", f"Scenario {sc['name']!r} (seed {sc['seed']}): the simulated IRISS, registered to the simulated OCT, ran "
                     f"the kinematic ILC with the paper's algorithm ({kp['iterations']} updates, {kp['scans']} volume scans) and "
                     f"with ilcrot's ({ki['iterations']} updates, {ki['scans']} scans) on the same rig; ilcrot's table became "
                     f"the {results['fast_trajectory']['duration_s']:.1f} s fast trajectory that both dynamic ILCs learned to track."),
        ("Does the rig reproduce the paper?", _band_section(results)),
        ("Kinematic ILC per iteration, the paper's algorithm", _per_iteration(kp)),
        ("Kinematic ILC per iteration, ilcrot", _per_iteration(ki)),
    ]
    if ki.get("safety"):
        sections.append(("Safety envelope of the kinematic ILC (ilcrot)", describe_safety(ki["safety"])))
    sections += [
        ("Dynamic ILC per iteration, the paper's algorithm (max error; deg, q3 in mm)", _dynamic_lines(results["dynamic"]["paper_algorithm"])),
        ("Dynamic ILC per iteration, ilcrot (max error; deg, q3 in mm)", _dynamic_lines(results["dynamic"]["ilcrot"])),
        ("The error budget", _budget_section(results)),
        ("The rig's parameters: sourced, estimated, fitted", _sources_section(results)),
    ]
    if trials is not None:
        sections.append(("Insertion trials (Table I)", trials.markdown()))
    sections.append(("Notes", "Tip positions along the fast trajectory come from the true robot's kinematics applied to the "
                              "encoder joints, as the paper's Fig. 8 does with its model; the OCT cannot image the fast motion. "
                              "True errors exist only in simulation. Every number here is in results.json and reproduced by "
                              "`ilcrot demo` with the same scenario."))
    return sections
