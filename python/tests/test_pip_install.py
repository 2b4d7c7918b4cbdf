"""The README's Python command: pip installs the package into a virtual environment, offline,
from Debian packages alone, and the installed package runs.

To keep the cost to a link, setup.py is pointed at the build that ctest runs from
(SADDLE_CMAKE_BUILD_DIR, documented in docs/python.md), so nothing is compiled again.
"""
import os
import pathlib
import re
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


def readme_python_command():
    readme = (REPO / "README.md").read_text()
    blocks = re.findall(r"```sh\n(.*?)\n```", readme, re.S)
    commands = [b for b in blocks if "pip install" in b]
    assert len(commands) == 1, "the README has one pip install command"
    return commands[0]


def test_readme_has_the_python_command_beside_the_other_two():
    readme = (REPO / "README.md").read_text()
    first_three = re.findall(r"```sh\n(.*?)\n```", readme, re.S)[:3]
    assert first_three[0].startswith("scripts/install-deps.sh && cmake")
    assert "ctest --test-dir build" in first_three[1]
    assert first_three[2] == readme_python_command()


def test_pip_install_into_a_venv_works_offline_and_the_package_runs(tmp_path):
    build = os.environ.get("SADDLE_BUILD_DIR")
    if not build:
        pytest.skip("run by ctest, which names its build folder in SADDLE_BUILD_DIR")
    parts = readme_python_command().split(" && ")
    assert parts[0] == "scripts/install-deps.sh"  # packages are installed already (CI ran it)
    assert parts[1] == "python3 -m venv --system-site-packages .venv"
    assert parts[2] == ".venv/bin/pip install --no-build-isolation ."
    assert parts[3].startswith('.venv/bin/python -c "') and parts[3].endswith('"')
    venv = tmp_path / "venv"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update(SADDLE_CMAKE_BUILD_DIR=build, PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1",
               PIP_NO_CACHE_DIR="1")
    # The interpreter the build was configured with (the README's python3 on Debian).
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(venv)], check=True, env=env)
    r = subprocess.run([str(venv / "bin" / "pip"), "install", "--no-build-isolation", "."], cwd=REPO, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    code = parts[3][len('.venv/bin/python -c "'):-1]
    r = subprocess.run([str(venv / "bin" / "python"), "-c", code], cwd=REPO, env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert re.fullmatch(r"\d+ vertices \d+ triangles\n", r.stdout), r.stdout
    r = subprocess.run([str(venv / "bin" / "python"), "-c", "import saddle; print(saddle.__file__)"], cwd=tmp_path,
                       env=env, capture_output=True, text=True, check=True)
    assert r.stdout.startswith(str(venv)), r.stdout
    # The reader modules come with the package: the installed one reads DICOM through its own.
    code = "import saddle, pathlib; print(saddle.read_volume('tests/data/dicom/rtdose.dcm').samples.shape)"
    r = subprocess.run([str(venv / "bin" / "python"), "-c", code], cwd=REPO, env=dict(env, LD_DEBUG="files"),
                       capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout == "(15, 10, 10)\n", r.stderr[-2000:]
    assert f"file={venv}" in r.stderr and "/saddle/saddle_io_dicom.so" in r.stderr, r.stderr[-2000:]
