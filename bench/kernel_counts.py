#!/usr/bin/env python3
"""Instructions, branches and branch misses per crossed cell of the extraction kernel.

  bench/kernel_counts.py BUILD_DIR [--label NAME] [--only VOLUME]

Runs BUILD_DIR/bench/kernel_probe once per configuration under
`valgrind --tool=callgrind --branch-sim=yes` and takes the inclusive counts of
saddle::pipeline::run (the extraction: both passes, no volume generation, no NaN scan); prints one Markdown row per
configuration. Callgrind's counts do not depend on the machine's load, unlike times: they are
the numbers to compare before and after a change of the kernel. ns per triangle comes from a
separate plain run (median of 5, one thread) and does depend on the load.
"""
import json
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REAL = os.path.join(HERE, "..", "tests", "data", "real")
# The function itself (`???:` or `file:` then its name), not its lambdas ("auto saddle::...")
# nor the TBB wrappers that name it among their template arguments; any overload's parameters.
RUN = re.compile(r"(^|\s)[^\s<]*:saddle::pipeline::run\(")

# (label, kernel_probe arguments)
CONFIGS = [
    ("gyroid 128³", ["--volume", "gyroid", "--n", "128"]),
    ("gyroid 128³ + normals", ["--volume", "gyroid", "--n", "128", "--normals"]),
    ("sphere 128³", ["--volume", "sphere", "--n", "128"]),
    ("white noise 64³", ["--volume", "white-noise", "--n", "64"]),
    ("white noise 128³", ["--volume", "white-noise", "--n", "128"]),
    ("headsq @ 1000 (uint16)", ["--volume", os.path.join(REAL, "headsq", "quarter.nhdr"), "--iso", "1000"]),
]


def callgrind(probe, args):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "cg.out")
        run = subprocess.run(["valgrind", "--tool=callgrind", "--branch-sim=yes", f"--callgrind-out-file={out}",
                              probe, "--threads", "1"] + args, capture_output=True, text=True, check=True)
        result = json.loads(run.stdout.strip().splitlines()[-1])
        # The inclusive cost of pipeline::run itself. (--toggle-collect cannot select it: the
        # names of its lambdas begin with its own, and entering one toggles collection off.)
        ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", "--show-percs=no", out],
                             capture_output=True, text=True, check=True).stdout
        events = re.search(r"^Events shown:\s+(.*)$", ann, re.M).group(1).split()
        # With debug information the function's lines come split by source file; its inclusive
        # cost is the largest of them.
        best = None
        for line in ann.splitlines():
            if RUN.search(line) and "{lambda" not in line:
                values = [int(v.replace(",", "")) if v != "." else 0 for v in line.split()[:len(events)]]
                if best is None or values[0] > best[0]:
                    best = values
        if best is None:
            raise RuntimeError("pipeline::run not found in the profile")
        return result, dict(zip(events, best))


def timed(probe, args):
    run = subprocess.run([probe, "--threads", "1", "--repeat", "5"] + args, capture_output=True, text=True, check=True)
    return json.loads(run.stdout.strip().splitlines()[-1])


def main():
    build = sys.argv[1]
    only = sys.argv[sys.argv.index("--only") + 1] if "--only" in sys.argv else None
    probe = os.path.join(build, "bench", "kernel_probe")
    print("| volume | crossed cells | triangles | instructions / crossed cell | branches / crossed cell | "
          "branch misses / crossed cell | ns / triangle | digest |")
    print("|---|---|---|---|---|---|---|---|")
    for label, args in CONFIGS:
        if only and not re.search(only, label):
            continue
        result, c = callgrind(probe, args)
        t = timed(probe, args)
        cells = result["crossed_cells"]
        branches = c.get("Bc", 0) + c.get("Bi", 0)
        misses = c.get("Bcm", 0) + c.get("Bim", 0)
        print(f'| {label} | {cells:,} | {result["triangles"]:,} | {c["Ir"] / cells:.1f} | {branches / cells:.1f} | '
              f'{misses / cells:.2f} | {t["ns_per_triangle"]:.1f} | {result["digest"].split(" p ")[1][:16]} |', flush=True)


if __name__ == "__main__":
    main()
