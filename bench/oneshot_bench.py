#!/usr/bin/env python3
"""The one-shot CLI path a user pays for: `saddle extract` on a raw uint8 volume file, against
the sum of its parts done alone — reading the file (cat from the page cache), the extraction
(saddle's own stage time) and writing the same number of bytes (dd at the output's disk speed).

  bench/oneshot_bench.py SADDLE_BINARY [--sizes 512,1024] [--repeat 3] [--threads 2] [--stats-repeat 1]
                              [--dir /tmp/saddle-oneshot]

Volumes: a procedural gyroid (8 periods, uint8, 128 + 80·g), written once to --dir and kept
there for later runs. Every time is the median of --repeat runs; the stage times come from a
separate run with --stats (median of --stats-repeat; --stats also measures the mesh, so
its wall time is not used).
Rewrites the table between the BEGIN/END ONESHOT markers of bench/README.md.
"""
import json, os, statistics, subprocess, sys, time, datetime, platform

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import cpu_model, load, option, replace_block  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def gyroid(n, path):
    if os.path.exists(path) and os.path.getsize(path) == n ** 3:
        return
    import numpy as np
    f = 2 * np.pi * 8 / n
    x = np.arange(n, dtype=np.float32) * f
    sx, cx = np.sin(x), np.cos(x)
    tmp = path + ".part"
    with open(tmp, "wb") as out:
        for z in range(n):
            g = sx[None, :] * cx[:, None] + sx[:, None] * np.cos(x[z]) + np.sin(x[z]) * cx[None, :]
            out.write(np.clip(128 + 80 * g, 0, 255).astype(np.uint8).tobytes())
    os.replace(tmp, path)


def timed(args, **kw):
    t = time.perf_counter()
    subprocess.run(args, check=True, **kw)
    return time.perf_counter() - t


def median_of(repeat, f):
    return statistics.median(f() for _ in range(repeat))


def main():
    saddle = os.path.abspath(sys.argv[1])
    sizes = [int(s) for s in option("--sizes", "512,1024").split(",")]
    repeat = int(option("--repeat", "3"))
    threads = option("--threads", "2")
    stats_repeat = int(option("--stats-repeat", "1"))
    work = option("--dir", "/tmp/saddle-oneshot")
    os.makedirs(work, exist_ok=True)
    rows = []
    load_before = load()[0]
    for n in sizes:
        volume = os.path.join(work, f"gyroid{n}.raw")
        gyroid(n, volume)
        out = os.path.join(work, f"gyroid{n}.ply")
        extract = [saddle, "extract", volume, "--dims", str(n), str(n), str(n), "--type", "uint8", "--iso", "128",
                   "-o", out, "--quiet", "--threads", threads]
        subprocess.run(["cat", volume], stdout=subprocess.DEVNULL, check=True)  # into the page cache
        read = median_of(repeat, lambda: timed(["cat", volume], stdout=subprocess.DEVNULL))

        def one_run():
            if os.path.exists(out):
                os.remove(out)
            return timed(extract)
        wall = median_of(repeat, one_run)
        stats_path = os.path.join(work, "stats.json")
        stage_runs = []
        for _ in range(stats_repeat):
            os.remove(out)
            subprocess.run(extract + ["--stats", stats_path], check=True)
            stage_runs.append(json.load(open(stats_path)))
        stage = {k: statistics.median(s[k] for s in stage_runs)
                 for k in ("read_seconds", "octree_build_seconds", "extract_seconds", "write_seconds")}
        ply_bytes = os.path.getsize(out)
        dd_out = os.path.join(work, "dd.out")
        blocks = (ply_bytes + (4 << 20) - 1) >> 22

        def dd():
            if os.path.exists(dd_out):
                os.remove(dd_out)
            return timed(["dd", "if=/dev/zero", f"of={dd_out}", "bs=4M", f"count={blocks}", "status=none"])
        write = median_of(repeat, dd)
        os.remove(dd_out)
        os.remove(out)
        parts = read + stage["extract_seconds"] + write
        row = {"n": n, "volume_bytes": n ** 3, "ply_bytes": ply_bytes, "triangles": stage_runs[0]["triangles"],
               "cat_seconds": read, "dd_seconds": write, "wall_seconds": wall, **stage, "ratio": wall / parts}
        rows.append(row)
        print(json.dumps(row), flush=True)
    write_readme(rows, repeat, stats_repeat, threads, load_before, load()[0])


def write_readme(rows, repeat, stats_repeat, threads, load_before, load_after):
    lines = [f"Measured {datetime.date.today().isoformat()} on {cpu_model()}, {os.cpu_count()} hardware threads, "
             f"{platform.system()} {platform.release()}; `--threads {threads}`, medians of {repeat} "
             f"(stage times: {stats_repeat} run{'s' if stats_repeat > 1 else ''} with --stats); "
             f"load average (1 min) {load_before} before and {load_after} after.", "",
             "| volume | triangles | PLY MB | cat (read alone) | saddle read | extract | dd (write alone) | saddle write "
             "| saddle extract wall | wall / (cat + extract + dd) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mb = r["ply_bytes"] / 1e6
        lines.append(
            f'| gyroid {r["n"]}³ uint8 | {r["triangles"]:,} | {mb:,.0f} | '
            f'{r["cat_seconds"]:.2f} s ({r["volume_bytes"] / r["cat_seconds"] / 1e9:.2f} GB/s) | '
            f'{r["read_seconds"]:.2f} s ({r["volume_bytes"] / r["read_seconds"] / 1e9:.2f} GB/s) | '
            f'{r["extract_seconds"]:.2f} s | {r["dd_seconds"]:.2f} s ({mb / 1e3 / r["dd_seconds"]:.2f} GB/s) | '
            f'{r["write_seconds"]:.2f} s ({mb / 1e3 / r["write_seconds"]:.2f} GB/s) | {r["wall_seconds"]:.2f} s | '
            f'{r["ratio"]:.2f} |')
    replace_block(os.path.join(HERE, "README.md"), "ONESHOT", lines)

if __name__ == "__main__":
    main()
