"""A mesh with no surface: the arrays asked for are empty arrays of the mesh's dtypes and
shapes, like the vertices; the ones not asked for are None."""
import numpy as np
import pytest

import saddle

from conftest import ellipsoid


def empty_volume():
    return np.zeros((5, 6, 7), np.float32)


@pytest.mark.parametrize("normals,values", [(True, False), (False, True), (True, True)])
def test_extract_of_an_empty_surface_gives_empty_normals_and_values_when_asked(normals, values):
    mesh = saddle.extract(empty_volume(), 0.5, normals=normals, values=values)
    assert mesh.vertex_count == 0 and mesh.triangle_count == 0
    if normals:
        assert isinstance(mesh.normals, np.ndarray)
        assert mesh.normals.shape == (0, 3) and mesh.normals.dtype == np.float32
    else:
        assert mesh.normals is None
    if values:
        assert isinstance(mesh.values, np.ndarray)
        assert mesh.values.shape == (0,) and mesh.values.dtype == np.float32
    else:
        assert mesh.values is None


def test_extract_of_an_empty_surface_without_normals_or_values_gives_none():
    mesh = saddle.extract(empty_volume(), 0.5)
    assert mesh.normals is None and mesh.values is None
    assert mesh.vertices.shape == (0, 3)


def test_an_extractor_of_an_empty_surface_gives_empty_normals_and_values_when_asked():
    mesh = saddle.Extractor(empty_volume()).extract(0.5, normals=True, values=True)
    assert mesh.normals.shape == (0, 3) and mesh.normals.dtype == np.float32
    assert mesh.values.shape == (0,) and mesh.values.dtype == np.float32


def test_a_volume_file_with_no_surface_gives_empty_normals(tmp_path):
    # saddle.Volume goes through the same binding path as arrays (_extract_volume).
    path = tmp_path / "flat.raw"
    empty_volume().tofile(path)
    volume = saddle.read_volume(str(path), dims=(7, 6, 5), dtype="float32")
    mesh = saddle.extract(volume, 0.5, normals=True, values=True)
    assert mesh.normals.shape == (0, 3) and mesh.values.shape == (0,)


def test_a_surface_still_gives_one_normal_and_value_per_vertex():
    mesh = saddle.extract(ellipsoid(), 0.0, normals=True, values=True)
    assert mesh.vertex_count > 0
    assert mesh.normals.shape == (mesh.vertex_count, 3) and mesh.values.shape == (mesh.vertex_count,)
