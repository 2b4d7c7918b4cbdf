#!/usr/bin/env python3
"""Before/after figures and numbers for `saddle extract --smooth` (docs/algorithms.md,
"Constrained smoothing").

    python3 scripts/smoothing_figures.py build/tools/saddle [--out docs/img] [--table]

Voxelises a sphere (radius 16.3 in a 48^3 grid) and a torus as 0/1 label maps, meshes them at
iso 0.5 with and without --smooth, prints per mesh the RMS and largest distance of the vertices
to the true surface, the area-weighted RMS angle between triangle normals and the true normals,
and triangle quality (the smallest angle, and the radius ratio 2r/R, 1 for an equilateral
triangle), and renders PNGs with a small z-buffer rasteriser (numpy; PNG written with zlib).
Everything is deterministic: the same binary gives the same bytes.
"""
import argparse
import os
import struct
import subprocess
import sys
import tempfile
import zlib

import numpy as np

N = 48
CENTRE = (N - 1) / 2.0
SPHERE_R = 16.3
TORUS_R, TORUS_r = 13.0, 5.2


def sphere_field(p):
    return np.linalg.norm(p - CENTRE, axis=-1) - SPHERE_R


def torus_field(p):
    q = p - CENTRE
    ring = np.sqrt(q[..., 0] ** 2 + q[..., 1] ** 2) - TORUS_R
    return np.sqrt(ring ** 2 + q[..., 2] ** 2) - TORUS_r


def label_map(field):
    z, y, x = np.mgrid[0:N, 0:N, 0:N].astype(np.float64)
    p = np.stack([x, y, z], axis=-1)
    return (field(p) <= 0).astype(np.uint8)  # x fastest in memory: index [z, y, x]


def read_ply(path):
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    nv = nf = 0
    vprops = 0
    for line in header:
        w = line.split()
        if w[:2] == ["element", "vertex"]:
            nv = int(w[2])
        elif w[:2] == ["element", "face"]:
            nf = int(w[2])
        elif w[:1] == ["property"] and nf == 0 and w[1] == "float":
            vprops += 1
    verts = np.frombuffer(data, dtype="<f4", count=nv * vprops, offset=end).reshape(nv, vprops)
    faces = np.frombuffer(data, dtype=np.dtype([("n", "u1"), ("i", "<u4", 3)]), count=nf,
                          offset=end + nv * vprops * 4)
    return verts[:, :3].astype(np.float64), faces["i"].astype(np.int64)


def extract(saddle, volume_path, out, smooth):
    cmd = [saddle, "extract", volume_path, "--dims", str(N), str(N), str(N), "--type", "uint8",
           "--iso", "0.5", "--smooth", str(smooth), "-o", out, "-q", "--threads", "1"]
    subprocess.run(cmd, check=True)
    return read_ply(out)


def true_normal(name, p):
    q = p - CENTRE
    if name == "sphere":
        g = q
    else:
        ring = np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2)
        c = np.stack([q[:, 0] * TORUS_R / ring, q[:, 1] * TORUS_R / ring, np.zeros(len(q))], axis=1)
        g = q - c
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def measures(name, v, f):
    field = sphere_field if name == "sphere" else torus_field
    d = field(v)  # both fields are exact distances
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    area2 = np.linalg.norm(n, axis=1)
    n = n / area2[:, None]
    # Outward: saddle's normals point toward decreasing values, from 1 (inside) to 0.
    t = true_normal(name, (a + b + c) / 3.0)
    angle = np.degrees(np.arccos(np.clip(np.sum(n * t, axis=1), -1.0, 1.0)))
    la, lb, lc = np.linalg.norm(b - c, axis=1), np.linalg.norm(c - a, axis=1), np.linalg.norm(a - b, axis=1)
    s = (la + lb + lc) / 2.0
    area = area2 / 2.0
    inradius = area / s
    circumradius = la * lb * lc / (4.0 * area)
    ratio = 2.0 * inradius / circumradius

    def corner(x, y, z):
        return np.degrees(np.arccos(np.clip((y ** 2 + z ** 2 - x ** 2) / (2 * y * z), -1, 1)))

    min_angle = np.minimum(np.minimum(corner(la, lb, lc), corner(lb, lc, la)), corner(lc, la, lb))
    return {
        "rms_distance": float(np.sqrt(np.mean(d ** 2))),
        "max_distance": float(np.max(np.abs(d))),
        "rms_normal_deg": float(np.sqrt(np.sum(area * angle ** 2) / np.sum(area))),
        "mean_radius_ratio": float(np.mean(ratio)),
        "min_angle_p5_deg": float(np.percentile(min_angle, 5)),
    }


def render(v, f, path, size=360, azimuth=0.6, elevation=0.45):
    """Flat-shaded z-buffer rendering, orthographic, one directional light."""
    ca, sa, ce, se = np.cos(azimuth), np.sin(azimuth), np.cos(elevation), np.sin(elevation)
    rot = np.array([[ca, -sa, 0], [sa * se, ca * se, ce], [-sa * ce, -ca * ce, se]])
    q = (v - CENTRE) @ rot.T
    scale = size / (N * 0.85)
    sx = q[:, 0] * scale + size / 2
    sy = size / 2 - q[:, 1] * scale
    depth = q[:, 2]
    img = np.full((size, size), 255.0)
    zbuf = np.full((size, size), -np.inf)
    light = np.array([0.3, 0.5, 0.81])
    light /= np.linalg.norm(light)
    tri = np.stack([np.stack([sx[f[:, k]], sy[f[:, k]], depth[f[:, k]]], axis=1) for k in range(3)], axis=1)
    n = np.cross(q[f[:, 1]] - q[f[:, 0]], q[f[:, 2]] - q[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    shade = 40 + 200 * np.abs(n @ light)
    for t in range(len(f)):
        p = tri[t]
        x0, x1 = int(max(np.floor(p[:, 0].min()), 0)), int(min(np.ceil(p[:, 0].max()), size - 1))
        y0, y1 = int(max(np.floor(p[:, 1].min()), 0)), int(min(np.ceil(p[:, 1].max()), size - 1))
        if x1 < x0 or y1 < y0:
            continue
        xs, ys = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = p
        det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        if abs(det) < 1e-12:
            continue
        l0 = ((by - cy) * (xs - cx) + (cx - bx) * (ys - cy)) / det
        l1 = ((cy - ay) * (xs - cx) + (ax - cx) * (ys - cy)) / det
        l2 = 1 - l0 - l1
        inside = (l0 >= 0) & (l1 >= 0) & (l2 >= 0)
        z = l0 * az + l1 * bz + l2 * cz
        sub = zbuf[y0:y1 + 1, x0:x1 + 1]
        win = inside & (z > sub)
        sub[win] = z[win]
        img[y0:y1 + 1, x0:x1 + 1][win] = shade[t]
    write_png(path, img.astype(np.uint8))


def write_png(path, gray):
    h, w = gray.shape
    raw = b"".join(b"\x00" + gray[r].tobytes() for r in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("saddle")
    ap.add_argument("--out", default=None, help="directory for the PNGs (default: none)")
    ap.add_argument("--iterations", type=int, nargs="+", default=[0, 10, 40])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print("| shape | --smooth | RMS distance | largest distance | RMS normal error | mean 2r/R | 5th pct. smallest angle |")
        print("|---|---|---|---|---|---|---|")
        for name, field in (("sphere", sphere_field), ("torus", torus_field)):
            vol = os.path.join(tmp, name + ".raw")
            label_map(field).tofile(vol)
            for it in args.iterations:
                v, f = extract(args.saddle, vol, os.path.join(tmp, f"{name}{it}.ply"), it)
                m = measures(name, v, f)
                print(f"| {name} | {it} | {m['rms_distance']:.3f} | {m['max_distance']:.3f} | "
                      f"{m['rms_normal_deg']:.1f}° | {m['mean_radius_ratio']:.3f} | {m['min_angle_p5_deg']:.1f}° |")
                if args.out and it in (args.iterations[0], args.iterations[-1]):
                    render(v, f, os.path.join(args.out, f"smooth-{name}-{it}.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
