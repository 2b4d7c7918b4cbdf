"""Every sample type saddle supports, bool, C and Fortran order, views and memmaps."""
import numpy as np
import pytest

import saddle
from conftest import gyroid

TYPES = ["uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64"]


def scaled(dtype):
    g = gyroid(16, np.float64)
    if np.dtype(dtype).kind == "f":
        return g.astype(dtype)
    return np.round(g * 50 + 60).astype(dtype)


@pytest.mark.parametrize("dtype", TYPES)
def test_every_type_is_meshed_in_its_own_type(dtype):
    a = scaled(dtype)
    iso = 0.1 if a.dtype.kind == "f" else 60.5
    m = saddle.extract(a, iso)
    ref = saddle.extract(a.astype(np.float64), iso)
    assert m.triangle_count > 50
    np.testing.assert_array_equal(m.faces, ref.faces)
    np.testing.assert_allclose(m.vertices, ref.vertices, atol=1e-5)
    verts, faces, normals, values = saddle.marching_cubes(a, iso)
    assert verts.dtype == np.float32 and faces.dtype == np.int32 and len(faces) == m.triangle_count


def test_other_types_are_converted_by_marching_cubes_only():
    a = scaled("int16").astype(np.int64)
    ref = saddle.marching_cubes(a.astype(np.float64), 60.5)
    got = saddle.marching_cubes(a, 60.5)
    np.testing.assert_array_equal(got[1], ref[1])
    f16 = gyroid(16).astype(np.float16)
    assert len(saddle.marching_cubes(f16, 0.1)[1]) == len(saddle.marching_cubes(f16.astype(np.float32), 0.1)[1])
    big_endian = scaled("uint16").astype(">u2")
    assert len(saddle.marching_cubes(big_endian, 60.5)[1]) == len(saddle.marching_cubes(scaled("uint16"), 60.5)[1])
    with pytest.raises(ValueError, match="byte order"):
        saddle.extract(big_endian, 60.5)


def test_bool_is_zero_and_one():
    b = gyroid(16) > 0.2
    m = saddle.extract(b, 0.5)
    ref = saddle.extract(b.astype(np.uint8), 0.5)
    np.testing.assert_array_equal(m.vertices, ref.vertices)
    np.testing.assert_array_equal(m.faces, ref.faces)


def test_memory_orders_views_and_memmaps_give_the_same_marching_cubes(tmp_path):
    a = gyroid(18)
    ref = saddle.marching_cubes(a, 0.1)
    path = tmp_path / "a.f32"
    a.tofile(path)
    big = np.zeros((20, 36, 19), np.float32)
    big[1:19, ::2, :18][:] = a
    for b in (np.asfortranarray(a), big[1:19, ::2, :18], np.memmap(path, np.float32, "r", shape=a.shape),
              np.lib.stride_tricks.as_strided(a, a.shape, a.strides)):
        got = saddle.marching_cubes(b, 0.1)
        for x, y in zip(got, ref):
            np.testing.assert_array_equal(x, y)


def test_a_read_volume_is_accepted_by_marching_cubes_and_extractor(data):
    vol = saddle.read_volume(data / "real" / "bucky" / "Bucky.raw", dims=(32, 32, 32), dtype="uint8")
    verts, faces, _, _ = saddle.marching_cubes(vol, 128.5)
    assert len(faces) == saddle.extract(vol, 128.5).triangle_count
    ex = saddle.Extractor(vol)
    for iso in (64.5, 128.5):
        np.testing.assert_array_equal(ex.extract(iso).faces, saddle.extract(vol, iso).faces)


def test_nibabel_order_transposed_is_what_saddle_reads_from_the_nifti_file(data):
    """docs/python.md: nibabel's array is indexed [i, j, k] (Fortran order); its transpose is
    what read_volume returns, and extracting it gives the file's mesh in index coordinates."""
    path = data / "real" / "avg152T1" / "avg152T1_RL_nifti.nii.gz"
    vol = saddle.read_volume(path)
    try:
        import nibabel
        nib_data = np.asanyarray(nibabel.load(str(path)).dataobj)
    except ImportError:  # the layout nibabel returns: the same samples indexed [i, j, k]
        nib_data = np.asfortranarray(vol.samples.T)
    assert nib_data.shape == tuple(vol.dims)
    np.testing.assert_array_equal(nib_data.T, vol.samples)
    a = saddle.extract(nib_data.T, 100.5, frame="index")
    b = saddle.extract(vol, 100.5, frame="index")
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    # marching_cubes(nib_data) returns columns (i, j, k): the same crossings (interior vertices
    # may sit elsewhere: the interior test sweeps along saddle's x, here k).
    verts = saddle.marching_cubes(nib_data, 100.5)[0]
    assert len(verts) == b.vertex_count
    lo = verts.min(axis=0)
    np.testing.assert_allclose(lo, b.vertices.min(axis=0), atol=1e-4)


def test_simpleitk_order_is_what_saddle_reads(data):
    """docs/python.md: SimpleITK's array is C-order [z, y, x]; with the image's spacing, origin
    and direction saddle.extract gives the command line's world-frame mesh."""
    vol = saddle.read_volume(data / "real" / "HeadMRVolume" / "HeadMRVolume.mhd")
    try:
        import SimpleITK as sitk
        img = sitk.ReadImage(str(data / "real" / "HeadMRVolume" / "HeadMRVolume.mhd"))
        arr, spacing, origin = sitk.GetArrayViewFromImage(img), img.GetSpacing(), img.GetOrigin()
        direction = np.reshape(img.GetDirection(), (3, 3))
    except ImportError:  # what SimpleITK returns: the samples [z, y, x], geometry (x, y, z)
        arr, spacing, origin, direction = vol.samples, vol.spacing, vol.origin, vol.direction
    a = saddle.extract(arr, 100.5, spacing=spacing, origin=origin, direction=direction)
    b = saddle.extract(vol, 100.5)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    verts = saddle.marching_cubes(arr, 100.5, spacing=spacing[::-1])[0][:, ::-1]   # to (x, y, z)
    np.testing.assert_allclose(np.sort(verts[:, 2]), np.sort(b.vertices[:, 2] - origin[2]), atol=1e-3)


def test_an_unaligned_array_is_read_correctly():
    a = gyroid(14)
    buf = bytearray(a.nbytes + 1)
    unaligned = np.frombuffer(buf, np.float32, count=a.size, offset=1).reshape(a.shape)
    unaligned[...] = a
    assert not unaligned.flags.aligned
    ref = saddle.extract(a, 0.1)
    got = saddle.extract(unaligned, 0.1)
    np.testing.assert_array_equal(got.vertices, ref.vertices)
    np.testing.assert_array_equal(got.faces, ref.faces)


def test_a_transposed_array_moves_only_vertices_inside_tunnel_cells():
    a = np.random.default_rng(1).random((12, 13, 14)).astype(np.float32)
    v1, f1, _, _ = saddle.marching_cubes(a, 0.5)
    v2, f2, _, _ = saddle.marching_cubes(np.ascontiguousarray(a.T), 0.5)
    assert len(v1) == len(v2) and len(f1) == len(f2)
    assert saddle.extract(a, 0.5).stats["interior_vertices"] == 278

    def on_edge(v):  # a vertex on a grid edge has two whole coordinates
        return (np.abs(v - np.round(v)) < 1e-6).sum(axis=1) >= 2

    edge1 = set(map(tuple, np.round(v1[on_edge(v1)], 5)))
    edge2 = set(map(tuple, np.round(v2[on_edge(v2)][:, ::-1], 5)))
    assert edge1 == edge2
    inside1 = set(map(tuple, np.round(v1[~on_edge(v1)], 5)))
    inside2 = set(map(tuple, np.round(v2[~on_edge(v2)][:, ::-1], 5)))
    assert len(inside1) == len(inside2) == 278
    assert len(inside1 - inside2) == 15
    for verts, faces, vol in ((v1, f1, a), (v2, f2, np.ascontiguousarray(a.T))):
        assert saddle.verify(vol, 0.5, verts, faces, order="array", normals="descent").passed
