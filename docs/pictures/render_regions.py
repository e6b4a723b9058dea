"""Renders a `metrograph geom segment --out` PLY as a PNG: each region one
colour, flat-shaded, orthographic, z-buffered. Needs numpy only (the PNG is
written with zlib). Used for the pictures in docs/segmentation.md:

    python docs/pictures/render_regions.py SEG.ply OUT.png [AZIMUTH_DEG ELEVATION_DEG]
"""
import struct
import sys
import zlib

import numpy as np


def read_segment_ply(path):
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    nv = nf = 0
    vprops, fprops, cur = [], [], None
    for line in header:
        w = line.split()
        if w[:2] == ["element", "vertex"]:
            nv, cur = int(w[2]), vprops
        elif w[:2] == ["element", "face"]:
            nf, cur = int(w[2]), fprops
        elif w[0] == "property" and w[1] != "list":
            cur.append((w[1], w[2]))
    size = {"double": 8, "float": 4, "int": 4}
    vrec = sum(size[t] for t, _ in vprops)
    vdt = np.dtype([(n, {"double": "<f8", "float": "<f4", "int": "<i4"}[t]) for t, n in vprops])
    verts = np.frombuffer(data, dtype=vdt, count=nv, offset=end)
    fdt = np.dtype([("n", "u1"), ("i", "<i4", 3)] + [(n, "<i4") for _, n in fprops])
    faces = np.frombuffer(data, dtype=fdt, count=nf, offset=end + nv * vrec)
    pos = np.stack([verts["x"], verts["y"], verts["z"]], axis=1)
    return pos, faces["i"], faces["region"]


def palette(k):
    # Golden-angle hues: neighbouring ids get distant colours.
    h = (k * 0.618033988749895) % 1.0
    s, v = 0.65, 0.95
    i = int(h * 6)
    f = h * 6 - i
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    return [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i % 6]


def render(pos, tri, region, az, el, w=900, h=700):
    a, e = np.radians(az), np.radians(el)
    view = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.cross([0, 0, 1], view)
    right /= np.linalg.norm(right)
    up = np.cross(view, right)
    p = pos - pos.mean(axis=0)
    xy = np.stack([p @ right, p @ up], axis=1)
    depth = p @ view
    scale = 0.9 * min(w / np.ptp(xy[:, 0]), h / np.ptp(xy[:, 1]))
    px = np.stack([w / 2 + scale * xy[:, 0], h / 2 - scale * xy[:, 1]], axis=1)
    img = np.ones((h, w, 3))
    zbuf = np.full((h, w), -np.inf)
    n = np.cross(pos[tri[:, 1]] - pos[tri[:, 0]], pos[tri[:, 2]] - pos[tri[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    light = view + 0.3 * up
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.abs(n @ light)
    for k in range(len(tri)):
        if n[k] @ view <= 0:
            continue
        t = tri[k]
        q = px[t]
        x0, x1 = int(max(np.floor(q[:, 0].min()), 0)), int(min(np.ceil(q[:, 0].max()), w - 1))
        y0, y1 = int(max(np.floor(q[:, 1].min()), 0)), int(min(np.ceil(q[:, 1].max()), h - 1))
        if x1 < x0 or y1 < y0:
            continue
        ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
        d = (q[1, 1] - q[2, 1]) * (q[0, 0] - q[2, 0]) + (q[2, 0] - q[1, 0]) * (q[0, 1] - q[2, 1])
        if abs(d) < 1e-12:
            continue
        l0 = ((q[1, 1] - q[2, 1]) * (xs - q[2, 0]) + (q[2, 0] - q[1, 0]) * (ys - q[2, 1])) / d
        l1 = ((q[2, 1] - q[0, 1]) * (xs - q[2, 0]) + (q[0, 0] - q[2, 0]) * (ys - q[2, 1])) / d
        l2 = 1 - l0 - l1
        inside = (l0 >= -1e-6) & (l1 >= -1e-6) & (l2 >= -1e-6)
        z = l0 * depth[t[0]] + l1 * depth[t[1]] + l2 * depth[t[2]]
        sub = zbuf[y0 : y1 + 1, x0 : x1 + 1]
        hit = inside & (z > sub)
        sub[hit] = z[hit]
        img[y0 : y1 + 1, x0 : x1 + 1][hit] = np.array(palette(int(region[k]))) * shade[k]
    return img


def write_png(path, img):
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + (np.clip(img[y], 0, 1) * 255).astype(np.uint8).tobytes() for y in range(h))
    chunk = lambda tag, body: struct.pack(">I", len(body)) + tag + body + struct.pack(">I", zlib.crc32(tag + body) & 0xFFFFFFFF)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(png)


if __name__ == "__main__":
    az = float(sys.argv[3]) if len(sys.argv) > 3 else 35.0
    el = float(sys.argv[4]) if len(sys.argv) > 4 else 30.0
    pos, tri, region = read_segment_ply(sys.argv[1])
    write_png(sys.argv[2], render(pos, tri, region, az, el))
