#!/usr/bin/env python3
"""The harder curvature set: irregular and sliver-laden tessellations of the
analytic shapes of ../shared/bench/peers (sphere r=10, open cylinder r=10,
saddle z=(x²-y²)/(2R) with R=10, plane), written in that harness's format
(PLY + .truth.f64 + .interior.u8 + .bdist.f64 + manifest.json) so that its
curvature.py runs the peers on them and benches/peers/compare_curvature.py
runs metrograph on the very same files.

Usage: python make_hard_meshes.py --harness ../shared/bench/peers [--out /tmp/mg-hard]

Vertices lie exactly on the surface (up to rounding); only the connectivity
and the sampling are hard:
  *_delaunay_*  uniform random sampling, Delaunay triangulation (on the sphere
                the convex hull; on the cylinder a periodic Delaunay in the
                unrolled (arc, z) plane), so valences 3..12 and slivers;
  sphere_jitter icosphere vertices moved along the surface by up to 0.4 edge;
  sphere_uv     latitude-longitude grid: needle triangles and 400-valent poles;
  *_sliver_*    anisotropic grids (aspect ~7:1) with randomly spaced rows, the
                shape CAD exporters produce on cylinders.
"""
import argparse, json, os, sys, time
import numpy as np

R = 10.0


def orient_outward(v, f, centre=np.zeros(3)):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    c = v[f].mean(1) - centre
    bad = np.einsum("ij,ij->i", n, c) < 0
    f = f.copy()
    f[bad] = f[bad][:, [0, 2, 1]]
    return f


def drop_long(uv, f, n, area):
    """Drops the hull's needle triangles along straight domain borders (edges
    over 6 x the mean spacing), which also join the two sides of the seam."""
    lim = 6.0 * np.sqrt(area / n)
    e = np.max([np.linalg.norm(uv[f[:, i]] - uv[f[:, (i + 1) % 3]], axis=1) for i in range(3)], axis=0)
    return f[e < lim]


def ccw(uv, f):
    a, b, c = uv[f[:, 0]], uv[f[:, 1]], uv[f[:, 2]]
    cr = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    f = f.copy()
    f[cr < 0] = f[cr < 0][:, [0, 2, 1]]
    return f[np.abs(cr) > 0]


def sphere_delaunay(n, rng):
    from scipy.spatial import ConvexHull
    p = rng.normal(size=(n, 3))
    p = R * p / np.linalg.norm(p, axis=1, keepdims=True)
    return p, orient_outward(p, ConvexHull(p).simplices.astype(np.int64))


def sphere_jitter(mm, freq, rng):
    v, f = mm.geodesic_sphere(freq, R)
    e = np.linalg.norm(v[f[:, 0]] - v[f[:, 1]], axis=1).mean()
    d = rng.uniform(-1, 1, size=v.shape)
    d -= np.einsum("ij,ij->i", d, v)[:, None] * v / (R * R)   # tangential
    d *= 0.4 * e / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12) * rng.uniform(0, 1, (len(v), 1))
    v = v + d
    return R * v / np.linalg.norm(v, axis=1, keepdims=True), f


def sphere_uv(nth, nph):
    th = np.arange(nth) * 2 * np.pi / nth
    ph = np.arange(1, nph) * np.pi / nph
    P, T = np.meshgrid(ph, th, indexing="ij")
    v = np.stack([R * np.sin(P) * np.cos(T), R * np.sin(P) * np.sin(T), R * np.cos(P)], -1).reshape(-1, 3)
    v = np.vstack([[0, 0, R], v, [0, 0, -R]])
    idx = lambda r, i: 1 + r * nth + (i % nth)
    f = []
    for i in range(nth):
        f.append([0, idx(0, i), idx(0, i + 1)])
        f.append([len(v) - 1, idx(nph - 2, i + 1), idx(nph - 2, i)])
    for r in range(nph - 2):
        for i in range(nth):
            a, b, c, d = idx(r, i), idx(r, i + 1), idx(r + 1, i), idx(r + 1, i + 1)
            f += [[a, c, b], [b, c, d]]
    return v, orient_outward(v, np.array(f, dtype=np.int64))


def cylinder_delaunay(n, rng, height=40.0):
    from scipy.spatial import Delaunay
    circ = 2 * np.pi * R
    u = rng.uniform(0, circ, n)
    z = rng.uniform(-height / 2, height / 2, n)
    m = 0.05 * circ
    lo, hi = u < m, u > circ - m
    uu = np.concatenate([u, u[lo] + circ, u[hi] - circ])
    zz = np.concatenate([z, z[lo], z[hi]])
    orig = np.concatenate([np.arange(n), np.nonzero(lo)[0], np.nonzero(hi)[0]])
    uv = np.stack([uu, zz], 1)
    f = Delaunay(uv).simplices.astype(np.int64)
    f = drop_long(uv, ccw(uv, f), n, circ * height)
    cu = uv[f, 0].mean(1)
    f = orig[f[(cu >= 0) & (cu < circ)]]
    th = u / R
    return np.stack([R * np.cos(th), R * np.sin(th), z], 1), f


def cylinder_sliver(rng, nth=1000, nz=100, height=40.0):
    zs = np.sort(np.concatenate([[-height / 2, height / 2], rng.uniform(-height / 2, height / 2, nz - 2)]))
    v, f = [], []
    for r, z in enumerate(zs):
        off = rng.uniform(0, 1)
        th = (np.arange(nth) + off) * 2 * np.pi / nth
        v.append(np.stack([R * np.cos(th), R * np.sin(th), np.full(nth, z)], 1))
    v = np.concatenate(v)
    # stitch consecutive rings by walking both in angle order (a zipper), which
    # gives the long thin triangles of a CAD export
    for r in range(nz - 1):
        a0, b0 = r * nth, (r + 1) * nth
        ta = np.arctan2(v[a0:a0 + nth, 1], v[a0:a0 + nth, 0]) % (2 * np.pi)
        tb = np.arctan2(v[b0:b0 + nth, 1], v[b0:b0 + nth, 0]) % (2 * np.pi)
        i = j = 0
        # start both at their smallest angle
        ia, ib = int(np.argmin(ta)), int(np.argmin(tb))
        while i < nth or j < nth:
            pa, pb = a0 + (ia + i) % nth, b0 + (ib + j) % nth
            na, nb = a0 + (ia + i + 1) % nth, b0 + (ib + j + 1) % nth
            ang_a = ta[(ia + i + 1) % nth] + (2 * np.pi if (ia + i + 1) >= nth else 0)
            ang_b = tb[(ib + j + 1) % nth] + (2 * np.pi if (ib + j + 1) >= nth else 0)
            if j >= nth or (i < nth and ang_a <= ang_b):
                f.append([pa, na, pb]); i += 1
            else:
                f.append([pa, nb, pb]); j += 1
    f = np.array(f, dtype=np.int64)
    return v, orient_outward(v, f, centre=None) if False else _orient_cyl(v, f)


def _orient_cyl(v, f):
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    c = v[f].mean(1).copy()
    c[:, 2] = 0
    bad = np.einsum("ij,ij->i", n, c) < 0
    f = f.copy()
    f[bad] = f[bad][:, [0, 2, 1]]
    return f


def patch_delaunay(n, rng, half=10.0):
    from scipy.spatial import Delaunay
    xy = rng.uniform(-half, half, (n, 2))
    xy[0] = 0.0   # a vertex at the origin, where k = ±0.1
    f = drop_long(xy, ccw(xy, Delaunay(xy).simplices.astype(np.int64)), n, (2 * half) ** 2)
    return xy, f


def patch_sliver(rng, nx=900, ny=112, half=10.0):
    ys = np.sort(np.concatenate([[-half, 0.0, half], rng.uniform(-half, half, ny - 3)]))
    xs = np.linspace(-half, half, nx)
    X, Y = np.meshgrid(xs, ys)
    xy = np.stack([X.ravel(), Y.ravel()], 1)
    f = []
    for r in range(ny - 1):
        for i in range(nx - 1):
            a, b, c, d = r * nx + i, r * nx + i + 1, (r + 1) * nx + i, (r + 1) * nx + i + 1
            if rng.uniform() < 0.5:
                f += [[a, b, d], [a, d, c]]
            else:
                f += [[a, b, c], [b, d, c]]
    return xy, ccw(xy, np.array(f, dtype=np.int64))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--harness", required=True, help="path of ../shared/bench/peers")
    ap.add_argument("--out", default="/tmp/mg-hard")
    ap.add_argument("--seed", type=int, default=11)
    args = ap.parse_args()
    sys.path.insert(0, args.harness)
    sys.dont_write_bytecode = True
    import make_meshes as mm
    out = os.path.join(args.out, "meshes")
    os.makedirs(out, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    specs = []
    v, f = sphere_delaunay(100_000, rng); specs.append(("sphere_delaunay_100k", "sphere", v, f, mm.truth_sphere(v, R), True))
    v, f = sphere_jitter(mm, 100, rng); specs.append(("sphere_jitter_100k", "sphere", v, f, mm.truth_sphere(v, R), True))
    v, f = sphere_uv(400, 250); specs.append(("sphere_uv_100k", "sphere", v, f, mm.truth_sphere(v, R), True))
    v, f = cylinder_delaunay(100_000, rng); specs.append(("cylinder_delaunay_100k", "cylinder", v, f, mm.truth_cylinder(v, R), False))
    v, f = cylinder_sliver(rng); specs.append(("cylinder_sliver_100k", "cylinder", v, f, mm.truth_cylinder(v, R), False))
    xy, f = patch_delaunay(100_000, rng)
    v = np.column_stack([xy, (xy[:, 0] ** 2 - xy[:, 1] ** 2) / (2 * R)])
    specs.append(("saddle_delaunay_100k", "saddle", v, f, mm.truth_saddle(v, R), False))
    xy, f = patch_sliver(rng)
    v = np.column_stack([xy, (xy[:, 0] ** 2 - xy[:, 1] ** 2) / (2 * R)])
    specs.append(("saddle_sliver_100k", "saddle", v, f, mm.truth_saddle(v, R), False))
    xy, f = patch_delaunay(100_000, rng)
    v = np.column_stack([xy, np.zeros(len(xy))])
    specs.append(("plane_delaunay_100k", "plane", v, f, mm.truth_plane(v), False))
    manifest = []
    for name, shape, v, f, truth, closed in specs:
        v = np.ascontiguousarray(v, dtype=np.float64)
        mean_e, min_e, max_e, interior, dist_b, nb = mm.check_and_mask(v, f, not closed)
        base = os.path.join(out, name)
        mm.write_ply(base + ".ply", v, f)
        np.ascontiguousarray(truth, dtype="<f8").tofile(base + ".truth.f64")
        interior.astype(np.uint8).tofile(base + ".interior.u8")
        np.where(np.isfinite(dist_b), dist_b, -1.0).astype("<f8").tofile(base + ".bdist.f64")
        # triangle quality: the largest angle, to say how sliver-laden a mesh is
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        def ang(p, q, r):
            u, w = q - p, r - p
            return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", u, w) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1)), -1, 1)))
        amax = np.maximum(np.maximum(ang(a, b, c), ang(b, c, a)), ang(c, a, b))
        manifest.append(dict(name=name, shape=shape, params=dict(radius=R), n_vertices=len(v), n_faces=len(f),
                             n_boundary_vertices=int(nb), n_interior=int(interior.sum()), mean_edge=mean_e,
                             min_edge=min_e, max_edge=max_e, max_angle_p99=float(np.percentile(amax, 99)),
                             frac_faces_angle_over_120=float(np.mean(amax > 120)), files=[name + ".ply"]))
        print(json.dumps(manifest[-1]), flush=True)
    with open(os.path.join(out, "manifest.json"), "w") as fh:
        json.dump(dict(meshes=manifest), fh, indent=1)


if __name__ == "__main__":
    main()
