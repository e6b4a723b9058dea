"""Diagnosis (issue 4): the pump-cover fine step with the model view's surface
taken from metrograph's own segmentation, instead of k-NN tangent planes.

Segment the model view first (in its file frame):

    metrograph geom segment tests/data/multisensor/pump_cover/scan_view2.ply --json > /tmp/seg2.json

then iterate the point-to-plane step from the TRUE pose (ground truth, so a
diagnosis, not a method):

    python3 benches/registration_bias_segmented.py A B /tmp/segB.json [knn]

A, B: view indices 0..2 (scene, model). Each model point is assigned the
fitted region primitive (plane, cylinder, torus with at least MINP fit
points and fit rms at most MAXRMS mm) nearest to it, if within ASSIGN mm.
A scene point's residual is its signed distance to the nearest of the
primitives assigned to its KN nearest model points, else (and with `knn`
for all points) the k-NN tangent plane of its nearest model point, as
built. Rejections as built: model border (angular gap > 135 deg), 3 x rmse
reach (at least 0.6 mm). Prints the rotation (deg) and the translation at
the scene centroid (mm) of the fixed point. Needs numpy and scipy.
"""
import json, os, sys
import numpy as np
from scipy.spatial import cKDTree

from pump_cover_views import compose_small_motion, ground_truth, rotation_angle_deg, surface_distance, view_in_part_frame

MINP = int(os.environ.get('MINP', '30'))
MAXRMS = float(os.environ.get('MAXRMS', '0.02'))
ASSIGN = float(os.environ.get('ASSIGN', '0.05'))
KN = int(os.environ.get('KN', '8'))
K = 16


def primitives_by_region(path, m):
    """Fitted region primitives of a `geom segment --json` output whose fit
    is accepted (at least MINP fit points, rms at most MAXRMS mm), by region
    id in the file's order, moved by m into the part frame, as (kind,
    origin, axis, radii) for surface_distance."""
    r, t = m[:3, :3], m[:3, 3]
    out = {}
    for g in json.load(open(path))['regions']:
        if g['fit_points'] is None or g['fit_points'] < MINP or g['rms'] is None or g['rms'] > MAXRMS:
            continue
        p = g['parameters']
        if g['primitive'] == 'plane':
            out[g['id']] = ('plane', r @ p['point'] + t, r @ p['normal'], ())
        elif g['primitive'] == 'cylinder':
            out[g['id']] = ('cylinder', r @ p['axis_point'] + t, r @ p['axis_direction'], (p['radius'],))
        elif g['primitive'] == 'torus':
            out[g['id']] = ('torus', r @ p['center'] + t, r @ p['axis_direction'], (p['major_radius'], p['minor_radius']))
    return out


def primitives(path, m):
    """The same as a list."""
    return list(primitives_by_region(path, m).values())


def distance(pr, p):
    """Signed distance (n,) and unit gradient (n, 3) of points p to primitive pr."""
    return surface_distance(*pr, p)


def nearest_candidate_surface(p, cand, count, dist_of, r, n):
    """For each point of `p`, the surface k < `count` nearest to it among
    those its row of `cand` lists: where there is one, its signed distance
    and unit gradient overwrite `r` and `n`. Returns |distance| per point
    (inf where no candidate). `dist_of(k, q)` gives surface k's signed
    distance and gradient at the points `q`."""
    best = np.full(len(p), np.inf)
    for k in range(count):
        sel = np.where((cand == k).any(1))[0]
        if len(sel) == 0:
            continue
        dd, g = dist_of(k, p[sel])
        better = np.abs(dd) < best[sel]
        idx = sel[better]
        best[idx], r[idx], n[idx] = np.abs(dd[better]), dd[better], g[better]
    return best


def tangent_planes(m):
    """k-NN normals and the border flag (angular gap > 135 deg), as built."""
    tree = cKDTree(m)
    _, nn = tree.query(m, K + 1)
    nb = m[nn[:, 1:]]
    x = nb - nb.mean(1)[:, None, :]
    _, v = np.linalg.eigh(np.einsum('nki,nkj->nij', x, x))
    n = v[:, :, 0]
    t1 = np.cross(n, [0.3, 0.5, 0.8])
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    t2 = np.cross(n, t1)
    off = nb - m[:, None, :]
    ang = np.sort(np.arctan2(np.einsum('nki,ni->nk', off, t2), np.einsum('nki,ni->nk', off, t1)), 1)
    gap = np.maximum(np.diff(ang, axis=1).max(1), ang[:, 0] + 2 * np.pi - ang[:, -1])
    return tree, n, gap > 0.75 * np.pi


def main():
    a, b, seg = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    knn_only = 'knn' in sys.argv[4:]
    gt = ground_truth()
    s, _, _, _ = view_in_part_frame(gt, a)
    m, _, mm, _ = view_in_part_frame(gt, b)
    prims = primitives(seg, mm)
    d = np.stack([np.abs(distance(pr, m)[0]) for pr in prims], 1)
    label = np.where(d.min(1) < ASSIGN, d.argmin(1), -1)
    tree, normals, border = tangent_planes(m)
    rot, t, c = np.eye(3), np.zeros(3), s.mean(0)
    for it in range(60):
        p = s @ rot.T + t
        dist, j = tree.query(p)
        keep = ~border[j]
        n = normals[j].copy()
        r = np.einsum('ni,ni->n', p - m[j], n)
        if not knn_only:
            _, jk = tree.query(p, KN)
            nearest_candidate_surface(p, label[jk], len(prims), lambda k, q: distance(prims[k], q), r, n)
        keep &= dist < max(3 * np.sqrt(np.mean(dist[keep] ** 2)), 0.6)
        jac = np.hstack([np.cross(p - c, n), n])[keep]
        x = np.linalg.solve(jac.T @ jac, -jac.T @ r[keep])
        rot, t = compose_small_motion(x, c, rot, t)
        if np.linalg.norm(x) < 1e-10:
            break
    angle = rotation_angle_deg(rot)
    mode = 'k-NN planes' if knn_only else f'{len(prims)} primitives, {np.mean(label >= 0):.3f} of model points assigned'
    print(f'views {a + 1} -> {b + 1} ({mode}): {angle:.4f} deg, {np.linalg.norm(c @ rot.T + t - c):.4f} mm at the scene centroid, {it + 1} iterations, {keep.sum()} pairs')


if __name__ == '__main__':
    main()
