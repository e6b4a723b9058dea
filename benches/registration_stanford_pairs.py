"""Every pair of Stanford range scans (issue 4: no confident wrong pose on
real data): each later scan onto each earlier one through `metrograph
geom register --json`, scored against the data set's `.conf` poses; with
`--halves`, each scan's half (its points beyond their median x, then y,
in the `.conf` frame) onto each of the neighbouring scans listed in
NEIGHBOURS instead. Prints, per run, the rotation error, the translation
error at the scene's centroid (mm), the seconds and whether the output
carries a note (`ambiguity`); then how many runs landed within 0.5° and
how many of the others carry no note. Reads ../shared/data (research-use
scans, never copied into the project). Needs numpy.

    python3 benches/registration_stanford_pairs.py METROGRAPH_BINARY [--happy] [--halves] [OPTIONS...]

OPTIONS go to `geom register`.
"""
import json, os, subprocess, sys, tempfile, time
import numpy as np

from stanford_scans import conf_poses, pose_error, scan_points, write_cloud

HERE = os.path.dirname(os.path.abspath(__file__))
BIN = sys.argv[1]
ARGS = sys.argv[2:]
HAPPY, HALVES = '--happy' in ARGS, '--halves' in ARGS
OPTIONS = [a for a in ARGS if a not in ('--happy', '--halves')]
SHARED = os.path.join(HERE, '..', '..', 'shared', 'data')
if HAPPY:
    DATA, CONF = os.path.join(SHARED, 'stanford_happy_scans'), 'happyStandRight.conf'
    NEIGHBOURS = [('happyStandRight_24', 'happyStandRight_0'), ('happyStandRight_0', 'happyStandRight_24'),
                  ('happyStandRight_48', 'happyStandRight_24'), ('happyStandRight_0', 'happyStandRight_336')]
else:
    DATA, CONF = os.path.join(SHARED, 'stanford_bunny_scans'), 'bun.conf'
    NEIGHBOURS = [('bun045', 'bun000'), ('bun000', 'bun045'), ('bun090', 'bun045'), ('bun315', 'bun000'), ('bun000', 'bun315')]
poses = conf_poses(os.path.join(DATA, CONF))
# (The Happy Buddha's .conf lists more scans than the data set holds.)
names = [n[:-4] for n in poses if os.path.exists(os.path.join(DATA, n))]


def runs(tmp):
    """(label, scene file, its points, model name) for every run."""
    if not HALVES:
        for i, a in enumerate(names):
            for b in names[:i]:
                path = os.path.join(DATA, a + '.ply')
                yield f'{a} -> {b}', path, scan_points(path), a, b
        return
    for a, b in NEIGHBOURS:
        pts = scan_points(os.path.join(DATA, a + '.ply'))
        m = poses[a + '.ply']
        world = pts @ m[:3, :3].T + m[:3, 3]
        for axis, name in ((0, 'x'), (1, 'y')):
            half = pts[world[:, axis] > np.median(world[:, axis])]
            path = os.path.join(tmp, 'half.ply')
            write_cloud(path, half)
            yield f'{a} {name} half -> {b}', path, half, a, b


start = time.time()
rows = []
with tempfile.TemporaryDirectory() as tmp:
    for label, path, pts, a, b in runs(tmp):
        out = subprocess.run([BIN, 'geom', 'register', '--scene', path, '--model', os.path.join(DATA, b + '.ply'), '--json', *OPTIONS], capture_output=True, text=True, check=True)
        r = json.loads(out.stdout)
        truth = np.linalg.inv(poses[b + '.ply']) @ poses[a + '.ply']
        angle, shift = pose_error(np.array(r['matrix']).reshape(4, 4), truth, pts.mean(0))
        rows.append((angle, r['ambiguity']))
        print(f"| {label} | {angle:.3f}° | {1000 * shift:.3f} mm | {r['seconds']:.1f} s | {r['ambiguity'] or '—'} |", flush=True)
wrong = [n for a, n in rows if a > 0.5]
print(f'{len(rows)} runs: {len(rows) - len(wrong)} within 0.5°, {len(wrong)} beyond, of which {sum(1 for n in wrong if not n)} with no note; {time.time() - start:.0f} s')
