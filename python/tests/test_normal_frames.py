"""Normals under the identity direction matrix (which skips the matrix product) carry the same
bits as under a permutation matrix (which does the product): the permuted columns, zero signs
included, on samples with many exactly zero gradient components and -0.0 samples."""
import numpy as np
import pytest

import saddle

# Cyclic: det +1 (no mirroring, the same winding), every entry 0 or 1 (no sign change of a zero).
CYCLE = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]], float)


def plateaus():
    # Integer steps of a ball: wide flat runs (zero gradient components) and -0.0 outside.
    z, y, x = np.mgrid[:14, :15, :16].astype(np.float64)
    f = np.floor(6.0 - np.sqrt((x - 7.3) ** 2 + (y - 6.9) ** 2 + (z - 6.6) ** 2) / 1.4)
    f = np.maximum(f, 0.0).astype(np.float32)
    f[f == 0] = -0.0
    return f


def saddles(n=10, seed=7):
    # Random samples: many ambiguous cells, so interior vertices (the trilinear gradient) too.
    rng = np.random.default_rng(seed)
    return np.round(rng.uniform(-2, 2, (n, n + 1, n + 2))).astype(np.float32)


@pytest.mark.parametrize("volume,iso", [(plateaus(), 0.5), (plateaus(), 2.5), (saddles(), 0.5)])
@pytest.mark.parametrize("flip", [False, True])
def test_identity_normals_are_the_permuted_products_bit_for_bit(volume, iso, flip):
    plain = saddle.extract(volume, iso, normals=True, flip=flip)
    turned = saddle.extract(volume, iso, normals=True, flip=flip, direction=CYCLE)
    assert plain.vertex_count > 0 and turned.vertex_count == plain.vertex_count
    np.testing.assert_array_equal(turned.faces, plain.faces)
    # w = D^-T v = D v for a permutation: (v1, v2, v0).
    expected = plain.normals[:, [1, 2, 0]]
    assert np.array_equal(turned.normals.view(np.uint32), np.ascontiguousarray(expected).view(np.uint32))
    # The case the shortcut must get right does occur: exact zero components, of both signs.
    zeros = plain.normals[plain.normals == 0]
    assert zeros.size > 0


def test_plateaus_give_negative_zero_normal_components():
    # The signed-zero argument is exercised, not vacuous: some component is -0.0.
    n = saddle.extract(plateaus(), 0.5, normals=True).normals
    assert np.any((n == 0) & np.signbit(n))
