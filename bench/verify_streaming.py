#!/usr/bin/env python3
"""Streamed verification (`saddle verify --memory-limit`) against the in-memory checks.

    bench/verify_streaming.py BUILD_DIR WORK_DIR [--n 1024] [--limits 2G] [--threads 0] [--skip-in-memory]
                              [--verify-iso T]

Uses WORK_DIR/gyroid-N-P.raw (bench/streaming.py's volume: N^3 uint8, a gyroid of P periods;
written when missing) and its mesh WORK_DIR/gyroid-N-P.ply (extracted in slabs, kept for later
runs), then times, each in its own process: `saddle verify` in memory and `saddle verify
--memory-limit L` for every L. Prints one Markdown table row per run with the wall time, the
peak resident memory (the child's ru_maxrss), the ratio to the in-memory time and the load
average before the run, and checks that every report (text and JSON, seconds aside) is the
in-memory one (with --skip-in-memory, the first limit's). --verify-iso T verifies the mesh of
--iso at another threshold: a wrong mesh, whose cells disagree with the truth's partition (a
run that is refused, exit 4, is a row saying so). A limit under which the mesh's
arrays take more than half of it spills the mesh to $TMPDIR (docs/cli.md): set TMPDIR to a disk
with room for about 16 bytes per vertex and per triangle and a quarter more. Results go in
bench/streaming.md and bench/verify_streaming.md.
"""
import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from streaming import write_volume  # noqa: E402


def run(cmd):
    start = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    return time.monotonic() - start, proc.returncode, proc.stdout.decode(), proc.stderr.decode()


def run_measured(cmd):
    """Wall time, exit status, stdout and the child's peak resident memory."""
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out = proc.stdout.read()
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - start
    proc.stdout.close()
    proc.stderr.close()
    return wall, os.waitstatus_to_exitcode(status), out.decode(), err.decode(), usage.ru_maxrss * 1024


def without_seconds(report_text, json_path):
    text = report_text[: report_text.find("verdict:")]
    with open(json_path) as f:
        j = json.load(f)
    j.pop("seconds", None)
    return text, json.dumps(j, sort_keys=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("work")
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--periods", type=int, default=6)
    ap.add_argument("--limits", nargs="*", default=["2G"])
    ap.add_argument("--threads", default="0")
    ap.add_argument("--iso", default="128")
    ap.add_argument("--verify-iso", default=None, help="verify at this threshold (default: --iso)")
    ap.add_argument("--skip-in-memory", action="store_true",
                    help="only the runs under a limit (the first one's report is the reference)")
    args = ap.parse_args()
    saddle = os.path.join(args.build, "tools", "saddle")
    os.makedirs(args.work, exist_ok=True)
    base = os.path.join(args.work, f"gyroid-{args.n}-{args.periods}")
    volume = base + ".raw"
    mesh = base + ".ply"
    write_volume(volume, args.n, args.periods)
    layout = ["--dims", str(args.n), str(args.n), str(args.n), "--type", "uint8"]
    if not os.path.exists(mesh):
        wall, status, _, err = run([saddle, "extract", volume, *layout, "--iso", args.iso, "-o", mesh + ".part.ply",
                                    "--memory-limit", "2G", "-q"])
        if status != 0:
            sys.exit(f"extract failed: {err}")
        os.replace(mesh + ".part.ply", mesh)
    verify = [saddle, "verify", volume, *layout, mesh, "--iso", args.verify_iso or args.iso, "--threads", args.threads]
    print(f"| {args.n}^3 gyroid ({os.path.getsize(mesh) / 2**30:.2f} GiB mesh) | wall s | peak RSS | vs in memory "
          f"| load average (1 min) before | verdict |")
    print("|---|---|---|---|---|---|")
    reference = None
    in_memory_wall = None
    runs = [] if args.skip_in_memory else [("in memory", [])]
    runs += [(f"--memory-limit {limit}", ["--memory-limit", limit]) for limit in args.limits]
    for name, extra in runs:
        report = os.path.join(args.work, f"report-{len(extra)}-{extra[-1] if extra else 'mem'}.json")
        load = os.getloadavg()[0]
        wall, status, out, err, rss = run_measured(verify + extra + ["--json", report])
        if status == 4:
            print(f"| {name} | {wall:.1f} | {rss / 2**30:.2f} GiB | - | {load:.2f} | refused (exit 4): "
                  f"{err.strip().splitlines()[-1][:160]} |", flush=True)
            continue
        if status not in (0, 1):
            sys.exit(f"verify {name} failed ({status}): {err}")
        verdict = "PASS" if status == 0 else "FAIL"
        same = ""
        if reference is None:
            reference = without_seconds(out, report)
            in_memory_wall = wall if not extra else None
        elif reference is not None:
            same = " (report identical)" if without_seconds(out, report) == reference else " (REPORT DIFFERS)"
        ratio = f"{wall / in_memory_wall:.2f}x" if in_memory_wall else "-"
        print(f"| {name} | {wall:.1f} | {rss / 2**30:.2f} GiB | {ratio} | {load:.2f} | {verdict}{same} |", flush=True)


if __name__ == "__main__":
    main()
