"""The shipped protocols and parameter sets travel inside the package."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import gsh_lab
from gsh_lab.resources import shipped_dir, shipped_files

ROOT = Path(__file__).resolve().parent.parent


def test_resources_are_found():
    assert "drained_triaxial" in shipped_files("protocols")
    assert set(shipped_files("parameter_sets")) >= {"I", "II", "III"}


def test_installed_package_carries_its_data():
    """When gsh_lab is installed (not imported from the source tree), the data live inside it."""
    pkg = Path(gsh_lab.__file__).resolve().parent
    if pkg.parent == ROOT and not (pkg / "protocols").exists():
        # source tree or editable install: resources map to the top-level folders
        assert shipped_dir("protocols") == ROOT / "protocols"
    else:
        assert shipped_dir("protocols").resolve() == (pkg / "protocols").resolve()
        assert shipped_dir("parameter_sets").resolve() == (pkg / "parameter_sets").resolve()


@pytest.mark.skipif(not (ROOT / "pyproject.toml").exists(), reason="needs the source tree")
def test_wheel_contains_protocols_and_parameter_sets(tmp_path):
    pytest.importorskip("setuptools")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(tmp_path), str(ROOT)],
        check=True, capture_output=True,
    )
    wheel = next(tmp_path.glob("gsh_lab-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    for stem in ("I", "II", "III"):
        assert f"gsh_lab/parameter_sets/{stem}.yaml" in names
    assert "gsh_lab/protocols/drained_triaxial.yaml" in names
    assert "gsh_lab/cli/run.py" in names
