"""Every Stanford bunny range scan onto the zippered reconstruction (issue 4,
a partial scan onto its reference model from real data): `metrograph geom
register --scene SCAN.ply --model bun_zipper.ply --json` with the defaults,
from the raw scan frames, errors against bun.conf.

    python3 benches/registration_scans_onto_model.py METROGRAPH_BINARY [DATA] [--trials N] [OPTIONS...]

DATA is the shared data directory (default ../shared/data); the scans and
the model are research-use only and are read from there, never copied
(a moved scan goes to a temporary file). With `--trials N` each scan is
also moved by N random rigid motions (rotations uniform over SO(3),
Shoemake's method; shifts up to 0.1 m; seed 4) and every trial is scored.
OPTIONS go to `geom register`. Needs numpy.

bun.conf's convention (its README): q = (x, y, z, w), p_world = R(q)^T p +
t; the reconstruction lies in that world frame. Prints, per scan, the
rotation error, the translation error at the scan's centroid (mm), the
share of the scan within 3 × rmse of the model (`overlap`), the rmse, the
command's `seconds`, what the partial-scene retry kept and the ambiguity;
then how many landed within 0.2° and 0.2 mm (the reference alignment's own
scatter is about 0.1°: docs/benchmarks.md).
"""
import json, os, subprocess, sys, tempfile
import numpy as np

from stanford_scans import conf_poses, pose_error, scan_points, write_cloud

BIN = sys.argv[1]
ARGS = sys.argv[2:]
DATA = ARGS.pop(0) if ARGS and not ARGS[0].startswith('-') else os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'data')
TRIALS = int(ARGS[ARGS.index('--trials') + 1]) if '--trials' in ARGS else 0
OPTIONS = [a for i, a in enumerate(ARGS) if a != '--trials' and (i == 0 or ARGS[i - 1] != '--trials')]
rng = np.random.default_rng(4)
SCANS = os.path.join(DATA, 'stanford_bunny_scans')
MODEL = os.path.join(DATA, 'stanford_models', 'bun_zipper.ply')


def random_motion():
    """A rigid motion (4, 4): rotation uniform over SO(3) (Shoemake), shift up to 0.1 m."""
    u1, u2, u3 = rng.random(3)
    w, x, y, z = np.sqrt(1 - u1) * np.sin(2 * np.pi * u2), np.sqrt(1 - u1) * np.cos(2 * np.pi * u2), np.sqrt(u1) * np.sin(2 * np.pi * u3), np.sqrt(u1) * np.cos(2 * np.pi * u3)
    t = np.eye(4)
    t[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    t[:3, 3] = rng.uniform(-0.1, 0.1, 3)
    return t


poses = conf_poses(os.path.join(SCANS, 'bun.conf'))
landed = total = 0
print('| scan | rotation error | translation error | overlap | rmse | seconds | partial-scene retry | ambiguity |')
print('|---|---|---|---|---|---|---|---|')
with tempfile.TemporaryDirectory() as tmp:
    for name, pose in poses.items():
        own = scan_points(os.path.join(SCANS, name))
        for trial in range(max(TRIALS, 1)):
            path, truth, pts, label = os.path.join(SCANS, name), pose, own, name
            if TRIALS:
                # The scan moved by `motion`; its truth undoes the motion first.
                motion = random_motion()
                pts = own @ motion[:3, :3].T + motion[:3, 3]
                truth, label = pose @ np.linalg.inv(motion), f'{name} #{trial}'
                path = os.path.join(tmp, 'moved.ply')
                write_cloud(path, pts)
            out = subprocess.run([BIN, 'geom', 'register', '--scene', path, '--model', MODEL, '--json', *OPTIONS], capture_output=True, text=True)
            total += 1
            if out.returncode != 0:
                print(f'| {label} | exit {out.returncode}: {out.stderr.strip()[-200:]} |||||||')
                continue
            r = json.loads(out.stdout)
            est = np.array(r['matrix']).reshape(4, 4)
            angle, shift = pose_error(est, truth, pts.mean(0))
            shift *= 1000
            landed += angle <= 0.2 and shift <= 0.2
            kept = (r.get('partial_scene') or {}).get('kept', '—')
            print(f"| {label} | {angle:.3f}° | {shift:.3f} mm | {r['overlap']:.3f} | {1000 * r['rmse']:.3f} mm | {r['seconds']:.2f} s | {kept} | {r['ambiguity'] or '—'} |", flush=True)
print(f'{landed} of {total} within 0.2° and 0.2 mm')
