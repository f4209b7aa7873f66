"""Resumable sweeps: many ``run(settings, seed) -> dict`` runs, locally or on a Slurm cluster.

Each run's result is written atomically to ``<out_dir>/<name>.json`` with its metadata;
:func:`run_sweep` skips a run whose file holds a finished result of the same settings and seed,
so a sweep interrupted even by ``kill -9`` restarts where it stopped. Executors: ``"local"``
(a process pool), ``"serial"`` (in this process), ``"submitit-local"`` (submitit's
``LocalExecutor``, the cluster path on one machine) and ``"slurm"`` (one Slurm job array; pass
options in ``slurm_parameters``, e.g. ``{"slurm_partition": "cpu", "timeout_min": 30}``). The
last two need the extra ``horde[sweep]`` (submitit).
"""

import json
import os
import re
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from horde.progress import progress
from horde.provenance import REPO_ROOT, atomic_write_json, run_metadata, to_jsonable

EXECUTORS = ("local", "serial", "submitit-local", "slurm")


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: ``run(settings, seed)``, written to ``<out_dir>/<name>.json``."""

    name: str
    settings: Any
    seed: int

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9._=+-]+", self.name):
            raise ValueError(f"name must use only letters, digits and . _ = + -; got {self.name!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative int; got {self.seed!r}")


def _execute(run: Callable[[Any, int], Mapping[str, Any]], spec: RunSpec, path: Path) -> Path:
    """Run one spec and write its result with its metadata (what a worker does)."""
    result = dict(run(spec.settings, spec.seed))
    metadata = run_metadata(spec.settings, spec.seed, run=spec.name)
    return atomic_write_json(path, {"result": result, "metadata": metadata})


def _is_done(spec: RunSpec, path: Path) -> bool:
    """True if ``path`` holds a finished result of exactly this spec's settings and seed."""
    try:
        record = json.loads(path.read_text())
        metadata, result = record["metadata"], record["result"]
    except (OSError, ValueError, KeyError, TypeError):
        return False  # missing, unreadable, cut short or foreign: redo it
    if not (isinstance(result, dict) and isinstance(metadata, dict)):
        return False
    # compared as JSON text, where 1, 1.0 and True differ (as Python values they are equal),
    # and with paths as run_metadata wrote them (relative to the repository when under it)
    recorded = json.dumps([metadata.get("seed"), metadata.get("settings")], sort_keys=True)
    wanted = [spec.seed, to_jsonable(spec.settings, REPO_ROOT)]
    return recorded == json.dumps(wanted, sort_keys=True)


def run_sweep(
    run: Callable[[Any, int], Mapping[str, Any]],
    specs: Sequence[RunSpec],
    out_dir: Path | str,
    executor: str = "local",
    max_workers: int | None = None,
    slurm_parameters: Mapping[str, Any] | None = None,
    description: str = "sweep",
) -> list[Path]:
    """Run every spec (names unique) without a finished result of its own settings and seed,
    with ``executor`` (one of :data:`EXECUTORS`; ``max_workers`` processes for ``"local"``, the
    cores by default; ``slurm_parameters`` for submitit's ``update_parameters``), writing to
    ``out_dir``; return every result path, in spec order. ``run`` must be picklable."""
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}; got {executor!r}")
    if max_workers is not None and (not isinstance(max_workers, int) or max_workers < 1):
        raise ValueError(f"max_workers must be a positive int or None; got {max_workers!r}")
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        dupes = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"spec names must be unique; repeated: {dupes}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{s.name}.json" for s in specs]
    for spec in specs:  # left by a writer that was killed (see provenance.atomic_write)
        for tmp in out.glob(f".{spec.name}.json.*.tmp.json"):
            tmp.unlink(missing_ok=True)
    todo = [(s, p) for s, p in zip(specs, paths, strict=True) if not _is_done(s, p)]
    bar = progress(total=len(specs), initial=len(specs) - len(todo), desc=description, unit="run")
    try:
        if executor == "serial" or not todo:
            for spec, path in todo:
                _execute(run, spec, path)
                bar.update()
        elif executor == "local":
            workers = min(max_workers or os.cpu_count() or 1, len(todo))
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for future in as_completed([pool.submit(_execute, run, *job) for job in todo]):
                    future.result()
                    bar.update()
        else:
            try:
                import submitit
            except ImportError:
                raise ImportError(
                    f"executor {executor!r} runs through submitit, which is not installed: "
                    "pip install 'horde[sweep]'"
                ) from None
            folder = out / "_submitit"
            ex: Any
            if executor == "submitit-local":
                ex = submitit.LocalExecutor(folder=folder)
            else:
                ex = submitit.AutoExecutor(folder=folder, cluster="slurm")
            ex.update_parameters(**{"timeout_min": 60, **(slurm_parameters or {})})
            specs_todo, paths_todo = zip(*todo, strict=True)
            for job in ex.map_array(_execute, [run] * len(todo), specs_todo, paths_todo):
                job.result()
                bar.update()
    finally:
        bar.close()
    return paths


def load_results(paths: Sequence[Path | str]) -> list[dict[str, Any]]:
    """The ``result`` dicts of finished runs, in order; a file that is not one is a
    ``ValueError`` naming it."""
    results = []
    for p in paths:
        try:
            result = json.loads(Path(p).read_text())["result"]
        except (ValueError, KeyError, TypeError) as err:
            raise ValueError(f"{p}: not a finished run's result file ({err!r})") from err
        if not isinstance(result, dict):
            raise ValueError(f"{p}: not a finished run's result file (result is not an object)")
        results.append(result)
    return results
