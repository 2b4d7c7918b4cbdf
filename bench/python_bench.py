#!/usr/bin/env python3
"""saddle.marching_cubes against scikit-image's marching_cubes (lewiner) and VTK's
vtkFlyingEdges3D (through vtk.util.numpy_support), on the same NumPy arrays.

  PYTHONPATH=build/python bench/python_bench.py [--quick] [--repeat 5] [--json OUT]

Each (volume, tool, threads) runs in a fresh process: a first call, then `repeat` timed calls;
reported are the median time of those and, for the first call, the peak resident memory of
the process (VmHWM, reset once the volume is built) minus its resident memory before the call:
the call's own memory (outputs, conversions, working set), as a script that meshes one volume
sees it. Memory is measured twice, in two processes: `extra_mb` after one call of the same
tool on an 8^3 volume (the library's code is then paged in and its one-time set-up done, so
what remains is the call's allocations), and `cold_mb` for the very first call of the process
(which also counts the pages of the tool's compiled code it is the first to touch: file-backed
memory that every process using the library shares; `cold_code_mb` is that part, the growth of
the resident file-backed pages over the call, and the table's "less code pages" column the
first call's memory without it). Every tool returns what scikit-image
returns — vertices, faces, normals as NumPy arrays — so the conversions each needs are timed
with it:

  saddle    saddle.marching_cubes(volume, level)                    (normals always computed)
  skimage   skimage.measure.marching_cubes(volume, level, method='lewiner')   (one thread)
  vtk       numpy_to_vtk into a vtkImageData, vtkFlyingEdges3D with ComputeNormals on, then
            vtk_to_numpy of points, triangles and normals (vtkSMPTools threads)

Volumes: sphere and gyroid (synthetic float32) and the real volumes of tests/data/real in
their own sample types (scikit-image converts to float32 itself, which is timed).
"""
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import cpu_model  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REAL = os.path.join(HERE, "..", "tests", "data", "real")

# name -> (reader expression, level)
VOLUMES = {
    "sphere-128": ("synthetic('sphere', 128)", 0.0),
    "gyroid-128": ("synthetic('gyroid', 128)", 0.1),
    "sphere-256": ("synthetic('sphere', 256)", 0.0),
    "gyroid-256": ("synthetic('gyroid', 256)", 0.1),
    "headsq (CT, uint16)": ("real('headsq/quarter.nhdr')", 1150.5),
    "HeadMRVolume (MR, uint8)": ("real('HeadMRVolume/HeadMRVolume.mhd')", 100.5),
    "bucky (uint8)": ("real('bucky/Bucky.raw', dims=(32, 32, 32), dtype='uint8')", 128.5),
    "ironProt (uint8)": ("real('ironProt/ironProt.vtk')", 128.5),
    "avg152T1 (MRI, uint8)": ("real('avg152T1/avg152T1_RL_nifti.nii.gz')", 100.5),
}

CHILD = r"""
import os, resource, statistics, sys, time, json
import numpy as np
import saddle

REAL = %(real)r

def synthetic(kind, n):
    z, y, x = np.mgrid[:n, :n, :n].astype(np.float32)
    if kind == "sphere":
        c = (n - 1) / 2 + 0.123
        return (0.4 * n) ** 2 - ((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2)
    w = np.float32(2 * np.pi * 8 / n)
    x, y, z = x * w, y * w, z * w
    return np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x)

def real(path, **layout):
    # The samples saddle reads (a copy, so that the Volume object does not count).
    return np.ascontiguousarray(saddle.read_volume(os.path.join(REAL, path), **layout).samples).copy()

volume = %(volume)s
level = %(level)r
tool, threads, repeat = %(tool)r, %(threads)d, %(repeat)d

if tool == "saddle":
    def run():
        return saddle.marching_cubes(volume, level, threads=threads)
elif tool == "skimage":
    from skimage.measure import marching_cubes
    def run():
        return marching_cubes(volume, level, method="lewiner")
else:
    import vtk
    from vtk.util import numpy_support
    vtk.vtkSMPTools.Initialize(threads)
    def run():
        image = vtk.vtkImageData()
        nz, ny, nx = volume.shape
        image.SetDimensions(nx, ny, nz)
        flat = np.ascontiguousarray(volume).reshape(-1)
        image.GetPointData().SetScalars(numpy_support.numpy_to_vtk(flat, deep=0))
        fe = vtk.vtkFlyingEdges3D()
        fe.SetInputData(image)
        fe.SetValue(0, level)
        fe.ComputeNormalsOn()
        fe.ComputeGradientsOff()
        fe.ComputeScalarsOff()
        fe.Update()
        out = fe.GetOutput()
        verts = numpy_support.vtk_to_numpy(out.GetPoints().GetData())[:, ::-1]   # to (z, y, x)
        faces = numpy_support.vtk_to_numpy(out.GetPolys().GetConnectivityArray()).reshape(-1, 3)
        normals = numpy_support.vtk_to_numpy(out.GetPointData().GetNormals())[:, ::-1]
        return verts, faces, normals, fe

def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096

def peak_rss():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024

def file_rss():
    # Resident file-backed pages (the code and read-only data of the libraries mapped).
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("RssFile:"):
                return int(line.split()[1]) * 1024

if %(warm)r:
    # One call on a small volume of the same sample type first (a surface through every
    # cell), so that the code is paged in and one-time set-up done.
    whole, saved = volume, level
    volume, level = (np.indices((8, 8, 8)).sum(0) %% 5).astype(whole.dtype), 2.5
    run()
    volume, level = whole, saved
    del whole

# Memory: the first call on this volume, from a high-water mark reset once the volume is
# built (Linux: 5 resets it); later calls would reuse what the allocator kept from it. The
# heap's free pages (the temporaries that built the volume) go back to the system first:
# otherwise a call would reuse them without raising the mark, and count less than it uses.
import ctypes
ctypes.CDLL("libc.so.6").malloc_trim(0)
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")
base, base_file = rss(), file_rss()
result = run()
peak = peak_rss()
code = file_rss() - base_file
triangles = len(result[1])
del result
times = []
for _ in range(repeat):
    t = time.perf_counter()
    result = run()
    times.append(time.perf_counter() - t)
    del result
print(json.dumps({"median": statistics.median(times) if times else None, "triangles": triangles,
                  "extra_mb": (peak - base) / 1e6, "code_mb": code / 1e6}))
"""


def child(volume, tool, threads, repeat, warm):
    expr, level = VOLUMES[volume]
    code = CHILD % {"real": REAL, "volume": expr, "level": level, "tool": tool, "threads": threads,
                    "repeat": repeat, "warm": warm}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{volume} {tool} {threads}: {out.stderr.strip()}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(volume, tool, threads, repeat):
    r = child(volume, tool, threads, repeat, True)
    cold = child(volume, tool, threads, 0, False)
    r["cold_mb"], r["cold_code_mb"] = cold["extra_mb"], cold["code_mb"]
    return r



def main():
    quick = "--quick" in sys.argv
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
    volumes = [v for v in VOLUMES if not (quick and "256" in v)]
    rows = []
    for volume in volumes:
        for threads in (1, 2):
            r = {"volume": volume, "threads": threads}
            for tool in ("saddle", "skimage", "vtk"):
                if tool == "skimage" and threads == 2:
                    r["skimage"] = rows[-1]["skimage"]   # single-threaded: the 1-thread figure
                    continue
                r[tool] = measure(volume, tool, threads, repeat)
            rows.append(r)
            s, k, v = r["saddle"], r["skimage"], r["vtk"]
            print(f"| {volume} | {threads} | {s['median'] * 1e3:.1f} | {k['median'] * 1e3:.1f} | "
                  f"{v['median'] * 1e3:.1f} | {k['median'] / s['median']:.1f}x | {s['median'] / v['median']:.2f} | "
                  f"{s['extra_mb']:.1f} / {k['extra_mb']:.1f} / {v['extra_mb']:.1f} | "
                  f"{s['cold_mb']:.1f} / {k['cold_mb']:.1f} / {v['cold_mb']:.1f} | "
                  f"{s['cold_mb'] - s['cold_code_mb']:.1f} / {k['cold_mb'] - k['cold_code_mb']:.1f} / "
                  f"{v['cold_mb'] - v['cold_code_mb']:.1f} | "
                  f"{s['triangles']:,} / {k['triangles']:,} / {v['triangles']:,} |", flush=True)
    if "--json" in sys.argv:
        with open(sys.argv[sys.argv.index("--json") + 1], "w") as f:
            json.dump({"cpu": cpu_model(), "cores": os.cpu_count(), "repeat": repeat, "rows": rows}, f, indent=1)
    print(f"CPU: {cpu_model()}, {os.cpu_count()} logical CPUs, median of {repeat} warm runs")


if __name__ == "__main__":
    print("| volume | threads | saddle ms | skimage ms | VTK FE ms | skimage / saddle | saddle / VTK | "
          "extra MB saddle / skimage / VTK | first-call MB saddle / skimage / VTK | "
          "first-call MB less code pages saddle / skimage / VTK | triangles saddle / skimage / VTK |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    main()
