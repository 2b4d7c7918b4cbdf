#!/usr/bin/env python3
"""Warm extraction (repeated calls in one process) with the working memory kept between calls
(saddle/extract.hpp, "Working memory kept between extractions"), against vtkFlyingEdges3D in
the same run and, optionally, a baseline build of saddle: median wall time of runs 2..N and
minor page faults per run, the retained working memory, and peak resident memory beyond the
volume. Each configuration runs in a fresh saddle_bench process; the methods alternate.

  bench/warm_reuse.py BUILD_DIR [--baseline OTHER_BUILD_DIR] [--volumes gyroid,sphere]
                      [--sizes 128,160,192,256] [--threads 1,2] [--repeat 9]
                      [--allocator system|keep] [--cache DIR] [--write]

--allocator system (the default here, unlike ratio_matrix.py) keeps glibc's defaults in the
warm runs: what the library's own retention does for a program that does not tune its
allocator; --allocator keep gives every method the fault-free warm runs of ratio_matrix.py.
Prints a Markdown table; --write also puts it between the BEGIN/END WARM REUSE markers of
bench/README.md.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import cache_args, cpu_model, load, option, replace_block, saddle_bench  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    if len(sys.argv) < 2 or sys.argv[1].startswith("--"):
        print(__doc__, file=sys.stderr)
        return 2
    builds = [("saddle", sys.argv[1])]
    if "--baseline" in sys.argv:
        builds.insert(0, ("saddle (baseline)", option("--baseline", "")))
    volumes = option("--volumes", "gyroid,sphere").split(",")
    sizes = [int(s) for s in option("--sizes", "128,160,192,256").split(",")]
    threads = [int(t) for t in option("--threads", "1,2").split(",")]
    repeat = option("--repeat", "9")
    allocator = option("--allocator", "system")
    cache = cache_args()
    before = load()
    rows = []
    for volume in volumes:
        for n in sizes:
            for t in threads:
                base = ["--volume", volume, "--n", str(n), "--threads", str(t), "--repeat", repeat,
                        "--allocator", allocator] + cache
                runs = {}
                for label, build in builds:
                    runs[label] = saddle_bench(os.path.join(build, "bench", "saddle_bench"), base + ["--method", "saddle"])
                runs["FlyingEdges"] = saddle_bench(os.path.join(builds[-1][1], "bench", "saddle_bench"),
                                                   base + ["--method", "vtk-flying-edges"])
                for label, d in runs.items():
                    if d is None:
                        continue
                    extra = d["peak_rss_bytes"] - d["rss_before_bytes"]
                    rows.append((f"{volume} {n}³", t, label, d["median_seconds"] * 1e3, d.get("median_faults", -1),
                                 d.get("retained_bytes", 0), extra, d["triangles"], d.get("max_faults", -1),
                                 d.get("median_major_faults", 0)))
                    print(f"{volume} {n}³ t{t} {label:18} {d['median_seconds'] * 1e3:8.1f} ms "
                          f"{d.get('median_faults', -1):6} faults/run", file=sys.stderr, flush=True)
    after = load()
    how = ("glibc's defaults" if allocator == "system" else
           "glibc told to keep freed memory after the cold run, one untimed settle run")
    lines = [f"Measured on {cpu_model()}, {os.cpu_count()} hardware threads; warm = median of runs 2..{repeat} "
             f"in one process ({how}); load average (1 min) {before[0]} before and {after[0]} after.", "",
             "| volume | threads | method | warm ms | minor faults per run (median; most) | major faults | "
             "retained working memory | peak RSS beyond the volume |",
             "|---|---|---|---|---|---|---|---|"]
    for label, t, method, ms, faults, kept, extra, _, most, major in rows:
        lines.append(f"| {label} | {t} | {method} | {ms:.1f} | {faults}; {most} | {major} | "
                     f"{kept / 2**20:.1f} MiB | {extra / 2**20:.1f} MiB |")
    print("\n".join(lines))
    if "--write" in sys.argv:
        replace_block(os.path.join(HERE, "README.md"), "WARM REUSE", lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
