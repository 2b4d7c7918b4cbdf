"""marching_cubes against Debian's scikit-image (0.19): same results where both are right."""
import numpy as np
import pytest
from scipy.spatial import cKDTree

import saddle
from conftest import clear_level, ellipsoid, margin

skimage_measure = pytest.importorskip("skimage.measure")
sk_marching_cubes = skimage_measure.marching_cubes


def match(ours, theirs, tol=1e-5):
    """Index of each of our vertices in theirs; asserts a one-to-one match within tol."""
    d, i = cKDTree(theirs).query(ours)
    assert d.max() <= tol, f"a vertex is {d.max()} from every scikit-image vertex"
    assert len(np.unique(i)) == len(ours)
    return i


def vertex_normals_from_faces(verts, faces):
    """Area-weighted right-hand face normals accumulated at the vertices."""
    v = verts.astype(np.float64)
    n = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    acc = np.zeros_like(v)
    for k in range(3):
        np.add.at(acc, faces[:, k], n)
    return acc


def assert_same_surface(ours, theirs):
    verts, faces, normals, values = ours
    sv, sf, sn, sval = theirs
    assert verts.dtype == sv.dtype and faces.dtype == sf.dtype
    assert normals.dtype == sn.dtype and values.dtype == sval.dtype
    assert verts.shape == sv.shape and faces.shape == sf.shape
    i = match(verts, sv)
    # Same winding: the face normals around each vertex point the same way.
    a = vertex_normals_from_faces(verts, faces)
    b = vertex_normals_from_faces(sv, sf)[i]
    assert np.all(np.einsum("ij,ij->i", a, b) > 0)
    # Gradient normals: both toward decreasing values.
    assert np.all(np.einsum("ij,ij->i", normals.astype(np.float64), sn[i].astype(np.float64)) > 0.5)
    np.testing.assert_allclose(values, sval[i], rtol=1e-5, atol=1e-4)


@pytest.fixture(scope="module")
def field():
    v = ellipsoid()
    v -= np.float32(clear_level(v))   # no sample near level 0
    assert margin(v, 0.0) > 0.05
    assert saddle.extract(v, 0.0).stats["ambiguous_cells"] == 0
    return v


@pytest.mark.parametrize("direction", ["descent", "ascent"])
def test_same_mesh_and_orientation_as_skimage_for_both_gradient_directions(field, direction):
    assert_same_surface(saddle.marching_cubes(field, 0.0, gradient_direction=direction),
                        sk_marching_cubes(field, 0.0, gradient_direction=direction))


def test_descent_faces_point_outward_by_the_left_hand_rule_on_a_bright_object(field):
    verts, faces, _, _ = saddle.marching_cubes(field, 0.0)
    n = vertex_normals_from_faces(verts, faces)
    outward = verts - verts.mean(axis=0)
    assert np.all(np.einsum("ij,ij->i", n, outward) < 0)  # right-hand normals inward


def test_same_spacing_semantics(field):
    spacing = (0.5, 1.5, 2.25)
    ours = saddle.marching_cubes(field, 0.0, spacing=spacing)
    theirs = sk_marching_cubes(field, 0.0, spacing=spacing)
    assert ours[0].dtype == np.float64
    assert_same_surface(ours, theirs)


@pytest.mark.parametrize("step", [2, 3])
def test_same_step_size_semantics(step):
    v = ellipsoid((31, 34, 37), (15.2, 16.1, 18.3), (11.1, 12.3, 14.2))
    v -= np.float32(clear_level(v[::step, ::step, ::step]))
    assert margin(v[::step, ::step, ::step], 0.0) > 0.05
    assert_same_surface(saddle.marching_cubes(v, 0.0, step_size=step),
                        sk_marching_cubes(v, 0.0, step_size=step))


@pytest.mark.parametrize("step", [1, 2])
def test_same_mask_semantics(field, step):
    mask = np.zeros(field.shape, bool)
    mask[4:15, 3:17, 9:23] = True
    mask[8, 12, 14] = False
    ours = saddle.marching_cubes(field, 0.0, mask=mask, step_size=step)
    theirs = sk_marching_cubes(field, 0.0, mask=mask, step_size=step)
    assert 0 < len(ours[1]) < len(saddle.marching_cubes(field, 0.0, step_size=step)[1])
    assert_same_surface(ours, theirs)


def test_default_level_is_the_middle_of_the_range(field):
    lo, hi = float(field.min()), float(field.max())
    assert_same_surface(saddle.marching_cubes(field), saddle.marching_cubes(field, 0.5 * (lo + hi)))
    assert len(saddle.marching_cubes(field)[0]) == len(sk_marching_cubes(field)[0])


def test_bool_volume_level_defaults_to_one_half(field):
    b = field > 0
    verts, faces, _, _ = saddle.marching_cubes(b)
    sv, sf, _, _ = sk_marching_cubes(b)
    assert verts.shape == sv.shape and faces.shape == sf.shape
    match(verts, sv)


def test_allow_degenerate_false_gives_skimage_dtypes(field):
    ours = saddle.marching_cubes(field, 0.0, spacing=(1, 2, 3), allow_degenerate=False)
    theirs = sk_marching_cubes(field, 0.0, spacing=(1, 2, 3), allow_degenerate=False)
    assert [a.dtype for a in ours] == [a.dtype for a in theirs]
    assert ours[1].shape == theirs[1].shape


def test_skimage_method_names_map_to_saddle(field):
    ref = saddle.marching_cubes(field, 0.0)
    for method in ("lewiner", "lorensen"):
        got = saddle.marching_cubes(field, 0.0, method=method)
        for a, b in zip(got, ref):
            np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="method should be one of"):
        saddle.marching_cubes(field, 0.0, method="dual")


def test_same_errors_as_skimage_for_bad_arguments(field):
    for kwargs, text in (({"level": 1e9}, "Surface level must be within volume data range."),
                         ({"level": 0.0, "step_size": 0}, "step_size must be at least one."),
                         ({"level": 0.0, "gradient_direction": "up"}, "Incorrect input up")):
        with pytest.raises(ValueError) as ours:
            saddle.marching_cubes(field, **kwargs)
        with pytest.raises(ValueError) as theirs:
            sk_marching_cubes(field, **kwargs)
        assert text in str(ours.value) and text in str(theirs.value)
    with pytest.raises(ValueError, match="at least 2x2x2"):
        saddle.marching_cubes(np.zeros((1, 4, 4), np.float32))


def test_ambiguous_volume_saddle_verifies_and_skimage_fails(data):
    bucky = np.fromfile(data / "real" / "bucky" / "Bucky.raw", np.uint8).reshape(32, 32, 32)
    level = 128.5
    ours = saddle.marching_cubes(bucky, level)
    report = saddle.verify(bucky, level, ours[0], ours[1], order="array", normals="descent")
    assert report.passed, report.text()
    theirs = sk_marching_cubes(bucky, level)
    report = saddle.verify(bucky, level, theirs[0], theirs[1], order="array", normals="descent")
    assert not report.passed
    assert not report["topology"].passed and report["topology"].failed > 0
    assert report["orientation"].passed and report["normals"].passed  # right way round, wrong topology
