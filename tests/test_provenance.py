"""Provenance: the recorded commit is the last one that changed source, and only source
changes make it dirty; paths are relative to the checkout."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from horde.provenance import SOURCE_PATHS, atomic_write_json, git_commit, run_metadata


def _git(root: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(root), *args], capture_output=True, text=True, check=True
    ).stdout.strip()


@pytest.fixture
def checkout(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    (root / "horde").mkdir(parents=True)
    (root / "data" / "fig1").mkdir(parents=True)
    (root / "data" / "raw").mkdir(parents=True)
    (root / "horde" / "a.py").write_text("x = 1\n")
    (root / "data" / "raw" / "log.txt").write_text("raw\n")
    (root / "data" / "fig1" / "results.json").write_text("{}\n")
    (root / "README.md").write_text("readme\n")
    _git(root, "init", "-q")
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "add", "-A")
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "source")
    return root


def _commit_all(root: Path, message: str) -> str:
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "add", "-A")
    _git(root, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", message)
    return _git(root, "rev-parse", "HEAD")


def test_outputs_regenerated_or_deleted_never_make_it_dirty(checkout: Path) -> None:
    source = _git(checkout, "rev-parse", "HEAD")
    assert git_commit(checkout) == source
    (checkout / "data" / "fig1" / "results.json").write_text('{"changed": 1}\n')
    (checkout / "data" / "fig1" / "new.csv").write_text("new\n")
    (checkout / "README.md").unlink()
    assert git_commit(checkout) == source
    # a data-only commit of the regenerated outputs does not change what is recorded
    assert _commit_all(checkout, "outputs regenerated") != source
    assert git_commit(checkout) == source
    shutil.rmtree(checkout / "data" / "fig1")  # make clean
    assert git_commit(checkout) == source


@pytest.mark.parametrize(
    "change",
    [
        lambda root: (root / "horde" / "a.py").write_text("x = 2\n"),
        lambda root: (root / "horde" / "new.py").write_text("y = 1\n"),
        lambda root: (root / "data" / "raw" / "log.txt").write_text("other\n"),
        lambda root: (root / "pyproject.toml").write_text("[project]\n"),
        lambda root: (root / "robustness.mk").write_text("x:\n"),
    ],
)
def test_a_source_change_makes_it_dirty_and_its_commit_is_recorded(checkout, change) -> None:
    change(checkout)
    assert git_commit(checkout).endswith("-dirty")
    new = _commit_all(checkout, "source changed")
    assert git_commit(checkout) == new


def test_outside_a_checkout_or_below_its_top_it_is_unknown(checkout: Path, tmp_path) -> None:
    assert git_commit(tmp_path / "nowhere") == "unknown"
    assert git_commit(checkout / "horde") == "unknown"  # an installed copy inside a repo


def test_metadata_paths_are_relative_to_the_checkout(checkout: Path, tmp_path) -> None:
    settings = {"out_dir": checkout / "data" / "fig1", "elsewhere": tmp_path / "x.csv"}
    meta = run_metadata(settings, 0, root=checkout, log=checkout / "data" / "raw" / "log.txt")
    assert meta["settings"] == {"out_dir": "data/fig1", "elsewhere": str(tmp_path / "x.csv")}
    assert meta["log"] == "data/raw/log.txt"
    assert meta["git_commit"] == _git(checkout, "rev-parse", "HEAD")
    assert not {"created_utc", "platform"} & set(meta)  # nothing that changes run to run


def test_the_same_run_writes_the_same_bytes(checkout: Path) -> None:
    first = atomic_write_json(checkout / "m1.json", run_metadata({"a": 1}, 0, root=checkout))
    second = atomic_write_json(checkout / "m2.json", run_metadata({"a": 1}, 0, root=checkout))
    assert first.read_bytes() == second.read_bytes()
    assert json.loads(first.read_text())["seed"] == 0


def test_source_paths_cover_the_library_experiments_and_raw_data() -> None:
    for path in ("horde", "experiments", "data/raw", "pyproject.toml", "Makefile"):
        assert path in SOURCE_PATHS
    assert not any(p.startswith(("data/fig1", "figures", "tests")) for p in SOURCE_PATHS)
