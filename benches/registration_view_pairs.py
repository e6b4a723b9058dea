"""The three pump-cover view pairs as a user registers them (issue 4):
`metrograph geom register --scene scan_viewA.ply --model scan_viewB.ply
--json` on the recorded files, from their own frames, and each printed
matrix compared with the truth from ground_truth.json (which only this
script reads). Needs numpy.

    python3 benches/registration_view_pairs.py METROGRAPH_BINARY [OPTIONS...]

OPTIONS go to `geom register` (e.g. --symmetric, --fine imls). Prints, per
pair, the rotation error and the translation error at the scene's
centroid, and the run's own `seconds`; with --symmetric also each run's
own errors and the reported `role_swap` (half their difference).
"""
import json, os, subprocess, sys
import numpy as np

from pump_cover_views import VIEWS, ground_truth, view_in_part_frame

BIN, OPTIONS = sys.argv[1], sys.argv[2:]
gt = ground_truth()
index = {v['file']: k for k, v in enumerate(gt['views'])}
for s, m in [('scan_view1.ply', 'scan_view2.ply'), ('scan_view2.ply', 'scan_view3.ply'), ('scan_view3.ply', 'scan_view1.ply')]:
    out = subprocess.run([BIN, 'geom', 'register', '--scene', os.path.join(VIEWS, s), '--model', os.path.join(VIEWS, m), '--json', *OPTIONS], capture_output=True, text=True, check=True)
    r = json.loads(out.stdout)
    est = np.array(r['matrix']).reshape(4, 4)
    # File frame -> part frame for each view; the truth maps scene file
    # coordinates into the model file's frame.
    to_part = {f: np.array(gt['views'][index[f]]['transform']['matrix_4x4']) for f in (s, m)}
    truth = np.linalg.inv(to_part[m]) @ to_part[s]
    d = est @ np.linalg.inv(truth)
    angle = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
    # The scene's centroid in its file frame (the part-frame points mapped back).
    q = view_in_part_frame(gt, index[s])[0]
    c = (np.linalg.inv(to_part[s]) @ np.append(q.mean(0), 1.0))[:3]
    shift = np.linalg.norm(est[:3, :3] @ c + est[:3, 3] - (truth[:3, :3] @ c + truth[:3, 3]))
    line = f"{s} -> {m} {' '.join(OPTIONS)}: {angle:.4f}° {shift:.4f} mm, {r['seconds']:.2f} s"
    w = r.get('role_swap')
    if w:
        # Each run alone, and half their difference as the run reports it.
        def error(key):
            e = np.array(w[key]).reshape(4, 4)
            dd = e @ np.linalg.inv(truth)
            return (np.degrees(np.arccos(np.clip((np.trace(dd[:3, :3]) - 1) / 2, -1, 1))),
                    np.linalg.norm(e[:3, :3] @ c + e[:3, 3] - (truth[:3, :3] @ c + truth[:3, 3])))
        (fa, fs), (ra, rs) = error('forward_matrix'), error('reverse_matrix')
        line += f"; forward {fa:.4f}° {fs:.4f} mm, reverse {ra:.4f}° {rs:.4f} mm, role_swap {w['rotation_deg']:.4f}° {w['translation']:.4f} mm"
    print(line)
