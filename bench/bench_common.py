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
