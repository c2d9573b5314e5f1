"""Packaging: every package is installed, configs and weights ship as package data, the CLI knows its
version, and a foreign top-level `robot` package is reported instead of silently used."""
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

import neurojax
from neurojax.engine import config
from neurojax.paper.classifier import deploy
from neurojax.cli import train_classifier

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_every_source_package_is_listed_for_install():
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for top in ("neurojax", "robot") for p in (ROOT / top).rglob("__init__.py")}
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    assert found | {"neurojax.configs", "neurojax.data"} == listed


def test_shipped_configs_and_weights_are_found():
    assert {p.name for p in config.config_dir().glob("*.toml")} == {p.name for p in (ROOT / "configs").glob("*.toml")}
    assert deploy.DEFAULT_PATH.is_file()
    assert deploy.load_weights().vth


def test_version_from_the_installed_metadata():
    out = subprocess.run([sys.executable, "-m", "neurojax", "--version"], capture_output=True, text=True,
                         cwd=ROOT.parent, check=True).stdout
    assert out.strip() == f"neurojax {PYPROJECT['project']['version']}" == f"neurojax {neurojax.__version__}"


def test_a_foreign_robot_package_is_named(tmp_path):
    (tmp_path / "robot").mkdir()
    (tmp_path / "robot" / "__init__.py").write_text("\"\"\"Someone else's robot.\"\"\"\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    res = subprocess.run([sys.executable, "-c", "import neurojax"], capture_output=True, text=True, env=env,
                         cwd=tmp_path)
    assert res.returncode != 0
    assert f"`robot` at {tmp_path / 'robot'} is not neurojax's" in res.stderr


def test_training_never_writes_into_the_package(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert train_classifier.output_path(None) == tmp_path / "classifier.npz"
    assert train_classifier.output_path(Path("w/x.npz")) == tmp_path / "w" / "x.npz"


def test_wheel_holds_configs_weights_and_license(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT), "-w", str(tmp_path)],
                   check=True, capture_output=True)
    (wheel,) = tmp_path.glob("neurojax-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for cfg in (ROOT / "configs").glob("*.toml"):
        assert f"neurojax/configs/{cfg.name}" in names
    assert {"neurojax/data/classifier.npz", "neurojax/py.typed", "neurojax/__main__.py"} <= names
    assert any(n.endswith("licenses/LICENSE") for n in names)
