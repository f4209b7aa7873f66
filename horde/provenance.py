"""Provenance and interruption-safe writing for every run's outputs.

Every run writes its settings, the package version and the git commit beside its data, and
writes each file atomically (to a temporary file in the same folder, then ``os.replace``), so an
interrupted run leaves either the old file or the new one, never half of one.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "REPO_ROOT",
    "atomic_write",
    "atomic_write_json",
    "git_commit",
    "package_version",
    "run_metadata",
    "to_jsonable",
]

#: The repository root when horde is used from a checkout (``pip install -e``). Experiments use
#: it for their default paths so that nothing depends on the working directory.
REPO_ROOT = Path(__file__).resolve().parent.parent


def package_version() -> str:
    """The installed horde version, or the source tree's if it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("horde")
    except PackageNotFoundError:  # running from a bare source tree
        from horde import __version__

        return __version__


def git_commit(repo: Path = REPO_ROOT) -> str:
    """The commit of ``repo``'s HEAD, with ``-dirty`` when the work tree has changes.

    Returns ``"unknown"`` outside a git checkout (an installed wheel, say), never raises.
    """
    try:
        commit = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def to_jsonable(value: Any) -> Any:
    """``value`` as plain JSON types: dataclasses and mappings to dicts, paths to strings."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: to_jsonable(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return value.item()
    return value


def run_metadata(settings: Any, seed: int | list[int] | None, **extra: Any) -> dict[str, Any]:
    """The record written beside a run's data: settings, seed(s), version, commit, machine."""
    import numpy

    return {
        "settings": to_jsonable(settings),
        "seed": to_jsonable(seed),
        "horde_version": package_version(),
        "git_commit": git_commit(),
        "python": sys.version.split()[0],
        "numpy": numpy.__version__,
        "platform": platform.platform(),
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        **{k: to_jsonable(v) for k, v in extra.items()},
    }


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
