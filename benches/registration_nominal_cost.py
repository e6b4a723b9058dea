"""What `geom register --nominal` costs: interleaved rounds of the same
registration onto the pump cover's CAD mesh with and without the fit onto
its nominal surfaces (issue 4; docs/registration.md, *Onto the nominal
surfaces*).

    python3 benches/registration_nominal_cost.py BIN [ROUNDS] [FILES...]

BIN: the metrograph binary; FILES: names under
tests/data/multisensor/pump_cover/ (default scan_view1.ply probe.ply).
Prints, per file and mode, the medians of the whole process's wall time
and of the reported `seconds` (registration and fit, without reading),
and the ratio of the wall medians. Standard library only.
"""
import json, os, statistics, subprocess, sys, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = sys.argv[1]
ROUNDS = int(sys.argv[2]) if len(sys.argv) > 2 else 5
FILES = sys.argv[3:] or ['scan_view1.ply', 'probe.ply']
CAD = os.path.join(ROOT, 'tests/data/cad/pump_cover_20k.ply')
FACES = os.path.join(ROOT, 'tests/data/cad/pump_cover.faces.json')
for f in FILES:
    runs = {'base': [], 'nominal': []}
    for _ in range(ROUNDS):
        for mode in runs:
            cmd = [BIN, '--json', 'geom', 'register', '--scene', os.path.join(ROOT, 'tests/data/multisensor/pump_cover', f), '--model', CAD]
            if mode == 'nominal':
                cmd += ['--nominal', FACES]
            t = time.perf_counter()
            out = subprocess.run(cmd, capture_output=True, text=True, check=True)
            runs[mode].append((time.perf_counter() - t, json.loads(out.stdout)['seconds']))
    med = {m: (statistics.median(w for w, _ in v), statistics.median(s for _, s in v)) for m, v in runs.items()}
    for m, (w, s) in med.items():
        print(f'{f} {m}: wall median {w:.3f} s, seconds median {s:.3f} s over {ROUNDS} rounds')
    print(f'{f}: nominal / base wall {med["nominal"][0] / med["base"][0]:.2f}')
