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
    """Installed (non-editable): the data live inside the package; source tree or editable
    install: they are the top-level folders next to the package."""
    pkg = Path(gsh_lab.__file__).resolve().parent
    for kind in ("protocols", "parameter_sets"):
        if (pkg / kind).is_dir():
            assert shipped_dir(kind) == pkg / kind
        else:
            assert shipped_dir(kind) == pkg.parent / kind
            assert (pkg.parent / "pyproject.toml").exists()
        assert any(shipped_dir(kind).glob("*.yaml"))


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
