"""The experiments' settings, the run-output writer, the Fig. 1 band and the make rules.

Fig. 1, its full-speed variant, the stopping curve and the adaptation study each have one flat
settings dataclass that checks its own fields and keeps the key order of the settings records
the runs write (the report's Fig. 1 settings table lists them in that order).
"""

from __future__ import annotations

import functools
import json
import subprocess
from dataclasses import fields
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from experiments.adaptation.settings import AdaptationSettings
from experiments.common.files import predictions_frame, write_run_outputs
from experiments.common.stats import t_half_width
from experiments.common.stream import settings_record
from experiments.fig1.run import Fig1Settings
from experiments.fig1_full_speed.run import FullSpeedSettings
from experiments.plotting import PredictionBand
from experiments.stopping_curve.run import StoppingCurveSettings
from horde.provenance import REPO_ROOT, to_jsonable

SETTINGS = {
    "fig1": Fig1Settings,
    "fig1_full_speed": FullSpeedSettings,
    "stopping_curve": StoppingCurveSettings,
    "adaptation": AdaptationSettings,
}
FIG1_ORDER = ["seed", "n_seeds", "alpha", "eta", "lam", "epsilon", "behaviour_step_size",
              "wood_steps", "suspended_steps", "other_surface_steps", "window_steps", "tolerance",
              "encoder_noise", "record_every"]  # fmt: skip


def test_the_fig1_variants_share_fig1s_field_order() -> None:
    for settings in (Fig1Settings, FullSpeedSettings):
        assert [f.name for f in fields(settings)][: len(FIG1_ORDER)] == FIG1_ORDER
    assert [f.name for f in fields(StoppingCurveSettings)][:7] == [
        "seed", "n_seeds", "steps", "alpha", "eta", "lam", "epsilon"]  # fmt: skip
    assert [f.name for f in fields(AdaptationSettings)][:3] == [
        "seed", "n_seeds", "selection_seed_offset"]  # fmt: skip


@pytest.mark.parametrize("name", sorted(SETTINGS))
def test_the_settings_record_matches_the_written_one(name: str) -> None:
    metadata = REPO_ROOT / "data" / name / "metadata.json"
    if not metadata.exists():
        pytest.skip(f"run `make {name}` first")
    written = json.loads(metadata.read_text())["settings"]
    results = json.loads((metadata.parent / "results.json").read_text())[name]
    chosen = results.get("selection", {}).get("chosen", {})
    default = to_jsonable(SETTINGS[name](out_dir=REPO_ROOT / "data" / name), REPO_ROOT)
    assert list(default) == list(written)  # the same settings, in the same order
    for key, value in written.items():  # a setting the selection chose is written as chosen
        assert value == (chosen[key] if key in chosen else default[key]), key


@pytest.mark.parametrize(
    ("settings", "field", "value", "message"),
    [
        (Fig1Settings, "ablation_seeds", 0, "ablation_seeds must be a positive int"),
        (Fig1Settings, "ablation_steps", 100, r"ablation_steps must be >= 3 \* window_steps"),
        (Fig1Settings, "ablation", ((0.05, 1.0, 1.5),), r"epsilon must be in \[0, 1\]"),
        (Fig1Settings, "ablation_seeds", 1, "ablation_seeds must be >= 2"),
        (Fig1Settings, "eta", -1.0, "eta must be >= 0"),
        (Fig1Settings, "tolerance", 1.0, r"tolerance must be in \(0, 1\)"),
        (Fig1Settings, "record_every", 0, "record_every must be a positive int"),
        (Fig1Settings, "n_seeds", 1, "n_seeds must be >= 2"),
        (Fig1Settings, "lam", 1.5, r"lam must be in \[0, 1\]"),
        (Fig1Settings, "alpha", 0.0, "alpha must be > 0"),
        (FullSpeedSettings, "alpha_study_steps", 100, "alpha_study_steps must be >= 3"),
        (FullSpeedSettings, "other_surface_steps", 100, "other_surface_steps must be >= 3"),
        (FullSpeedSettings, "alpha_study", (0.01, -0.1), "alpha must be > 0"),
        (FullSpeedSettings, "wood_steps", 100, "wood_steps must be >= 3"),
        (FullSpeedSettings, "alpha", 0.0, "alpha must be > 0"),
        (StoppingCurveSettings, "n_speeds", 5, "n_speeds must be >= 10"),
        (StoppingCurveSettings, "steps", 0, "steps must be a positive int"),
        (StoppingCurveSettings, "max_burst_steps", True, "max_burst_steps must be a positive int"),
        (StoppingCurveSettings, "epsilon", -0.1, r"epsilon must be in \[0, 1\]"),
        (AdaptationSettings, "curve_every", 0, "curve_every must be a positive int"),
        (AdaptationSettings, "selection_robots", 1, "selection_robots must be >= 2"),
        (AdaptationSettings, "suspended_steps", 0, "suspended_steps must be a positive int"),
        (AdaptationSettings, "band", 1.0, r"band must be in \(0, 1\)"),
    ],
)
def test_every_settings_class_checks_its_fields(
    settings: type, field: str, value: object, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        settings(**{field: value})


def test_each_experiment_keeps_its_demon_and_wheel() -> None:
    assert Fig1Settings().demon().alpha == 0.005
    assert FullSpeedSettings().demon().alpha == 0.015
    assert FullSpeedSettings().demon(0.05).alpha == 0.05
    assert StoppingCurveSettings().demon().alpha == 0.02 / 8
    assert AdaptationSettings().demon().alpha == 0.005
    assert Fig1Settings(encoder_noise=0.1).wheel().encoder_noise == 0.1
    assert StoppingCurveSettings(encoder_noise=0.1).wheel().encoder_noise == 0.1
    assert [(p.surface, p.steps) for p in AdaptationSettings().phases()] == [
        ("wood", 30_000), ("suspended", 30_000)]  # fmt: skip
    assert "out_dir" not in settings_record(Fig1Settings())


def test_run_outputs_write_tables_metadata_and_results_last(tmp_path: Path) -> None:
    settings = Fig1Settings(out_dir=tmp_path)
    frame = pd.DataFrame({"x": [1.0 / 3.0]})

    def other(path: Path) -> Path:
        path.write_text("other\n")
        return path

    paths = write_run_outputs(
        settings, "key", {"value": 1}, {"b.csv": frame, "a.csv": frame}, seed=7,
        float_formats={"a.csv": "%.2g"}, other_files={"c.txt": other}, n_robots=3,
    )  # fmt: skip
    assert [p.name for p in paths] == ["b.csv", "a.csv", "c.txt", "metadata.json", "results.json"]
    assert (tmp_path / "a.csv").read_text() == "x\n0.33\n"
    assert (tmp_path / "b.csv").read_text() == "x\n0.333333\n"
    metadata = json.loads((tmp_path / "metadata.json").read_text())
    assert metadata["seed"] == 7 and metadata["n_robots"] == 3
    assert metadata["files"] == ["a.csv", "b.csv", "c.txt", "results.json"]
    assert list(metadata)[-2:] == ["n_robots", "files"]
    assert json.loads((tmp_path / "results.json").read_text()) == {"key": {"value": 1}}
    write_run_outputs(settings, "key", {}, {}, seed=[1, 2], list_files=False)
    assert "files" not in json.loads((tmp_path / "metadata.json").read_text())


@functools.cache
def _make_database(*targets: str) -> str:
    """make's database after considering ``targets`` (so that pattern rules are resolved)."""
    return subprocess.run(
        ["make", "-pq", "-C", str(REPO_ROOT), "--no-print-directory",
         *(str(REPO_ROOT / t) for t in targets)],
        capture_output=True, text=True, check=False,
    ).stdout  # fmt: skip


def _prerequisites(target: str) -> set[str]:
    """The prerequisites make knows for ``target`` (relative to the repository), as paths
    relative to the repository."""
    for line in _make_database(target).splitlines():
        if line.startswith(f"{REPO_ROOT / target}:"):
            return {str(Path(p).relative_to(REPO_ROOT)) for p in line.split(":", 1)[1].split()}
    raise AssertionError(f"make has no rule for {target}")


# long studies: make figures only draws them; make <name>_study reruns them (experiments.mk)
STUDIES = {"adaptation", "fig1_full_speed", "stopping_curve", "aliasing"}


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_a_long_study_is_drawn_from_its_committed_data_and_rerun_by_its_own_target(
    name: str,
) -> None:
    assert _prerequisites(f"data/{name}/results.json") == set()
    assert f"make {name}_study" in (REPO_ROOT / "experiments" / "experiments.mk").read_text()
    long_studies = subprocess.run(
        ["make", "-s", "--no-print-directory", "-C", str(REPO_ROOT), "print-long-studies"],
        capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    assert name in long_studies  # so that CI reruns it (.ci/run: make -j2 long_studies)


@pytest.mark.parametrize("name", sorted(set(SETTINGS) - STUDIES))
def test_a_change_to_a_plot_or_a_table_reruns_no_experiment(name: str) -> None:
    run = _prerequisites(f"data/{name}/results.json")
    assert {f"experiments/{name}/run.py", "experiments/common/stream.py",
            "experiments/paths.py", "horde/learners/gq.py"} <= run  # fmt: skip
    drawing = {p for p in run if p.endswith(("/plot.py", "/tables.py", "plotting.py"))}
    assert not {p for p in drawing if not p.startswith("horde/")}  # the library's own may be
    others = {p for p in run if p.startswith("experiments/") and p.count("/") == 2}
    assert all(p.startswith((f"experiments/{name}/", "experiments/common/")) for p in others)
    drawn = _prerequisites(f"data/{name}/figures.done")
    assert {f"data/{name}/results.json", f"experiments/{name}/plot.py",
            "experiments/plotting.py"} <= drawn  # fmt: skip


def test_the_prediction_band_is_the_t_interval_over_the_robots(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    values = rng.normal(10.0, 2.0, size=(3, 5))  # 3 recorded steps, 5 robots
    frame = pd.DataFrame(
        {
            "step": np.repeat([0, 100, 200], 5),
            "time_s": np.repeat([0.1, 10.1, 20.1], 5),
            "surface": np.repeat(["wood", "suspended", "suspended"], 5),
            "robot": np.tile(np.arange(5), 3),
            "predicted_steps": values.ravel(),
        }
    )
    frame.to_csv(tmp_path / "predictions.csv", index=False)
    band = PredictionBand.read(tmp_path / "predictions.csv")
    np.testing.assert_allclose(band.mean, values.mean(axis=1))
    np.testing.assert_allclose(band.half, [t_half_width(v) for v in values])
    assert band.n_robots == 5 and band.change_s == 10.1
    assert band.spans() == {"wood": (0.0, 10.1), "suspended": (10.1, 20.1)}


def test_predictions_frame_keeps_every_robot_at_the_sampled_steps_and_the_last() -> None:
    prediction = np.arange(12.0).reshape(6, 2)  # 6 steps, 2 robots
    surface = np.array(["wood"] * 3 + ["suspended"] * 3)
    frame = predictions_frame(prediction, surface, every=4, control_period_s=0.1)
    assert frame["step"].tolist() == [0, 0, 4, 4, 5, 5]
    np.testing.assert_allclose(frame["time_s"], [0.1, 0.1, 0.5, 0.5, 0.6, 0.6])
    assert frame["surface"].tolist() == ["wood", "wood"] + ["suspended"] * 4
    assert frame["robot"].tolist() == [0, 1, 0, 1, 0, 1]
    assert frame["predicted_steps"].tolist() == [0.0, 1.0, 8.0, 9.0, 10.0, 11.0]


@pytest.mark.parametrize("name", ["curiosity_introspective", "behaviour_regimes"])
def test_a_study_too_long_for_ci_is_drawn_from_its_committed_data_and_left_out(name: str) -> None:
    # about 40 and 50 minutes on two cores: like the soak, its own target reruns it, CI does not
    assert _prerequisites(f"data/{name}/results.json") == set()
    mk = (REPO_ROOT / "experiments" / "experiments.mk").read_text()
    assert f"\n{name}_study: " in mk
    drawn = _prerequisites(f"data/{name}/figures.done")
    assert {f"data/{name}/results.json", f"experiments/{name}/plot.py"} <= drawn
    long_studies = subprocess.run(
        ["make", "-s", "--no-print-directory", "-C", str(REPO_ROOT), "print-long-studies"],
        capture_output=True, text=True, check=True,
    ).stdout.split()  # fmt: skip
    assert name not in long_studies
    assert f"make {name}_study" in (REPO_ROOT / "README.md").read_text()
