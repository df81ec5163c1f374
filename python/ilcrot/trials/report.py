"""The trials in words and numbers: the JSON, the report's markdown section, the terminal table."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from ilcrot.trials.model import MODES
from ilcrot.trials.stats import fisher_exact, wilson_interval

if TYPE_CHECKING:
    from ilcrot.trials.study import TrialsResult

__all__ = ["result_json", "markdown", "table_text", "verdict"]

_LABEL = {"success": "success", "no_entry": "no entry", "overshoot": "overshoot", "leak": "leak / tear"}


def _finite(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _median(values: np.ndarray) -> float:
    v = values[np.isfinite(values)]
    return float(np.median(v)) if v.size else math.nan


def _paper_p() -> float:
    from ilcrot.trials.study import PAPER

    r, s = PAPER["rotation"], PAPER["straight"]
    return fisher_exact([[r["successes"], r["eyes"] - r["successes"]], [s["successes"], s["eyes"] - s["successes"]]])


def _arm_json(res: TrialsResult, arm: str) -> dict[str, Any]:
    n = res.eyes.n
    counts = res.outcomes.counts(arm)
    k = counts["success"]
    lo, hi = wilson_interval(k, n)
    j = res.arms.index(arm)
    metrics = {name: _median(res.outcomes.metric(name)[:, j])
               for name in ("puncture_force_mn", "indentation_at_puncture_um", "max_deformation_um", "lateral_sweep_um",
                            "entry_tear_um", "winding_strain")}
    return {
        "name": arm,
        "eyes": n,
        "successes": k,
        "failures": {m: c for m, c in counts.items() if m != "success"},
        "success_rate": k / n,
        "wilson_95": [lo, hi],
        "fisher_p_vs_straight": res.fisher_p(arm, "straight") if arm != "straight" else 1.0,
        "median": metrics,
        "path": res.paths[arm].summary(),
        "warnings": list(res.paths[arm].warnings),
    }


def verdict(res: TrialsResult) -> str:
    """One paragraph: does the model favour rotation, beside the paper, and if not what would have to change."""
    n = res.eyes.n
    kr, ks = res.outcomes.successes("rotation"), res.outcomes.successes("straight")
    head = (f"rotation {kr}/{n} against straight {ks}/{n} (Fisher p = {_p(res.fisher_p())}); the paper: 9/10 against 5/10 "
            f"(p = {_paper_p():.3g})")
    if res.favours_rotation():
        return f"With these parameters the model favours rotation: {head}."
    text = f"With these parameters the model does not favour rotation: {head}."
    best = res.sensitivity.what_it_takes() if res.sensitivity is not None else None
    if best is not None and res.sensitivity is not None:
        base = res.sensitivity.base
        r = best["rates"]
        text += (f" Of every eye and procedure parameter scaled alone ({res.sensitivity.eyes} eyes), {best['parameter']} "
                 f"x {best['factor']:g} favours rotation most: rotation {100 * r['rotation']:.0f} % against straight "
                 f"{100 * r['straight']:.0f} % (from {100 * base['rotation']:.0f} % and {100 * base['straight']:.0f} %).")
    return text


def result_json(res: TrialsResult) -> dict[str, Any]:
    """The trials JSON: docs/DESIGN.md's ``arms`` and ``fisher_p``, then the rest."""
    per_eye = [{"eye": i, **{a: res.outcomes.modes(a)[i] for a in res.arms}} for i in range(res.eyes.n)]
    out: dict[str, Any] = {
        "arms": [_arm_json(res, a) for a in res.arms],
        "fisher_p": res.fisher_p(),
        "paper": {"rotation": {"successes": 9, "eyes": 10}, "straight": {"successes": 5, "eyes": 10}, "fisher_p": _paper_p()},
        "favours_rotation": res.favours_rotation(),
        "verdict": verdict(res),
        "modes": list(MODES),
        "per_eye": per_eye,
        "trace_eye": next(iter(res.traces.values())).eye if res.traces else None,
        "settings": res.settings,
        "success_map": res.success_map.as_dict() if res.success_map else None,
        "sensitivity": (
            {"change": res.sensitivity.change, "eyes": res.sensitivity.eyes, "base": res.sensitivity.base,
             "parameters": res.sensitivity.rows(), "beyond": list(res.sensitivity.beyond),
             "what_it_takes": res.sensitivity.what_it_takes()} if res.sensitivity else None
        ),
        "elapsed_s": res.elapsed_s,
    }
    return dict(_finite(out))


def _p(p: float) -> str:
    return f"{p:.3g}" if p >= 1e-16 else "< 1e-16"


def _pct(x: float) -> str:
    return f"{100 * x:.0f}" if x == 0 or x >= 0.1 else f"{100 * x:.1f}"


def _rate(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} ({_pct(k / n)} %, {_pct(lo)}-{_pct(hi)} %)"


def _summary_rows(res: TrialsResult) -> list[list[str]]:
    n = res.eyes.n
    paper = {"rotation": "9/10", "straight": "5/10"}
    rows = []
    for a in res.arms:
        c = res.outcomes.counts(a)
        p = "" if a == "straight" else _p(res.fisher_p(a))
        rows.append([a, _rate(c["success"], n), str(c["no_entry"]), str(c["overshoot"]), str(c["leak"]), p, paper.get(a, "—")])
    return rows


_HEADER = ["arm", "successes (95 % Wilson)", "no entry", "overshoot", "leak / tear", "Fisher p vs straight", "paper"]


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _per_eye_rows(res: TrialsResult, limit: int) -> list[list[str]]:
    modes = {a: res.outcomes.modes(a) for a in res.arms}
    return [[str(i)] + [_LABEL[modes[a][i]] for a in res.arms] for i in range(min(limit, res.eyes.n))]


def markdown(res: TrialsResult) -> str:
    """The report's trials section (markdown)."""
    s = res.settings
    parts = [
        f"{res.eyes.n} simulated eyes (seed {s['seed']}), each through the four arms; the roll swings "
        f"{s['roll_range_deg'][0]:g}-{s['roll_range_deg'][1]:g}° at {s['roll_frequency_hz']:g} Hz during the "
        f"{s['insertion']['depth_mm'][1] - s['insertion']['depth_mm'][0]:g} mm insertion. Every outcome follows from the "
        "needle-tissue model's state (docs/TRIALS.md); success rates with 95 % Wilson intervals, p from Fisher's exact test.",
        _md_table(_HEADER, _summary_rows(res)),
        verdict(res),
        f"Per eye (the first {min(10, res.eyes.n)}, as the paper's Table I):",
        _md_table(["eye", *res.arms], _per_eye_rows(res, 10)),
    ]
    if res.success_map is not None:
        m = res.success_map
        rows = [[f"{a:g}°"] + [f"{100 * v:.0f} %" for v in m.rates["rotation"][i]] for i, a in enumerate(m.amplitudes_deg)]
        parts += [f"Success rate of the rotation arm over roll amplitude x frequency ({m.eyes} eyes per cell):",
                  _md_table(["amplitude", *[f"{f:g} Hz" for f in m.frequencies_hz]], rows)]
    if res.sensitivity is not None:
        sens = res.sensitivity
        top = sorted(sens.low, key=lambda p: -max(abs(sens.low[p][a] - sens.base[a]) + abs(sens.high[p][a] - sens.base[a])
                                                 for a in res.arms))[:8]
        rows = [[p] + [f"{100 * sens.low[p][a]:.0f} / {100 * sens.high[p][a]:.0f} %" for a in res.arms] for p in top]
        parts += [f"Sensitivity ({sens.eyes} eyes; success rate with the parameter at -{100 * sens.change:.0f} % / "
                  f"+{100 * sens.change:.0f} %, base " + ", ".join(f"{a} {100 * sens.base[a]:.0f} %" for a in res.arms)
                  + "; the eight parameters that move it most):",
                  _md_table(["parameter", *res.arms], rows)]
    return "\n\n".join(parts) + "\n"


def table_text(res: TrialsResult) -> str:
    """The summary and the first eyes as aligned text."""

    def aligned(header: list[str], rows: list[list[str]]) -> list[str]:
        widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
        return ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in [header, *rows]]

    lines = aligned(_HEADER, _summary_rows(res))
    lines += ["", verdict(res), ""]
    lines += aligned(["eye", *res.arms], _per_eye_rows(res, 10))
    return "\n".join(lines) + "\n"


def parameters_markdown(trials: Any = None) -> str:
    """Every sourced parameter of the trials section (eye ranges, procedure) as a markdown table:
    key, value, unit, what it is, source (docs/TRIALS.md prints it)."""
    from ilcrot._internal.config import sources
    from ilcrot.trials.config import TrialsScenario

    rows = []
    for s in sources(trials if trials is not None else TrialsScenario()):
        value = s.value
        text = f"{value[0]:g} - {value[1]:g}" if isinstance(value, tuple) else f"{value:g}"
        rows.append([f"`{s.key}`", text, s.unit or "", s.doc, s.source or ""])
    return _md_table(["key", "value / range", "unit", "what", "source"], rows) + "\n"
