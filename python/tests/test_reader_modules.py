"""The TIFF, HDF5 and DICOM readers are modules the extension loads on first use
(docs/architecture.md, "Reader modules"); the package ships them beside the extension."""
import os
import pathlib
import subprocess
import sys

import saddle

DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data"
MODULES = ["saddle_io_tiff.so", "saddle_io_hdf5.so", "saddle_io_dicom.so"]


def test_the_modules_lie_beside_the_extension():
    here = pathlib.Path(saddle._saddle.__file__).parent
    assert sorted(p.name for p in here.glob("saddle_io_*.so")) == sorted(MODULES)


def test_tiff_hdf5_and_dicom_read_through_the_modules():
    assert saddle.read_volume(str(DATA / "volumes" / "tiff" / "bucky_i8.tif")).samples.shape == (32, 32, 32)
    assert saddle.read_volume(str(DATA / "volumes" / "hdf5" / "single.h5")).samples.ndim == 3
    assert saddle.read_volume(str(DATA / "dicom" / "rtdose.dcm")).samples.shape == (15, 10, 10)


def test_importing_loads_no_format_library_and_a_missing_module_is_a_value_error(tmp_path):
    code = (
        "import os, saddle\n"
        "maps = open('/proc/self/maps').read()\n"
        "assert 'libgdcm' not in maps and 'libhdf5' not in maps and 'saddle_io_' not in maps, 'loaded at import'\n"
        "try:\n"
        f"    saddle.read_volume({str(DATA / 'dicom' / 'rtdose.dcm')!r})\n"
        "except ValueError as e:\n"
        "    print(e)\n"
    )
    env = dict(os.environ, SADDLE_MODULE_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "cannot read DICOM files: the DICOM reader module cannot be loaded: saddle_io_dicom.so is not in " + str(
        tmp_path) + " (SADDLE_MODULE_DIR)" in r.stdout, r.stdout
