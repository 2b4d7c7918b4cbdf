#!/usr/bin/env python3
"""What a cold `saddle` run pays before and around its work (bench/README.md, "Process start").

For each program given (a build's tools/saddle; several to compare builds), from the repository
root:
  - instructions (valgrind --tool=callgrind --trace-children=no) of `saddle --version`, of a
    cold `saddle extract` of the 64 x 64 x 93 CT head (NRRD) and of the RT dose grid (DICOM,
    which loads the DICOM reader module; its GDCM child processes are not counted);
  - the shared objects the dynamic loader maps for `saddle --version` and for the CT head
    (LD_DEBUG=files), and its relocations (LD_DEBUG=statistics);
  - wall-time medians of N launches of each (default 20), with the load average before them.

    bench/process_start.py build/tools/saddle [other/tools/saddle ...] [--runs 20] [--no-callgrind]
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

CASES = {
    "version": ["--version"],
    "extract_headsq": ["extract", "tests/data/real/headsq/quarter.nhdr", "--iso", "1150", "-o", "{tmp}/skull.ply",
                       "-q", "--threads", "1"],
    "extract_dicom": ["extract", "tests/data/dicom/rtdose.dcm", "--iso", "1", "-o", "{tmp}/dose.ply", "-q",
                      "--threads", "1"],
}


def args_for(case, tmp):
    return [a.replace("{tmp}", tmp) for a in CASES[case]]


def instructions(binary, case, tmp):
    out = os.path.join(tmp, f"callgrind.{case}")
    r = subprocess.run(["valgrind", "--tool=callgrind", "--trace-children=no", f"--callgrind-out-file={out}.%p",
                        binary, *args_for(case, tmp)], capture_output=True, text=True, check=True)
    # A DICOM read forks children (volume_dicom.cpp): the process that ends last is the parent.
    counts = re.findall(r"Collected : (\d+)", r.stderr)
    return int(counts[-1])


def loaded_objects(binary, case, tmp):
    env = dict(os.environ, LD_DEBUG="files,statistics")
    r = subprocess.run([binary, *args_for(case, tmp)], capture_output=True, text=True, env=env, check=True)
    objects = set(re.findall(r"file=(\S+) \[0\];  generating link map", r.stderr))
    relocations = re.findall(r"final number of relocations: (\d+)", r.stderr)
    return len(objects) + 1, int(relocations[-1]) if relocations else 0  # + the program itself


def wall_median(binary, case, tmp, runs):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run([binary, *args_for(case, tmp)], stdout=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1000


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("binaries", nargs="+")
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--no-callgrind", action="store_true")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for binary in a.binaries:
            for case in CASES:
                objects, relocations = loaded_objects(binary, case, tmp)
                ir = "" if a.no_callgrind else f"{instructions(binary, case, tmp) / 1e6:8.1f} M instructions  "
                load = os.getloadavg()[0]
                ms = wall_median(binary, case, tmp, a.runs)
                print(f"{binary}  {case:15s} {ir}{objects:3d} objects {relocations:6d} relocations  "
                      f"median of {a.runs}: {ms:7.1f} ms (load {load:.1f})", flush=True)


if __name__ == "__main__":
    sys.exit(main())
