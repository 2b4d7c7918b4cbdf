"""saddle.retained_working_memory and saddle.release_working_memory: what a call keeps for the
next one, and giving it back without changing any later mesh."""
import numpy as np

import saddle
from conftest import gyroid


def test_a_finished_call_leaves_working_memory_that_release_frees_and_counts():
    volume = gyroid(40)
    saddle.release_working_memory()
    assert saddle.retained_working_memory() == 0
    result = saddle.marching_cubes(volume, 0.1, threads=1)
    del result
    kept = saddle.retained_working_memory()
    assert isinstance(kept, int)
    assert kept > 0  # at least the workspace: one 8-byte record per crossed cell
    assert saddle.release_working_memory() == kept
    assert saddle.retained_working_memory() == 0
    assert saddle.release_working_memory() == 0


def test_meshes_after_a_release_are_the_same_bit_for_bit():
    volume = gyroid(40)
    before = [np.array(a) for a in saddle.marching_cubes(volume, 0.1, threads=2)]
    m = saddle.extract(volume, 0.1, normals=True, values=True)
    extracted = [np.array(a) for a in (m.vertices, m.faces, m.normals, m.values)]
    del m
    saddle.release_working_memory()
    after = saddle.marching_cubes(volume, 0.1, threads=2)
    for a, b in zip(before, after):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    saddle.release_working_memory()
    m = saddle.extract(volume, 0.1, normals=True, values=True)
    for a, b in zip(extracted, (m.vertices, m.faces, m.normals, m.values)):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_an_extractors_idle_workspace_is_counted_and_released():
    ex = saddle.Extractor(gyroid(32))
    saddle.release_working_memory()
    ex.extract(0.1)
    kept = saddle.retained_working_memory()
    assert kept > 0
    assert saddle.release_working_memory() == kept
    assert saddle.retained_working_memory() == 0
