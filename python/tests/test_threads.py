"""The GIL is released while saddle works; concurrent calls give the meshes serial calls give."""
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import saddle
from conftest import gyroid


def test_concurrent_calls_from_threads_equal_serial_calls():
    volumes = [gyroid(20 + k) for k in range(4)]
    serial = [saddle.marching_cubes(v, 0.1) for v in volumes]
    ex = saddle.Extractor(volumes[0])
    serial_ex = ex.extract(0.3)

    def work(k):
        got = saddle.marching_cubes(volumes[k % 4], 0.1, threads=1)
        e = ex.extract(0.3, threads=1)
        return k % 4, got, e

    with ThreadPoolExecutor(max_workers=4) as pool:
        for k, got, e in pool.map(work, range(16)):
            for a, b in zip(got, serial[k]):
                np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(e.faces, serial_ex.faces)


def test_other_python_threads_run_during_an_extraction():
    volume = gyroid(120)
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.01)
    start = time.perf_counter()
    saddle.extract(volume, 0.1, threads=1)
    saddle.marching_cubes(volume, 0.1, threads=1)
    end = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if start < x < end]
    # With the GIL held for the whole call the counter would stall (Python's switch interval
    # is 5 ms, a single C call never yields it).
    assert end - start > 0.05
    assert len(during) > (end - start) / 0.01, f"{len(during)} ticks in {end - start:.3f} s"
