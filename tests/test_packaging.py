"""The package installs as a real wheel that carries the robot model and finds it from any
working directory."""

import subprocess
import sys
import zipfile

import pytest

from conftest import ROOT


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(ROOT), "-w", str(out)],
                   check=True, cwd=out)
    (path,) = out.glob("m2v2-*.whl")
    return path


def test_the_wheel_carries_the_model(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert "m2v2/models/m2v2.urdf" in names and "m2v2/models/package.xml" in names
    assert "m2v2/control/balance/controller.py" in names


def test_the_unpacked_wheel_loads_the_model_from_anywhere(wheel, tmp_path):
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = ("import m2v2, m2v2.model as m; from pydrake.multibody.plant import MultibodyPlant; "
            "p = MultibodyPlant(0.0); m.add_m2v2(p); p.Finalize(); "
            "print(m2v2.__file__); print(m.MODELS_DIR); print(p.num_actuators())")
    run = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, capture_output=True, text=True,
                         env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"}, check=True)
    module, models, actuators = run.stdout.split()
    assert module.startswith(str(site)) and models == str(site / "m2v2" / "models")
    assert actuators == "12"

