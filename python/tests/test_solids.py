"""Closed solids, constrained smoothing and the smoothstep interpolant from Python: the same
bytes as `saddle extract --closed / --smooth / --interpolant`, and the same refusals."""
import numpy as np
import pytest

import saddle
from conftest import gyroid
from test_cli_equal import run_cli


@pytest.mark.parametrize("flags, kwargs", [
    (["--closed"], {"closed": True}),
    (["--closed", "--flip"], {"closed": True, "flip": True}),
    (["--smooth", "3"], {"smooth": 3}),
    (["--interpolant", "smoothstep", "--normals"], {"interpolant": "smoothstep", "normals": True}),
])
def test_solids_and_moved_vertices_equal_the_cli_bit_for_bit(cli, tmp_path, flags, kwargs):
    volume = gyroid(18)
    out = run_cli(cli, tmp_path, volume, 0.1, *flags)
    mesh = saddle.extract(volume, 0.1, **kwargs)
    ours = tmp_path / "py.ply"
    mesh.write(ours)
    assert mesh.triangle_count > 100
    assert ours.read_bytes() == out.read_bytes()
    again = saddle.Extractor(volume).extract(0.1, **kwargs)
    np.testing.assert_array_equal(again.vertices, mesh.vertices)
    np.testing.assert_array_equal(again.faces, mesh.faces)


def test_a_closed_mesh_has_no_boundary_edge():
    mesh = saddle.extract(gyroid(18), 0.1, closed=True)
    faces = mesh.faces.astype(np.int64)
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert set(counts.tolist()) == {2}


@pytest.mark.parametrize("kwargs, words", [
    ({"closed": True, "method": "mc"}, "mc method"),
    ({"closed": True, "smooth": 2}, "cannot be combined with --closed"),
    ({"interpolant": "cubic"}, "unknown interpolant 'cubic'"),
    ({"smooth": -1}, "must be >= 0"),
])
def test_impossible_requests_are_value_errors(kwargs, words):
    with pytest.raises(ValueError, match=words):
        saddle.extract(gyroid(10), 0.1, **kwargs)
