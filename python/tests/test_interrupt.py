"""Ctrl-C (SIGINT) during an extraction or a verification raises KeyboardInterrupt promptly.

One child process (SIGINT goes to it alone) runs every case; each case starts a timer once
saddle has begun to work and measures the time from the signal to the KeyboardInterrupt. On a
loaded machine the scheduler alone can delay a wake-up, so a case gets up to three tries and
its best latency is the one judged; every try must end in KeyboardInterrupt.
"""
import json
import subprocess
import sys
import textwrap

import pytest

from conftest import SANITIZED

# Instrumented code runs two to three times slower between two checks for a signal.
PROMPT = 0.5 if SANITIZED else 0.2

SCRIPT = textwrap.dedent("""
    import json, os, signal, threading, time
    import numpy as np, saddle
    n = 160
    z, y, x = np.mgrid[:n, :n, :n].astype(np.float32) * np.float32(0.37)
    v = np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x)
    small = np.ascontiguousarray(v[:40, :40, :40])
    mesh = saddle.extract(small, 0.1)
    sent = []
    def arm(delay):
        def fire():
            sent.append(time.perf_counter())
            os.kill(os.getpid(), signal.SIGINT)
        t = threading.Timer(delay, fire)
        t.start()
        return t
    def first_call(delay):
        armed = []
        def progress(f):
            if not armed:
                armed.append(arm(delay))
        return progress
    # Each case repeats its call, so that the signal lands inside one however fast the machine
    # is (a single 160^3 extraction can end before the timer fires).
    def repeat(call, progress):
        return [call(progress) for _ in range(200)]
    cases = {
        "extract-1": lambda: repeat(lambda p: saddle.extract(v, 0.1, threads=1, progress=p), first_call(0.2)),
        "extract-2": lambda: repeat(lambda p: saddle.extract(v, 0.1, threads=2, progress=p), first_call(0.1)),
        "marching_cubes": lambda: (arm(0.3), [saddle.marching_cubes(v, 0.1, threads=2) for _ in range(200)]),
        "verify": lambda: [saddle.verify(small, 0.1, mesh, progress=first_call(0.05)) for _ in range(100)],
    }
    out = {}
    for name, case in cases.items():
        out[name] = []
        for attempt in range(3):
            sent.clear()
            try:
                case()
                out[name].append(None)   # finished: the signal came too late
            except KeyboardInterrupt:
                out[name].append(time.perf_counter() - sent[0])
            if out[name][-1] is not None and out[name][-1] < %(prompt)r:
                break
    print(json.dumps(out))
""") % {"prompt": PROMPT}


@pytest.fixture(scope="module")
def latencies():
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.parametrize("case", ["extract-1", "extract-2", "marching_cubes"])
def test_sigint_during_extraction_raises_keyboard_interrupt_within_a_fifth_of_a_second(latencies, case):
    tries = latencies[case]
    assert None not in tries, f"an extraction finished despite the signal: {tries}"
    assert min(tries) < PROMPT, tries


def test_sigint_during_verify_raises_keyboard_interrupt(latencies):
    tries = latencies["verify"]
    assert None not in tries and min(tries) < 2.5 * PROMPT, tries
