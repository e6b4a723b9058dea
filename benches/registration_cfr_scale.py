"""Diagnosis (issue 4): why CFR's pairing is displaced on the pump cover,
and what scale of its curvature term would not displace it.

CFR pairs each scene point with the model point of least geometric
distance d_g = lambda d_e + (1 - lambda) k d_c (thesis eq. 4-12 to 4-16),
among its KC nearest model points, and moves the scene by Horn's closed
form (point-to-point), here iterated from the TRUE pose of two simulated
views (ground truth: a diagnosis, not a method). Curvatures are the
principal curvatures of a height quadric over each point's 16 nearest
neighbours; rejections as built (model border, 3 x rmse reach). SCALE chooses d_c and k:

  thesis  d_c on principal radii capped at the model's size, k by eq. 4-16
          (as built);
  noise   d_c on principal curvatures, k = spacing / sigma_kappa, with
          sigma_kappa the median |kappa| of the larger-magnitude curvature
          over the model (what its flat faces' noise gives): a curvature
          difference at the noise level weighs as one point spacing.

    python3 benches/registration_cfr_scale.py A B [LAMBDA]
    python3 benches/registration_cfr_scale.py kappa

`kappa` prints, per view and per CAD face type (ground-truth labels), the
median magnitudes of the two curvatures and the 90th percentile of the
larger: how far the noise lets a radius be told from flat.

A, B: view indices 0..2 (scene, model). Prints the rotation (deg) and
translation at the scene centroid (mm) of the fixed point, the kept pairs'
rmse, and point-to-point's (LAMBDA 1) for comparison. Needs numpy, scipy.
"""
import json, os, sys
import numpy as np
from scipy.spatial import cKDTree

from pump_cover_views import DATA, ground_truth, rotation_angle_deg, view_in_part_frame
from registration_bias_segmented import tangent_planes

KC = int(os.environ.get('KC', '16'))
SCALE = os.environ.get('SCALE', 'thesis')


def curvatures(p):
    """(kappa_large, kappa_small) by magnitude per point, and the spacing."""
    d, nn = cKDTree(p).query(p, 17)
    nb = p[nn]
    x0 = nb - nb.mean(1)[:, None]
    _, v = np.linalg.eigh(np.einsum('nki,nkj->nij', x0, x0))
    n, t1, t2 = v[:, :, 0], v[:, :, 2], v[:, :, 1]
    l = nb - p[:, None]
    x, y, z = (np.einsum('nki,ni->nk', l, e) for e in (t1, t2, n))
    a = np.stack([x * x / 2, x * y, y * y / 2, x, y, np.ones_like(x)], 2)
    sol = np.linalg.solve(np.einsum('nki,nkj->nij', a, a) + 1e-12 * np.eye(6), np.einsum('nki,nk->ni', a, z)[..., None])[..., 0]
    h = np.stack([np.stack([sol[:, 0], sol[:, 1]], 1), np.stack([sol[:, 1], sol[:, 2]], 1)], 1)
    ev = np.linalg.eigvalsh(h)
    order = np.argsort(-np.abs(ev), 1)
    ev = np.take_along_axis(ev, order, 1)
    return ev[:, 0], ev[:, 1], np.median(d[:, 1])


def horn(s, m):
    cs, cm = s.mean(0), m.mean(0)
    u, _, vt = np.linalg.svd((s - cs).T @ (m - cm))
    d = np.diag([1, 1, np.sign(np.linalg.det(vt.T @ u.T))])
    r = vt.T @ d @ u.T
    return r, cm - r @ cs


def run(s, m, ks, km, lam, spacing, size):
    tree, _, border = tangent_planes(m)
    if SCALE == 'thesis':
        cap = size
        rad = lambda k: np.where(np.abs(k) > 1 / cap, 1 / np.where(k == 0, 1, k), cap)
        fs, fm = np.stack([rad(ks[0]), rad(ks[1])], 1), np.stack([rad(km[0]), rad(km[1])], 1)
        k = size / max(fs[:, 0].max() + fs[:, 1].max(), fm[:, 0].max() + fm[:, 1].max())
    else:
        fs, fm = np.stack(ks, 1), np.stack(km, 1)
        k = spacing / np.median(np.abs(km[0]))
    rot, t, c = np.eye(3), np.zeros(3), s.mean(0)
    prev = np.inf
    for it in range(100):
        p = s @ rot.T + t
        d, jj = tree.query(p, KC)
        dc = np.linalg.norm(fs[:, None, :] - fm[jj], axis=2)
        g = lam * d + (1 - lam) * k * dc
        pick = np.argmin(g, 1)
        j = jj[np.arange(len(p)), pick]
        e = d[np.arange(len(p)), pick]
        keep = ~border[j]
        keep &= e < max(3 * np.sqrt(np.mean(e[keep] ** 2)), 0.6)
        dr, dt = horn(p[keep], m[j[keep]])
        rot, t = dr @ rot, dr @ t + dt
        err = np.sqrt(np.mean(e[keep] ** 2))
        if abs(prev - err) < 1e-7:
            break
        prev = err
    return rotation_angle_deg(rot), np.linalg.norm(rot @ c + t - c), err, it + 1, k


def kappa_by_face_type():
    gt = ground_truth()
    faces = json.load(open(os.path.join(DATA, 'cad', 'pump_cover.faces.json')))
    kind = {f['id']: f['type'] for f in (faces['faces'] if isinstance(faces, dict) else faces)}
    for v in range(3):
        p, f, _, _ = view_in_part_frame(gt, v)
        large, small, _ = curvatures(p)
        types = np.array([kind.get(int(x), '?') for x in f])
        for t in sorted(set(types)):
            s = types == t
            print(f'view {v + 1} {t}: {s.sum()} points, median |kappa| {np.median(np.abs(large[s])):.4f} / {np.median(np.abs(small[s])):.4f} per mm, '
                  f'90th percentile of the larger {np.percentile(np.abs(large[s]), 90):.4f}')


def main():
    if sys.argv[1] == 'kappa':
        return kappa_by_face_type()
    a, b = int(sys.argv[1]), int(sys.argv[2])
    lam = float(sys.argv[3]) if len(sys.argv) > 3 else 0.8
    gt = ground_truth()
    s, m = view_in_part_frame(gt, a)[0], view_in_part_frame(gt, b)[0]
    ks, km = curvatures(s), curvatures(m)
    size = np.linalg.norm(m.max(0) - m.min(0))
    for l in (lam, 1.0):
        ang, tr, err, it, k = run(s, m, ks[:2], km[:2], l, km[2], size)
        print(f'views {a + 1} -> {b + 1} SCALE={SCALE} lambda {l}: {ang:.4f} deg, {tr:.4f} mm, rmse {err:.4f} mm, {it} iterations, k {k:.4g}')


if __name__ == '__main__':
    main()
