#!/usr/bin/env python3
"""Nanoseconds per triangle against volume size: saddle's `saddle` and `mc` methods and VTK's
vtkFlyingEdges3D, on 1 and 2 threads, each configuration in a fresh saddle_bench process.

  bench/plot_ns_per_triangle.py BUILD_DIR [--volume gyroid] [--sizes 64,96,128,160,192,256] [--repeat 5]
                                [--allocator keep|system] [--cache DIR] [--out PREFIX]
  bench/plot_ns_per_triangle.py --plot-only     # redraw from bench/ns_per_triangle.json

Warm runs as in ratio_matrix.py: with --allocator keep (the default) every method's process
keeps freed memory after its cold run and runs once untimed before the timed warm runs, so
that no warm run faults its output in again; the faults of every run are in the JSON and the
table. With --out PREFIX the JSON, PNG and table go to PREFIX.json, PREFIX.png and PREFIX.md.

Writes bench/ns_per_triangle.json (the measurements, with the CPU model and the machine's load
average before and after) and bench/ns_per_triangle.png (drawn with matplotlib; Debian:
python3-matplotlib, installed by scripts/install-deps.sh --bench), and rewrites the table
between the BEGIN/END NS PER TRIANGLE markers of bench/README.md.
"""
import json, os, platform, sys, datetime

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_common import cache_args, cpu_model, load, option, outputs, saddle_bench, warm_cpu_seconds  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
METHODS = ["saddle", "mc", "vtk-flying-edges"]
LABELS = {"saddle": "saddle", "mc": "saddle mc", "vtk-flying-edges": "VTK FlyingEdges3D"}


def measure(build, json_path):
    exe = os.path.join(build, "bench", "saddle_bench")
    volume = option("--volume", "gyroid")
    sizes = [int(s) for s in option("--sizes", "64,96,128,160,192,256").split(",")]
    repeat = option("--repeat", "5")
    allocator = option("--allocator", "keep")
    cache = cache_args()
    data = {"cpu": cpu_model(), "hardware_threads": os.cpu_count(), "system": f"{platform.system()} {platform.release()}",
            "date": datetime.date.today().isoformat(), "volume": volume, "repeat": int(repeat), "allocator": allocator,
            "load_before": load(), "rows": []}
    for n in sizes:
        for threads in (1, 2):
            for m in METHODS:
                d = saddle_bench(exe, ["--volume", volume, "--n", str(n), "--method", m, "--threads", str(threads),
                                       "--repeat", repeat, "--allocator", allocator] + cache)
                if d is None:
                    continue
                data["rows"].append(d)
                print(f'{volume} {n}³ {m:18} t{threads} {d["median_seconds"]*1e3:9.1f} ms '
                      f'{1e9 * d["median_seconds"] / max(d["triangles"], 1):6.1f} ns/tri '
                      f'faults warm {d["max_faults"]} cold {d["cold_faults"]}', flush=True)
    data["load_after"] = load()
    with open(json_path, "w") as f:
        json.dump(data, f, indent=1)
    return data


def ns(d, key="median_seconds"):
    return 1e9 * d[key] / max(d["triangles"], 1)


def plot(data, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, threads in zip(axes, (1, 2)):
        for m, style in zip(METHODS, ("o-", "s--", "^-")):
            rows = sorted((r for r in data["rows"] if r["method"] == m and r["threads"] == threads), key=lambda r: r["n"])
            ax.plot([r["n"] for r in rows], [ns(r) for r in rows], style, label=LABELS[m])
        ax.set_title(f'{threads} thread{"s" if threads > 1 else ""}')
        ax.set_xlabel(f'{data["volume"]} volume size n (n³ samples)')
        ax.set_xscale("log", base=2)
        sizes = sorted({r["n"] for r in data["rows"]})
        ax.set_xticks(sizes)
        ax.set_xticklabels([str(s) for s in sizes])
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("ns per triangle (median warm run, no page faults)" if data.get("allocator") == "keep"
                       else "ns per triangle (median warm run)")
    axes[0].set_ylim(bottom=0)
    axes[1].legend()
    fig.suptitle(f'{data["cpu"]}, {data["date"]}, load average {data["load_before"][0]} before / '
                 f'{data["load_after"][0]} after', fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def table(data, write):
    keep = data.get("allocator", "system") == "keep"
    how = ("after one untimed settle run, glibc told to keep freed memory for every method" if keep
           else "glibc's defaults")
    lines = [f'Measured {data["date"]} on {data["cpu"]}, {data["hardware_threads"]} hardware threads, '
             f'{data["system"]}; {data["volume"]}, median of the warm runs of {data["repeat"]} per fresh process '
             f'({how}); load average (1 min) {data["load_before"][0]} before and {data["load_after"][0]} after the run.',
             "", "| n³ | method | threads | median ms | cold ms | triangles | ns/triangle | × FlyingEdges | "
             "CPU ms per warm run | most faults in a warm run | cold-run faults |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    fe = {(r["n"], r["threads"]): r for r in data["rows"] if r["method"] == "vtk-flying-edges"}
    for r in sorted(data["rows"], key=lambda r: (r["n"], r["threads"], METHODS.index(r["method"]))):
        ref = fe.get((r["n"], r["threads"]))
        ratio = f'{r["median_seconds"] / ref["median_seconds"]:.2f}' if ref else "–"
        cpu = f'{warm_cpu_seconds(r) * 1e3:.1f}' if "runs" in r else "–"
        lines.append(f'| {r["n"]}³ | {r["method"]} | {r["threads"]} | {r["median_seconds"]*1e3:.1f} | '
                     f'{r["cold_seconds"]*1e3:.1f} | {r["triangles"]:,} | {ns(r):.1f} | {ratio} | {cpu} | '
                     f'{r.get("max_faults", "–")} | {r.get("cold_faults", "–")} |')
    write(lines)


def main():
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    json_path, write = outputs("ns_per_triangle.json", "NS PER TRIANGLE")
    png = json_path[:-len(".json")] + ".png"
    if "--plot-only" in sys.argv:
        data = json.load(open(json_path))
    else:
        data = measure(sys.argv[1], json_path)
    plot(data, png)
    table(data, write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
