"""A non-editable install (a wheel, ``pip install .``) finds the layouts and the config without the
repository.

pyproject.toml ships maps/ inside the package as clars/maps, and workflow/config.yaml with its
schema as clars/workflow. Building a real wheel needs a newer
setuptools than a fresh Python 3.11 venv has (or the network, for build isolation), so this test
lays out the same files the wheel holds and runs clars from them, away from the repository.
"""

import fnmatch
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

from clars.config import REPO_ROOT


def test_the_wheel_ships_every_map_file():
    setuptools = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "clars.maps" in setuptools["packages"] and setuptools["package-dir"]["clars.maps"] == "maps"
    patterns = setuptools["package-data"]["clars.maps"]
    files = sorted(p.name for p in (REPO_ROOT / "maps").iterdir())
    assert files and all(any(fnmatch.fnmatch(name, pattern) for pattern in patterns) for name in files)


def test_the_wheel_ships_the_config_and_its_schema():
    setuptools = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert "clars.workflow" in setuptools["packages"] and setuptools["package-dir"]["clars.workflow"] == "workflow"
    assert sorted(setuptools["package-data"]["clars.workflow"]) == ["config.yaml", "schemas/config.schema.yaml"]


def installed_copy(tmp_path: Path) -> Path:
    """The files a wheel holds, laid out as site-packages/clars."""
    site = tmp_path / "site-packages"
    shutil.copytree(REPO_ROOT / "clars", site / "clars", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO_ROOT / "maps", site / "clars" / "maps")
    for name in ("config.yaml", "schemas/config.schema.yaml"):
        (site / "clars" / "workflow" / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(REPO_ROOT / "workflow" / name, site / "clars" / "workflow" / name)
    return site


def test_an_installed_copy_finds_the_layouts_by_name(tmp_path):
    site = installed_copy(tmp_path)
    code = ("from clars.envs import mapfile; from clars.tools.cli import main; "
            "print(mapfile.MAPS_DIR); print(mapfile.load_map('leaf')[1].shape); "
            "main(['check-map', str(mapfile.map_path('leaf'))])")
    # PYTHONPATH comes before the editable install's finder, so the copy is the clars imported.
    env = {**os.environ, "PYTHONPATH": str(site)}
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    maps_dir, shape, check = result.stdout.splitlines()
    assert Path(maps_dir) == site / "clars" / "maps"
    assert shape == "(16, 16)" and check.endswith("leaf.map: ok 16x16, 130 free cells")


def test_an_installed_copy_reads_and_checks_its_config(tmp_path):
    site = installed_copy(tmp_path)
    bad = tmp_path / "bad.yaml"
    bad.write_text((REPO_ROOT / "workflow" / "config.yaml").read_text().replace("gamma: 0.95", "gamma: 7"))
    code = ("from clars import config; print(config.DEFAULT_CONFIG); print(config.load_config()['gamma']); "
            f"config.load_config({str(bad)!r})")
    env = {**os.environ, "PYTHONPATH": str(site)}
    result = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True)
    default, gamma = result.stdout.splitlines()
    assert Path(default) == site / "clars" / "workflow" / "config.yaml" and gamma == "0.95"
    # the schema was found: the bad file is refused by it, by name and key
    assert "ConfigError" in result.stderr and f"{bad}: gamma:" in result.stderr
