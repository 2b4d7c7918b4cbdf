"""saddle.extract gives the mesh `saddle extract` writes, bit for bit, for the same samples."""
import pathlib
import subprocess

import numpy as np
import pytest

import saddle
from conftest import ellipsoid, gyroid


def run_cli(cli, tmp_path, volume, iso, *extra):
    raw = tmp_path / "v.raw"
    np.ascontiguousarray(volume).tofile(raw)
    nz, ny, nx = volume.shape
    out = tmp_path / "cli.ply"
    subprocess.run([cli, "extract", str(raw), "--dims", str(nx), str(ny), str(nz), "--type",
                    volume.dtype.name, "--iso", repr(iso), "-o", str(out), *extra],
                   check=True, capture_output=True)
    return out


@pytest.mark.parametrize("dtype", ["uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64"])
def test_extract_equals_cli_bit_for_bit(cli, tmp_path, dtype):
    g = gyroid(20, np.float64)
    info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else None
    if info is not None:
        lo, hi = max(info.min, -100), min(info.max, 200)
        volume = np.round((g + 1.5) / 3.0 * (hi - lo) + lo).astype(dtype)
        iso = float(volume.astype(np.float64).mean()) + 0.5
    else:
        volume = g.astype(dtype)
        iso = 0.0625
    out = run_cli(cli, tmp_path, volume, iso, "--normals")
    mesh = saddle.extract(volume, iso, normals=True)
    ours = tmp_path / "py.ply"
    mesh.write(ours)
    assert mesh.triangle_count > 100
    assert ours.read_bytes() == out.read_bytes()
    back = saddle.read_mesh(out)
    np.testing.assert_array_equal(back.vertices, mesh.vertices)
    np.testing.assert_array_equal(back.faces, mesh.faces)
    np.testing.assert_array_equal(back.normals, mesh.normals)


@pytest.mark.parametrize("method", ["saddle", "greedy", "mc"])
def test_every_method_and_geometry_equals_cli(cli, tmp_path, method):
    volume = gyroid(18)
    out = run_cli(cli, tmp_path, volume, 0.1, "--method", method, "--spacing", "0.5", "1.25", "2",
                  "--origin", "-3", "4", "0.5", "--values")
    mesh = saddle.extract(volume, 0.1, method=method, spacing=(0.5, 1.25, 2), origin=(-3, 4, 0.5), values=True)
    ours = tmp_path / "py.ply"
    mesh.write(ours)
    assert ours.read_bytes() == out.read_bytes()


def test_layouts_of_the_same_samples_give_the_same_mesh(tmp_path):
    volume = gyroid(20)
    ref = saddle.extract(volume, 0.2)
    fortran = np.asfortranarray(volume)
    transposed_back = np.ascontiguousarray(volume.T).T      # F-order view of the same samples
    padded = np.zeros((22, 24, 26), np.float32)
    padded[1:21, 2:22, 3:23] = volume
    view = padded[1:21, 2:22, 3:23]                          # strided view
    doubled = np.repeat(volume, 2, axis=2)[:, :, ::2]         # every second sample
    mm_path = tmp_path / "v.f32"
    volume.tofile(mm_path)
    memmap = np.memmap(mm_path, dtype=np.float32, mode="r", shape=volume.shape)
    for a in (fortran, transposed_back, view, doubled, memmap):
        m = saddle.extract(a, 0.2)
        np.testing.assert_array_equal(m.vertices, ref.vertices)
        np.testing.assert_array_equal(m.faces, ref.faces)


def test_reversed_axes_give_the_mirrored_samples_mesh():
    volume = gyroid(16)
    a = saddle.extract(volume[:, ::-1, :], 0.2)
    b = saddle.extract(np.ascontiguousarray(volume[:, ::-1, :]), 0.2)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)


def test_read_volume_then_extract_equals_cli_on_a_real_file(cli, tmp_path, data):
    path = data / "real" / "headsq" / "quarter.nhdr"
    out = tmp_path / "cli.ply"
    subprocess.run([cli, "extract", str(path), "--iso", "1150", "-o", str(out)], check=True, capture_output=True)
    vol = saddle.read_volume(path)
    ours = tmp_path / "py.ply"
    saddle.extract(vol, 1150).write(ours)
    assert ours.read_bytes() == out.read_bytes()
    # The samples as an array, with the header's spacing, give the same mesh too.
    ours2 = tmp_path / "py2.ply"
    saddle.extract(vol.samples, 1150, spacing=vol.spacing, origin=vol.origin, direction=vol.direction).write(ours2)
    assert ours2.read_bytes() == out.read_bytes()


def test_bool_arrays_are_zero_one_samples(cli, tmp_path):
    mask = ellipsoid() > 0
    out = run_cli(cli, tmp_path, mask.astype(np.uint8), 0.5)
    ours = tmp_path / "py.ply"
    saddle.extract(mask, 0.5).write(ours)
    assert ours.read_bytes() == out.read_bytes()
