"""Diagnosis (issue 4): the pump-cover fine step with each model point given
the primitive of its own segmented region (bounded to the region), instead
of the nearest primitive of any region (benches/registration_bias_segmented.py).

Segment the model view first, keeping the labelled mesh:

    metrograph geom segment tests/data/multisensor/pump_cover/scan_view2.ply \
        --out /tmp/seg2.ply --json > /tmp/seg2.json

then iterate the point-to-plane step from the TRUE pose (ground truth: a
diagnosis, not a method):

    python3 benches/registration_bias_regions.py A B /tmp/segB.ply /tmp/segB.json [nearest] [oracle]

A, B: view indices 0..2 (scene, model). A model point is labelled with its
region when all its mesh faces lie in that region, the region's fit is
accepted (at least MINP fit points, rms at most MAXRMS mm) and the point is
within ASSIGN mm of the fitted primitive; other points carry no surface. A
scene point takes, among the labels of its KN nearest model points (only the
nearest with `nearest`), the primitive it is closest to; with none it is
dropped. `oracle` replaces each region's fitted primitive by the exact CAD
face most of its points lie on (ground-truth labels), to separate the
pairing's error from the fit's. Rejections: the model border and the 3 x
rmse reach as built, and with RCUT=c also residuals above c x their rms.
Prints the rotation (deg) and the translation at the scene centroid (mm) of
the fixed point, and the purity of the regions (share of each region's
labelled points on its majority CAD face) below 0.99. Needs numpy and scipy.
"""
import json, os, sys
import numpy as np
from scipy.spatial import cKDTree

from pump_cover_views import DATA, compose_small_motion, ground_truth, rotation_angle_deg, surface_distance, view_in_part_frame
from registration_bias_segmented import nearest_candidate_surface, primitives_by_region, tangent_planes
from registration_noise_bound import surface

ASSIGN = float(os.environ.get('ASSIGN', '0.05'))
KN = int(os.environ.get('KN', '8'))
RCUT = float(os.environ.get('RCUT', '0'))


def read_labelled_mesh(path):
    """Vertices (n, 3) and faces (m, 3) of a `geom segment --out` PLY, and
    each face's region (m,)."""
    b = open(path, 'rb').read()
    i = b.index(b'end_header\n') + len(b'end_header\n')
    head = b[:i].decode().split('\n')
    count = lambda e: int([l for l in head if l.startswith(f'element {e}')][0].split()[2])
    nv, nf = count('vertex'), count('face')
    vd = np.dtype([('x', '<f8'), ('y', '<f8'), ('z', '<f8'), ('t', '<i4')])
    fd = np.dtype([('n', 'u1'), ('a', '<i4'), ('b', '<i4'), ('c', '<i4'), ('r', '<i4'), ('t', '<i4')])
    v = np.frombuffer(b[i:i + nv * vd.itemsize], dtype=vd)
    f = np.frombuffer(b[i + nv * vd.itemsize:i + nv * vd.itemsize + nf * fd.itemsize], dtype=fd)
    return np.stack([v['x'], v['y'], v['z']], 1), np.stack([f['a'], f['b'], f['c']], 1), f['r'].copy()


def main():
    a, b, mesh_path, json_path = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
    nearest, oracle = 'nearest' in sys.argv[5:], 'oracle' in sys.argv[5:]
    gt = ground_truth()
    s, _, _, _ = view_in_part_frame(gt, a)
    m, faces_true, mm, _ = view_in_part_frame(gt, b)
    vpos, tri, region = read_labelled_mesh(mesh_path)
    fits = primitives_by_region(json_path, mm)
    ids = sorted(fits)
    slot = {rid: k for k, rid in enumerate(ids)}
    # A vertex is in a region when all its faces are; -1 on a region border.
    vreg = np.full(len(vpos), -2)
    for c in range(3):
        for v, rid in zip(tri[:, c], region):
            vreg[v] = rid if vreg[v] in (-2, rid) else -1
    vlabel = np.array([slot.get(int(x), -1) if x >= 0 else -1 for x in vreg])
    # The mesh may drop scan points, so match its vertices by position.
    dv, jv = cKDTree(vpos @ mm[:3, :3].T + mm[:3, 3]).query(m)
    label = np.where(dv < 1e-6, vlabel[jv], -1)
    surfaces = [fits[rid] for rid in ids]
    dist_to = lambda k, p: surface_distance(*surfaces[k], p)
    if oracle:
        cad = {f['id']: f for f in json.load(open(os.path.join(DATA, 'cad', 'pump_cover.faces.json')))['faces']}
        majority = []
        for k in range(len(ids)):
            on = faces_true[label == k]
            face = int(np.bincount(on).argmax()) if len(on) else -1
            majority.append(cad.get(face))
        dist_to = lambda k, p: surface(majority[k], p)
    for k in range(len(ids)):
        sel = np.where(label == k)[0]
        if ASSIGN > 0 and len(sel):
            label[sel[np.abs(dist_to(k, m[sel])[0]) > ASSIGN]] = -1
    for k in range(len(ids)):
        on = faces_true[label == k]
        if len(on):
            purity = np.mean(on == np.bincount(on).argmax())
            if purity < 0.99:
                print(f'  region {ids[k]} ({surfaces[k][0]}, {len(on)} points): purity {purity:.3f}')
    tree, normals, border = tangent_planes(m)
    rot, t, c = np.eye(3), np.zeros(3), s.mean(0)
    for it in range(60):
        p = s @ rot.T + t
        dist, j = tree.query(p)
        _, jk = tree.query(p, KN)
        cand = label[jk][:, :1] if nearest else label[jk]
        r, n = np.zeros(len(p)), normals[j].copy()
        best = nearest_candidate_surface(p, cand, len(ids), dist_to, r, n)
        keep = ~border[j] & np.isfinite(best)
        keep &= dist < max(3 * np.sqrt(np.mean(dist[keep] ** 2)), 0.6)
        if RCUT > 0:
            keep &= np.abs(r) < RCUT * np.sqrt(np.mean(r[keep] ** 2))
        jac = np.hstack([np.cross(p - c, n), n])[keep]
        x = np.linalg.lstsq(jac, -r[keep], rcond=None)[0]
        rot, t = compose_small_motion(x, c, rot, t)
        if np.linalg.norm(x) < 1e-10:
            break
    angle = rotation_angle_deg(rot)
    mode = ('oracle surfaces' if oracle else 'fitted surfaces') + (', nearest label' if nearest else f', {KN} nearest labels')
    print(f'views {a + 1} -> {b + 1} ({mode}; {len(ids)} regions, {np.mean(label >= 0):.3f} of model points labelled): '
          f'{angle:.4f} deg, {np.linalg.norm(c @ rot.T + t - c):.4f} mm at the scene centroid, {it + 1} iterations, {keep.sum()} pairs')


if __name__ == '__main__':
    main()
