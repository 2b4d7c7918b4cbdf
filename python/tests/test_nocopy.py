"""No copies: outputs are views of the C++ mesh, inputs are read where they lie."""
import gc
import subprocess
import sys
import textwrap
import weakref

import numpy as np
import pytest

import saddle
from conftest import SANITIZED, gyroid

# Whether the library reads strided NumPy memory in place (saddle::VolumeView). Until it does,
# the binding copies each input once into a saddle::Volume.
IN_PLACE = getattr(saddle._saddle, "_reads_in_place", False)


def base_chain(a):
    out = []
    while a is not None:
        out.append(a)
        a = getattr(a, "base", None)
    return out


def test_mesh_arrays_are_views_of_the_cpp_mesh():
    mesh = saddle.extract(gyroid(16), 0.1, normals=True, values=True)
    for name in ("vertices", "faces", "normals", "values"):
        a, b = getattr(mesh, name), getattr(mesh, name)
        assert a.base is mesh and not a.flags.owndata
        assert np.shares_memory(a, b)            # two reads, one buffer
        assert a.ctypes.data == b.ctypes.data
    assert mesh.vertices.dtype == np.float32 and mesh.faces.dtype == np.uint32


def test_mesh_arrays_keep_the_mesh_alive():
    mesh = saddle.extract(gyroid(16), 0.1)
    verts = mesh.vertices
    ref = weakref.ref(mesh) if hasattr(mesh, "__weakref__") else None
    expected = verts.copy()
    del mesh
    gc.collect()
    np.testing.assert_array_equal(verts, expected)
    assert isinstance(verts.base, saddle.Mesh)
    del ref


def test_marching_cubes_outputs_share_one_cpp_mesh():
    verts, faces, normals, values = saddle.marching_cubes(gyroid(16), 0.1)
    owners = {id(base_chain(a)[-1]) for a in (verts, faces, normals, values)}
    assert len(owners) == 1
    assert isinstance(base_chain(verts)[-1], saddle.Mesh)
    assert not any(a.flags.owndata for a in (verts, faces, normals, values))


def test_masked_and_stepped_marching_cubes_outputs_are_views_of_the_mesh_too():
    v = gyroid(24)
    for kwargs in ({"mask": v > -0.5}, {"step_size": 2}, {"mask": v > -0.5, "step_size": 3}):
        verts, faces, normals, values = saddle.marching_cubes(v, 0.1, **kwargs)
        assert len(faces) > 0
        assert len({id(base_chain(a)[-1]) for a in (verts, faces, normals, values)}) == 1, kwargs
        assert not any(a.flags.owndata for a in (verts, faces, normals, values)), kwargs


def test_read_volume_samples_are_a_view_of_the_volume(data):
    vol = saddle.read_volume(data / "real" / "headsq" / "quarter.nhdr")
    s1, s2 = vol.samples, vol.samples
    assert s1.base is vol and np.shares_memory(s1, s2)
    assert s1.shape == tuple(reversed(vol.dims)) and s1.dtype == np.int16
    del vol
    gc.collect()
    assert int(s1.max()) > 1150   # the view keeps the samples alive


def test_extractor_keeps_the_array_alive():
    a = gyroid(16)
    expected = saddle.extract(a, 0.1)
    ex = saddle.Extractor(a)
    ref = weakref.ref(a) if hasattr(a, "__weakref__") else None
    del a
    gc.collect()
    m = ex.extract(0.1)
    np.testing.assert_array_equal(m.vertices, expected.vertices)
    np.testing.assert_array_equal(m.faces, expected.faces)
    assert ex.volume is not None
    del ref


PEAK = textwrap.dedent("""
    import resource, sys, numpy as np, saddle
    n = 384
    a = np.ones((n, n, n), np.uint8)             # 56.6 MB, every page touched
    a[150:230, 150:230, 150:230] = 200
    view = a[::{step}, :, ::-1] if {step} > 1 else a
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    m = saddle.extract(view, 100, threads=1)
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print((after - before) * 1024, view.size)
""")


@pytest.mark.parametrize("step", [1, 2])
@pytest.mark.skipif(SANITIZED, reason="AddressSanitizer's redzones and quarantine change peak memory")
@pytest.mark.xfail(not IN_PLACE, strict=True,
                   reason="the library has no strided view yet: the binding copies the samples into a saddle::Volume")
def test_extraction_does_not_copy_the_samples(step):
    out = subprocess.run([sys.executable, "-c", PEAK.format(step=step)], check=True, capture_output=True, text=True)
    grown, sample_bytes = (int(x) for x in out.stdout.split())
    # A copy would add the samples' size; the extraction's own working memory here is ~8 MB.
    assert grown < sample_bytes // 2, f"peak memory grew by {grown} bytes for {sample_bytes} bytes of samples"
