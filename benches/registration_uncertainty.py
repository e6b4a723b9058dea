"""Is the reported pose uncertainty (`geom register --json` `uncertainty`)
calibrated? Re-noises the simulated pump-cover views and compares the
spread of the fine step's results with what it reports.

    python3 benches/registration_uncertainty.py BIN [TRIALS] [PAIRS...]

BIN: the metrograph binary. PAIRS: e.g. 12 23 31 (default all three).
Each trial takes both views in the part frame, removes their recorded range
noise (ground truth: a diagnosis, not a method) and adds fresh Gaussian
noise of the same σ (0.01 mm) along each view's laser direction, then runs
`geom register --coarse none` from the true pose (the identity: both in
the part frame). Prints, per pair, the empirical standard deviation of the
result along the direction the reports name as the worst (translation at
the reported point, rotation about the reported axis) against the mean
reported value. MODEL_CLEAN=1 leaves the model view noise-free (only the
scene re-noised); EXTRA adds options to `geom register` (e.g. EXTRA='--fine
imls'). With EXTRA=--symmetric, also how often the mean pose's error lies
within the reported `role_swap` half difference, and within twice it and
the reported std combined. Needs numpy.
"""
import json, os, subprocess, sys, tempfile
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pump_cover_views import ground_truth, view_in_part_frame

BIN = sys.argv[1]
TRIALS = int(sys.argv[2]) if len(sys.argv) > 2 else 20
PAIRS = sys.argv[3:] or ['12', '23', '31']
SIGMA = 0.01
gt = ground_truth()


def clean(k):
    q, _, _, sensor, r = view_in_part_frame(gt, k, with_noise=True)
    d = np.array(sensor['laser_direction_part_frame'], float)
    d /= np.linalg.norm(d)
    return q - r[:, None] * d, d


def rotvec(r):
    a = np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1))
    if a < 1e-15:
        return np.zeros(3)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2 * np.sin(a))
    return a * w


rng = np.random.default_rng(7)
with tempfile.TemporaryDirectory() as tmp:
    for pair in PAIRS:
        a, b = int(pair[0]) - 1, int(pair[1]) - 1
        (ca, da), (cb, db) = clean(a), clean(b)
        ts, ws, reps, swaps = [], [], [], []
        for _ in range(TRIALS):
            sa = ca + rng.normal(0, SIGMA, len(ca))[:, None] * da
            sb = cb + (0 if os.environ.get("MODEL_CLEAN") else 1) * rng.normal(0, SIGMA, len(cb))[:, None] * db
            fa, fb = os.path.join(tmp, 'a.xyz'), os.path.join(tmp, 'b.xyz')
            np.savetxt(fa, sa, fmt='%.9f')
            np.savetxt(fb, sb, fmt='%.9f')
            out = subprocess.run([BIN, '--json', 'geom', 'register', '--scene', fa, '--model', fb, '--coarse', 'none', *os.environ.get('EXTRA', '').split()], capture_output=True, text=True, check=True)
            j = json.loads(out.stdout)
            m = np.array(j['matrix'])
            u = j['uncertainty']
            at = np.array(u['at'])
            ts.append(m[:3, :3] @ at + m[:3, 3] - at)
            ws.append(np.degrees(rotvec(m[:3, :3])))
            reps.append(u)
            w = j.get('role_swap')
            if w:
                # The mean's error where role_swap measures, against its half difference.
                p = np.array(w['at'])
                swaps.append((np.linalg.norm(m[:3, :3] @ p + m[:3, 3] - p), w['translation'], u['translation_std']))
        ts, ws = np.array(ts), np.array(ws)
        tdir = np.array(reps[0]['translation_direction'])
        wax = np.array(reps[0]['rotation_axis'])
        rep_t = np.mean([r['translation_std'] for r in reps])
        rep_w = np.mean([r['rotation_std_deg'] for r in reps])
        emp_t = np.std(ts @ tdir, ddof=1)
        emp_w = np.std(ws @ wax, ddof=1)
        emp_tmax = np.sqrt(np.linalg.eigvalsh(np.cov(ts.T)).max())
        if swaps:
            e, h, sd = np.array(swaps).T
            k2 = 2 * np.sqrt(h ** 2 + sd ** 2)
            print(f'{pair[0]} -> {pair[1]}, role_swap over {len(e)} trials: error of the mean pose mean {e.mean():.4f} mm (largest {e.max():.4f}), reported half difference mean {h.mean():.4f} mm; error within the half difference in {np.mean(e <= h) * 100:.0f} %, within 2 × sqrt(half² + std²) in {np.mean(e <= k2) * 100:.0f} %, within 2 × std alone in {np.mean(e <= 2 * sd) * 100:.0f} %')
        print(f'{pair[0]} -> {pair[1]}, {TRIALS} trials: translation along the reported direction: spread {emp_t:.4f} mm, reported {rep_t:.4f} mm (largest spread in any direction {emp_tmax:.4f}); rotation about the reported axis: spread {emp_w:.4f}°, reported {rep_w:.4f}°; mean offset {np.linalg.norm(ts.mean(0)):.4f} mm, mean rotation offset {np.linalg.norm(ws.mean(0)):.4f}°')
