"""The three pump-cover views into one frame as a user does it (issue 4):
`metrograph geom register-views scan_view1.ply scan_view2.ply
scan_view3.ply --json` on the recorded files, each view's printed pose
(after the refinement rounds, and as first placed) compared with the truth
from ground_truth.json (which only this script reads). With --symmetric it
also scores each view's `role_swap`: its last registration's two runs and
half their difference. Needs numpy.

    python3 benches/registration_views_pump_cover.py METROGRAPH_BINARY [OPTIONS...]

OPTIONS go to `geom register-views` (e.g. --symmetric, --rounds 0).
Translation errors are at the view's centroid, in view 1's frame.
"""
import json, subprocess, sys, os
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pump_cover_views import VIEWS, ground_truth, view_in_part_frame
BIN, OPT = sys.argv[1], sys.argv[2:]
gt = ground_truth()
files = [v['file'] for v in gt['views']]
out = subprocess.run([BIN, '--json', 'geom', 'register-views', *[os.path.join(VIEWS, f) for f in files], *OPT], capture_output=True, text=True, check=True)
j = json.loads(out.stdout)
T = [np.array(v['transform']['matrix_4x4']) for v in gt['views']]
def err(est, k):
    truth = np.linalg.inv(T[0]) @ T[k]
    d = est @ np.linalg.inv(truth)
    a = np.degrees(np.arccos(np.clip((np.trace(d[:3,:3]) - 1) / 2, -1, 1)))
    q = view_in_part_frame(gt, k)[0]
    c = (np.linalg.inv(T[k]) @ np.append(q.mean(0), 1))[:3]
    return a, np.linalg.norm(est[:3,:3] @ c + est[:3,3] - truth[:3,:3] @ c - truth[:3,3])
for k, v in enumerate(j['views'][1:], 1):
    a, t = err(np.array(v['matrix']), k)
    sa, st = err(np.array(v['sequential_matrix']), k)
    line = f"view {k+1}: sequential {sa:.4f}° {st:.4f} mm, after rounds {a:.4f}° {t:.4f} mm"
    w = v.get('role_swap')
    if w:
        fa, ft = err(np.array(w['forward_matrix']), k); ra, rt = err(np.array(w['reverse_matrix']), k)
        line += f"; last run forward {fa:.4f}° {ft:.4f} mm, reverse {ra:.4f}° {rt:.4f} mm, half difference {w['rotation_deg']:.4f}° {w['translation']:.4f} mm"
    print(line)
print('seconds', j['seconds'])
