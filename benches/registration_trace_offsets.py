"""Where each fine-step iteration put the scene, against the truth (issue 4;
a diagnosis: it reads ground_truth.json). Needs numpy.

    METROGRAPH_TIMING=3 metrograph geom register --scene scan_viewA.ply \
        --model scan_viewB.ply [--symmetric] --json 2> TRACE > /dev/null
    python3 benches/registration_trace_offsets.py TRACE scan_viewA.ply scan_viewB.ply [--symmetric]

The level-3 trace prints, per ICP iteration, `at [x, y, z]`: where the pose
puts that run's scene centroid, in that run's model frame. This prints, for
the last two runs (the fine step's sampled pass and its last pass), or the
last three with --symmetric (then the reverse run, model onto scene), each
iteration's offset of that point from where the truth puts it, in the part
frame (mm). A slide along a weakly held direction shows as a steady drift,
jitter as back and forth.
"""
import re, sys
import numpy as np

from pump_cover_views import ground_truth, view_in_part_frame

trace, scene, model = sys.argv[1:4]
gt = ground_truth()
index = {v['file']: k for k, v in enumerate(gt['views'])}


def centroid_and_pose(f):
    """The view's centroid in its file frame and its file-to-part matrix."""
    q, _, to_part, _ = view_in_part_frame(gt, index[f])
    return (np.linalg.inv(to_part) @ np.append(q.mean(0), 1))[:3], to_part


(cs, ps), (cm, pm) = centroid_and_pose(scene), centroid_and_pose(model)
runs, current = [], []
for line in open(trace).read().splitlines():
    it = re.match(r'\[icp-it\] (\d+) e (\S+) pairs (\d+) .* at \[(\S+), (\S+), (\S+)\]', line)
    if it:
        current.append((int(it[1]), float(it[2]), int(it[3]), np.array([float(it[k]) for k in (4, 5, 6)])))
    done = re.match(r'\[icp\] (\d+) points', line)
    if done and current:
        runs.append((int(done[1]), current))
        current = []
# The fine step: a sampled pass and a last pass (forward), then with
# --symmetric one pass of the reverse run. Earlier runs are the coarse step's.
tail = runs[-3:] if len(sys.argv) > 4 and sys.argv[4] == '--symmetric' else runs[-2:]
for k, (n, its) in enumerate(tail):
    reverse = len(tail) == 3 and k == 2
    c, own, other = (cm, pm, ps) if reverse else (cs, ps, pm)
    truth = (own @ np.append(c, 1))[:3]
    print(f"{'reverse' if reverse else 'forward'} run, pass over {n} points")
    for i, e, pairs, at in its:
        off = (other @ np.append(at, 1))[:3] - truth
        print(f"  {i:2d}  e {e:.6e}  pairs {pairs:6d}  offset [{off[0]:+.4f} {off[1]:+.4f} {off[2]:+.4f}]  |{np.linalg.norm(off):.4f}| mm")
