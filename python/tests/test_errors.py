"""Errors: ValueError for usage and bad input (the command line's message), MemoryError for
sizes that cannot be met, OSError for files."""
import subprocess

import numpy as np
import pytest

import saddle

PREFIX = "saddle: error: "


def cli_message(cli, *args):
    r = subprocess.run([cli, *args], capture_output=True, text=True)
    assert r.returncode != 0
    line = r.stderr.strip()
    assert line.startswith(PREFIX) and "\n" not in line
    return line[len(PREFIX):]


def test_a_truncated_raw_file_is_a_value_error_with_the_cli_message(cli, tmp_path):
    raw = tmp_path / "short.raw"
    np.zeros(100, np.float32).tofile(raw)
    expected = cli_message(cli, "extract", str(raw), "--dims", "6", "5", "5", "--type", "float32", "--iso", "0",
                           "-o", str(tmp_path / "o.ply"))
    with pytest.raises(ValueError) as e:
        saddle.read_volume(raw, dims=(6, 5, 5), dtype="float32")
    assert str(e.value) == expected


def test_a_malformed_header_is_a_value_error_with_the_cli_message(cli, tmp_path):
    bad = tmp_path / "bad.nrrd"
    bad.write_bytes(b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 4\nencoding: raw\n\n" + bytes(256))
    expected = cli_message(cli, "info", str(bad))
    with pytest.raises(ValueError) as e:
        saddle.read_volume(bad)
    assert str(e.value) == expected


def test_nan_samples_are_a_value_error_naming_the_first_index(cli, tmp_path):
    a = np.zeros((4, 5, 6), np.float32)
    a[2, 3, 4] = np.nan
    raw = tmp_path / "nan.raw"
    a.tofile(raw)
    expected = cli_message(cli, "extract", str(raw), "--dims", "6", "5", "4", "--type", "float32", "--iso", "0",
                           "-o", str(tmp_path / "o.ply"))
    with pytest.raises(ValueError) as e:
        saddle.extract(a, 0.0)
    # The library names the array "volume" where the command line names the file.
    assert str(e.value) == expected.replace(str(raw), "volume", 1)
    assert "(i=4, j=3, k=2)" in str(e.value)


def test_usage_errors_are_value_errors():
    a = np.zeros((4, 5, 6), np.float32)
    with pytest.raises(ValueError, match="^threshold: nan is not a finite threshold$"):
        saddle.extract(a, float("nan"))
    with pytest.raises(ValueError, match="unknown method 'x'"):
        saddle.extract(a, 0.0, method="x")
    with pytest.raises(ValueError, match="unsupported sample type int64"):
        saddle.extract(a.astype(np.int64), 0.0)
    with pytest.raises(ValueError, match="needs 3"):
        saddle.extract(a[0], 0.0)
    with pytest.raises(ValueError, match="spacing"):
        saddle.extract(a, 0.0, spacing=(1, 0, 1))


def test_no_surface_is_a_runtime_error_as_in_skimage():
    a = np.zeros((4, 5, 6), np.float32)
    a[0, 0, 0] = 1
    with pytest.raises(RuntimeError, match="No surface found at the given iso value."):
        saddle.marching_cubes(a, 1.0, mask=np.zeros(a.shape, bool))


def test_absurd_sizes_are_memory_errors(tmp_path):
    raw = tmp_path / "v.raw"
    np.zeros(100, np.float32).tofile(raw)
    with pytest.raises(MemoryError, match="hint: the header's dimensions are probably corrupt"):
        saddle.read_volume(raw, dims=(600000, 500000, 500000), dtype="float32")


def test_missing_files_and_unwritable_outputs_are_os_errors(tmp_path):
    with pytest.raises(FileNotFoundError):
        saddle.read_volume(tmp_path / "missing.nrrd")
    with pytest.raises(FileNotFoundError):
        saddle.read_mesh(tmp_path / "missing.ply")
    mesh = saddle.extract(np.arange(27, dtype=np.float32).reshape(3, 3, 3), 13.5)
    with pytest.raises(OSError, match="cannot create a temporary file"):
        mesh.write(tmp_path / "no" / "such" / "dir.ply")
    assert not (tmp_path / "no").exists()


def test_a_progress_callback_returning_false_stops_with_cancelled():
    from conftest import gyroid
    volume = gyroid(40)
    seen = []
    with pytest.raises(saddle.Cancelled, match="cancel"):
        saddle.extract(volume, 0.1, threads=1, progress=lambda f: seen.append(f) or False)
    assert seen and issubclass(saddle.Cancelled, RuntimeError)
    # A callback returning None (or anything but False) only watches; fractions end at 1.
    seen.clear()
    saddle.extract(volume, 0.1, progress=seen.append)
    assert seen[-1] == 1.0 and seen == sorted(seen)


def test_an_exception_raised_by_a_progress_callback_propagates():
    from conftest import gyroid
    volume = gyroid(40)

    def boom(fraction):
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        saddle.extract(volume, 0.1, progress=boom)
    mesh = saddle.extract(volume, 0.1)
    with pytest.raises(ZeroDivisionError):
        saddle.verify(volume, 0.1, mesh, progress=boom)
    with pytest.raises(ZeroDivisionError):
        saddle.Extractor(volume, progress=boom)
