"""Packaging: the bundled assets, scenarios and campaigns are package data.

What can be checked without building a wheel: mjauv._resources finds the files, the
symlinks in mjauv/_data/ point at the top-level folders, and pyproject.toml's package-data
patterns (expanded the way setuptools' build_py expands them) cover every file in
assets/ and scenarios/.  .ci/run builds and installs the wheel itself.
"""
from __future__ import annotations

import glob
import os
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

import mjauv
from mjauv import _resources, cli

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("assets", "scenarios", "campaigns")
FROM_THIS_CHECKOUT = Path(mjauv.__file__).resolve().parent == ROOT / "mjauv"
checkout_only = pytest.mark.skipif(not FROM_THIS_CHECKOUT,
                                   reason="mjauv is not imported from this checkout")


def _repo_files(folder: str) -> list[str]:
    """Files under a top-level folder, relative to ROOT: git's view (tracked or new, not
    ignored) in a git checkout, else every file but byte-code."""
    if shutil.which("git") and (ROOT / ".git").exists():
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others",
                              "--exclude-standard", "--", folder],
                             check=True, capture_output=True, text=True).stdout
        return sorted(f for f in out.split("\0") if f and (ROOT / f).is_file())
    found = []
    for dirpath, dirnames, filenames in os.walk(ROOT / folder):
        dirnames[:] = [d for d in dirnames if d != "__pycache__"]
        found += [os.path.relpath(os.path.join(dirpath, f), ROOT) for f in filenames
                  if not f.endswith(".pyc")]
    return sorted(found)


def _shipped() -> set[str]:
    """Files the wheel takes from the package-data patterns, as ROOT-relative paths of
    the top-level folders (mjauv/_data/<folder>/x -> <folder>/x)."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        setuptools = tomllib.load(f)["tool"]["setuptools"]
    patterns = setuptools["package-data"]["mjauv"]
    package = ROOT / "mjauv"
    shipped = set()
    for pattern in patterns:
        for path in glob.glob(os.path.join(package, pattern), recursive=True):  # as build_py
            if os.path.isfile(path):
                rel = Path(os.path.relpath(path, package))
                assert rel.parts[0] == "_data", pattern
                shipped.add(Path(*rel.parts[1:]).as_posix())
    return shipped


def test_resources_find_the_bundled_files(monkeypatch):
    monkeypatch.delenv("MJAUV_ASSETS", raising=False)
    vehicle = _resources.assets_dir() / "vehicles" / "remus100"
    for name in ("coefficients.toml", "remus100.xml", "remus100_hover.xml",
                 "meshes/hull.stl", "meshes/hull_low.stl"):
        assert (vehicle / name).is_file(), name
    assert _resources.demo_scenario().is_file()
    assert _resources.demo_scenario().parent == _resources.scenarios_dir()
    assert (_resources.scenarios_dir() / "flocking.toml").is_file()
    assert cli.DEMO == str(_resources.demo_scenario())
    assert _resources.campaigns_dir().name == "campaigns"


def test_assets_override(monkeypatch, tmp_path):
    monkeypatch.setenv("MJAUV_ASSETS", str(tmp_path))
    assert _resources.assets_dir() == tmp_path


@checkout_only
def test_data_links_point_at_the_top_level_folders():
    for folder in FOLDERS:
        link = ROOT / "mjauv" / "_data" / folder
        assert link.is_symlink(), link
        assert not os.path.isabs(os.readlink(link)), "relative, so any clone works"
        assert link.resolve() == ROOT / folder
    assert _resources.scenarios_dir() == ROOT / "scenarios"
    assert _resources.campaigns_dir() == ROOT / "campaigns"


@checkout_only
def test_package_data_patterns_cover_every_bundled_file():
    shipped = _shipped()
    wanted = _repo_files("assets") + _repo_files("scenarios")
    wanted += [f for f in _repo_files("campaigns") if f.endswith(".toml")]
    assert any(f.endswith(".stl") for f in wanted) and "scenarios/flocking.toml" in wanted
    missing = sorted(set(wanted) - shipped)
    assert not missing, (f"not in the wheel: {missing}; add a pattern to "
                         "[tool.setuptools.package-data] in pyproject.toml")


def test_list_prints_paths_that_work_from_anywhere(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    head = out.split("controllers:")[0]
    listed = [line.strip() for line in head.splitlines() if line.strip().endswith(".toml")]
    assert os.path.basename(cli.DEMO) in {os.path.basename(p) for p in listed}
    assert all(os.path.isfile(p) for p in listed), listed
    assert any("/campaigns/" in p for p in listed)
    # each with its name and description (mjauv run NAME takes the name)
    assert "demo_leader_follower" in head and "Leader-follower echelon" in head
