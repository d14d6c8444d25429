"""The summary of a sweep's rows: one line per scenario and variant (algorithm and overrides).

Plans: how many, how many succeeded (the planner's checks) and passed the re-check, length /
straight line (the mean over the vehicles of each plan, then the mean and the worst plan), the
planner's CPU seconds (mean, max), the mission time, the schedule margin (the smallest tolerated
slip: how far one UAV may run off its schedule).  Monte-Carlo flights: how many, how many passed
every replay check (the robustness), the closest approach to d_ss(t) (metres over it; below 0
is inside it) and the largest arrival spread.
"""
from __future__ import annotations

import csv
import math
import os
import statistics

COLUMNS = ("scenario", "variant", "uav", "plans", "success", "ok", "ratio_mean", "ratio_worst", "cpu_mean_s",
           "cpu_max_s", "mission_s", "slip_min_s", "flights", "flights_ok", "closest_m", "spread_max_s")


def _vals(rows, name) -> list[float]:
    out = []
    for r in rows:
        v = r.get(name)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v):
            out.append(float(v))
    return out


def _agg(xs, f):
    return f(xs) if xs else math.nan


def summary_rows(rows: list[dict]) -> list[dict]:
    """One dict per (scenario, variant), sorted by them (:data:`COLUMNS`)."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["variant"]), []).append(r)
    out = []
    for (scenario, variant), rs in sorted(groups.items()):
        plans = [r for r in rs if r["kind"] == "plan"]
        flights = [r for r in rs if r["kind"] == "flight"]
        ok_plans = [r for r in plans if r.get("success")]
        n = _vals(rs, "n_uav")
        out.append({
            "scenario": scenario, "variant": variant, "uav": int(max(n)) if n else 0,
            "plans": len(plans), "success": sum(bool(r.get("success")) for r in plans),
            "ok": sum(bool(r.get("ok")) for r in plans),
            "ratio_mean": _agg(_vals(ok_plans, "length_ratio"), statistics.fmean),
            "ratio_worst": _agg(_vals(ok_plans, "length_ratio_worst"), max),
            "cpu_mean_s": _agg(_vals(plans, "cpu_s"), statistics.fmean), "cpu_max_s": _agg(_vals(plans, "cpu_s"), max),
            "mission_s": _agg(_vals(ok_plans, "mission_time_s"), statistics.fmean),
            "slip_min_s": _agg(_vals(ok_plans, "tolerated_slip_s"), min),
            "flights": len(flights), "flights_ok": sum(bool(r.get("ok")) for r in flights),
            "closest_m": _agg(_vals(flights, "closest_margin_m"), min),
            "spread_max_s": _agg([x for x in _vals(flights, "arrival_spread_s") if math.isfinite(x)], max),
        })
    return out


def write_summary(summary: list[dict], path) -> str:
    """``summary.csv`` (the columns of :data:`COLUMNS`; an empty cell: no value)."""
    path = os.fspath(path)
    tmp = path + ".tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for s in summary:
            w.writerow(["" if isinstance(s[c], float) and math.isnan(s[c]) else
                        (f"{s[c]:.4g}" if isinstance(s[c], float) else s[c]) for c in COLUMNS])
    os.replace(tmp, path)
    return path
