"""Touch-probe points on faces a laser view of the pump cover saw.

Writes `pump_cover/probe_seen_by_viewK.ply`: a probe plan on the faces of
`PLANS[K]` (faces.json ids), each contact where view K has scan points
around it, in the CMM frame of `probe.ply` (so `ground_truth.json`'s probe
transform maps it to the part frame). For the sensor-to-sensor
registration of issue 4: the shared probe.ply measures what the scans
barely see (11 of its 208 points lie within 0.5 mm of any scan point).

How a contact is made, per planned face:
- candidates: view K's points of that face (their ground-truth face_id is
  read here, to build the fixture only), in the part frame, moved by
  Gaussian N(0, 0.5 mm) per axis and projected onto the face's nominal
  surface (faces.json: plane, cylinder, torus);
- kept if a scan point lies within 0.3 mm, no scan point of another face
  within 1.5 mm (0.8 mm on a fillet: a plan keeps its contacts off edges),
  and the scan points within 1.5 mm surround it (no angular gap over 90°:
  not in a shadow of the scan);
- spread by farthest-point sampling from a random first one;
- Gaussian noise sigma 0.001 mm along the nominal normal (probe.ply's).

Plans: view 1 sees the plate's side wall x = +60 and the boss walls, so
its plan fixes every motion; view 2 the boss walls; view 3 only planes
normal to z and the boss's coaxial fillet, whose spin about the boss
axis nothing in its plan fixes; `1tops` only view 1's three tops
(parallel planes: the spin and both slides free; committed as seed 3,
the plan that had no note).

usage: python3 make_probe_on_seen_faces.py PLAN [seed [OUT.ply]]   (numpy, scipy; seed 1 as
committed but for 1tops; OUT defaults to pump_cover/probe_seen_by_viewPLAN.ply)
"""
import json
import os
import sys

import numpy as np
from scipy.spatial import cKDTree

HERE = os.path.dirname(os.path.abspath(__file__))
D = os.path.join(HERE, 'pump_cover')
FACES = os.path.join(HERE, '..', 'cad', 'pump_cover.faces.json')
PLANS = {
    '1': {0: 40, 23: 16, 24: 8, 19: 24, 20: 12, 16: 16, 21: 12},
    '2': {0: 40, 23: 16, 24: 8, 19: 24, 20: 16, 21: 12},
    '3': {0: 40, 23: 16, 24: 8, 10: 24},
    # Only the three tops, parallel planes: the spin and both slides free.
    '1tops': {0: 60, 23: 20, 24: 10},
}


def read_binary_ply(path):
    """The vertex element of a binary little-endian PLY as a structured array."""
    raw = open(path, 'rb').read()
    end = raw.index(b'end_header\n') + len(b'end_header\n')
    lines = raw[:end].decode('ascii', 'replace').split('\n')
    count, props, in_vertex = 0, [], False
    types = {'double': '<f8', 'float': '<f4', 'int': '<i4', 'uchar': 'u1'}
    for line in lines:
        w = line.split()
        if w[:1] == ['element']:
            in_vertex = w[1] == 'vertex'
            if in_vertex:
                count = int(w[2])
        elif w[:1] == ['property'] and in_vertex:
            props.append((w[2], types[w[1]]))
    dt = np.dtype(props)
    return np.frombuffer(raw[end:end + count * dt.itemsize], dtype=dt)


def project(f, p):
    """Feet of points `p` on face `f`'s nominal surface, and the outward normals there."""
    if f['type'] == 'plane':
        n = np.array(f['normal'])
        return p - np.outer((p - f['point']) @ n, n), np.tile(n, (len(p), 1))
    if f['type'] == 'torus':
        c = np.array(f['center']); d = np.array(f['axis_direction']); d /= np.linalg.norm(d)
        v = p - c; radial = v - np.outer(v @ d, d); u = radial / np.linalg.norm(radial, axis=1)[:, None]
        ring = c + f['major_radius'] * u; w = p - ring; w /= np.linalg.norm(w, axis=1)[:, None]
        # A concave fillet's outward normal points to the tube's centre line.
        return ring + f['minor_radius'] * w, (w if f['convex'] else -w)
    c = np.array(f['axis_point']); d = np.array(f['axis_direction']); d /= np.linalg.norm(d)
    v = p - c; along = v @ d; radial = v - np.outer(along, d)
    u = radial / np.linalg.norm(radial, axis=1)[:, None]
    return c + np.outer(along, d) + f['radius'] * u, (u if f['convex'] else -u)


def main():
    view = sys.argv[1]
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    plan = PLANS[view]
    faces = json.load(open(FACES))['faces']
    gt = json.load(open(os.path.join(D, 'ground_truth.json')))
    mv = np.array([v for v in gt['views'] if v['file'] == f'scan_view{view[0]}.ply'][0]['transform']['matrix_4x4'])
    mp = np.array(gt['probe']['transform']['matrix_4x4'])
    rng = np.random.default_rng(seed)
    scan = read_binary_ply(os.path.join(D, f'scan_view{view[0]}.ply'))
    q = np.stack([scan['x'], scan['y'], scan['z']], 1).astype(float) @ mv[:3, :3].T + mv[:3, 3]
    fid = scan['face_id']
    tree = cKDTree(q)
    pts, nrm, ids = [], [], []
    for face, k in plan.items():
        c, n = project(faces[face], q[fid == face] + rng.normal(0, 0.5, (int((fid == face).sum()), 3)))
        keep = tree.query(c)[0] < 0.3
        keep &= cKDTree(q[fid != face]).query(c)[0] > (0.8 if faces[face]['type'] == 'torus' else 1.5)
        c, n = c[keep], n[keep]
        inside = np.zeros(len(c), bool)
        for j in range(len(c)):
            near = tree.query_ball_point(c[j], 1.5)
            if len(near) < 8:
                continue
            u = np.cross(n[j], [0.3, 0.5, 0.8]); u /= np.linalg.norm(u); w = np.cross(n[j], u)
            dd = q[near] - c[j]
            ang = np.sort(np.arctan2(dd @ w, dd @ u))
            inside[j] = np.diff(np.concatenate([ang, [ang[0] + 2 * np.pi]])).max() < np.pi / 2
        c, n = c[inside], n[inside]
        if len(c) < k:
            sys.exit(f'face {face}: only {len(c)} contacts possible, {k} planned')
        sel = [int(rng.integers(len(c)))]
        dist = np.linalg.norm(c - c[sel[0]], axis=1)
        for _ in range(k - 1):
            j = int(dist.argmax()); sel.append(j)
            dist = np.minimum(dist, np.linalg.norm(c - c[j], axis=1))
        c, n = c[sel], n[sel]
        pts.append(c + n * rng.normal(0, 0.001, (k, 1))); nrm.append(n); ids += [face] * k
    p, n = np.vstack(pts), np.vstack(nrm)
    r, t = mp[:3, :3], mp[:3, 3]
    pf, nf = (p - t) @ r, n @ r  # part -> CMM frame: p_file = R^T (p_part - t)
    out = sys.argv[3] if len(sys.argv) > 3 else os.path.join(D, f'probe_seen_by_view{view}.ply')
    with open(out, 'w') as o:
        o.write('ply\nformat ascii 1.0\n')
        o.write(f'comment simulated touch-probe points on faces {sorted(plan)} of pump_cover.faces.json where laser view {view[0]} saw them (plan {view}, seed {seed}); units mm\n')
        o.write("comment coordinates in probe.ply's CMM frame: p_part = R p_file + t, probe transform of ground_truth.json\n")
        o.write('comment noise: gaussian along the nominal normal, sigma 0.001 mm; nx ny nz = nominal outward normal; face_id = evaluation only\n')
        o.write(f'element vertex {len(pf)}\n' + ''.join(f'property double {a}\n' for a in ('x', 'y', 'z', 'nx', 'ny', 'nz')) + 'property int face_id\nend_header\n')
        for a, b, f in zip(pf, nf, ids):
            o.write(f'{a[0]:.6f} {a[1]:.6f} {a[2]:.6f} {b[0]:.6f} {b[1]:.6f} {b[2]:.6f} {f}\n')
    print(f'{len(pf)} points -> {out}')


if __name__ == '__main__':
    main()
