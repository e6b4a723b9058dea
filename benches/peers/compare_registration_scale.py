#!/usr/bin/env python3
"""Registration speed at scale: metrograph against Open3D on the same pair.

Usage:
  cargo run --example registration_scale -- 100000 1 --write /tmp/pair100k
  /tmp/peers-venv/bin/python benches/peers/compare_registration_scale.py \
      --bin "$CARGO_TARGET_DIR/debug/metrograph" --pair /tmp/pair100k [--repeat 3]

The pair directory holds scene.ply, model.ply (binary point clouds) and
T_true.txt (4x4 row-major, scene -> model), as `registration_scale --write`
makes them. In the same run, medians of --repeat wall-clock runs of:
  * metrograph `geom register --json` with the defaults (whole command:
    reading both files, coarse + fine);
  * Open3D's global + fine pipeline (FPFH + RANSAC on voxels of 0.5 % of
    the model's diagonal, then point-to-plane ICP on the full clouds; the
    pipeline of compare_registration.py), time = normals, features, RANSAC
    and ICP, not reading the files;
  * Open3D's point-to-plane ICP alone (normals + ICP on the full clouds),
    started from the true pose: the least any Open3D pipeline spends on
    these clouds, since every one ends in this ICP;
  * metrograph's point-to-plane fine step alone on the same start: the
    scene moved by T_true into `scene_at_truth.ply` in the pair directory,
    `geom register --coarse none --max-distance D --json` with D = Open3D's
    correspondence distance (0.5 % of the diagonal), time = the JSON
    `seconds` (preparation and fine step, not reading the files): the like
    of the row above.
Errors against T_true: rotation in degrees, translation at the scene's
centroid in the data's unit (mm).
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from compare_registration import errors, ours, open3d_icp, open3d_pipeline


def read_points(path):
    """x y z (double) of a binary little-endian PLY written by metrograph."""
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode("ascii")
    lines = header.splitlines()
    first = next(i for i, ln in enumerate(lines) if ln.startswith("element vertex"))
    n = int(lines[first].split()[-1])
    props = []
    for ln in lines[first + 1:]:
        if not ln.startswith("property"):
            break
        props.append(ln.split())
    if [p[1] for p in props] != ["double"] * 3:
        raise SystemExit(f"{path}: expected exactly double x, y, z per vertex, got {props}")
    return np.frombuffer(data, dtype="<f8", count=3 * n, offset=end).reshape(n, 3).copy()


def open3d_icp_only(scene, model, diag, start):
    import open3d as o3d
    src, dst = o3d.geometry.PointCloud(), o3d.geometry.PointCloud()
    src.points, dst.points = o3d.utility.Vector3dVector(scene), o3d.utility.Vector3dVector(model)
    t0 = time.perf_counter()
    T = open3d_icp(src, dst, 0.005 * diag, start)
    return T, time.perf_counter() - t0


def write_points(path, pts):
    """A binary little-endian PLY of double x, y, z."""
    head = f"ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\nproperty double x\nproperty double y\nproperty double z\nend_header\n"
    with open(path, "wb") as f:
        f.write(head.encode("ascii"))
        f.write(np.ascontiguousarray(pts, dtype="<f8").tobytes())


def ours_fine_only(binary, moved_path, model_path, truth, reach):
    """Our fine step from the true pose: the estimate maps the moved scene
    onto the model, so the whole motion is estimate ∘ truth."""
    m, _, j = ours(binary, moved_path, model_path, ("--coarse", "none", "--max-distance", repr(reach)))
    return m @ truth, float(j["seconds"])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--pair", required=True)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    scene, model = read_points(f"{a.pair}/scene.ply"), read_points(f"{a.pair}/model.ply")
    truth = np.loadtxt(f"{a.pair}/T_true.txt")
    diag = float(np.linalg.norm(model.max(0) - model.min(0)))
    moved = f"{a.pair}/scene_at_truth.ply"
    write_points(moved, scene @ truth[:3, :3].T + truth[:3, 3])
    rows = []
    for name, run in [
        ("metrograph (defaults, whole command)", lambda: ours(a.bin, f"{a.pair}/scene.ply", f"{a.pair}/model.ply")[:2]),
        ("Open3D FPFH + RANSAC + point-to-plane ICP", lambda: open3d_pipeline(scene, model, diag)),
        ("Open3D point-to-plane ICP alone, from the true pose", lambda: open3d_icp_only(scene, model, diag, truth)),
        ("metrograph point-to-plane fine step alone, from the true pose (`--coarse none --max-distance`, JSON seconds)",
         lambda: ours_fine_only(a.bin, moved, f"{a.pair}/model.ply", truth, 0.005 * diag)),
    ]:
        results = [run() for _ in range(a.repeat)]
        times = [t for _, t in results]
        # errors() gives the translation in % of `diag`: back to mm.
        errs = [(ang, pct * diag / 100.0) for ang, pct in (errors(T, truth, scene, diag) for T, _ in results)]
        mid = sorted(range(len(errs)), key=lambda i: errs[i][0])[len(errs) // 2]
        rows.append((name, statistics.median(times), times, errs[mid]))
    print(f"{len(scene)} + {len(model)} points, {a.repeat} runs each, same run\n")
    print("| method | time median (s) | times (s) | rotation error (°) | translation error (mm) |")
    print("|---|---|---|---|---|")
    for name, med, times, (ang, sh) in rows:
        print(f"| {name} | {med:.2f} | {', '.join(f'{t:.2f}' for t in times)} | {ang:.4f} | {sh:.4f} |")


if __name__ == "__main__":
    main()
