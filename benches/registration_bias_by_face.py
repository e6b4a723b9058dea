"""Where the pump-cover translation bias comes from, face by face (issue 4;
docs/registration.md, *The translation bias*).

A numpy re-implementation of the point-to-plane fine step (nearest model
point, k-NN tangent plane, border pairs and pairs beyond 3 rmse dropped, as
`benches/registration_bias_modes.py`), run from the TRUE pose of two
simulated views. It reads the ground truth (face labels, range noise): a
diagnosis, not a registration method. Needs numpy and scipy.

    python3 benches/registration_bias_by_face.py A B [OPTIONS]

A, B: view indices 0..2 (scene, model). OPTIONS:
  oracle  pairs only between points of the same CAD face, and each model
          normal fitted to its 16 nearest points of the same face (labels
          from the ground truth; faces with fewer points keep the k-NN fit)
  quad    the residual to the quadric z = a x² + b xy + c y² fitted over
          the same neighbourhood in the point's tangent frame, instead of
          to the tangent plane
  clean   the recorded range noise removed from both views first

Prints the fixed point (rotation in degrees, translation at the scene's
centroid in mm) and, at the true pose, the one-step correction split by
the scene point's CAD face: the faces whose pairs move the translation
most, with their pair count and mean residual (mm).
"""
import os, sys
import numpy as np
from scipy.spatial import cKDTree

from pump_cover_views import compose_small_motion, ground_truth, rotation_angle_deg, view_in_part_frame

K = 16


def view(gt, k, clean):
    q, faces, _, sensor, noise = view_in_part_frame(gt, k, with_noise=True)
    if clean:
        q = q - noise[:, None] * np.array(sensor['laser_direction_part_frame'])
    return q, faces


def plane_fit(nb):
    """Normal (n, 3) of each neighbourhood nb (n, k, 3): the smallest
    principal axis."""
    x = nb - nb.mean(1)[:, None, :]
    _, v = np.linalg.eigh(np.einsum('nki,nkj->nij', x, x))
    return v[:, :, 0]


def tangent_frame(n):
    t1 = np.cross(n, [0.3, 0.5, 0.8])
    t1 /= np.linalg.norm(t1, axis=1)[:, None]
    return t1, np.cross(n, t1)


def model_surface(pts, faces, oracle, quad):
    """Tree, normals, border flags and quadric coefficients (or None) of the
    model points."""
    tree = cKDTree(pts)
    _, nn = tree.query(pts, K + 1)
    normal = plane_fit(pts[nn])
    if oracle:
        for f in np.unique(faces):
            idx = np.where(faces == f)[0]
            if len(idx) < K + 1:
                continue
            _, nf = cKDTree(pts[idx]).query(pts[idx], K + 1)
            nn[idx] = idx[nf]
            normal[idx] = plane_fit(pts[idx][nf])
    t1, t2 = tangent_frame(normal)
    off = pts[nn[:, 1:]] - pts[:, None, :]
    x, y = np.einsum('nki,ni->nk', off, t1), np.einsum('nki,ni->nk', off, t2)
    ang = np.sort(np.arctan2(y, x), 1)
    gap = np.maximum(np.diff(ang, axis=1).max(1), ang[:, 0] + 2 * np.pi - ang[:, -1])
    border = gap > 0.75 * np.pi
    coef = None
    if quad:
        z = np.einsum('nki,ni->nk', off, normal)
        a = np.stack([x * x, x * y, y * y], 2)
        coef = np.linalg.solve(np.einsum('nki,nkj->nij', a, a) + 1e-12 * np.eye(3), np.einsum('nki,nk->ni', a, z)[..., None])[..., 0]
    return tree, normal, border, (t1, t2, coef)


def pairs(p, sf, m, mf, tree, normal, border, frame, oracle):
    """Kept pairs' rows J (n, 6) about the scene centroid c, residuals r (n,)
    and the scene points' faces."""
    dist, j = tree.query(p)
    keep = ~border[j]
    keep &= dist < max(3 * np.sqrt(np.mean(dist[keep] ** 2)), 0.6)
    if oracle:
        keep &= sf == mf[j]
    n = normal[j]
    d = p - m[j]
    r = np.einsum('ni,ni->n', d, n)
    t1, t2, coef = frame
    if coef is not None:
        x, y, c = np.einsum('ni,ni->n', d, t1[j]), np.einsum('ni,ni->n', d, t2[j]), coef[j]
        g = np.stack([2 * c[:, 0] * x + c[:, 1] * y, c[:, 1] * x + 2 * c[:, 2] * y], 1)
        gn = np.sqrt(1 + (g * g).sum(1))
        r = (r - (c[:, 0] * x * x + c[:, 1] * x * y + c[:, 2] * y * y)) / gn
        n = (n - g[:, :1] * t1[j] - g[:, 1:] * t2[j]) / gn[:, None]
    return keep, n, r


def main():
    a, b = int(sys.argv[1]), int(sys.argv[2])
    oracle, quad, clean = ('oracle' in sys.argv), ('quad' in sys.argv), ('clean' in sys.argv)
    gt = ground_truth()
    (s, sf), (m, mf) = view(gt, a, clean), view(gt, b, clean)
    tree, normal, border, frame = model_surface(m, mf, oracle, quad)
    c = s.mean(0)
    # The one-step correction at the true pose, split by the scene's faces.
    keep, n, r = pairs(s, sf, m, mf, tree, normal, border, frame, oracle)
    jac = np.hstack([np.cross(s - c, n), n])
    hinv = np.linalg.inv(jac[keep].T @ jac[keep])
    step = -hinv @ (jac[keep].T @ r[keep])
    rows = []
    for f in np.unique(sf[keep]):
        sel = keep & (sf == f)
        part = -hinv @ (jac[sel].T @ r[sel])
        rows.append((np.linalg.norm(part[3:]), f, sel.sum(), r[sel].mean()))
    # The fixed point, iterated from the true pose.
    rot, t = np.eye(3), np.zeros(3)
    for it in range(80):
        p = s @ rot.T + t
        keep, n, r = pairs(p, sf, m, mf, tree, normal, border, frame, oracle)
        jac = np.hstack([np.cross(p - c, n), n])[keep]
        x = np.linalg.solve(jac.T @ jac, -jac.T @ r[keep])
        rot, t = compose_small_motion(x, c, rot, t)
        if np.linalg.norm(x) < 1e-10:
            break
    angle = rotation_angle_deg(rot)
    label = ' '.join(o for o in ('oracle', 'quad', 'clean') if o in sys.argv) or 'as built'
    print(f'{a + 1} -> {b + 1} ({label}): fixed point {angle:.4f} deg, {np.linalg.norm(rot @ c + t - c):.4f} mm after {it + 1} iterations; '
          f'one step at the truth {np.linalg.norm(step[3:]):.4f} mm')
    for size, f, count, mean in sorted(rows, reverse=True)[:int(os.environ.get('TOP', '4'))]:
        print(f'  face {f}: {size:.4f} mm from {count} pairs, mean residual {mean:+.5f} mm')


main()
