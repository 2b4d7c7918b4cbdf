"""Builds the extension saddle._saddle with CMake (the project's own build), for setuptools.

`pip install --no-build-isolation .` (see pyproject.toml) configures a build of the library and
the extension alone (no tests) in setuptools' temporary folder, or, when the environment
variable SADDLE_CMAKE_BUILD_DIR names an existing CMake build folder of this repository (one
configured with SADDLE_BUILD_PYTHON=ON, the default), builds the extension there and takes it
from there: a build that is already up to date costs no compilation.
"""
import os
import pathlib
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build import build
from setuptools.command.build_ext import build_ext

ROOT = pathlib.Path(__file__).resolve().parent


class CMakeBuildExt(build_ext):
    def build_extension(self, ext):
        build_dir = os.environ.get("SADDLE_CMAKE_BUILD_DIR")
        if build_dir:
            build_dir = pathlib.Path(build_dir).resolve()
            if not (build_dir / "CMakeCache.txt").exists():
                raise RuntimeError(f"SADDLE_CMAKE_BUILD_DIR={build_dir} is not a CMake build folder")
        else:
            build_dir = pathlib.Path(self.build_temp).resolve() / "cmake"
            build_dir.mkdir(parents=True, exist_ok=True)
            args = ["cmake", "-S", str(ROOT), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release",
                    "-DSADDLE_BUILD_TESTS=OFF", "-DSADDLE_BUILD_PYTHON=ON", f"-DPython3_EXECUTABLE={sys.executable}"]
            if shutil.which("ninja"):
                args += ["-G", "Ninja"]
            subprocess.run(args, check=True)
        jobs = os.environ.get("CMAKE_BUILD_PARALLEL_LEVEL", str(os.cpu_count() or 1))
        subprocess.run(["cmake", "--build", str(build_dir), "--target", "saddle_python", "--parallel", jobs],
                       check=True)
        built = list((build_dir / "python" / "saddle").glob("_saddle*.so"))
        if len(built) != 1:
            raise RuntimeError(f"expected one built extension in {build_dir / 'python' / 'saddle'}, found {built}")
        target = pathlib.Path(self.get_ext_fullpath(ext.name))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built[0], target)
        # The TIFF, HDF5 and DICOM reader modules, which the extension loads from its own folder.
        for module in sorted((build_dir / "python" / "saddle").glob("saddle_io_*.so")):
            shutil.copyfile(module, target.parent / module.name)


class Build(build):
    # setuptools' default build folder is ./build, the CMake build folder of the README.
    def initialize_options(self):
        super().initialize_options()
        self.build_base = "build-python"


setup(ext_modules=[Extension("saddle._saddle", sources=[])], cmdclass={"build_ext": CMakeBuildExt, "build": Build})
