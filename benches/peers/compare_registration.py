#!/usr/bin/env python3
"""Stanford bunny range-scan pairs: metrograph against Open3D, same run.

Usage:
  /tmp/peers-venv/bin/python benches/peers/compare_registration.py \
      --bin target/release/metrograph --data ../shared/data/stanford_bunny_scans \
      [--pairs bun045:bun000,bun090:bun045,bun315:bun000] [--repeat 3]
  ... --data ../shared/data/stanford_happy_scans --conf happyStandRight.conf \
      --pairs happyStandRight_24:happyStandRight_0,...      (the Happy Buddha)
  ... --data tests/data/multisensor/pump_cover --pump     (the simulated pump cover)

For each pair (scene:model), from the raw scan frames:
  * metrograph `geom register --json` (defaults: principal poses + point-to-plane);
  * Open3D (0.19 and 0.20 measured): voxel down-sampling, FPFH + RANSAC global registration, then
    point-to-plane ICP on the full clouds (the pipeline of Open3D's tutorial,
    parameters scaled to the scan: voxel 0.5 % of the model's diagonal).
Errors against bun.conf's reference alignment (README there: p_world =
R(q)^T p + t with q = (x, y, z, w)): rotation in degrees, translation at the
scene's centroid in % of the model's bounding-box diagonal. Because the
reference is itself a registration result, the residual point-to-surface
distance (median distance from the moved scene points to their nearest model
point, over pairs closer than 1 mm) is reported for each method and for the
reference. Times are medians of --repeat wall-clock runs (whole command for
metrograph, including reading the ASCII PLYs; global + ICP for Open3D).
The scans are research-use only: they are read from ../shared, never copied.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from stanford_scans import conf_poses, scan_points  # noqa: E402


def read_pump_view(path):
    """A simulated pump-cover view: binary PLY, double x y z, int face_id,
    float range_noise (the last two are ground truth and are not used)."""
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    rec = np.dtype([("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("face_id", "<i4"), ("range_noise", "<f4")])
    arr = np.frombuffer(data, dtype=rec, offset=end)
    return np.stack([arr["x"], arr["y"], arr["z"]], 1)


def read_pump_truth(path):
    g = json.load(open(path))
    return {v["file"].rsplit(".", 1)[0]: np.array(v["transform"]["matrix_4x4"]) for v in g["views"]}


def errors(T, truth, scene, diag):
    D = T @ np.linalg.inv(truth)
    R = D[:3, :3]
    # atan2 of the skew part against the trace: accurate at small angles.
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    ang = np.degrees(np.arctan2(np.linalg.norm(w), np.trace(R) - 1))
    cen = np.append(scene.mean(0), 1.0)
    return ang, 100.0 * np.linalg.norm((T @ cen)[:3] - (truth @ cen)[:3]) / diag


def residual(T, scene, tree, unit):
    moved = scene @ T[:3, :3].T + T[:3, 3]
    d, _ = tree.query(moved)
    close = d[d < unit]
    return float(np.median(close)) if len(close) else float("nan"), len(close) / len(d)


def ours(binary, scene_path, model_path, extra=()):
    t0 = time.perf_counter()
    out = subprocess.run([binary, "geom", "register", "--scene", scene_path, "--model", model_path, "--json", *extra],
                         check=True, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    j = json.loads(out.stdout)
    return np.array(j["matrix"]), wall, j


def open3d_pipeline(scene, model, diag):
    """Open3D's global + fine pipeline (Open3D tutorial), scaled to the data."""
    import open3d as o3d
    voxel = 0.005 * diag
    src, dst = o3d.geometry.PointCloud(), o3d.geometry.PointCloud()
    src.points, dst.points = o3d.utility.Vector3dVector(scene), o3d.utility.Vector3dVector(model)
    t0 = time.perf_counter()
    feats = []
    for pc in (src, dst):
        down = pc.voxel_down_sample(voxel)
        down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
        f = o3d.pipelines.registration.compute_fpfh_feature(down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
        feats.append((down, f))
    reg = o3d.pipelines.registration
    glob = reg.registration_ransac_based_on_feature_matching(
        feats[0][0], feats[1][0], feats[0][1], feats[1][1], True, 1.5 * voxel,
        reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(1.5 * voxel)],
        reg.RANSACConvergenceCriteria(100000, 0.999))
    return open3d_icp(src, dst, voxel, glob.transformation), time.perf_counter() - t0


def open3d_icp(src, dst, voxel, start):
    """The pipeline's fine step: normals on the full clouds, then
    point-to-plane ICP from `start` with a `voxel` correspondence distance."""
    import open3d as o3d
    reg = o3d.pipelines.registration
    for pc in (src, dst):
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    fine = reg.registration_icp(src, dst, voxel, start, reg.TransformationEstimationPointToPlane(),
                                reg.ICPConvergenceCriteria(max_iteration=100))
    return np.array(fine.transformation)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--pairs", default="bun045:bun000,bun090:bun045,bun315:bun000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--conf", default="bun.conf", help="the reference alignment in --data (Stanford .conf), e.g. happyStandRight.conf")
    ap.add_argument("--ours-args", default="", help="extra options for `geom register`, e.g. --symmetric")
    ap.add_argument("--pump", action="store_true",
                    help="--data is the simulated pump cover (scan_view*.ply, ground_truth.json); "
                         "default pairs scan_view1:scan_view2,scan_view2:scan_view3,scan_view3:scan_view1; "
                         "residuals within 1 mm are in mm there")
    a = ap.parse_args()
    if a.pump:
        poses = read_pump_truth(f"{a.data}/ground_truth.json")
        if a.pairs == ap.get_default("pairs"):
            a.pairs = "scan_view1:scan_view2,scan_view2:scan_view3,scan_view3:scan_view1"
        reader, unit = read_pump_view, 1.0      # files in mm
    else:
        poses = {name.rsplit(".", 1)[0]: m for name, m in conf_poses(f"{a.data}/{a.conf}").items()}
        reader, unit = scan_points, 1e-3        # files in m
    print("| pair | method | rotation error (°) | translation error (% diag) | residual median (mm) | within 1 mm | time median (s) |")
    print("|---|---|---|---|---|---|---|")
    for pair in a.pairs.split(","):
        s, m = pair.split(":")
        sp, mp = f"{a.data}/{s}.ply", f"{a.data}/{m}.ply"
        scene, model = reader(sp), reader(mp)
        diag = float(np.linalg.norm(model.max(0) - model.min(0)))
        truth = np.linalg.inv(poses[m]) @ poses[s]
        tree = cKDTree(model)
        rows = []
        runs = [ours(a.bin, sp, mp, a.ours_args.split()) for _ in range(a.repeat)]
        T = runs[0][0]
        rows.append(("metrograph", T, float(np.median([r[1] for r in runs]))))
        o3 = [open3d_pipeline(scene, model, diag) for _ in range(a.repeat)]
        # RANSAC is random: report the median-error run, and the spread.
        errs = sorted((errors(T3, truth, scene, diag)[0], i) for i, (T3, _) in enumerate(o3))
        rows.append((f"Open3D FPFH+RANSAC+p2plane (median of {a.repeat}; worst {errs[-1][0]:.3f}°)", o3[errs[len(errs) // 2][1]][0],
                     float(np.median([t for _, t in o3]))))
        rows.append(("ground truth" if a.pump else f"reference ({a.conf})", truth, float("nan")))
        for name, T, wall in rows:
            ang, tr = errors(T, truth, scene, diag)
            res, share = residual(T, scene, tree, unit)
            print(f"| {s} → {m} | {name} | {ang:.4f} | {tr:.4f} | {res / unit:.4f} | {100 * share:.1f} % | {wall:.2f} |")
        print(f"<!-- {s}->{m}: metrograph ambiguity {runs[0][2].get('ambiguity')!r}, rmse {runs[0][2]['rmse']:.3e} -->")


if __name__ == "__main__":
    main()
