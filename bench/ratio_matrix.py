#!/usr/bin/env python3
"""saddle against VTK's vtkFlyingEdges3D over the size matrix of the speed targets: sphere,
gyroid, Marschner–Lobb and smoothed noise at 64³ … 512³, white noise, and the real volumes of
tests/data/real, on 1 and 2 threads, warm and cold. Each configuration runs in a fresh
saddle_bench process (extraction only, float32 samples for both); the two methods alternate,
so that a change in the machine's load reaches both.

  bench/ratio_matrix.py BUILD_DIR [--repeat 5] [--sizes 64,96,128,160,192,256,512] [--quick]
                        [--allocator keep|system] [--cache DIR] [--out PREFIX]

Cold = the first run in the process (glibc's defaults, as one `saddle extract` meets them).
Warm = the median of the later runs under --allocator keep (the default): after the cold run
saddle_bench tells glibc to keep freed memory and runs once untimed, for both methods alike, so
that no warm run faults its output or working storage in again (bench/README.md, "Fair warm
runs"). --allocator system keeps glibc's defaults (the harness before: warm runs then pay this
VM's page faults, ~14 µs each, whenever the allocator returned a block). Every run's minor and
major page faults and CPU time are in the JSON; the table shows the faults, checks the
thread counts and gives the 1-thread warm ratio by CPU time too (user + system time of the
process: on one thread it is the wall time less the waits for a loaded machine's cores, so a
run under load can be checked against it; on a quiet machine the two agree).

Repeats: --repeat timed runs per process below 256³, at most 3 at 256³ and 512³ and for white
noise 256³, at most 2 for smoothed noise 512³ (120 M triangles). Synthetic volumes are generated
once into --cache (default /tmp/saddle-bench-volumes, about 2.5 GB for the full matrix).

Writes bench/ratio_matrix.json (every measurement, the CPU model, the load average before and
after) and the table between the BEGIN/END RATIO MATRIX markers of bench/README.md; with
--out PREFIX, PREFIX.json and PREFIX.md instead. A ratio is saddle's time over FlyingEdges' time
in the same run: below 1 saddle is faster.
"""
import datetime
import json
import os
import platform
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import (cache_args, children_cpu_seconds, cpu_model, fault_pair, load, option, outputs,  # noqa: E402
                          saddle_bench, threads_check, warm_cpu_seconds)

HERE = os.path.dirname(os.path.abspath(__file__))
REAL_DIR = os.path.abspath(os.path.join(HERE, "..", "tests", "data", "real"))
SMOOTH = ["sphere", "gyroid", "marschner-lobb", "smoothed-noise"]
REAL_ISO = {"bucky/Bucky.raw": 128, "nucleon/nucleon.nrrd": 128, "headsq/quarter.nhdr": 1150,
            "HeadMRVolume/HeadMRVolume.mhd": 100, "frogtissue/frogtissue.mhd": 2.5, "ironProt/ironProt.vtk": 128,
            "carotid/carotid.vtk": 200, "hydrogen/hydrogen.vti": 0.05, "avg152T1/avg152T1_RL_nifti.nii.gz": 100}
METHODS = ["saddle", "vtk-flying-edges"]
# The targets: saddle over FlyingEdges on 1 and on 2 threads; white noise has its own.
TARGET = {1: 0.8, 2: 1.0}
WHITE_TARGET = 1.0


def configs(sizes, quick):
    out = [(v, n) for v in SMOOTH for n in sizes]
    out += [("white-noise", n) for n in ([128] if quick else [64, 128, 256])]
    if not quick:
        out += [(r, 0) for r in REAL_ISO]
    return out


def repeats(volume, n, repeat):
    if volume == "smoothed-noise" and n >= 512:
        return min(repeat, 2)
    if n >= 256:
        return min(repeat, 3)
    return repeat


def measure(build, json_path):
    exe = os.path.join(build, "bench", "saddle_bench")
    quick = "--quick" in sys.argv
    sizes = [int(s) for s in option("--sizes", "64,128" if quick else "64,96,128,160,192,256,512").split(",")]
    repeat = int(option("--repeat", "5"))
    allocator = option("--allocator", "keep")
    cache = cache_args()
    start, cpu0 = time.time(), children_cpu_seconds()
    data = {"cpu": cpu_model(), "hardware_threads": os.cpu_count(), "system": f"{platform.system()} {platform.release()}",
            "date": datetime.date.today().isoformat(), "repeat": repeat, "allocator": allocator,
            "load_before": load(), "rows": []}
    for volume, n in configs(sizes, quick):
        for threads in (1, 2):
            for m in METHODS:
                args = ["--method", m, "--threads", str(threads), "--repeat", str(repeats(volume, n, repeat)),
                        "--allocator", allocator] + cache
                if n:
                    args += ["--volume", volume, "--n", str(n)]
                else:
                    args += ["--volume", os.path.join(REAL_DIR, volume), "--iso", str(REAL_ISO[volume])]
                d = saddle_bench(exe, args)
                if d is None:
                    continue
                d["label"] = f"{volume} {n}³" if n else volume
                data["rows"].append(d)
                print(f'{d["label"]:34} {m:17} t{threads} {d["median_seconds"] * 1e3:9.1f} ms '
                      f'cold {d["cold_seconds"] * 1e3:9.1f} ms {d["triangles"]:>11,} '
                      f'faults warm {d["max_faults"]:>7,} cold {d["cold_faults"]:>9,}', flush=True)
    data["load_after"] = load()
    data["wall_seconds"] = time.time() - start
    data["children_cpu_seconds"] = children_cpu_seconds() - cpu0
    with open(json_path, "w") as f:
        json.dump(data, f, indent=1)
    return data


def table(data):
    by = {(r["label"], r["method"], r["threads"]): r for r in data["rows"]}
    labels = list(dict.fromkeys(r["label"] for r in data["rows"]))
    keep = data.get("allocator", "system") == "keep"
    warm_how = ("median of runs 2..N after one untimed settle run, glibc told to keep freed memory for both methods"
                if keep else "median of runs 2..N, glibc's defaults")
    lines = [f'Measured {data["date"]} on {data["cpu"]}, {data["hardware_threads"]} hardware threads, '
             f'{data["system"]}; saddle over vtkFlyingEdges3D, each in a fresh process: warm = {warm_how} '
             f'(N = {data["repeat"]}; 3 at 256³, 512³ and white noise 256³, 2 at smoothed noise 512³), cold = the '
             f'first run; load average (1 min) {data["load_before"][0]} before and {data["load_after"][0]} after '
             f'the run, which took {data.get("wall_seconds", 0) / 60:.1f} min.', "",
             "| volume | triangles (saddle) | ns/triangle (1 thread, warm) | 1 thread warm | 1 thread cold | "
             "2 threads warm | 2 threads cold | 1 thread warm, by CPU time | most faults in a warm run, saddle / FE "
             "(1; 2 threads) | cold-run faults, saddle / FE (1 thread) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    met = {}  # (group, threads, kind) -> [met, cells]

    def count(group, threads, kind, ratio):
        target = WHITE_TARGET if group == "white noise" else TARGET[threads]
        c = met.setdefault((group, threads, kind), [0, 0])
        c[1] += 1
        c[0] += ratio <= target

    for label in labels:
        group = "white noise" if label.startswith("white-noise") else "the others"
        cells = []
        s1 = by.get((label, "saddle", 1))
        for threads in (1, 2):
            s, f = by.get((label, "saddle", threads)), by.get((label, "vtk-flying-edges", threads))
            for key, kind in (("median_seconds", "warm"), ("cold_seconds", "cold")):
                if s and f and f[key] > 0:
                    ratio = s[key] / f[key]
                    cells.append(f"{ratio:.2f}")
                    count(group, threads, kind, ratio)
                else:
                    cells.append("–")
        f1 = by.get((label, "vtk-flying-edges", 1))
        cells.append(f"{warm_cpu_seconds(s1) / warm_cpu_seconds(f1):.2f}" if s1 and f1 and "runs" in s1 and "runs" in f1
                     and warm_cpu_seconds(f1) > 0 else "–")
        ns = f'{s1["median_seconds"] / s1["triangles"] * 1e9:.1f}' if s1 and s1["triangles"] else "–"
        tris = f'{s1["triangles"]:,}' if s1 else "–"
        warm_faults = "; ".join(fault_pair(by.get((label, "saddle", t)), by.get((label, "vtk-flying-edges", t)))
                                for t in (1, 2))
        cold_faults = fault_pair(s1, by.get((label, "vtk-flying-edges", 1)), "cold_faults")
        lines.append(f"| {label} | {tris} | {ns} | " + " | ".join(cells) + f" | {warm_faults} | {cold_faults} |")
    summary = []
    for group in ("the others", "white noise"):
        for threads in (1, 2):
            target = WHITE_TARGET if group == "white noise" else TARGET[threads]
            parts = [f"{kind} {met[(group, threads, kind)][0]} of {met[(group, threads, kind)][1]}"
                     for kind in ("warm", "cold") if (group, threads, kind) in met]
            if parts:
                summary.append(f"{group} on {threads} thread{'s' if threads > 1 else ''} (≤ {target}×): " + ", ".join(parts))
    rows = data["rows"]
    warm_max = {m: max((r["max_faults"] for r in rows if r["method"] == m and "max_faults" in r), default=0)
                for m in METHODS}
    major = sum(r.get("cold_major_faults", 0) + r.get("median_major_faults", 0) for r in rows)
    lines += ["", "Targets met: " + "; ".join(summary) + ".", "",
              f"Page faults (getrusage around each call): at most {warm_max['saddle']:,} (saddle) and "
              f"{warm_max['vtk-flying-edges']:,} (FlyingEdges) minor faults in any warm run; major faults in the cold "
              f"and median warm runs, all rows together: {major:,}.", "", threads_check(rows)]
    return lines


def main():
    if len(sys.argv) < 2 or sys.argv[1].startswith("--"):
        print(__doc__, file=sys.stderr)
        return 2
    json_path, write = outputs("ratio_matrix.json", "RATIO MATRIX")
    write(table(measure(sys.argv[1], json_path)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
