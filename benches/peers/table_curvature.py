#!/usr/bin/env python3
"""Markdown table of per-vertex RMS relative error (%) of k1 / k2 over the
interior vertices, one row per mesh, one column per method, from JSON lines
of ../shared/bench/peers/curvature.py and compare_curvature.py.
Usage: python table_curvature.py peers.jsonl ours.jsonl"""
import json, sys

COLS = [("metrograph", "implicit-quadric"), ("metrograph", "quadric"), ("metrograph", "meyer"),
        ("libigl", "principal_curvature"), ("libigl", "cotan_meyer"),
        ("pymeshlab", "Quadric Fitting"), ("pymeshlab", "discrete (Meyer)")]


def cell(m):
    if not m:
        return "-"
    if "e_rms" in m:
        return f"{100 * m['e_rms']:.2g}"
    if "abs_mean" in m:
        return f"\\|k\\| {m['abs_mean']:.1g}"
    return f"mae {m['mae']:.2g}"


rows, order = {}, []
for path in sys.argv[1:]:
    for line in open(path):
        r = json.loads(line)
        if r.get("bench") != "curvature" or r.get("status") != "ok":
            continue
        if r["mesh"] not in order:
            order.append(r["mesh"])
        rows.setdefault(r["mesh"], {})[(r["peer"], r["method"])] = r
print("| mesh | " + " | ".join(f"{p} {m}" for p, m in COLS) + " |")
print("|---" * (len(COLS) + 1) + "|")
for mesh in order:
    cells = []
    for key in COLS:
        r = rows[mesh].get(key)
        cells.append(f"{cell(r.get('k1'))} / {cell(r.get('k2'))}" if r else "-")
    print(f"| {mesh} | " + " | ".join(cells) + " |")
