"""Shared by the pump-cover registration diagnoses (benches/registration_*.py):
the simulated views in the part frame, and signed distances to analytic
surfaces. Reads tests/data/multisensor/pump_cover/ (ground truth included:
these scripts are diagnoses, not methods). Needs numpy.
"""
import json, os
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, '..', 'tests', 'data')
VIEWS = os.path.join(DATA, 'multisensor', 'pump_cover')


def ground_truth():
    return json.load(open(os.path.join(VIEWS, 'ground_truth.json')))


def view_in_part_frame(gt, k, with_noise=False):
    """View k's points in the part frame (n, 3), their true faces (n,), the
    file-to-part matrix (4, 4) and the sensor record; with `with_noise`,
    also each point's recorded range noise (n,; mm along the laser ray)."""
    v = gt['views'][k]
    b = open(os.path.join(VIEWS, v['file']), 'rb').read()
    i = b.index(b'end_header\n') + len(b'end_header\n')
    n = int([l for l in b[:i].decode().split('\n') if l.startswith('element vertex')][0].split()[2])
    dt = np.dtype([('x', '<f8'), ('y', '<f8'), ('z', '<f8'), ('f', '<i4'), ('r', '<f4')])
    a = np.frombuffer(b[i:i + n * dt.itemsize], dtype=dt)
    m = np.array(v['transform']['matrix_4x4'])
    out = (np.stack([a['x'], a['y'], a['z']], 1) @ m[:3, :3].T + m[:3, 3], a['f'].copy(), m, v['sensor'])
    return out + (a['r'].astype(float),) if with_noise else out


def surface_distance(kind, origin, axis, radii, p):
    """Signed distance (n,) of points p (n, 3) to an analytic surface and its
    unit gradient (n, 3). kind: 'plane' (origin a point, axis the normal),
    'cylinder' (radii = (r,)), 'cone' (origin on the axis, radii =
    (radius at origin, signed half angle in rad, > 0 when the radius grows
    along axis)), 'torus' (origin the centre, radii = (major, minor))."""
    axis = np.asarray(axis, float)
    if kind == 'plane':
        return (p - origin) @ axis, np.broadcast_to(axis, p.shape).copy()
    q = p - origin
    h = q @ axis
    radial = q - np.outer(h, axis)
    rl = np.linalg.norm(radial, axis=1)
    u = radial / rl[:, None]
    if kind == 'cylinder':
        return rl - radii[0], u
    if kind == 'cone':
        r0, al = radii
        return (rl - (r0 + h * np.tan(al))) * np.cos(al), u * np.cos(al) - np.sin(al) * axis
    if kind == 'torus':
        g = np.stack([rl - radii[0], h], 1)
        gl = np.linalg.norm(g, axis=1)
        return gl - radii[1], u * (g[:, :1] / gl[:, None]) + np.outer(g[:, 1] / gl, axis)
    raise ValueError(f'unknown surface kind {kind!r}')


def compose_small_motion(x, c, rot, t):
    """The pose (rot, t) after a point-to-plane step x = (rotation vector,
    translation) (6,) taken about the point c (3,): the rotation by
    Rodrigues' formula, so the pose stays a rigid motion."""
    w = x[:3]
    th = np.linalg.norm(w)
    kx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    dr = np.eye(3) + np.sin(th) / th * kx + (1 - np.cos(th)) / th ** 2 * kx @ kx if th > 0 else np.eye(3)
    return dr @ rot, dr @ (t - c) + c + x[3:]


def rotation_angle_deg(rot):
    """Angle of the rotation matrix rot (3, 3), degrees."""
    return np.degrees(np.arccos(np.clip((np.trace(rot) - 1) / 2, -1, 1)))
