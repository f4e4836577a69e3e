"""Pool the JSON outputs of ``eyehand juggle sim --json`` runs into one summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def _true_errors(d: dict) -> list:
    if "true_errors" in d:
        return d["true_errors"]
    return [f["true_error"] for f in d.get("flights", []) if f.get("true_error")]


def compact(d: dict) -> dict:
    """A result without its per-flight log, keeping the scored (position, time) prediction
    errors so that pooled statistics can still be recomputed."""
    out = {k: v for k, v in d.items() if k != "flights"}
    out["true_errors"] = _true_errors(d)
    out["outcomes"] = {o: sum(f["outcome"] == o for f in d.get("flights", []))
                       for o in ("caught", "dropped", "empty", "flying")}
    return out


def summarize_runs(paths) -> tuple[dict, str]:
    """Summary dict and markdown table of several ``sim --json`` result files."""
    runs = []
    for p in sorted(Path(x) for x in paths):
        try:
            d = json.loads(Path(p).read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"{p}: not a juggle sim JSON result ({e})") from None
        if "catches" not in d:
            raise ValueError(f"{p}: not a juggle sim JSON result (no 'catches')")
        runs.append((p.name, d))
    errs = [e for _, d in runs for e in _true_errors(d)]
    pe = [e[0] for e in errs]
    te = [e[1] for e in errs]

    def st(x):
        x = np.asarray(x, float)
        return ({"n": int(len(x)), "median": float(np.median(x)), "p95": float(np.percentile(x, 95))}
                if len(x) else {"n": 0})
    summary = {"schema_version": 1, "runs": [
        {"file": n, "seed": d["seed"], "duration": d["config"]["duration"], "wind": d["config"]["wind"]["kind"],
         "catches": d["catches"], "drops": d["drops"], "throws": d["throws"], "feeds": d["feeds"],
         "longest_run": d["longest_run"], "wall_time_s": d["wall_time_s"],
         "prediction_error_m": d["prediction_error_m"], "prediction_time_error_s": d["prediction_time_error_s"],
         "drop_causes": d.get("drop_causes", {})}
        for n, d in runs], "pooled_prediction_error_m": st(pe), "pooled_prediction_time_error_s": st(te)}
    causes: dict = {}
    for r in summary["runs"]:
        for k, v in r["drop_causes"].items():
            causes[k] = causes.get(k, 0) + v
    summary["pooled_drop_causes"] = dict(sorted(causes.items(), key=lambda kv: -kv[1]))
    lines = ["| run | seed | sim s | wind | catches | drops | longest run | throws | pred. err median / p95 (mm) | time err median / p95 (ms) | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary["runs"]:
        p, t = r["prediction_error_m"], r["prediction_time_error_s"]
        pm = f"{1000 * p['median']:.1f} / {1000 * p['p95']:.1f}" if p.get("n") else "–"
        tm = f"{1000 * t['median']:.1f} / {1000 * t['p95']:.1f}" if t.get("n") else "–"
        lines.append(f"| {r['file']} | {r['seed']} | {r['duration']:g} | {r['wind']} | {r['catches']} | {r['drops']} | "
                     f"{r['longest_run']} | {r['throws']} | {pm} | {tm} | {r['wall_time_s']:.0f} |")
    for n, d in runs:
        learn = d.get("learning") or {}
        rows = [(k, v) for k, v in learn.items() if v.get("errors_m")]
        if rows:
            lines += ["", f"Run-to-run learning in {n} (tracker-observed landing miss per throw of each "
                      "cup and ball plane, mm; noise floor = median of the second half):", "",
                      "| learner | first 8 throws | noise floor | within 2× floor from throw |", "|---|---|---|---|"]
            for k, v in rows:
                first = ", ".join(f"{1000 * e:.0f}" for e in v["errors_m"][:8])
                floor = f"{1000 * v['noise_floor_m']:.0f}" if "noise_floor_m" in v else "–"
                conv = v.get("converged_at_throw")
                lines.append(f"| {k} | {first} | {floor} | {'–' if conv is None else conv + 1} |")
    if causes:
        lines += ["", "Drop causes, all runs (world-side classification, `juggle.sim.classify_drop`): "
                  + ", ".join(f"{k} {v}" for k, v in summary["pooled_drop_causes"].items()) + "."]
    P, T = summary["pooled_prediction_error_m"], summary["pooled_prediction_time_error_s"]
    if P.get("n"):
        lines += ["", f"Pooled catch-point prediction at the 300 ms horizon over {P['n']} scored flights: "
                  f"position error median {1000 * P['median']:.1f} mm, p95 {1000 * P['p95']:.1f} mm; "
                  f"time error median {1000 * T['median']:.1f} ms, p95 {1000 * T['p95']:.1f} ms."]
    return summary, "\n".join(lines)
