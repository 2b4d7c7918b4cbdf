"""Concurrent multi-threaded calls from several Python threads: each borrows its own worker
arena from the library's pool (src/core/arenas.hpp), gets the mesh a lone call gets, and the
process does not grow over many rounds."""
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import saddle
from conftest import SANITIZED, gyroid


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def round_of_calls(pool, volumes, ex):
    def work(k):
        mc = saddle.marching_cubes(volumes[k % 3], 0.1, threads=2)
        m = ex.extract(0.2, normals=True, threads=2)
        return k % 3, mc, m
    return list(pool.map(work, range(6)))


def test_concurrent_multithreaded_calls_equal_lone_calls_and_do_not_grow_the_process():
    volumes = [gyroid(12 + k) for k in range(3)]
    alone = [saddle.marching_cubes(v, 0.1, threads=2) for v in volumes]
    ex = saddle.Extractor(volumes[0])
    alone_ex = ex.extract(0.2, normals=True, threads=2)
    with ThreadPoolExecutor(max_workers=3) as pool:
        for _ in range(50):
            for k, mc, m in round_of_calls(pool, volumes, ex):
                for a, b in zip(mc, alone[k]):
                    np.testing.assert_array_equal(a, b)
                np.testing.assert_array_equal(m.faces, alone_ex.faces)
                np.testing.assert_array_equal(m.normals, alone_ex.normals)
        before = rss_bytes()
        for _ in range(300):
            round_of_calls(pool, volumes, ex)
        grown = rss_bytes() - before
    # 3,600 multi-threaded calls; with an arena per call oneTBB kept ~7 KB each (25 MB).
    assert SANITIZED or grown < 2 * 1024 * 1024, f"RSS grew by {grown} bytes"
