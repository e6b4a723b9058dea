"""Several real range scans into one frame (issue 4, `geom register-views`):
the ten Stanford bunny scans, or the four Happy Buddha scans, from their raw
frames, against the reference alignment of their `.conf`.

    python3 benches/registration_views_stanford.py METROGRAPH_BINARY [--happy] [DATA] [OPTIONS...]

DATA is the shared data directory (default ../shared/data); the scans are
research-use only and are read from there, never copied. OPTIONS go to
`geom register-views` (e.g. --rounds 0). Needs numpy and scipy.

The reference alignment is itself a registration (about 0.1° good), so
besides each view's pose error in the first view's frame (rotation, and
translation at the view's centroid, before and after the global
refinement) this prints, for our poses and for the reference's, each
view's median distance to the union of the other views (pairs under 1 mm):
the tighter fit is the better alignment of the data. Convention of the
.conf files (their READMEs): q = (x, y, z, w), p_world = R(q)^T p + t.
"""
import json, os, subprocess, sys, time
import numpy as np
from scipy.spatial import cKDTree

from stanford_scans import conf_poses, pose_error, scan_points

BIN = sys.argv[1]
ARGS = sys.argv[2:]
HAPPY = '--happy' in ARGS
ARGS = [a for a in ARGS if a != '--happy']
DATA = ARGS.pop(0) if ARGS and not ARGS[0].startswith('-') else os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'data')
if HAPPY:
    DIR, CONF = os.path.join(DATA, 'stanford_happy_scans'), 'happyStandRight.conf'
    NAMES = ['happyStandRight_0', 'happyStandRight_24', 'happyStandRight_48', 'happyStandRight_336']
else:
    DIR, CONF = os.path.join(DATA, 'stanford_bunny_scans'), 'bun.conf'
    NAMES = ['bun000', 'bun045', 'bun090', 'bun180', 'bun270', 'bun315', 'chin', 'ear_back', 'top2', 'top3']


def errors(est, truth, at):
    angle, shift = pose_error(est, truth, at)
    return angle, 1000 * shift


def residuals(points, poses):
    """Per view, the median distance (mm) of its moved points to the union of the others, pairs under 1 mm."""
    moved = [p @ m[:3, :3].T + m[:3, 3] for p, m in zip(points, poses)]
    out = []
    for k in range(len(moved)):
        d = 1000 * cKDTree(np.vstack([moved[j] for j in range(len(moved)) if j != k])).query(moved[k])[0]
        out.append(float(np.median(d[d < 1.0])))
    return out


conf = conf_poses(os.path.join(DIR, CONF))
paths = [os.path.join(DIR, n + '.ply') for n in NAMES]
t0 = time.time()
out = subprocess.run([BIN, 'geom', 'register-views', *paths, '--json', *ARGS], capture_output=True, text=True)
wall = time.time() - t0
if out.returncode != 0:
    sys.exit(f'exit {out.returncode}: {out.stderr.strip()[-400:]}')
r = json.loads(out.stdout)
points = [scan_points(p) for p in paths]
to_first = np.linalg.inv(conf[NAMES[0] + '.ply'])
truths = [to_first @ conf[n + '.ply'] for n in NAMES]
ours = [np.array(v['matrix']).reshape(4, 4) for v in r['views']]
print('| view | placed (before refinement) | refined | rmse | note |')
print('|---|---|---|---|---|')
for name, v, pts, truth in zip(NAMES, r['views'], points, truths):
    c = pts.mean(0)
    seq = v.get('sequential_matrix')
    placed = '%.3f° / %.3f mm' % errors(np.array(seq).reshape(4, 4), truth, c) if seq else '—'
    print(f"| {name} | {placed} | {'%.3f° / %.3f mm' % errors(np.array(v['matrix']).reshape(4, 4), truth, c)} | {1000 * v['rmse']:.3f} mm | {v['ambiguity'] or '—'} |")
print(f"\nrounds {r['rounds']}, last change {r['last_change_deg']:.4f}° / {1000 * r['last_change_length']:.4f} mm; `seconds` {r['seconds']:.1f} (wall {wall:.1f})")
mine, ref = residuals(points, ours), residuals(points, truths)
print('median distance to the other views (mm), ours:      ', ' '.join(f'{x:.4f}' for x in mine), f'mean {np.mean(mine):.4f}')
print('median distance to the other views (mm), reference: ', ' '.join(f'{x:.4f}' for x in ref), f'mean {np.mean(ref):.4f}')
print(f'ours tighter on {sum(a < b for a, b in zip(mine, ref))} of {len(NAMES)} views')
