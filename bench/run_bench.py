#!/usr/bin/env python3
"""Runs saddle_bench over the benchmark matrix, each configuration in a fresh process, and
writes the results table into bench/README.md (between the BEGIN/END RESULTS markers).

  bench/run_bench.py BUILD_DIR [--quick] [--repeat 5]

Reported per configuration: median warm time, the cold time (first run in a fresh process),
triangles per second, the peak resident memory of the process minus the resident memory
before extraction (the extraction's own memory: output and working set), the ratio to VTK's
FlyingEdges3D at the same thread count, and the ratio to the read-bandwidth bound (the
time to read the samples once at the bandwidth measured here), and the page faults of the
cold run and the most of any warm run. Warm runs are saddle_bench's fair ones (glibc keeps
freed memory after the cold run, one untimed settle run, for every method: bench/README.md,
"Fair warm runs").
"""
import json, os, platform, subprocess, sys, time, statistics, datetime

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import replace_block  # noqa: E402

def run(exe, args):
    out = subprocess.run([exe] + args, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])

def bandwidth_gbs():
    # Reads a 256 MiB buffer a few times (numpy-free): a rough read-bandwidth figure.
    buf = bytearray(256 << 20)
    t = time.perf_counter(); b = bytes(buf); t = time.perf_counter() - t  # copy: read + write
    return 2 * len(buf) / t / 1e9

def main():
    build = sys.argv[1]
    quick = "--quick" in sys.argv
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
    exe = os.path.join(build, "bench", "saddle_bench")
    here = os.path.dirname(os.path.abspath(__file__))
    real_dir = os.path.abspath(os.path.join(here, "..", "tests", "data", "real"))
    synthetic = ["sphere", "gyroid", "marschner-lobb", "smoothed-noise", "white-noise"]
    sizes = [128] if quick else [128, 256]
    configs = [(v, n) for n in sizes for v in synthetic]
    if not quick:
        configs.append(("sphere", 512))
    real = ["bucky/Bucky.raw", "nucleon/nucleon.nrrd", "headsq/quarter.nhdr", "HeadMRVolume/HeadMRVolume.mhd",
            "frogtissue/frogtissue.mhd", "ironProt/ironProt.vtk", "carotid/carotid.vtk", "hydrogen/hydrogen.vti",
            "avg152T1/avg152T1_RL_nifti.nii.gz"]
    real_iso = {"bucky/Bucky.raw": 128, "nucleon/nucleon.nrrd": 128, "headsq/quarter.nhdr": 1150,
                "HeadMRVolume/HeadMRVolume.mhd": 100, "frogtissue/frogtissue.mhd": 2.5, "ironProt/ironProt.vtk": 128,
                "carotid/carotid.vtk": 200, "hydrogen/hydrogen.vti": 0.05, "avg152T1/avg152T1_RL_nifti.nii.gz": 100}
    for r in real:
        configs.append((os.path.join(real_dir, r), 0))
    methods = ["saddle", "greedy", "mc", "vtk-flying-edges", "vtk-marching-cubes"]
    rows = []
    for volume, n in configs:
        for threads in (1, 2):
            for m in methods:
                # vtkMarchingCubes merges points through a locator: minutes per run on 256³
                # white noise (53 M triangles); it is measured at 128³.
                if m == "vtk-marching-cubes" and volume == "white-noise" and n >= 256:
                    continue
                args = ["--volume", volume, "--method", m, "--threads", str(threads), "--repeat", str(repeat)]
                if n:
                    args += ["--n", str(n)]
                if not n:
                    args += ["--iso", str(real_iso[os.path.relpath(volume, real_dir)])]
                try:
                    d = run(exe, args)
                except subprocess.CalledProcessError as e:
                    print("skipped", volume, m, threads, e.stderr.strip(), file=sys.stderr)
                    continue
                d["label"] = (os.path.relpath(volume, real_dir) if not n else f"{volume} {n}³")
                rows.append(d)
                print(f'{d["label"]:28} {m:20} t{threads} {d["median_seconds"]*1e3:9.1f} ms {d["triangles"]:>10}', flush=True)
    # Octree: second threshold on a sparse surface (sphere 512³), through the octree and by a scan.
    octree = []
    if not quick:
        for use_octree in (False, True):
            args = ["--volume", "sphere", "--n", "512", "--method", "saddle", "--threads", "1", "--repeat", str(repeat),
                    "--iso", "7.5"]
            if use_octree:
                args.append("--octree")
            octree.append(run(exe, args))
    bw = bandwidth_gbs()
    write_readme(here, rows, octree, bw, quick)

def write_readme(here, rows, octree, bw, quick):
    fe = {(r["label"], r["threads"]): r for r in rows if r["method"] == "vtk-flying-edges"}
    lines = []
    cpu = "unknown CPU"
    try:
        for l in open("/proc/cpuinfo"):
            if l.startswith("model name"):
                cpu = l.split(":", 1)[1].strip(); break
    except OSError:
        pass
    lines.append(f"Measured {datetime.date.today().isoformat()} on {cpu}, {os.cpu_count()} hardware threads, "
                 f"{platform.system()} {platform.release()}; read bandwidth ~{bw:.1f} GB/s (copy test). "
                 "Extraction only; median of the warm runs (runs 2..N in one process, after one untimed settle "
                 "run, glibc keeping freed memory for every method); cold = the first run in a fresh process.")
    lines.append("")
    lines.append("| volume | method | threads | median ms | cold ms | triangles | Mtri/s | extra memory MB | × FlyingEdges | "
                 "× read bound | faults: warm (most) / cold |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        ref = fe.get((r["label"], r["threads"]))
        ratio = f'{r["median_seconds"] / ref["median_seconds"]:.2f}' if ref else "–"
        bound = r["volume_bytes"] / (bw * 1e9)
        extra = (r["peak_rss_bytes"] - r["rss_before_bytes"]) / 1e6
        rate = r["triangles"] / r["median_seconds"] / 1e6 if r["median_seconds"] > 0 else 0
        lines.append(f'| {r["label"]} | {r["method"]} | {r["threads"]} | {r["median_seconds"]*1e3:.1f} | '
                     f'{r["cold_seconds"]*1e3:.1f} | {r["triangles"]:,} | {rate:.1f} | {extra:.0f} | {ratio} | '
                     f'{r["median_seconds"] / bound:.0f} | {r.get("max_faults", "–")} / {r.get("cold_faults", "–")} |')
    if octree:
        scan, tree = octree
        lines.append("")
        lines.append(f'Second threshold on sphere 512³ (iso 7.5, saddle, 1 thread): plain scan '
                     f'{scan["median_seconds"]*1e3:.1f} ms, through the min–max octree {tree["median_seconds"]*1e3:.1f} ms '
                     f'({scan["median_seconds"]/tree["median_seconds"]:.1f}× faster; octree built once in '
                     f'{tree["octree_seconds"]*1e3:.1f} ms).')
    replace_block(os.path.join(here, "README.md"), "RESULTS", lines)

if __name__ == "__main__":
    main()
