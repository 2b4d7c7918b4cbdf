#!/usr/bin/env python3
"""`mpirun -n P saddle extract` against the single process, on a gyroid and a CT-like volume.

    bench/mpi_bench.py BUILD_DIR WORK_DIR [--n 320] [--ranks 1 2] [--split-vertices N] [--write docs/scaling.md]

BUILD_DIR must be configured with -DSADDLE_MPI=ON. Writes once into WORK_DIR a gyroid
(N^3 uint8, 6 periods) and a procedural CT-like volume (N x N x 3N/4 uint16: a skull-like
shell of bone values in soft tissue with noise, air outside; its surface at the bone threshold
is crowded in the middle layers and absent at the ends, so equal layer counts would not
balance). For each volume: the single process (no mpirun) and every P, each writing binary
PLY; checks that every file is byte for byte the single process's, and prints per run the wall
time, each rank's layers and slab time (reading, extracting, writing: the balanced phase), the
load imbalance (slowest / mean of the slab times), the bytes each rank read, wrote and passed
to collectives, and the load average (the machine is shared). With --split-vertices N, each
volume is also written as parts of at most N vertices (saddle extract --split-vertices), by the
single process and under mpirun, every part compared byte for byte. With --write, the table
goes between the <!-- BEGIN mpi-bench --> markers of that file.
"""
import argparse
import filecmp
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_common  # noqa: E402


def write_gyroid(path, n):
    if os.path.exists(path) and os.path.getsize(path) == n ** 3:
        return
    k = 2.0 * math.pi * 6 / (n - 1)
    x = np.arange(n, dtype=np.float32) * np.float32(k)
    sx, cx = np.sin(x), np.cos(x)
    with open(path + ".part", "wb") as out:
        for z in range(n):
            g = sx[None, :] * cx[:, None] + sx[:, None] * cx[z] + sx[z] * cx[None, :]
            out.write(np.clip((g + 1.5) / 3.0 * 255.0 + 0.5, 0, 255).astype(np.uint8).tobytes())
    os.replace(path + ".part", path)


def write_ct(path, n):
    nz = 3 * n // 4
    if os.path.exists(path) and os.path.getsize(path) == n * n * nz * 2:
        return
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:n, 0:n].astype(np.float32)
    x = (x - n / 2) / (0.42 * n)
    y = (y - n / 2) / (0.5 * n)
    with open(path + ".part", "wb") as out:
        for k in range(nz):
            # A head in the upper 60 % of the layers, a neck below it: the bone surface is
            # dense in the head and sparse in the neck.
            z = (k - 0.65 * nz) / (0.33 * nz)
            r = np.sqrt(x * x + y * y + z * z)
            v = np.full((n, n), -1000.0, np.float32)           # air
            neck = (x * x + y * y < 0.12) & (z < -0.5)
            v[(r < 1.0) | neck] = 40.0                          # soft tissue
            v[(r < 0.95) & (r > 0.85)] = 1200.0                 # the skull
            v[neck & (x * x + y * y < 0.01)] = 1200.0           # the spine
            v[(r < 0.5) & (np.abs(np.sin(12 * x) * np.cos(9 * y)) > 0.7)] = 700.0  # trabecular bone
            v += rng.normal(0.0, 30.0, v.shape).astype(np.float32)
            out.write(np.clip(v + 1024.0, 0, 65535).astype(np.uint16).tobytes())
    os.replace(path + ".part", path)


def run(cmd, env=None):
    start = time.monotonic()
    p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    if p.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{p.stderr.decode()}")
    return time.monotonic() - start


def parts_of(stem):
    """The part files STEM-part0.ply, ... that exist, in order."""
    out = []
    while os.path.exists(f"{stem}-part{len(out)}.ply"):
        out.append(f"{stem}-part{len(out)}.ply")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("work")
    ap.add_argument("--n", type=int, default=320)
    ap.add_argument("--ranks", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--mpirun", default="mpirun")
    ap.add_argument("--split-vertices", type=int, default=0)
    ap.add_argument("--write", default="")
    a = ap.parse_args()
    saddle = os.path.join(a.build, "tools", "saddle")
    os.makedirs(a.work, exist_ok=True)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    n = a.n
    gyroid = os.path.join(a.work, f"gyroid-{n}.raw")
    ct = os.path.join(a.work, f"ct2-{n}.raw")
    write_gyroid(gyroid, n)
    write_ct(ct, n)
    volumes = [
        ("gyroid", [gyroid, "--dims", str(n), str(n), str(n), "--type", "uint8", "--iso", "128"]),
        ("CT-like", [ct, "--dims", str(n), str(n), str(3 * n // 4), "--type", "uint16", "--iso", "1424"]),
    ]
    rows = [f"CPU: {bench_common.cpu_model()}, {os.cpu_count()} hardware threads shared with other work "
            f"(load average at the start: {' '.join(bench_common.load())}).", "",
            "| volume | run | wall s | per rank: layers, slab s (read + extract + write) | imbalance | "
            "read MB per rank | written MB per rank | communicated B per rank | same bytes | load 1 min |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    modes = [("", [])]
    if a.split_vertices:
        modes.append((f", split {a.split_vertices}", ["--split-vertices", str(a.split_vertices)]))
    for (name, volume_args), (label, more) in [(v, m) for v in volumes for m in modes]:
        args = volume_args + more
        tag = "split-" if more else ""
        serial_out = os.path.join(a.work, f"{name}-{tag}serial.ply")
        run(["cat", args[0]])  # into the page cache, as every run below finds it
        wall = run([saddle, "extract"] + args + ["-o", serial_out, "-q"])
        serial_parts = parts_of(serial_out[:-4]) if more else [serial_out]
        count = f" ({len(serial_parts)} part{'s' if len(serial_parts) != 1 else ''})" if more else ""
        rows.append(f"| {name} | single process{label}{count} | "
                    f"{wall:.2f} | | | | | | | {bench_common.load()[0]} |")
        for p in a.ranks:
            out = os.path.join(a.work, f"{name}-{tag}mpi{p}.ply")
            stats_path = os.path.join(a.work, f"{name}-{tag}mpi{p}.json")
            wall = run([a.mpirun, "--oversubscribe", "-n", str(p), saddle, "extract"] + args +
                       ["-o", out, "-q", "--stats", stats_path], env)
            st = json.load(open(stats_path))
            m = st["mpi"]
            ranks = "; ".join(f"[{r['first_layer']}, {r['end_layer']}) {r['slab_seconds']:.2f} "
                              f"({r['read_seconds']:.2f} + {r['extract_seconds']:.2f} + {r['write_seconds']:.2f})"
                              for r in m["per_rank"])
            mpi_parts = parts_of(out[:-4]) if more else [out]
            same = len(mpi_parts) == len(serial_parts) and all(
                filecmp.cmp(x, y, shallow=False) for x, y in zip(serial_parts, mpi_parts))
            rows.append(f"| {name} | mpirun -n {p}{label} | {wall:.2f} | {ranks} | {m['imbalance']:.3f} | "
                        + ", ".join(f"{r['bytes_read'] / 1e6:.1f}" for r in m["per_rank"]) + " | "
                        + ", ".join(f"{r['bytes_written'] / 1e6:.1f}" for r in m["per_rank"]) + " | "
                        + ", ".join(str(r["bytes_communicated"]) for r in m["per_rank"])
                        + f" | {'yes' if same else 'NO'} | {bench_common.load()[0]} |")
            if not same:
                print(f"{name}: mpirun -n {p} differs from the single process", file=sys.stderr)
    # The per-slab costs of the model (docs/scaling.md): one rank, one thread, on the gyroid at
    # its threshold and at one no cell crosses, against the cells and crossed cells.
    fit = []
    for iso in ("128", "300"):
        stats_path = os.path.join(a.work, f"fit-{iso}.json")
        run([a.mpirun, "-n", "1", saddle, "extract", gyroid, "--dims", str(n), str(n), str(n), "--type", "uint8",
             "--iso", iso, "--threads", "1", "-o", os.path.join(a.work, "fit.ply"), "-q", "--stats", stats_path], env)
        st = json.load(open(stats_path))
        fit.append((st["crossed_cells"], st["mpi"]["per_rank"][0]))
    cells = (n - 1) ** 3
    per_cell = fit[1][1]["extract_seconds"] / cells
    per_crossed = (fit[0][1]["extract_seconds"] - per_cell * cells) / fit[0][0]
    read_rate = fit[0][1]["bytes_read"] / max(1e-9, fit[0][1]["read_seconds"] + fit[0][1]["prepass_seconds"])
    write_rate = fit[0][1]["bytes_written"] / max(1e-9, fit[0][1]["write_seconds"])
    rows += ["", f"Model fit (one rank, one thread, gyroid {n}^3): {per_cell * 1e9:.2f} ns per cell, "
             f"{per_crossed * 1e9:.1f} ns per crossed cell (ratio {per_cell / per_crossed:.3f}), "
             f"pre-pass and reading {read_rate / 1e6:.0f} MB/s, writing {write_rate / 1e6:.0f} MB/s; "
             f"pre-pass {fit[0][1]['prepass_seconds']:.3f} s for {n ** 3 / 1e6:.1f} M samples; "
             f"{fit[0][0]} crossed cells."]
    print("\n".join(rows))
    if a.write:
        bench_common.replace_block(a.write, "mpi-bench", rows)


if __name__ == "__main__":
    main()
