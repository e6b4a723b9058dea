"""Part of a scan view onto the pump cover's CAD mesh (issue 4, partial
scenes): each simulated view cut to the points with x > 0, x < 0 or y > 0
in the part frame (halves), or x > 0 and y > 0, x < 0 and y < 0
(quarters), written in the view's own frame, and registered by
`metrograph geom register --scene PART.ply --model
tests/data/cad/pump_cover_20k.ply --json`. The cut uses ground_truth.json,
which only this script reads; the method gets the points alone. Needs
numpy.

    python3 benches/registration_partial_scans.py METROGRAPH_BINARY [--quarters] [--onto-views] [--trials N] [OPTIONS...]

With `--onto-views`, each cut is registered onto each of the other two
whole views (in their own frames) instead of the CAD mesh: no mesh, no
sensor side, partial overlap on both sides. The truth is then
inv(M_j) · M_i.

With `--trials N`, each cut is also moved by N random rigid motions
(rotations uniform over SO(3), Shoemake's method, shifts up to 100 mm;
seed 4) before it is written, and every trial is scored.

With KEEP_CUTS=DIR in the environment, each cut is kept in DIR.

OPTIONS go to `geom register` (e.g. --partial-scene off). Prints, per
cut, the rotation error, the translation error at the cut's centroid, the
share of it on the model (`overlap`), the `rmse`, the run's `seconds`, what the partial-scene
retry kept, and the ambiguity; then how many landed within 0.05° and
0.05 mm.
"""
import json, os, subprocess, sys, tempfile
import numpy as np

from pump_cover_views import DATA, VIEWS, ground_truth, view_in_part_frame

BIN = sys.argv[1]
ARGS = sys.argv[2:]
QUARTERS = '--quarters' in ARGS
ONTO_VIEWS = '--onto-views' in ARGS
TRIALS = int(ARGS[ARGS.index('--trials') + 1]) if '--trials' in ARGS else 0
OPTIONS = [a for i, a in enumerate(ARGS) if a not in ('--quarters', '--onto-views', '--trials') and (i == 0 or ARGS[i - 1] != '--trials')]
rng = np.random.default_rng(4)


def random_motion():
    """A rigid motion (4, 4): rotation uniform over SO(3) (Shoemake), shift up to 100 mm."""
    u1, u2, u3 = rng.random(3)
    w, x, y, z = np.sqrt(1 - u1) * np.sin(2 * np.pi * u2), np.sqrt(1 - u1) * np.cos(2 * np.pi * u2), np.sqrt(u1) * np.sin(2 * np.pi * u3), np.sqrt(u1) * np.cos(2 * np.pi * u3)
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = r, rng.uniform(-100, 100, 3)
    return t
CAD = os.path.join(DATA, 'cad', 'pump_cover_20k.ply')
CUTS = {
    'x > 0': lambda q: q[:, 0] > 0, 'x < 0': lambda q: q[:, 0] < 0, 'y > 0': lambda q: q[:, 1] > 0,
} if not QUARTERS else {
    'x > 0, y > 0': lambda q: (q[:, 0] > 0) & (q[:, 1] > 0), 'x < 0, y < 0': lambda q: (q[:, 0] < 0) & (q[:, 1] < 0),
}
gt = ground_truth()
landed = total = 0
with tempfile.TemporaryDirectory() as tmp:
    for k, view in enumerate(gt['views']):
        part, _, m, _ = view_in_part_frame(gt, k)
        own = (part - m[:3, 3]) @ m[:3, :3]  # back to the file's frame
        # (model file, its file-to-part matrix): the CAD mesh, or each other view.
        targets = [(CAD, np.eye(4), 'CAD')] if not ONTO_VIEWS else [
            (os.path.join(VIEWS, o['file']), np.array(o['transform']['matrix_4x4']), o['file'])
            for j, o in enumerate(gt['views']) if j != k]
        for (model, onto, onto_name), (name, cut) in ((t, c) for t in targets for c in CUTS.items()):
            for trial in range(max(TRIALS, 1)):
                # The cut moved by `motion`; its truth maps it back to the
                # file's frame, then into the part's, then into the model's.
                motion = random_motion() if TRIALS else np.eye(4)
                pts = own[cut(part)] @ motion[:3, :3].T + motion[:3, 3]
                truth = np.linalg.inv(onto) @ m @ np.linalg.inv(motion)
                path = os.path.join(tmp, 'cut.ply')
                if os.environ.get('KEEP_CUTS'):  # a directory: each cut kept there, for a rerun by hand
                    tag = f"{view['file'][:-4]}-{name.replace(' ', '').replace(',', '')}{'-' + onto_name[:-4] if ONTO_VIEWS else ''}-{trial}"
                    path = os.path.join(os.environ['KEEP_CUTS'], tag.replace('>', 'gt').replace('<', 'lt') + '.ply')
                with open(path, 'wb') as f:
                    f.write(f'ply\nformat binary_little_endian 1.0\nelement vertex {len(pts)}\nproperty double x\nproperty double y\nproperty double z\nend_header\n'.encode())
                    f.write(np.ascontiguousarray(pts, dtype='<f8').tobytes())
                out = subprocess.run([BIN, 'geom', 'register', '--scene', path, '--model', model, '--json', *OPTIONS], capture_output=True, text=True, check=True)
                r = json.loads(out.stdout)
                est = np.array(r['matrix']).reshape(4, 4)
                d = est @ np.linalg.inv(truth)
                angle = np.degrees(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))
                c = np.append(pts.mean(0), 1.0)
                shift = np.linalg.norm((est @ c - truth @ c)[:3])
                total += 1
                landed += angle <= 0.05 and shift <= 0.05
                kept = (r.get('partial_scene') or {}).get('kept', '—')
                label = f'{name} #{trial}' if TRIALS else name
                print(f"| {view['file']} | {label}{'' if not ONTO_VIEWS else ' onto ' + onto_name} | {len(pts)} | {angle:.4f}° | {shift:.4f} mm | {r['overlap']:.3f} | {r['rmse']:.4f} | {r['seconds']:.2f} s | {kept} | {r['ambiguity'] or '—'} |", flush=True)
print(f'{landed} of {total} within 0.05° and 0.05 mm')
