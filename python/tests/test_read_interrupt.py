"""Ctrl-C (SIGINT) during a long saddle.read_volume raises KeyboardInterrupt promptly, and the
reader is left usable (the next read of the same file succeeds)."""
import json
import subprocess
import sys
import textwrap

from conftest import SANITIZED

PROMPT = 0.5 if SANITIZED else 0.2

SCRIPT = textwrap.dedent("""
    import json, os, signal, sys, threading, time
    import saddle
    path = sys.argv[1]
    n = 200   # 8 million samples as text: the slowest reader, about a second here
    with open(path, "wb") as f:
        f.write(("NRRD0004\\ntype: uint8\\ndimension: 3\\nsizes: %%d %%d %%d\\nencoding: ascii\\n\\n" %% (n, n, n)).encode())
        f.write(b"7 " * n ** 3)
    sent = []
    def fire():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)
    tries = []
    for attempt in range(3):
        sent.clear()
        timer = threading.Timer(0.05, fire)
        try:
            start = time.perf_counter()
            timer.start()
            for _ in range(20):
                saddle.read_volume(path)
            tries.append(None)
        except KeyboardInterrupt:
            tries.append(time.perf_counter() - sent[0])
        if tries[-1] is not None and tries[-1] < %(prompt)r:
            break
    t = time.perf_counter()
    whole = saddle.read_volume(path)
    print(json.dumps({"tries": tries, "read_seconds": time.perf_counter() - t,
                      "after": [int(whole.samples.min()), int(whole.samples.max()), list(whole.dims)]}))
""") % {"prompt": PROMPT}


def test_sigint_during_read_volume_raises_keyboard_interrupt_promptly(tmp_path):
    r = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "text.nhdr")], capture_output=True, text=True,
                       timeout=240)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert None not in out["tries"], out
    assert min(out["tries"]) < PROMPT, out
    assert out["after"] == [7, 7, [200, 200, 200]]
