#!/usr/bin/env python3
"""A second threshold through the min-max octree against a plain scan of the same threshold:
saddle_bench in-memory, sphere 512³ (iso 7.5: a sparse surface, what the octree is for) and
gyroid (a dense one, where it cannot pay), on 1 and 2 threads.

  bench/octree_bench.py BUILD_DIR [--baseline OTHER_SADDLE_BENCH] [--n 512] [--gyroid-n 256]
                        [--repeat 7] [--rounds 3]

Each configuration runs --rounds times in fresh processes, interleaved (plain, octree, and the
baseline's octree when given), each process timing --repeat extractions; a time is the median
over rounds of each process's median warm run. `saddle_bench --octree` builds the Extractor
once (its octree_build_seconds, the NaN/Inf scan included, is the build time reported) and
times Extractor::extract, so every timed run is a further threshold. Rewrites the table
between the BEGIN/END OCTREE markers of bench/README.md.
"""
import json, os, statistics, subprocess, sys, datetime

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import cpu_model, load, option, replace_block  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def run(exe, args):
    out = subprocess.run([exe] + args, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    build = sys.argv[1]
    exe = os.path.join(build, "bench", "saddle_bench")
    baseline = option("--baseline", None)
    n = int(option("--n", "512"))
    gyroid_n = int(option("--gyroid-n", "256"))
    repeat = option("--repeat", "7")
    rounds = int(option("--rounds", "3"))
    configs = [("sphere", n, "7.5"), ("gyroid", gyroid_n, "0")]
    load_before = load()
    rows = []
    for volume, size, iso in configs:
        for threads in (1, 2):
            args = ["--volume", volume, "--n", str(size), "--iso", iso, "--method", "saddle", "--threads",
                    str(threads), "--repeat", repeat]
            runs = {"plain": [], "octree": [], "baseline": []}
            for _ in range(rounds):
                runs["plain"].append(run(exe, args))
                runs["octree"].append(run(exe, args + ["--octree"]))
                if baseline:
                    runs["baseline"].append(run(baseline, args + ["--octree"]))
            med = {k: statistics.median(r["median_seconds"] for r in v) for k, v in runs.items() if v}
            build_s = {k: statistics.median(r["octree_seconds"] for r in v) for k, v in runs.items() if v and k != "plain"}
            tree = runs["octree"][0]
            cells = (size - 1) ** 3
            row = {"volume": f"{volume} {size}³", "threads": threads, "triangles": tree["triangles"],
                   "plain_ms": med["plain"] * 1e3, "octree_ms": med["octree"] * 1e3,
                   "build_ms": build_s["octree"] * 1e3, "bytes_per_cell": tree.get("octree_bytes", 0) / cells,
                   "volume_bytes_per_cell": tree["volume_bytes"] / size ** 3}
            if "baseline" in med:
                row["baseline_ms"] = med["baseline"] * 1e3
                row["baseline_build_ms"] = build_s["baseline"] * 1e3
            rows.append(row)
            print(json.dumps(row), flush=True)
    load_after = load()
    lines = [f"Measured {datetime.date.today().isoformat()} on {cpu_model()}, {os.cpu_count()} hardware threads, "
             f"load average {load_before[0]} before and {load_after[0]} after (other builds were running); "
             f"medians of {rounds} fresh processes × {repeat} runs each (`bench/octree_bench.py`).", ""]
    head = "| volume | threads | triangles | plain scan ms | octree query ms | × faster | octree build ms |"
    rule = "|---|---|---|---|---|---|---|"
    if baseline:
        head += " before: query ms | before: × faster | before: build ms |"
        rule += "---|---|---|"
    head += " octree bytes per cell (the volume's) |"
    rule += "---|"
    lines += [head, rule]
    for r in rows:
        line = (f'| {r["volume"]} | {r["threads"]} | {r["triangles"]:,} | {r["plain_ms"]:.1f} | {r["octree_ms"]:.1f} | '
                f'{r["plain_ms"] / r["octree_ms"]:.2f} | {r["build_ms"]:.1f} |')
        if baseline:
            line += (f' {r["baseline_ms"]:.1f} | {r["plain_ms"] / r["baseline_ms"]:.2f} | '
                     f'{r["baseline_build_ms"]:.1f} |')
        line += f' {r["bytes_per_cell"]:.3f} ({r["volume_bytes_per_cell"]:.0f}) |'
        lines.append(line)
    replace_block(os.path.join(HERE, "README.md"), "OCTREE", lines)


if __name__ == "__main__":
    main()
