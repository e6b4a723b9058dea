"""Reading the Stanford 3D Scanning Repository's range scans and their
`.conf` reference alignments, for the benches that compare against them
(`registration_scans_onto_model.py`, `registration_views_stanford.py`,
`peers/compare_registration.py`). Needs numpy.

The convention of the .conf files (their READMEs in ../shared/data):
q = (x, y, z, w), p_world = R(q)^T p + t.
"""
import numpy as np


def conf_poses(path):
    """{file as the .conf names it: 4×4 scan → world}, quaternions normalised
    (bun.conf's are not exactly unit: bun090's |q| − 1 ~ 2e-7, enough to push
    the trace past 3 and hide a 0.04° error)."""
    poses = {}
    for line in open(path):
        w = line.split()
        if not w or w[0] != 'bmesh':
            continue
        t = np.array([float(v) for v in w[2:5]])
        q = np.array([float(v) for v in w[5:9]])
        x, y, z, qw = q / np.linalg.norm(q)
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - qw * z), 2 * (x * z + qw * y)],
                      [2 * (x * y + qw * z), 1 - 2 * (x * x + z * z), 2 * (y * z - qw * x)],
                      [2 * (x * z - qw * y), 2 * (y * z + qw * x), 1 - 2 * (x * x + y * y)]])
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = r.T, t
        poses[w[1]] = m
    return poses


def scan_points(path):
    """A Stanford range scan's vertices (#V, 3), metres (ASCII PLY, x y z first)."""
    lines = open(path, 'rb').read().split(b'\n')
    n = start = 0
    for i, line in enumerate(lines):
        if line.startswith(b'element vertex'):
            n = int(line.split()[-1])
        if line.strip() == b'end_header':
            start = i + 1
            break
    return np.array([line.split()[:3] for line in lines[start:start + n]], dtype=float)


def pose_error(est, truth, at):
    """(rotation error in degrees, translation error at the point `at`) of the
    4×4 `est` against `truth`, in the units of the matrices."""
    d = est @ np.linalg.inv(truth)
    angle = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
    c = np.append(at, 1.0)
    return angle, np.linalg.norm((est @ c - truth @ c)[:3])


def write_cloud(path, pts):
    """Writes points (n, 3) as a binary PLY point cloud of doubles."""
    with open(path, 'wb') as f:
        f.write(f'ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\nproperty double x\nproperty double y\nproperty double z\nend_header\n'.encode())
        f.write(np.ascontiguousarray(pts, dtype='<f8').tobytes())
