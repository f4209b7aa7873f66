"""Provenance and interruption-safe writing for every run's outputs.

Every run writes its settings, the package version and the git commit beside its data, and
writes each file atomically (to a temporary file in the same folder, then ``os.replace``), so an
interrupted run leaves either the old file or the new one, never half of one.

Which commit a run records
--------------------------
The commit recorded is the *source commit*: the last commit that changed one of
:data:`SOURCE_PATHS`, the tracked files that decide what a run computes (the library, the
experiments and their make fragments, the build settings, the raw input data and the report
templates). It is ``git log -1 --format=%H -- SOURCE_PATHS``, not ``HEAD``. It is marked
``-dirty`` only when one of those paths differs from that commit in the work tree or the index
(``git status --porcelain -- SOURCE_PATHS``, which also lists new, unignored files there).

Outputs (``data/`` other than ``data/raw/``, ``figures/``, ``paper/report.md``,
``paper/benchmarks.md``), tests, CI and documentation are not source: regenerating or deleting
them (``make clean``) never marks a run dirty, and a commit that only adds regenerated outputs
does not change what the next rebuild records, so a rebuild of a clean checkout writes the same
metadata bytes and leaves ``git status`` clean. A shallow clone may not hold the source commit;
the record is then the oldest commit it has.

The record holds nothing that changes from run to run on one machine (no clock time, no
kernel version); :func:`machine_facts` gives those for outputs that are not committed.
"""

from __future__ import annotations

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

__all__ = [
    "REPO_ROOT",
    "SOURCE_PATHS",
    "atomic_write",
    "atomic_write_json",
    "file_sha256",
    "git_commit",
    "machine_facts",
    "package_version",
    "run_metadata",
    "to_jsonable",
]

#: The checkout horde was imported from when it is used from one (``pip install -e``): the
#: default root of the functions below, which take the root as an argument.
REPO_ROOT = Path(__file__).resolve().parent.parent

#: Git pathspecs of the tracked inputs that decide what a run computes (see the module
#: docstring). Everything else (outputs, tests, CI, README, CHANGELOG) is not source.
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
    """The installed horde version, or the source tree's (its pyproject.toml) if it is not
    installed."""
    try:
        return version("horde")
    except PackageNotFoundError:  # running from a bare source tree
        pyproject = REPO_ROOT / "pyproject.toml"
        return str(tomllib.loads(pyproject.read_text())["project"]["version"])


def _git(root: Path, *args: str) -> str:
    command = ["git", "-C", str(root), *args]
    return subprocess.run(
        command, capture_output=True, text=True, check=True, timeout=10
    ).stdout.strip()


def git_commit(root: Path | None = None, paths: tuple[str, ...] = SOURCE_PATHS) -> str:
    """The source commit of the checkout at ``root`` (default :data:`REPO_ROOT`), with
    ``-dirty`` if its sources differ (see the module docstring); ``"unknown"`` unless ``root``
    is the top of a git work tree (an installed wheel, say). Never raises."""
    root = REPO_ROOT if root is None else Path(root)
    try:
        # Only the checkout itself: an installed horde inside some other repository (a venv in
        # a user's project, say) must not record that project's commit.
        if Path(_git(root, "rev-parse", "--show-toplevel")).resolve() != root.resolve():
            return "unknown"
        commit = _git(root, "log", "-1", "--format=%H", "--", *paths)
        if not commit:  # no commit touches the paths (a bare new repository, say)
            commit = _git(root, "rev-parse", "HEAD")
        dirty = _git(root, "status", "--porcelain", "--", *paths)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def _relative(path: Path, root: Path | None) -> str:
    if root is not None and path.is_absolute():
        for candidate in (path, path.resolve()):
            if candidate.is_relative_to(root.resolve()):
                return candidate.relative_to(root.resolve()).as_posix()
    return str(path)


def to_jsonable(value: Any, root: Path | None = None) -> Any:
    """``value`` as plain JSON types: dataclasses and mappings to dicts, paths to strings.

    With ``root``, an absolute path under ``root`` becomes a path relative to it (POSIX
    separators), so that a record does not depend on where the checkout lives.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: to_jsonable(v, root) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v, root) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v, root) for v in value]
    if isinstance(value, Path):
        return _relative(value, root)
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return value.item()
    return value


def run_metadata(
    settings: Any, seed: int | list[int] | None, *, root: Path | None = None, **extra: Any
) -> dict[str, Any]:
    """The record written beside a run's data: settings, seed(s), version, source commit.

    Paths in it are relative to ``root`` (the checkout; default :data:`REPO_ROOT`) where they
    lie under it. It holds nothing that changes between two runs of the same source on one
    machine, so a rebuild writes the same bytes; for clock time and the kernel see
    :func:`machine_facts`.
    """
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
    """What changes from run to run: the clock time (UTC) and the machine's platform string.

    For outputs that are not committed (a user's replay); committed records leave it out so
    that a rebuild reproduces them byte for byte.
    """
    return {
        "platform": platform.platform(),
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def file_sha256(path: Path | str) -> str:
    """The SHA-256 of the bytes of the file at ``path`` (as stored: compressed if it is)."""
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


def atomic_write(path: Path | str, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` to produce a file, then move it onto ``path`` in one step.

    ``write`` receives a temporary path in ``path``'s folder (same filesystem, so the final
    ``os.replace`` is atomic). If ``write`` raises, or the process is interrupted, ``path`` is
    untouched and the temporary file is removed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent
    )
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        # mkstemp makes the file private (0600); give it the permissions a plain open() would.
        umask = os.umask(0)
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
