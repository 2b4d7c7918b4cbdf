"""The public interface: scikit-image's signature, NumPy-style docstrings, type stubs."""
import inspect
import pathlib
import pydoc

import numpy as np
import pytest

import saddle

skimage_measure = pytest.importorskip("skimage.measure")


def test_marching_cubes_has_skimage_signature_plus_threads():
    ours = inspect.signature(saddle.marching_cubes)
    theirs = inspect.signature(skimage_measure.marching_cubes)
    names = list(ours.parameters)
    assert names[: len(theirs.parameters)] == list(theirs.parameters)
    assert names[len(theirs.parameters):] == ["threads"]
    for name, p in theirs.parameters.items():
        q = ours.parameters[name]
        assert q.kind == p.kind, name
        if name != "method":
            assert q.default == p.default, name
    assert ours.parameters["method"].default == "saddle"


def test_help_reads_like_skimage():
    text = pydoc.render_doc(saddle.marching_cubes, renderer=pydoc.plaintext)
    for section in ("Parameters\n    ----------", "Returns\n    -------", "Raises\n    ------", "Notes\n    -----",
                    "Examples\n    --------"):
        assert section in text, section
    for word in ("verts : (V, 3) array", "faces : (F, 3) array", "normals : (V, 3) array", "values : (V, ) array",
                 "mapped to 'saddle'", "highest corner", "degenerate"):
        assert word in text, word
    for f in (saddle.extract, saddle.read_volume, saddle.verify, saddle.write_mesh, saddle.Extractor):
        assert "Parameters" in (f.__doc__ or "") or "`mesh`" in (f.__doc__ or ""), f


def test_the_docstring_example_runs():
    import doctest
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner()
    for test in finder.find(saddle.marching_cubes, "marching_cubes", globs={"np": np, "saddle": saddle}):
        runner.run(test)
    assert runner.failures == 0 and runner.tries >= 3


def test_package_ships_type_stubs_for_every_public_name():
    pkg = pathlib.Path(saddle.__file__).parent
    assert (pkg / "py.typed").exists()
    stubs = (pkg / "__init__.pyi").read_text()
    for name in saddle.__all__:
        assert f"def {name}(" in stubs or f"class {name}" in stubs, name


def test_verify_report_exposes_every_check():
    volume = np.fromfunction(lambda z, y, x: (x - 5.3) ** 2 + (y - 4.1) ** 2 + (z - 4.7) ** 2, (10, 11, 12),
                             dtype=np.float32)
    mesh = saddle.extract(volume, 9.0)
    report = saddle.verify(volume, 9.0, mesh)
    assert report.passed and bool(report)
    names = [c.name for c in report.checks]
    assert names == ["welded", "degenerate_triangles", "duplicate_triangles", "manifold_edges", "manifold_vertices",
                     "holes", "orientation", "normals", "triangles_per_cell", "crossings", "partition", "topology",
                     "geometry", "self_intersections"]
    assert report["topology"].tested == report.crossed_cells > 0 and report["topology"].failed == 0
    assert "PASS" in report.text() and '"checks"' in report.json()
    flipped = saddle.verify(volume, 9.0, mesh.vertices, mesh.faces[:, ::-1])
    assert not flipped.passed and not flipped["normals"].passed


def test_write_mesh_accepts_marching_cubes_tuples(tmp_path):
    volume = np.fromfunction(lambda z, y, x: (x - 5.3) ** 2 + (y - 4.1) ** 2 + (z - 4.7) ** 2, (10, 11, 12),
                             dtype=np.float32)
    verts, faces, normals, values = saddle.marching_cubes(volume, 9.0)
    saddle.write_mesh((verts, faces, normals, values), tmp_path / "m.ply")
    back = saddle.read_mesh(tmp_path / "m.ply")
    np.testing.assert_array_equal(back.vertices, verts)
    np.testing.assert_array_equal(back.faces, faces)
    np.testing.assert_array_equal(back.normals, normals)
    np.testing.assert_array_equal(back.values, values)


def test_an_empty_surface_gives_empty_arrays_of_the_mesh_dtypes():
    # An empty mesh's buffers are null: the arrays are still (0, 3) views of the right dtypes
    # (under the sanitizers this is the check that no null buffer is dereferenced).
    mesh = saddle.extract(np.zeros((4, 4, 4), np.float32), 0.5)
    assert mesh.vertices.shape == (0, 3) and mesh.vertices.dtype == np.float32
    assert mesh.faces.shape == (0, 3) and mesh.faces.dtype == np.uint32
