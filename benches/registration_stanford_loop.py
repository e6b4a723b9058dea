"""Is a pair's disagreement with the `.conf` reference ours or the
reference's? (issue 4, the Happy Buddha's 336 -> 48 at 0.5°.) Registers
the pair directly and along a chain of neighbouring pairs with `metrograph
geom register --json`, then prints how far apart the direct pose, the
chained one and the reference are, and how tightly the scene lies on the
model under each pose (share of scene points within a tolerance of their
nearest model point, and the median distance of those), the reference's
own fit included. Reads ../shared/data (research-use scans, never copied
into the project). Needs numpy and scipy.

    python3 benches/registration_stanford_loop.py METROGRAPH_BINARY [--happy] SCENE MODEL VIA...

Names as the .conf lists them, without `.ply`, prefix included (e.g.
happyStandRight_336 happyStandRight_48 happyStandRight_0
happyStandRight_24: the chain 336 -> 0 -> 24 -> 48, each step registered
as the later scan of `registration_stanford_pairs.py` onto the earlier
one, or the other way and inverted, as VIA's order gives).
"""
import json, os, subprocess, sys
import numpy as np
from scipy.spatial import cKDTree

from stanford_scans import conf_poses, pose_error, scan_points

HERE = os.path.dirname(os.path.abspath(__file__))
ARGS = sys.argv[1:]
BIN = ARGS.pop(0)
HAPPY = '--happy' in ARGS
ARGS = [a for a in ARGS if a != '--happy']
SCENE, MODEL, VIA = ARGS[0], ARGS[1], ARGS[2:]
SHARED = os.path.join(HERE, '..', '..', 'shared', 'data')
DATA, CONF = (os.path.join(SHARED, 'stanford_happy_scans'), 'happyStandRight.conf') if HAPPY else (os.path.join(SHARED, 'stanford_bunny_scans'), 'bun.conf')
poses = conf_poses(os.path.join(DATA, CONF))
path = lambda n: os.path.join(DATA, n + '.ply')


def register(scene, model):
    """scene -> model, 4×4, as `geom register` prints it."""
    out = subprocess.run([BIN, 'geom', 'register', '--scene', path(scene), '--model', path(model), '--json'], capture_output=True, text=True, check=True)
    return np.array(json.loads(out.stdout)['matrix']).reshape(4, 4)


direct = register(SCENE, MODEL)
chain, here = np.eye(4), SCENE
for nxt in VIA + [MODEL]:
    chain = register(here, nxt) @ chain
    here = nxt
truth = np.linalg.inv(poses[MODEL + '.ply']) @ poses[SCENE + '.ply']
scene, model = scan_points(path(SCENE)), scan_points(path(MODEL))
at = scene.mean(0)
for a, b, ta, tb in (('direct', 'reference', direct, truth), ('chain', 'reference', chain, truth), ('direct', 'chain', direct, chain)):
    angle, shift = pose_error(ta, tb, at)
    print(f'{a} against {b}: {angle:.3f}° / {1000 * shift:.3f} mm at the scene centroid')
tree = cKDTree(model)
for name, t in (('direct', direct), ('chain', chain), ('reference', truth)):
    d, _ = tree.query(scene @ t[:3, :3].T + t[:3, 3])
    cells = []
    for tol in (0.0005, 0.001, 0.002):
        near = d < tol
        cells.append(f'within {1000 * tol:g} mm: {near.mean():.1%}, median {1000 * np.median(d[near]):.3f} mm')
    print(f'{name}: ' + '; '.join(cells))
