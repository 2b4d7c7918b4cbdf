#!/usr/bin/env python3
"""Out-of-core extraction against the in-memory path, on a procedural volume written once.

    bench/streaming.py BUILD_DIR WORK_DIR [--n 1024] [--limits 2G 1G] [--threads 0] [--saddle OTHER]

Writes WORK_DIR/gyroid-N-P.raw (N^3 uint8, a gyroid of P periods, default 6: at 1024^3 about the
61 M triangles of the issue's gyroid; kept for later runs), then
times, each in its own process: reading the file once (the read bound), `saddle extract` in
memory, and `saddle extract --memory-limit L` for every L. Prints one Markdown table row per
run with the wall time, the peak resident memory (the child's ru_maxrss), the bytes the child
wrote into the page cache (write_bytes of /proc/self/io, to which the kernel adds a child's
counts when it is reaped: the output, spools and copies), and the ratio to the in-memory time,
and checks that every streamed mesh is byte for byte the in-memory one. `--saddle PATH` times
another build's program as well (a "before" column set), run after this build's at each limit.
Results go in bench/streaming.md.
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


def write_volume(path, n, periods):
    if os.path.exists(path) and os.path.getsize(path) == n ** 3:
        return
    k = 2.0 * math.pi * periods / (n - 1)
    x = np.arange(n, dtype=np.float32) * np.float32(k)
    sx, cx = np.sin(x), np.cos(x)
    tmp = path + ".part"
    with open(tmp, "wb") as out:
        for z in range(n):
            # sin X cos Y + sin Y cos Z + sin Z cos X, layer z, x fastest
            g = sx[None, :] * cx[:, None] + sx[:, None] * cx[z] + sx[z] * cx[None, :]
            out.write(np.clip((g + 1.5) / 3.0 * 255.0 + 0.5, 0, 255).astype(np.uint8).tobytes())
    os.replace(tmp, path)


def io_counts():
    """This process's /proc/self/io, which includes the children it has reaped."""
    with open("/proc/self/io") as f:
        return {k: int(v) for k, v in (line.split(": ") for line in f.read().split("\n") if line)}


def run(cmd):
    before = io_counts()
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    err = proc.stderr.read().decode()
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{err}")
    written = io_counts()["write_bytes"] - before["write_bytes"]
    return wall, usage.ru_maxrss * 1024, written


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("work")
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--limits", nargs="*", default=["2G", "1G"])
    ap.add_argument("--threads", default="0")
    ap.add_argument("--iso", default="128")
    ap.add_argument("--periods", type=float, default=6.0)
    ap.add_argument("--saddle", help="another build's saddle program, timed after this one at each limit")
    a = ap.parse_args()
    saddle = os.path.join(a.build, "tools", "saddle")
    os.makedirs(a.work, exist_ok=True)
    volume = os.path.join(a.work, f"gyroid-{a.n}-{a.periods:g}.raw")
    write_volume(volume, a.n, a.periods)
    args = [volume, "--dims", str(a.n), str(a.n), str(a.n), "--type", "uint8", "--iso", a.iso, "--threads", a.threads, "-q"]
    base = [saddle, "extract"] + args
    rows = []
    load_start = os.getloadavg()[0]
    run(["cat", volume])  # page-cache state as the runs below see it
    wall, rss, written = run(["dd", f"if={volume}", "of=/dev/null", "bs=16M", "status=none"])
    rows.append(("read the file once (dd)", os.getloadavg()[0], wall, rss, written, None))
    mem_out = os.path.join(a.work, "memory.ply")
    # No --stats in memory: there it also measures the mesh (components and edges).
    load = os.getloadavg()[0]
    wall, rss, written = run(base + ["-o", mem_out])
    t_mem = wall
    rows.append(("in memory", load, wall, rss, written, None))
    programs = [("", saddle)] + ([("before, ", a.saddle)] if a.saddle else [])
    for limit in a.limits:
        for label, program in programs:
            out = os.path.join(a.work, f"stream-{limit}.ply")
            stats = os.path.join(a.work, f"stream-{limit}.json")
            load = os.getloadavg()[0]
            wall, rss, written = run([program, "extract"] + args + ["-o", out, "--memory-limit", limit, "--stats", stats])
            j = json.load(open(stats))
            s = j["streaming"]
            same = filecmp.cmp(out, mem_out, shallow=False)
            # finish: the held faces written and the spooled ones copied after the vertices at the
            # end; wait: the extraction waiting for the writing thread (both inside write_seconds).
            parts = "".join(f", {name} {s[key]:.1f} s" for name, key in (("finish", "finish_seconds"), ("wait", "write_wait_seconds"))
                            if key in s)
            if "spooled_bytes" in s:
                parts += f"; faces held {s['held_bytes'] / 1e9:.2f} GB, spooled {s['spooled_bytes'] / 1e9:.2f} GB"
            rows.append((f"{label}--memory-limit {limit} ({s['slabs']} slabs of {s['slab_layers']} layers; read {j['read_seconds']:.1f} s, "
                         f"write {j['write_seconds']:.1f} s{parts})", load, wall, rss, written, same))
            os.remove(out)
    m = json.load(open(os.path.join(a.work, f"stream-{a.limits[-1]}.json")))
    print(f"{a.n}^3 uint8 gyroid ({a.periods:g} periods), iso {a.iso}: {m['vertices']:,} vertices, {m['triangles']:,} triangles, "
          f"{os.path.getsize(mem_out) / 1e9:.2f} GB PLY; load average {load_start:.1f} at the start and "
          f"{os.getloadavg()[0]:.1f} at the end on {os.cpu_count()} CPUs")
    print("| run | load | wall s | peak RSS MB | written GB | time / in-memory | same bytes |")
    print("|---|---|---|---|---|---|---|")
    for name, load, wall, rss, written, same in rows:
        print(f"| {name} | {load:.1f} | {wall:.1f} | {rss / 1e6:,.0f} | {written / 1e9:.2f} | {wall / t_mem:.2f} | "
              f"{'' if same is None else ('yes' if same else 'NO')} |")
    os.remove(mem_out)


if __name__ == "__main__":
    main()
