"""Ctrl-C (SIGINT) during an extraction or a verification raises KeyboardInterrupt promptly."""
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""
    import os, signal, sys, threading, time
    import numpy as np, saddle
    n = 176
    z, y, x = np.mgrid[:n, :n, :n].astype(np.float32) * np.float32(0.37)
    v = np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x)
    what = sys.argv[1]
    if what == "verify":
        small = v[:40, :40, :40]
        mesh = saddle.extract(small, 0.1)
    started, sent = [], []
    def progress(f):
        if not started:
            started.append(time.perf_counter())
            threading.Timer(0.3, lambda: (sent.append(time.perf_counter()), os.kill(os.getpid(), signal.SIGINT))).start()
    try:
        if what == "extract":
            saddle.extract(v, 0.1, threads=int(sys.argv[2]), progress=progress)
        elif what == "marching_cubes":
            saddle.marching_cubes(v, 0.1, threads=int(sys.argv[2]))
        else:
            for _ in range(100):
                saddle.verify(small, 0.1, mesh, threads=int(sys.argv[2]), progress=progress)
        print("finished")
    except KeyboardInterrupt:
        print("interrupted", time.perf_counter() - sent[0] if sent else -1)
""")


def run(what, threads, timer=None):
    script = SCRIPT
    if timer is not None:  # no progress callback of ours: start the timer before the call
        script = script.replace("\ntry:\n", "\nprogress(0)\ntry:\n", 1)
    out = subprocess.run([sys.executable, "-c", script, what, str(threads)], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    words = out.stdout.split()
    assert words[0] == "interrupted", out.stdout
    return float(words[1])


@pytest.mark.parametrize("threads", [1, 2])
def test_sigint_during_extract_raises_keyboard_interrupt_within_a_fifth_of_a_second(threads):
    assert 0 <= run("extract", threads) < 0.2


def test_sigint_during_marching_cubes_raises_keyboard_interrupt():
    assert 0 <= run("marching_cubes", 2, timer=True) < 0.2


def test_sigint_during_verify_raises_keyboard_interrupt():
    assert 0 <= run("verify", 2) < 0.5
