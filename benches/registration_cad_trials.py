"""Robustness onto the CAD mesh (issue 4): the 208 simulated touch-probe
points (tests/data/multisensor/pump_cover/probe.ply) or one simulated laser
view (scan_view1..3.ply), coordinates only, in the part frame, are moved by
N random rigid motions (rotations uniform over SO(3), translations uniform
in +-100 mm), each registered onto the CAD mesh
(tests/data/cad/pump_cover_20k.ply) by `metrograph geom register --json`
with its defaults, and the result compared with the motion (the part
frame comes from ground_truth.json, which only this script reads). Needs
numpy and scipy.

    python3 benches/registration_cad_trials.py METROGRAPH_BINARY [probe|view1|view2|view3] [N]

Prints one line per trial (rotation and translation error at the points'
centroid) and the count within 0.02 deg / 0.1 mm. EXTRA adds options to
`geom register` (e.g. EXTRA='--fine imls').
"""
import json, os, subprocess, sys, tempfile
import numpy as np
from scipy.spatial.transform import Rotation

from pump_cover_views import ground_truth, view_in_part_frame

HERE = os.path.dirname(os.path.abspath(__file__))
VIEWS = os.path.join(HERE, '..', 'tests', 'data', 'multisensor', 'pump_cover')
CAD = os.path.join(HERE, '..', 'tests', 'data', 'cad', 'pump_cover_20k.ply')


def points_in_part_frame(which):
    if which.startswith('view'):
        return view_in_part_frame(ground_truth(), int(which[4:]) - 1)[0]
    lines = open(os.path.join(VIEWS, 'probe.ply')).read().split('\n')
    start = lines.index('end_header') + 1
    p = np.array([[float(x) for x in l.split()[:3]] for l in lines[start:] if l.strip()])
    m = np.array(ground_truth()['probe']['transform']['matrix_4x4'])
    return p @ m[:3, :3].T + m[:3, 3]


def main():
    binary = sys.argv[1]
    which = sys.argv[2] if len(sys.argv) > 2 else 'probe'
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 100
    points = points_in_part_frame(which)
    rng = np.random.default_rng(7)
    ok = 0
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(n):
            motion = np.eye(4)
            motion[:3, :3] = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
            motion[:3, 3] = rng.uniform(-100, 100, 3)
            moved = points @ motion[:3, :3].T + motion[:3, 3]
            path = os.path.join(tmp, 'scene.ply')
            with open(path, 'w') as out:
                out.write(f'ply\nformat ascii 1.0\nelement vertex {len(moved)}\nproperty double x\nproperty double y\nproperty double z\nend_header\n')
                out.writelines(f'{q[0]:.9f} {q[1]:.9f} {q[2]:.9f}\n' for q in moved)
            run = subprocess.run([binary, '--json', 'geom', 'register', '--scene', path, '--model', CAD, *os.environ.get('EXTRA', '').split()], capture_output=True, text=True, check=True)
            result = np.array(json.loads(run.stdout)['matrix'])
            truth = np.linalg.inv(motion)
            d = result @ np.linalg.inv(truth)
            deg = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
            c = moved.mean(0)
            mm = np.linalg.norm((result[:3, :3] @ c + result[:3, 3]) - (truth[:3, :3] @ c + truth[:3, 3]))
            good = deg <= 0.02 and mm <= 0.1
            ok += good
            print(f'trial {k}: {deg:.4f} deg, {mm:.4f} mm', 'ok' if good else 'off', flush=True)
    print(f'{ok} of {n} within 0.02 deg / 0.1 mm')


if __name__ == '__main__':
    main()
