#!/usr/bin/env python3
"""saddle against VTK's vtkFlyingEdges3D over the size matrix of the speed targets: sphere,
gyroid, Marschner–Lobb and smoothed noise at 64³ … 512³, white noise, and the real volumes of
tests/data/real, on 1 and 2 threads, warm and cold. Each configuration runs in a fresh
saddle_bench process (extraction only, float32 samples for both); the two methods alternate,
so that a change in the machine's load reaches both.

  bench/ratio_matrix.py BUILD_DIR [--repeat 5] [--sizes 64,96,128,160,192,256,512] [--quick]

Writes bench/ratio_matrix.json (every measurement, the CPU model, the load average before and
after) and the table between the BEGIN/END RATIO MATRIX markers of bench/README.md. A ratio is
saddle's time over FlyingEdges' time in the same run: below 1 saddle is faster.
"""
import datetime
import json
import os
import platform
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import cpu_model, load, option, replace_block, saddle_bench  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REAL_DIR = os.path.abspath(os.path.join(HERE, "..", "tests", "data", "real"))
SMOOTH = ["sphere", "gyroid", "marschner-lobb", "smoothed-noise"]
REAL_ISO = {"bucky/Bucky.raw": 128, "nucleon/nucleon.nrrd": 128, "headsq/quarter.nhdr": 1150,
            "HeadMRVolume/HeadMRVolume.mhd": 100, "frogtissue/frogtissue.mhd": 2.5, "ironProt/ironProt.vtk": 128,
            "carotid/carotid.vtk": 200, "hydrogen/hydrogen.vti": 0.05, "avg152T1/avg152T1_RL_nifti.nii.gz": 100}
METHODS = ["saddle", "vtk-flying-edges"]


def configs(sizes, quick):
    out = [(v, n) for v in SMOOTH for n in sizes]
    out += [("white-noise", n) for n in ([128] if quick else [64, 128, 256])]
    if not quick:
        out += [(r, 0) for r in REAL_ISO]
    return out


def measure(build):
    exe = os.path.join(build, "bench", "saddle_bench")
    quick = "--quick" in sys.argv
    sizes = [int(s) for s in option("--sizes", "64,128" if quick else "64,96,128,160,192,256,512").split(",")]
    repeat = int(option("--repeat", "5"))
    data = {"cpu": cpu_model(), "hardware_threads": os.cpu_count(), "system": f"{platform.system()} {platform.release()}",
            "date": datetime.date.today().isoformat(), "repeat": repeat, "load_before": load(), "rows": []}
    for volume, n in configs(sizes, quick):
        for threads in (1, 2):
            for m in METHODS:
                # 512³ runs take seconds each: three per process (two warm) keep the matrix short.
                r = str(min(repeat, 3) if n >= 512 else repeat)
                args = ["--method", m, "--threads", str(threads), "--repeat", r]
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
                      f'cold {d["cold_seconds"] * 1e3:9.1f} ms {d["triangles"]:>11,}', flush=True)
    data["load_after"] = load()
    with open(os.path.join(HERE, "ratio_matrix.json"), "w") as f:
        json.dump(data, f, indent=1)
    return data


def table(data):
    by = {(r["label"], r["method"], r["threads"]): r for r in data["rows"]}
    labels = list(dict.fromkeys(r["label"] for r in data["rows"]))
    lines = [f'Measured {data["date"]} on {data["cpu"]}, {data["hardware_threads"]} hardware threads, '
             f'{data["system"]}; saddle over vtkFlyingEdges3D, each in a fresh process: warm = median of runs '
             f'2..{data["repeat"]} (2..3 at 512³), cold = the first run; load average (1 min) '
             f'{data["load_before"][0]} before and {data["load_after"][0]} after the run.', "",
             "| volume | triangles (saddle) | ns/triangle (1 thread) | 1 thread warm | 1 thread cold | 2 threads warm | 2 threads cold |",
             "|---|---|---|---|---|---|---|"]
    met = {1: [0, 0], 2: [0, 0]}
    for label in labels:
        cells = []
        s1 = by.get((label, "saddle", 1))
        for threads in (1, 2):
            s, f = by.get((label, "saddle", threads)), by.get((label, "vtk-flying-edges", threads))
            for key in ("median_seconds", "cold_seconds"):
                if s and f and f[key] > 0:
                    ratio = s[key] / f[key]
                    cells.append(f"{ratio:.2f}")
                    met[threads][1] += 1
                    met[threads][0] += ratio <= (0.8 if threads == 1 else 1.0)
                else:
                    cells.append("–")
        ns = f'{s1["median_seconds"] / s1["triangles"] * 1e9:.1f}' if s1 and s1["triangles"] else "–"
        tris = f'{s1["triangles"]:,}' if s1 else "–"
        lines.append(f"| {label} | {tris} | {ns} | " + " | ".join(cells) + " |")
    lines += ["", f"Targets met (ratio ≤ 0.8 on 1 thread, ≤ 1.0 on 2 threads, warm and cold counted apart): "
                  f"{met[1][0]} of {met[1][1]} on 1 thread, {met[2][0]} of {met[2][1]} on 2 threads."]
    return lines


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    data = measure(sys.argv[1])
    replace_block(os.path.join(HERE, "README.md"), "RATIO MATRIX", table(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
