"""Provenance and interruption-safe writing for every run's outputs.

A run writes its settings, the package version and the git commit beside its data, each file
atomically. The commit recorded is the *source commit*, the last one that changed
:data:`SOURCE_PATHS` (``git log -1 -- SOURCE_PATHS``, not ``HEAD``), marked ``-dirty`` when
``git status --porcelain -- SOURCE_PATHS`` lists anything. Outputs, tests, CI and documentation
are not source, so regenerating or committing outputs leaves the record, and a rebuild's
metadata bytes, unchanged. The record holds nothing that changes from run to run on one machine;
:func:`machine_facts` gives that, for outputs that are not committed.
"""

import dataclasses
import datetime as _dt
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import tomllib
from collections.abc import Callable, Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy

#: The checkout horde was imported from (``pip install -e``): the functions' default root.
REPO_ROOT = Path(__file__).resolve().parent.parent

#: Git pathspecs of the tracked inputs that decide what a run computes.
SOURCE_PATHS: tuple[str, ...] = (
    "horde",
    "experiments",
    "benchmarks",
    "data/raw",
    "pyproject.toml",
    "Makefile",
    ":(glob)*.mk",
    ":(glob)paper/*.in",
    "paper/sections",
)


def package_version() -> str:
    """The installed horde version, else the source tree's pyproject.toml's."""
    try:
        return version("horde")
    except PackageNotFoundError:
        pyproject = REPO_ROOT / "pyproject.toml"
        return str(tomllib.loads(pyproject.read_text())["project"]["version"])


def _git(root: Path, *args: str) -> str:
    command = ["git", "-C", str(root), *args]
    return subprocess.run(
        command, capture_output=True, text=True, check=True, timeout=10
    ).stdout.strip()


def git_commit(root: Path | None = None, paths: tuple[str, ...] = SOURCE_PATHS) -> str:
    """The source commit of the checkout at ``root`` (default :data:`REPO_ROOT`), with
    ``-dirty`` if its sources differ; ``"unknown"`` unless ``root`` is the top of a git work
    tree (an installed horde inside a user's repository must not record its commit). Never
    raises."""
    root = REPO_ROOT if root is None else Path(root)
    try:
        if Path(_git(root, "rev-parse", "--show-toplevel")).resolve() != root.resolve():
            return "unknown"
        commit = _git(root, "log", "-1", "--format=%H", "--", *paths)
        if not commit:  # no commit touches the paths
            commit = _git(root, "rev-parse", "HEAD")
        dirty = _git(root, "status", "--porcelain", "--", *paths)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def to_jsonable(value: Any, root: Path | None = None) -> Any:
    """``value`` as plain JSON types: dataclasses and mappings to dicts, paths to strings
    (relative to ``root``, POSIX separators, when absolute and under it), numpy scalars to
    Python's."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: to_jsonable(v, root) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v, root) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v, root) for v in value]
    if isinstance(value, Path):
        if root is not None and value.is_absolute():
            for candidate in (value, value.resolve()):
                if candidate.is_relative_to(root.resolve()):
                    return candidate.relative_to(root.resolve()).as_posix()
        return str(value)
    if hasattr(value, "item") and callable(value.item):
        return value.item()
    return value


def run_metadata(
    settings: Any, seed: int | list[int] | None, *, root: Path | None = None, **extra: Any
) -> dict[str, Any]:
    """The record written beside a run's data: settings, seed(s), version, source commit, and
    ``extra``; paths relative to ``root`` (default :data:`REPO_ROOT`) where they lie under it."""
    root = REPO_ROOT if root is None else Path(root)
    return {
        "settings": to_jsonable(settings, root),
        "seed": to_jsonable(seed),
        "horde_version": package_version(),
        "git_commit": git_commit(root),
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        **{k: to_jsonable(v, root) for k, v in extra.items()},
    }


def machine_facts() -> dict[str, Any]:
    """What changes from run to run: the platform string and the clock time (UTC)."""
    return {
        "platform": platform.platform(),
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def file_sha256(path: Path | str) -> str:
    """The SHA-256 of the bytes of the file at ``path``."""
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


def atomic_write(path: Path | str, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary ``.<name>.*.tmp<suffix>`` in ``path``'s folder, flush
    it to disk, then ``os.replace`` it onto ``path``: a run killed at any point (even by
    ``kill -9``, or a power cut) leaves the old file or the new one, never half of one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        umask = os.umask(0)  # mkstemp's file is private (0600): give it open()'s permissions
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def atomic_write_json(path: Path | str, obj: Any) -> Path:
    """Write ``obj`` as indented JSON, atomically (see :func:`atomic_write`)."""
    text = json.dumps(to_jsonable(obj), indent=2, sort_keys=False) + "\n"
    return atomic_write(path, lambda tmp: tmp.write_text(text))
