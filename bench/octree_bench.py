#!/usr/bin/env python3
"""A second threshold through the min-max octree against a plain scan of the same threshold:
saddle_bench in-memory, sphere 512³ (iso 7.5: a sparse surface, what the octree is for) and
gyroid (a dense one, where it cannot pay), on 1 and 2 threads.

  bench/octree_bench.py BUILD_DIR [--baseline OTHER_SADDLE_BENCH] [--n 512] [--gyroid-n 256]
                        [--repeat 7] [--rounds 3] [--allocator keep|system] [--cache DIR]
                        [--out PREFIX]

Each configuration runs --rounds times in fresh processes, interleaved (plain, octree, the
plain scan at an empty threshold, and the baseline's octree when given), each process timing
--repeat extractions; a time is the median over rounds of each process's median warm run.
`saddle_bench --octree` builds the Extractor once (its octree_build_seconds, the NaN/Inf scan
included, is the build time reported) and times Extractor::extract, so every timed run is a
further threshold. Warm runs as in ratio_matrix.py (--allocator keep: no run refaults its
output). The plain scan at an empty threshold (no crossed cell) is the part of a plain scan
that the octree can save — the NaN/Inf scan and the colouring of every cell; the rest, the
crossed cells' vertices and triangles, every path pays, so plain / (plain − empty) bounds what
any octree query can gain over the plain scan. Rewrites the table between the BEGIN/END OCTREE
markers of bench/README.md (--out PREFIX: PREFIX.json and PREFIX.md instead).
"""
import datetime
import json
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import cache_args, cpu_model, load, option, outputs, saddle_bench, warm_cpu_seconds  # noqa: E402

EMPTY = "1e30"  # above every sample: no crossed cell


def main():
    if len(sys.argv) < 2 or sys.argv[1].startswith("--"):
        print(__doc__, file=sys.stderr)
        return 2
    exe = os.path.join(sys.argv[1], "bench", "saddle_bench")
    baseline = option("--baseline", None)
    n = int(option("--n", "512"))
    gyroid_n = int(option("--gyroid-n", "256"))
    repeat = option("--repeat", "7")
    rounds = int(option("--rounds", "3"))
    allocator = option("--allocator", "keep")
    cache = cache_args()
    json_path, write = outputs("octree_bench.json", "OCTREE")
    configs = [("sphere", n, "7.5"), ("gyroid", gyroid_n, "0")]
    load_before = load()
    rows = []
    for volume, size, iso in configs:
        for threads in (1, 2):
            base = ["--volume", volume, "--n", str(size), "--method", "saddle", "--threads", str(threads),
                    "--repeat", repeat, "--allocator", allocator] + cache
            args = base + ["--iso", iso]
            runs = {"plain": [], "octree": [], "empty": [], "baseline": []}
            for _ in range(rounds):
                for key, exe_of, extra in (("plain", exe, args), ("octree", exe, args + ["--octree"]),
                                           ("empty", exe, base + ["--iso", EMPTY]),
                                           ("baseline", baseline, args + ["--octree"])):
                    if exe_of:
                        d = saddle_bench(exe_of, extra)
                        if d is not None:
                            runs[key].append(d)
            med = {k: statistics.median(r["median_seconds"] for r in v) for k, v in runs.items() if v}
            cpu = {k: statistics.median(warm_cpu_seconds(r) for r in v) for k, v in runs.items() if v and "runs" in v[0]}
            faults = {k: max(r.get("max_faults", 0) for r in v) for k, v in runs.items() if v}
            build_s = {k: statistics.median(r["octree_seconds"] for r in v) for k, v in runs.items()
                       if v and k in ("octree", "baseline")}
            tree = runs["octree"][0]
            cells = (size - 1) ** 3
            row = {"volume": f"{volume} {size}³", "threads": threads, "triangles": tree["triangles"],
                   "plain_ms": med["plain"] * 1e3, "octree_ms": med["octree"] * 1e3, "empty_ms": med["empty"] * 1e3,
                   "plain_cpu_ms": cpu["plain"] * 1e3, "octree_cpu_ms": cpu["octree"] * 1e3,
                   "empty_cpu_ms": cpu["empty"] * 1e3, "plain_faults": faults["plain"], "octree_faults": faults["octree"],
                   "build_ms": build_s["octree"] * 1e3, "bytes_per_cell": tree.get("octree_bytes", 0) / cells,
                   "volume_bytes_per_cell": tree["volume_bytes"] / size ** 3, "processes": runs}
            if "baseline" in med:
                row["baseline_ms"] = med["baseline"] * 1e3
                row["baseline_build_ms"] = build_s["baseline"] * 1e3
                row["baseline_faults"] = faults["baseline"]
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "processes"}), flush=True)
    load_after = load()
    with open(json_path, "w") as f:
        json.dump({"cpu": cpu_model(), "date": datetime.date.today().isoformat(), "allocator": allocator,
                   "load_before": load_before, "load_after": load_after, "rows": rows}, f, indent=1)
    how = ("glibc told to keep freed memory after the cold run, one untimed settle run" if allocator == "keep"
           else "glibc's defaults")
    lines = [f"Measured {datetime.date.today().isoformat()} on {cpu_model()}, {os.cpu_count()} hardware threads, "
             f"load average {load_before[0]} before and {load_after[0]} after; medians of {rounds} fresh processes × "
             f"{repeat} runs each, warm runs ({how}; `bench/octree_bench.py`).", ""]
    head = ("| volume | threads | triangles | plain scan ms | octree query ms | × faster | × faster by CPU time | "
            "plain scan at an empty threshold ms | bound: plain / (plain − empty) | most faults in a warm run: "
            "plain / query | octree build ms |")
    rule = "|---|---|---|---|---|---|---|---|---|---|---|"
    if baseline:
        head += " before: query ms | before: × faster | before: build ms | before: most faults |"
        rule += "---|---|---|---|"
    head += " octree bytes per cell (the volume's) |"
    rule += "---|"
    lines += [head, rule]
    for r in rows:
        shared = r["plain_ms"] - r["empty_ms"]
        bound = f'{r["plain_ms"] / shared:.2f}' if shared > 0 else "–"
        line = (f'| {r["volume"]} | {r["threads"]} | {r["triangles"]:,} | {r["plain_ms"]:.1f} | {r["octree_ms"]:.1f} | '
                f'{r["plain_ms"] / r["octree_ms"]:.2f} | {r["plain_cpu_ms"] / r["octree_cpu_ms"]:.2f} | '
                f'{r["empty_ms"]:.1f} | {bound} | {r["plain_faults"]:,} / {r["octree_faults"]:,} | {r["build_ms"]:.1f} |')
        if baseline:
            line += (f' {r["baseline_ms"]:.1f} | {r["plain_ms"] / r["baseline_ms"]:.2f} | '
                     f'{r["baseline_build_ms"]:.1f} | {r["baseline_faults"]:,} |')
        line += f' {r["bytes_per_cell"]:.3f} ({r["volume_bytes_per_cell"]:.0f}) |'
        lines.append(line)
    write(lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
