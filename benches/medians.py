"""Prints the median of every criterion benchmark under target/criterion
(or $CARGO_TARGET_DIR/criterion), with throughput where the bench set one,
and each group's ratio to its baseline. Usage: python3 benches/medians.py"""
import json
import os
import pathlib

root = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", "target")) / "criterion"
rows = {}
for est in sorted(root.glob("*/*/new/estimates.json")):
    group, name = est.parts[-4], est.parts[-3]
    median_ns = json.loads(est.read_text())["median"]["point_estimate"]
    bench = json.loads((est.parent / "benchmark.json").read_text())
    elements = (bench.get("throughput") or {}).get("Elements")
    rows[(group, name)] = (median_ns, elements)
baselines = {"load": "oxigraph_raw", "query": "baseline_count_features", "curvature_1m": "baseline_vertex_normals"}
for (group, name), (ns, elements) in sorted(rows.items()):
    line = f"{group}/{name}: median {ns / 1e6:.2f} ms"
    if elements:
        line += f", {elements / (ns / 1e9):,.0f} triples/s"
    base = rows.get((group, baselines.get(group, "")))
    if base and name != baselines[group]:
        line += f", {ns / base[0]:.2f}x {baselines[group]}"
    print(line)
