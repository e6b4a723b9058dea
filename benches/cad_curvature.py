#!/usr/bin/env python3
"""Curvature inside every B-rep face of the CAD ground-truth parts
(../shared/data/cad_groundtruth: pump_cover, block, turned; gmsh 20k/200k and
the OCCT 'cadexport' tessellation with its slivers), against each face's
nominal curvature, for each estimator of `metrograph geom curvature`.

Usage: python3 benches/cad_curvature.py --data ../shared/data/cad_groundtruth \
           --bin target/release/metrograph [--methods implicit-quadric,quadric,meyer,csm,zhao]
Needs numpy. Prints one Markdown table: per part, mesh, method and surface
type, the per-vertex RMS relative error (%) of (k1, k2) over the vertices
whose two-ring lies inside one face ("deep"), relative to the face's larger
|k|; for planes the mean |k| in 1/mm.
"""
import argparse, json, os, subprocess, tempfile
import numpy as np


def read_ply(path):
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    hdr = data[:end].decode("ascii").splitlines()
    elems, cur = [], None
    for line in hdr:
        w = line.split()
        if w[:1] == ["element"]:
            cur = [w[1], int(w[2]), []]
            elems.append(cur)
        elif w[:1] == ["property"]:
            cur[2].append(w[1:])
    types = {"double": "<f8", "float": "<f4", "int": "<i4", "uchar": "u1"}
    off, out = end, {}
    for name, n, props in elems:
        dt = []
        for p in props:
            if p[0] == "list":
                dt += [("n", types[p[1]]), (p[3], types[p[2]], (3,))]
            else:
                dt.append((p[1], types[p[0]]))
        arr = np.frombuffer(data, dtype=dt, count=n, offset=off)
        off += arr.nbytes
        out[name] = arr
    return out


def truth(face, p):
    t = face["type"]
    n = len(p)
    if t == "plane":
        k = np.zeros((n, 2))
    elif t == "cylinder":
        k = np.tile([1 / face["radius"], 0.0], (n, 1))
    elif t == "sphere":
        k = np.full((n, 2), 1 / face["radius"])
    elif t in ("cone", "torus"):
        a = np.array(face["axis_point" if t == "cone" else "center"]); d = np.array(face["axis_direction"])
        d = d / np.linalg.norm(d)
        q = p - a
        rho = np.linalg.norm(q - np.outer(q @ d, d), axis=1)
        if t == "cone":
            k = np.column_stack([np.cos(face["semi_angle_rad"]) / rho, np.zeros(n)])
        else:
            R, r = face["major_radius"], face["minor_radius"]
            cphi = (rho - R) / r
            k = np.column_stack([np.full(n, 1 / r), cphi / (R + r * cphi)])
    else:
        return None
    if not face.get("convex", True):
        k = -k
    return np.column_stack([k.max(1), k.min(1)])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--methods", default="implicit-quadric,quadric,meyer,csm,zhao")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="mg-cad-")
    print("| part | mesh | method | plane mean \\|k\\| (1/mm) | cylinder | cone | sphere | torus | seconds |")
    print("|---|---|---|---|---|---|---|---|---|")
    for part in ("pump_cover", "block", "turned"):
        faces = {f["id"]: f for f in json.load(open(os.path.join(args.data, part, part + ".faces.json")))["faces"]}
        for mesh in ("20k", "200k", "cadexport"):
            path = os.path.join(args.data, part, f"{part}_{mesh}.ply")
            ply = read_ply(path)
            p = np.column_stack([ply["vertex"]["x"], ply["vertex"]["y"], ply["vertex"]["z"]])
            tri = ply["face"]["vertex_indices"].astype(np.int64)
            fid = ply["face"]["face_id"]
            nv = len(p)
            # The face of each vertex: the one all its triangles belong to, else -2.
            lo = np.full(nv, np.iinfo(np.int32).max, dtype=np.int64)
            hi = np.full(nv, -1, dtype=np.int64)
            for k in range(3):
                np.minimum.at(lo, tri[:, k], fid)
                np.maximum.at(hi, tri[:, k], fid)
            vf = np.where((lo == hi) & (hi >= 0), hi, -2)
            deep = vf >= 0
            e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
            cross = vf[e[:, 0]] != vf[e[:, 1]]
            deep[e[cross, 0]] = False
            deep[e[cross, 1]] = False
            for method in args.methods.split(","):
                out = os.path.join(tmp, "out.ply")
                r = subprocess.run([args.bin, "--json", "geom", "curvature", path, "--method", method, "--out", out],
                                   capture_output=True, text=True, check=True)
                secs = json.loads(r.stdout)["seconds"]
                o = read_ply(out)["vertex"]
                assert len(o) == nv
                est = np.column_stack([o["k1"], o["k2"]]).astype(np.float64)
                acc = {}
                for face_id, face in faces.items():
                    sel = np.nonzero(deep & (vf == face_id))[0]
                    if len(sel) == 0:
                        continue
                    t = truth(face, p[sel])
                    if t is None:
                        continue
                    acc.setdefault(face["type"], []).append((est[sel], t))
                cells = []
                for typ in ("plane", "cylinder", "cone", "sphere", "torus"):
                    if typ not in acc:
                        cells.append("-")
                        continue
                    E = np.concatenate([a for a, _ in acc[typ]]); T = np.concatenate([b for _, b in acc[typ]])
                    ok = np.all(np.isfinite(E), axis=1)
                    E, T = E[ok], T[ok]
                    if typ == "plane":
                        cells.append(f"{np.abs(E).mean():.1e}")
                    else:
                        sc = np.abs(T).max(1)[:, None]
                        rms = np.sqrt(np.mean(((E - T) / sc) ** 2, axis=0))
                        cells.append(f"{100 * rms[0]:.2g} / {100 * rms[1]:.2g} ({len(E)})")
                print(f"| {part} | {mesh} | {method} | " + " | ".join(cells) + f" | {secs:.3f} |", flush=True)


if __name__ == "__main__":
    main()
