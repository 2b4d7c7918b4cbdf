"""What the benchmark scripts of bench/ share: command-line options, the CPU and its load,
and the marked blocks of bench/README.md they rewrite."""
import os
import platform
import sys


def option(name, default):
    """The value after `name` on the command line, or `default`."""
    return sys.argv[sys.argv.index(name) + 1] if name in sys.argv else default


def cpu_model():
    """lscpu's model name (from /proc/cpuinfo), for the tables: ratios depend on the CPU."""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def load():
    """The 1, 5 and 15 minute load averages, as strings."""
    try:
        return open("/proc/loadavg").read().split()[:3]
    except OSError:
        return ["?", "?", "?"]


def replace_block(path, name, lines):
    """Puts `lines` between <!-- BEGIN name --> and <!-- END name --> in `path` (appended when
    the markers are absent)."""
    text = open(path).read() if os.path.exists(path) else ""
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    block = begin + "\n" + "\n".join(lines) + "\n" + end
    if begin in text:
        text = text[:text.index(begin)] + block + text[text.index(end) + len(end):]
    else:
        text += "\n" + block + "\n"
    open(path, "w").write(text)


def saddle_bench(exe, args):
    """One saddle_bench process: its JSON line as a dict, or None (with the reason on stderr)
    when it fails, e.g. a build without VTK asked for a VTK method."""
    import json
    import subprocess
    out = subprocess.run([exe] + args, capture_output=True, text=True)
    if out.returncode != 0:
        print("skipped", " ".join(args), out.stderr.strip(), file=sys.stderr)
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


DEFAULT_CACHE = "/tmp/saddle-bench-volumes"


def cache_args():
    """saddle_bench's --cache: the synthetic volumes' samples kept between processes (the
    folder of --cache, default /tmp/saddle-bench-volumes; --cache '' generates them in every
    process)."""
    path = option("--cache", DEFAULT_CACHE)
    if not path:
        return []
    os.makedirs(path, exist_ok=True)
    return ["--cache", path]


def outputs(default_json, block):
    """Where a script writes: with --out PREFIX, PREFIX.json and PREFIX.md (a trial run that
    leaves the committed tables alone); otherwise `default_json` and the `block` of
    bench/README.md. Returns (json path, function taking the table's lines)."""
    here = os.path.dirname(os.path.abspath(__file__))
    prefix = option("--out", None)
    if prefix:
        def write(lines):
            open(prefix + ".md", "w").write("\n".join(lines) + "\n")
        return prefix + ".json", write
    return os.path.join(here, default_json), lambda lines: replace_block(os.path.join(here, "README.md"), block, lines)


def children_cpu_seconds():
    """User + system CPU seconds of the finished child processes so far."""
    import resource
    u = resource.getrusage(resource.RUSAGE_CHILDREN)
    return u.ru_utime + u.ru_stime


def fault_pair(a, b, key="max_faults"):
    """'A / B' page faults of two rows (saddle's, the peer's)."""
    fa = f'{a[key]:,}' if a and key in a else "–"
    fb = f'{b[key]:,}' if b and key in b else "–"
    return f"{fa} / {fb}"


def threads_check(rows):
    """One sentence from saddle_bench's thread accounting: the threads that worked in the timed
    runs and CPU time over wall time per warm run, by requested thread count and method, and
    vtkSMPTools' backend and thread count. A process may use fewer threads than asked (a small
    volume, a loaded machine), never more: a breach is named."""
    parts, breaches = [], []
    for threads in sorted({r["threads"] for r in rows}):
        for method in sorted({r["method"] for r in rows}):
            sel = [r for r in rows if r["threads"] == threads and r["method"] == method and "threads_worked" in r]
            if not sel:
                continue
            worked = max(r["threads_worked"] for r in sel)
            share = max(r["max_cpu_share"] for r in sel)
            parts.append(f"{method} on {threads}: at most {worked} working thread{'s' if worked != 1 else ''}, "
                         f"CPU/wall ≤ {share:.2f}")
            for r in sel:
                if r["threads_worked"] > threads or r["max_cpu_share"] > threads + 0.05:
                    breaches.append(f'{r.get("label", r["volume"])} {method} t{threads}')
    vtk = sorted({(r["vtk_backend"], r["threads"], r["vtk_threads"]) for r in rows if r.get("vtk_backend")})
    text = "Threads (per process, over its timed runs): " + "; ".join(parts) + "."
    if vtk:
        text += (" vtkSMPTools backend " + ", ".join(sorted({b for b, _, _ in vtk})) + ", its estimated threads " +
                 ", ".join(f"{e} when asked for {t}" for _, t, e in vtk) + ".")
    text += " More threads than asked: " + (", ".join(breaches) if breaches else "none") + "."
    return text


def warm_cpu_seconds(row):
    """Median CPU seconds (user + system, all threads) of a saddle_bench row's warm runs."""
    import statistics
    runs = row["runs"][1:] or row["runs"]
    return statistics.median(r["cpu_seconds"] for r in runs)
