"""`geom register --nominal` over re-noised scans: its error against the
truth and whether its reported uncertainty is calibrated (issue 4;
docs/registration.md, *Onto the nominal surfaces*).

    python3 benches/registration_nominal_trials.py BIN [TRIALS] [VIEWS...]

BIN: the metrograph binary. VIEWS: 1 2 3 (default all). Each trial takes
a scan view in the part frame, removes its recorded range noise (ground
truth: a diagnosis, not a method), adds fresh Gaussian noise of the same
σ (0.01 mm) along the view's laser direction, and runs `geom register
--coarse none --model tests/data/cad/pump_cover_20k.ply --nominal
tests/data/cad/pump_cover.faces.json` from the true pose (the identity).
Prints, per view, the mean and largest errors (rotation, translation at
the scan's centroid), the mean offset, and the spread along the reported
worst directions against the mean reported standard deviations. Needs
numpy.
"""
import json, os, subprocess, sys, tempfile
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pump_cover_views import DATA, ground_truth, view_in_part_frame


def rotvec(r):
    a = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
    if a < 1e-15:
        return np.zeros(3)
    return a * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2 * np.sin(a))


BIN = sys.argv[1]
TRIALS = int(sys.argv[2]) if len(sys.argv) > 2 else 20
VIEWS = [int(v) for v in sys.argv[3:]] or [1, 2, 3]
SIGMA = 0.01
CAD = os.path.join(DATA, 'cad', 'pump_cover_20k.ply')
FACES = os.path.join(DATA, 'cad', 'pump_cover.faces.json')
gt = ground_truth()
rng = np.random.default_rng(11)
with tempfile.TemporaryDirectory() as tmp:
    for v in VIEWS:
        q, _, _, sensor, r = view_in_part_frame(gt, v - 1, with_noise=True)
        d = np.array(sensor['laser_direction_part_frame'], float)
        d /= np.linalg.norm(d)
        clean = q - r[:, None] * d
        c = clean.mean(0)
        ts, ws, reps = [], [], []
        for _ in range(TRIALS):
            scan = clean + rng.normal(0, SIGMA, len(clean))[:, None] * d
            f = os.path.join(tmp, 'scan.xyz')
            np.savetxt(f, scan, fmt='%.9f')
            out = subprocess.run([BIN, '--json', 'geom', 'register', '--scene', f, '--model', CAD, '--nominal', FACES, '--coarse', 'none'], capture_output=True, text=True, check=True)
            j = json.loads(out.stdout)
            m = np.array(j['matrix'])
            ts.append(m[:3, :3] @ c + m[:3, 3] - c)
            ws.append(np.degrees(rotvec(m[:3, :3])))
            reps.append(j['uncertainty'])
        ts, ws = np.array(ts), np.array(ws)
        tdir, wax = np.array(reps[0]['translation_direction']), np.array(reps[0]['rotation_axis'])
        print(f'view {v}, {TRIALS} trials: translation error mean {np.linalg.norm(ts, axis=1).mean():.4f} mm, largest {np.linalg.norm(ts, axis=1).max():.4f} mm, '
              f'mean offset {np.linalg.norm(ts.mean(0)):.4f} mm; rotation error mean {np.linalg.norm(ws, axis=1).mean():.4f}°, largest {np.linalg.norm(ws, axis=1).max():.4f}°; '
              f'spread along the reported direction {np.std(ts @ tdir, ddof=1):.4f} mm against reported {np.mean([u["translation_std"] for u in reps]):.4f} mm; '
              f'about the reported axis {np.std(ws @ wax, ddof=1):.4f}° against {np.mean([u["rotation_std_deg"] for u in reps]):.4f}°')
