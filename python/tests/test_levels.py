"""marching_cubes' level checks, which read the data range only when they must: the default
level (the middle of the range) and an empty surface (a level outside the range is a
ValueError there, an empty surface inside it a RuntimeError, as in scikit-image)."""
import numpy as np
import pytest
from skimage.measure import marching_cubes as sk_marching_cubes

import saddle
from conftest import gyroid

RANGE = "Surface level must be within volume data range."


@pytest.mark.parametrize("level", [1e9, -1e9, float("inf"), -float("inf")])
def test_a_level_outside_the_range_is_skimages_value_error(level):
    volume = gyroid(12)
    with pytest.raises(ValueError, match=RANGE):
        saddle.marching_cubes(volume, level)
    with pytest.raises(ValueError, match=RANGE):
        sk_marching_cubes(volume, level)


@pytest.mark.parametrize("dtype", ["uint8", "int16", "float32", "float64"])
def test_the_extremes_are_inside_the_range(dtype):
    volume = (np.indices((6, 7, 8)).sum(0) % 5).astype(dtype)
    # At the maximum the samples equal to it are inside: a surface.
    verts, faces, _, _ = saddle.marching_cubes(volume, 4.0)
    assert len(faces) > 0
    # At the minimum every sample is inside: no surface, but no range error either.
    with pytest.raises(RuntimeError, match="No surface found at the given iso value."):
        saddle.marching_cubes(volume, 0.0)


def test_a_level_outside_the_range_of_the_whole_array_is_refused_with_step_and_mask():
    volume = gyroid(12)
    top = float(volume.max())
    with pytest.raises(ValueError, match=RANGE):
        saddle.marching_cubes(volume, top + 1.0, step_size=2)
    with pytest.raises(ValueError, match=RANGE):
        saddle.marching_cubes(volume, top + 1.0, mask=np.ones(volume.shape, bool))
    # Inside the range, a surface the mask removes entirely is "No surface found".
    with pytest.raises(RuntimeError, match="No surface found"):
        saddle.marching_cubes(volume, 0.0, mask=np.zeros(volume.shape, bool))


def test_a_nan_sample_is_named_whether_or_not_the_level_is_given():
    volume = gyroid(10)
    volume[3, 4, 5] = np.nan
    for level in (None, 0.0, 1e9):
        with pytest.raises(ValueError, match=r"\(i=5, j=4, k=3\) is NaN"):
            saddle.marching_cubes(volume, level)


def test_a_nan_level_is_the_librarys_value_error():
    with pytest.raises(ValueError, match="not a finite threshold"):
        saddle.marching_cubes(gyroid(8), float("nan"))


def test_the_default_level_is_the_middle_of_the_finite_range_of_every_dtype():
    for dtype in ("uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64"):
        volume = (np.indices((9, 10, 11)).sum(0) % 7).astype(dtype)
        np.testing.assert_array_equal(saddle.marching_cubes(volume)[0], saddle.marching_cubes(volume, 3.0)[0])
    volume = gyroid(12)
    volume[0, 0, 0] = np.inf     # infinities do not move the default level ...
    volume[0, 0, 1] = -np.inf
    with pytest.raises(ValueError, match="infinite"):   # ... and are then refused by name
        saddle.marching_cubes(volume)
