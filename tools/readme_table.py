#!/usr/bin/env python3
"""Prints README's "What the suite finds" table from a summary.json: one row per (system, stage),
the verdict (per run where they differ), the failing levels, the largest L1 residual and the L3
orders. Usage: python3 tools/readme_table.py reports/summary.json"""
import json, sys

s = json.load(open(sys.argv[1]))
rows = {}
for r in s["results"]:
    rows.setdefault((r["system"], r["stage"]), []).append(r)
print("| system | stage | verdict (runs) | first failing level, component | largest L1 residual: rel (component, abs) | L3 order per run |")
print("|---|---|---|---|---|---|")
for (system, stage), rs in rows.items():
    verdicts = {r["verdict"] for r in rs}
    verdict = rs[0]["verdict"] if len(verdicts) == 1 else ", ".join(f"{r['run']}: {r['verdict']}" for r in rs)
    levels = []
    for r in rs:
        if r["level"]:
            w = f"{r['level']} {r['component']}"
            if w not in levels:
                levels.append(w)
    worst = None
    for r in rs:
        for c in (r.get("l1") or {}).get("components", []):
            rel = c["max_rel"]
            if rel is None:
                # A component with no scale (null in JSON): a NaN residual shows, an infinite ratio does not.
                if c["max_abs"] is None and (worst is None or worst[0] != worst[0]):
                    worst = (float("nan"), c["component"], float("nan"))
                continue
            if worst is None or rel > worst[0]:
                worst = (rel, c["component"], c["max_abs"])
    l1 = "- (quantity)" if rs[0].get("quantity") is not None else "-" if worst is None else f"{worst[0]:.1e} (`{worst[1]}`, abs {worst[2]:.1e})".replace("nan", "NaN")
    orders = [f"{r['run']}: {r['l3']['order']:.2f}" for r in rs if r.get("l3") and r["l3"].get("order") is not None]
    print(f"| {system} | `{stage}` | {verdict} | {'; '.join(levels) or '-'} | {l1} | {', '.join(orders) or '-'} |")
