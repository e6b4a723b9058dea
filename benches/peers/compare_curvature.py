#!/usr/bin/env python3
"""Runs `metrograph geom curvature` on the meshes of a peers data folder
(../shared/bench/peers/make_meshes.py or benches/peers/make_hard_meshes.py)
and evaluates the output with the harness' own `evaluate`, so metrograph's
figures and the peers' come from the same inputs and the same code.

Usage:
  python compare_curvature.py --harness ../shared/bench/peers --data /tmp/mg-hard \
      --bin target/release/metrograph [--methods implicit-quadric,quadric,meyer,csm,zhao] \
      [--peers /tmp/peers-hard.jsonl] [--meshes a,b] [--rings K] > ours.jsonl
Prints one JSON line per (method, mesh) in the harness' format (peer
"metrograph", wall_s = the estimation only, as reported by --json) and, on
stderr, a table of per-vertex RMS relative error of k1 and k2 over the
interior vertices (absolute mean |k| where the truth is 0) next to the best
peer of each mesh read from --peers.
"""
import argparse, json, os, subprocess, sys, tempfile
import numpy as np


def read_vertex_props(path):
    with open(path, "rb") as fh:
        data = fh.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    hdr = data[:end].decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in hdr
    props, nv, in_vertex = [], 0, False
    for line in hdr:
        w = line.split()
        if w[:2] == ["element", "vertex"]:
            nv, in_vertex = int(w[2]), True
        elif w[:1] == ["element"]:
            in_vertex = False
        elif w[:1] == ["property"] and in_vertex:
            props.append((w[2], {"double": "<f8", "float": "<f4", "int": "<i4"}[w[1]]))
    return np.frombuffer(data, dtype=props, count=nv, offset=end)


def cell(m):
    if m is None:
        return "-"
    if "e_rms" in m:
        return f"{100 * m['e_rms']:.3g} %"
    if "abs_mean" in m:
        return f"|k| {m['abs_mean']:.2g}"
    return f"mae {m['mae']:.2g}"


def score(m):
    if m is None:
        return float("inf")
    return m.get("e_rms", m.get("abs_mean", m.get("mae", float("inf"))))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--harness", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--methods", default="implicit-quadric,quadric,meyer,csm,zhao")
    ap.add_argument("--peers", default="")
    ap.add_argument("--meshes", default="")
    ap.add_argument("--rings", type=int, default=0, help="--rings for the quadric methods (default: theirs)")
    args = ap.parse_args()
    sys.path.insert(0, args.harness)
    sys.dont_write_bytecode = True
    from curvature import evaluate
    from make_meshes import read_ply
    man = json.load(open(os.path.join(args.data, "meshes", "manifest.json")))["meshes"]
    if args.meshes:
        man = [m for m in man if m["name"] in args.meshes.split(",")]
    peers = {}
    if args.peers:
        for line in open(args.peers):
            r = json.loads(line)
            if r.get("bench") == "curvature" and r.get("status") == "ok" and r["peer"] != "metrograph":
                peers.setdefault(r["mesh"], []).append(r)
    rows = []
    tmp = tempfile.mkdtemp(prefix="mg-compare-")
    for mesh in man:
        base = os.path.join(args.data, "meshes", mesh["name"])
        v, _ = read_ply(base + ".ply")
        truth = np.fromfile(base + ".truth.f64", dtype="<f8").reshape(-1, 4)
        interior = np.fromfile(base + ".interior.u8", dtype=np.uint8)
        bdist = np.fromfile(base + ".bdist.f64", dtype="<f8")
        for method in args.methods.split(","):
            out = os.path.join(tmp, "out.ply")
            extra = ["--rings", str(args.rings)] if args.rings and "quadric" in method else []
            p = subprocess.run([args.bin, "--json", "geom", "curvature", base + ".ply", "--method", method,
                                "--out", out] + extra, capture_output=True, text=True)
            if p.returncode != 0:
                print(json.dumps(dict(bench="curvature", peer="metrograph", method=method, mesh=mesh["name"],
                                      status="error", rc=p.returncode, stderr_tail=p.stderr[-400:])), flush=True)
                continue
            stats = json.loads(p.stdout)
            vp = read_vertex_props(out)
            assert len(vp) == len(v), "vertex order must be the input's"
            res = dict(k1=vp["k1"].astype(np.float64), k2=vp["k2"].astype(np.float64))
            ev = evaluate(res, truth, interior, v, mesh["shape"], bdist)
            rec = dict(bench="curvature", peer="metrograph", method=method, params=stats.get("params"), mesh=mesh["name"],
                       n_vertices=len(v), wall_s=stats["seconds"], runs=1, status="ok", **ev)
            print(json.dumps(rec), flush=True)
            rows.append(rec)
    # Table: ours vs the best peer (by k1 score, then k2) per mesh.
    sys.stderr.write("| mesh | method | k1 | k2 | best peer | peer k1 | peer k2 |\n|---|---|---|---|---|---|---|\n")
    for mesh in man:
        ps = peers.get(mesh["name"], [])
        best = min(ps, key=lambda r: (max(score(r.get("k1")), score(r.get("k2")))), default=None)
        for r in [r for r in rows if r["mesh"] == mesh["name"]]:
            bp = f"{best['peer']} {best['method']}" if best else "-"
            sys.stderr.write(f"| {mesh['name']} | {r['method']} | {cell(r.get('k1'))} | {cell(r.get('k2'))} | {bp} | "
                             f"{cell(best.get('k1') if best else None)} | {cell(best.get('k2') if best else None)} |\n")


if __name__ == "__main__":
    main()
