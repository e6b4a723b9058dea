"""How well can ANY registration place the simulated pump-cover views? (issue 4)

The scanner noise alone limits what two views can tell about their relative
pose. This script computes that limit for each view pair: the standard
deviation of the pose from a least-squares point-to-surface fit with perfect
correspondences and a perfect surface, where each residual carries the noise
of both scans projected on the surface normal. Under Gaussian noise that fit
is efficient, so no unbiased method does better than this spread (a
Cramér–Rao-type bound); real methods, which must also find the
correspondences from samples, do worse.

It reads ground truth, and is a diagnosis, not a method:
- the poses and each point's true face (`face_id`) from
  tests/data/multisensor/pump_cover/;
- the exact surfaces (planes, cylinders, cones, tori) from
  tests/data/cad/pump_cover.faces.json, for the normals;
- the noise model (sigma along the laser ray) from ground_truth.json.

A scene point is in the overlap when the model view also saw its face and
its nearest model point is within REACH mm (0.6, two scan spacings) at the
true pose. Needs numpy and scipy.

    python3 benches/registration_noise_bound.py [A B ...]

A, B: view indices 0..2 (scene, model); default all three pairs 0 1, 1 2, 2 0.
Prints, per pair, the standard deviations (mm) of the translation at the
scene centroid along its three principal directions (largest last), the
largest of them again with only the scene's noise (the model's surface
known exactly: a floor below any scan-to-scan method, which knows the
model surface only through its noisy points), and
the largest rotation standard deviation (degrees); then this data set's
own draw: how far the fit of the scene's recorded points onto the exact CAD
surfaces lands from the truth (only the scene's noise: the real problem has
the model scan's noise too).
"""
import json, os, sys
import numpy as np
from scipy.spatial import cKDTree

from pump_cover_views import DATA, ground_truth, surface_distance, view_in_part_frame

REACH = float(os.environ.get('REACH', '0.6'))


def view(gt, k):
    """Points in the part frame, their true faces, the laser direction, sigma."""
    p, f, _, sensor = view_in_part_frame(gt, k)
    return p, f, np.array(sensor['laser_direction_part_frame']), sensor['noise']['sigma_mm']


def surface(face, p):
    """Signed distance (n,) of points p (n, 3) to the exact surface of the
    CAD `face` and its unit normal (n, 3); NaN for a type not handled."""
    t = face['type']
    if t == 'plane':
        return surface_distance('plane', np.array(face['point']), face['normal'], (), p)
    if t == 'cylinder':
        return surface_distance('cylinder', np.array(face['axis_point']), face['axis_direction'], (face['radius'],), p)
    if t == 'cone':
        al = face['semi_angle_rad'] * (1 if face['radius_grows_along_axis'] else -1)
        return surface_distance('cone', np.array(face['axis_point']), face['axis_direction'], (face['ref_radius'], al), p)
    if t == 'torus':
        return surface_distance('torus', np.array(face['center']), face['axis_direction'], (face['major_radius'], face['minor_radius']), p)
    return np.full(len(p), np.nan), np.full(p.shape, np.nan)


def bound(gt, faces, a, b):
    s, fs, ds, sigma_s = view(gt, a)
    m, fm, dm, sigma_m = view(gt, b)
    dist, _ = cKDTree(m).query(s)
    inside = np.isin(fs, np.unique(fm)) & (dist < REACH)
    s, fs = s[inside], fs[inside]
    n, r = np.empty_like(s), np.empty(len(s))
    for f in np.unique(fs):
        sel = fs == f
        r[sel], n[sel] = surface(faces[int(f)], s[sel])
    ok = np.isfinite(n).all(1)
    s, n, r = s[ok], n[ok], r[ok]
    c = s.mean(0)
    j = np.hstack([np.cross(s - c, n), n])  # d(residual)/d(ω, t) at the scene centroid
    var = sigma_s ** 2 * (n @ ds) ** 2 + sigma_m ** 2 * (n @ dm) ** 2
    inv = np.linalg.inv(j.T @ j)
    cov = inv @ (j.T * var) @ j @ inv
    t_std = np.sqrt(np.linalg.eigvalsh(cov[3:, 3:]))
    # With the model's surface known exactly, only the scene's noise is left.
    var_s = sigma_s ** 2 * (n @ ds) ** 2
    t_std_scene = np.sqrt(np.linalg.eigvalsh((inv @ (j.T * var_s) @ j @ inv)[3:, 3:]))[-1]
    r_std = np.degrees(np.sqrt(np.linalg.eigvalsh(cov[:3, :3])[-1]))
    # This data set's draw: the fit of the scene's recorded points onto the
    # exact surfaces (the model's noise left out), one Gauss-Newton step
    # from the true pose (the offset is far inside the linear range).
    step = np.linalg.solve(j.T @ j, -j.T @ r)
    return len(s), t_std, r_std, t_std_scene, np.linalg.norm(step[3:]), np.degrees(np.linalg.norm(step[:3]))


def main():
    gt = ground_truth()
    faces = {f['id']: f for f in json.load(open(os.path.join(DATA, 'cad', 'pump_cover.faces.json')))['faces']}
    args = [int(x) for x in sys.argv[1:]] or [0, 1, 1, 2, 2, 0]
    for a, b in zip(args[::2], args[1::2]):
        n, t_std, r_std, t_scene, t_draw, r_draw = bound(gt, faces, a, b)
        print(f'views {a + 1} -> {b + 1}: {n} overlap points; translation std {t_std[0]:.4f} / {t_std[1]:.4f} / {t_std[2]:.4f} mm '
              f'({t_scene:.4f} with the model surface exact), rotation std up to {r_std:.4f} deg; '
              f'scene onto the exact CAD surfaces: {t_draw:.4f} mm, {r_draw:.4f} deg off')


if __name__ == '__main__':
    main()
