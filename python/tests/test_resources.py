"""No growth over 1,000 extractions: neither Python objects (tracemalloc) nor the process (RSS)."""
import gc
import tracemalloc

import numpy as np
import pytest

import saddle
from conftest import SANITIZED, gyroid


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def cycle(volume, ex, threads=1):
    m = saddle.extract(volume, 0.1, normals=True, values=True, threads=threads)
    _ = (m.vertices.sum(), m.faces.shape, m.normals, m.values)
    verts, faces, normals, values = saddle.marching_cubes(volume, 0.1, mask=volume > -0.5, threads=threads)
    _ = ex.extract(0.2, threads=threads).faces
    try:
        saddle.extract(volume, float("nan"))
    except ValueError:
        pass


def test_no_growth_over_a_thousand_extractions():
    volume = gyroid(12)
    ex = saddle.Extractor(volume)
    for _ in range(300):
        cycle(volume, ex)
    gc.collect()
    before_rss = rss_bytes()
    for _ in range(1000):
        cycle(volume, ex)
    gc.collect()
    after_rss = rss_bytes()
    # AddressSanitizer keeps freed memory in quarantine: RSS says nothing there.
    assert SANITIZED or after_rss - before_rss < 2 * 1024 * 1024, f"RSS grew by {after_rss - before_rss} bytes"
    # Python's caches (small strings, free lists) fill up over the first thousand calls or so
    # under tracemalloc: the second thousand is the one measured (tracemalloc's own records
    # make the RSS figure above meaningless while it runs).
    tracemalloc.start()
    for _ in range(1000):
        cycle(volume, ex)
    gc.collect()
    before_py = tracemalloc.get_traced_memory()[0]
    for _ in range(1000):
        cycle(volume, ex)
    gc.collect()
    after_py = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    assert after_py - before_py < 16 * 1024, f"Python memory grew by {after_py - before_py} bytes"


@pytest.mark.skipif(SANITIZED, reason="AddressSanitizer's quarantine grows RSS by design")
def test_no_rss_growth_over_a_thousand_multithreaded_extractions():
    # oneTBB keeps a few kilobytes per task arena that workers joined: the library borrows its
    # arenas from a pool (src/core/arenas.hpp) instead of creating one per call.
    volume = gyroid(12)
    ex = saddle.Extractor(volume)
    for _ in range(300):
        cycle(volume, ex, threads=2)
    gc.collect()
    before = rss_bytes()
    for _ in range(1000):
        cycle(volume, ex, threads=2)
    gc.collect()
    assert rss_bytes() - before < 2 * 1024 * 1024, f"RSS grew by {rss_bytes() - before} bytes"


def test_verify_reports_do_not_accumulate():
    volume = gyroid(10)
    mesh = saddle.extract(volume, 0.1)
    for _ in range(20):
        saddle.verify(volume, 0.1, mesh)
    before = rss_bytes()
    for _ in range(200):
        r = saddle.verify(volume, 0.1, mesh.vertices, mesh.faces)
        assert r.passed
    assert SANITIZED or rss_bytes() - before < 4 * 1024 * 1024
