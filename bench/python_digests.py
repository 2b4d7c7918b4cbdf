#!/usr/bin/env python3
"""Digests of saddle.marching_cubes's four arrays over sample types, memory orders, views,
options and thread counts, one line per combination, to compare before and after a change
that must keep the bytes (the four digests of a combination must agree for every thread count,
or the script stops):

  PYTHONPATH=build/python bench/python_digests.py > digests.txt
"""
import hashlib
import os

import numpy as np
import saddle

REAL = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "data", "real")


def real(path, **layout):
    return np.ascontiguousarray(saddle.read_volume(os.path.join(REAL, path), **layout).samples).copy()


def gyroid(n):
    z, y, x = np.mgrid[:n, :n, :n].astype(np.float64) * (2 * np.pi / 11.3)
    return np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x)


def digest(out):
    h = hashlib.sha256()
    for a in out:
        h.update(str(a.dtype).encode()); h.update(str(a.shape).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


cases = []
g = gyroid(23)
iron = real("ironProt/ironProt.vtk")
bucky = real("bucky/Bucky.raw", dims=(32, 32, 32), dtype="uint8")
for dt in ("float32", "float64", "int16", "int32", "uint16", "uint32"):
    a = (g * 1000).astype(dt) if dt[0] != "f" else g.astype(dt)
    lev = 100.5 if dt[0] != "f" else 0.1
    if dt[0] == "u":
        a = (g * 1000 + 1000).astype(dt); lev = 1100.5
    cases.append((f"gyroid {dt}", a, lev, {}))
cases.append(("gyroid int8", (g * 100).astype(np.int8), 10.5, {}))
cases.append(("gyroid uint8", (g * 100 + 120).astype(np.uint8), 130.5, {}))
cases.append(("gyroid bool", g > 0.1, None, {}))
g32 = g.astype(np.float32)
cases.append(("gyroid F order", np.asfortranarray(g32), 0.1, {}))
cases.append(("gyroid reversed", g32[::-1, :, ::-1], 0.1, {}))
cases.append(("gyroid transposed", g32.transpose(2, 0, 1), 0.1, {}))
cases.append(("gyroid strided", g32[1::2, :, 1:-1], 0.1, {}))
cases.append(("gyroid step2", g32, 0.1, {"step_size": 2}))
cases.append(("gyroid step3", g32, 0.1, {"step_size": 3}))
cases.append(("gyroid spacing", g32, 0.1, {"spacing": (0.5, 1.0, 2.0)}))
cases.append(("gyroid mask", g32, 0.1, {"mask": g32 > -0.5}))
cases.append(("gyroid ascent", g32, 0.1, {"gradient_direction": "ascent"}))
cases.append(("gyroid greedy", g32, 0.1, {"method": "greedy"}))
cases.append(("gyroid mc", g32, 0.1, {"method": "mc"}))
cases.append(("gyroid nodegen", g32, 0.1, {"allow_degenerate": False}))
cases.append(("gyroid default level", g32, None, {}))
cases.append(("ironProt", iron, 128.5, {}))
cases.append(("ironProt default level", iron, None, {}))
cases.append(("ironProt F", np.asfortranarray(iron), 128.5, {}))
cases.append(("bucky", bucky, 128.5, {}))
cases.append(("bucky ascent", bucky, 128.5, {"gradient_direction": "ascent"}))
cases.append(("bucky mask", bucky, 128.5, {"mask": bucky > 3}))
for name in ("headsq/quarter.nhdr", "HeadMRVolume/HeadMRVolume.mhd"):
    v = real(name)
    lev = 1150.5 if "headsq" in name else 100.5
    cases.append((name, v, lev, {}))
tiny = (np.indices((8, 8, 8)).sum(0) % 5).astype(np.float32)
cases.append(("tiny", tiny, 2.5, {}))
cases.append(("2x2x2", np.array([[[0, 1], [0, 0]], [[0, 0], [0, 2]]], np.float32), 0.5, {}))
for name, a, lev, kw in cases:
    ds = set()
    for t in (1, 2, 3, 0):
        ds.add(digest(saddle.marching_cubes(a, lev, threads=t, **kw)))
    if len(ds) != 1:
        raise SystemExit(f"{name}: the thread counts give different arrays: {sorted(ds)}")
    print(f"{name}: {ds.pop()}")
# saddle.extract with normals and values
for t in (1, 2):
    m = saddle.extract(g32, 0.1, normals=True, values=True, threads=t)
    print(f"extract t{t}:", digest((m.vertices, m.faces, m.normals, m.values)))
