"""Sensor to sensor (issue 4): touch-probe plans on faces a laser view saw,
registered onto that view as a user runs it (`metrograph geom register
--scene PLAN --model scan_viewK.ply --json`), for several random plans.
Each plan comes from tests/data/multisensor/make_probe_on_seen_faces.py
(seed by seed, into a scratch directory); the printed matrix is compared
with ground_truth.json (which only this script and the generator read).
Needs numpy and scipy.

    python3 benches/registration_probe_onto_scans.py METROGRAPH_BINARY [SEEDS] [OPTIONS...]

SEEDS (default 6) plans per view 1, 2, 3; OPTIONS go to `geom register`.
Prints per run the rotation error, the translation error at the plan's
centroid, the reported uncertainty, what was named undetermined, and the
start of the ambiguity note.
"""
import json, os, subprocess, sys, tempfile
import numpy as np

from pump_cover_views import DATA, VIEWS, ground_truth

BIN = sys.argv[1]
SEEDS = int(sys.argv[2]) if len(sys.argv) > 2 and sys.argv[2].isdigit() else 6
OPTIONS = sys.argv[3:] if len(sys.argv) > 2 and sys.argv[2].isdigit() else sys.argv[2:]
MAKE = os.path.join(DATA, 'multisensor', 'make_probe_on_seen_faces.py')
gt = ground_truth()
to_part = {v['file']: np.array(v['transform']['matrix_4x4']) for v in gt['views']}
probe = np.array(gt['probe']['transform']['matrix_4x4'])


def plan_points(path):
    lines = open(path).read().split('\n')
    start = lines.index('end_header') + 1
    return np.array([[float(x) for x in l.split()[:3]] for l in lines[start:] if l.strip()])


with tempfile.TemporaryDirectory() as tmp:
    for view in '123':
        model = f'scan_view{view}.ply'
        truth = np.linalg.inv(to_part[model]) @ probe
        for seed in range(1, SEEDS + 1):
            plan = os.path.join(tmp, f'plan_v{view}_{seed}.ply')
            subprocess.run([sys.executable, MAKE, view, str(seed), plan], check=True, capture_output=True)
            out = subprocess.run([BIN, '--json', 'geom', 'register', '--scene', plan, '--model', os.path.join(VIEWS, model), *OPTIONS], capture_output=True, text=True)
            if out.returncode != 0:
                print(f'view {view} seed {seed}: failed: {out.stderr.strip()[-200:]}')
                continue
            r = json.loads(out.stdout)
            est = np.array(r['matrix'])
            d = est @ np.linalg.inv(truth)
            angle = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
            c = plan_points(plan).mean(0)
            shift = np.linalg.norm((est[:3, :3] @ c + est[:3, 3]) - (truth[:3, :3] @ c + truth[:3, 3]))
            u = r['uncertainty']
            unc = f"{u['rotation_std_deg']:.4f}° / {u['translation_std']:.4f} mm" if u else 'none'
            free = ', '.join(m['motion'] for m in r['undetermined']) or '-'
            print(f"view {view} seed {seed}: {angle:.4f}° / {shift:.4f} mm, {r['pairs']} pairs, rmse {r['rmse']:.4f}, uncertainty {unc}, undetermined {free}, note: {(r['ambiguity'] or '-')[:90]}")
