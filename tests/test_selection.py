"""Every experiment's results carry a selection record, and no reported seed is a selection
seed (experiments/common/selection.py)."""

import json
from typing import Any

import pytest

from experiments.common.selection import SELECTION_SEED_BASE, selection_record, selection_seeds
from experiments.paths import REPO_ROOT

RESULTS = REPO_ROOT / "data" / "results.json"
# the experiments whose results carry the record (each is added as its selection lands)
EXPERIMENTS: tuple[str, ...] = (
    "fig1", "fig1_full_speed", "stopping_curve", "critterbot", "nexting", "adaptation",
    "many_questions", "curiosity_study", "curiosity_introspective", "aliasing",
    "behaviour_regimes",
)  # fmt: skip


def test_selection_seeds_are_above_the_base() -> None:
    assert selection_seeds(3, offset=5) == [1005, 1006, 1007]
    with pytest.raises(ValueError, match="n >= 1"):
        selection_seeds(0)


def test_a_record_refuses_reported_seeds_values_off_the_grid_and_no_criterion() -> None:
    grid = {"alpha": [0.1, 0.2]}
    ok = selection_record([1000], grid, "least error", {"alpha": 0.1}, reported_seeds=[0])
    assert ok["chosen"] == {"alpha": 0.1} and ok["fixed"] == {}
    with pytest.raises(ValueError, match="both selection and reported"):
        selection_record([1000], grid, "least error", {"alpha": 0.1}, reported_seeds=[1000])
    with pytest.raises(ValueError, match=">= 1000"):
        selection_record([3], grid, "least error", {"alpha": 0.1})
    with pytest.raises(ValueError, match="not in its grid"):
        selection_record([1000], grid, "least error", {"alpha": 0.3})
    with pytest.raises(ValueError, match="no chosen value"):
        selection_record([1000], grid, "least error", {})
    with pytest.raises(ValueError, match="criterion"):
        selection_record([1000], grid, " ", {"alpha": 0.1})


@pytest.mark.skipif(not RESULTS.exists(), reason="run `make figures` first")
@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_experiment_records_its_selection_on_unreported_seeds(name: str) -> None:
    entry: dict[str, Any] = json.loads(RESULTS.read_text())[name]
    selection, reported = entry["selection"], entry["reported_seeds"]
    assert set(selection) == {"seeds", "grid", "criterion", "chosen", "fixed"}
    assert reported and all(0 <= s < SELECTION_SEED_BASE for s in reported)
    assert all(s >= SELECTION_SEED_BASE for s in selection["seeds"])
    assert not set(selection["seeds"]) & set(reported)
    assert set(selection["grid"]) <= set(selection["chosen"])
    for setting, value in selection["chosen"].items():
        if setting in selection["grid"]:
            assert value in selection["grid"][setting], (setting, value)


@pytest.mark.skipif(not RESULTS.exists(), reason="run `make figures` first")
def test_the_list_above_covers_every_experiment_in_the_results() -> None:
    # A new experiment's entry fails here until it carries a selection record and joins the list.
    # ``curiosity`` is the per-behaviour part of the curiosity study, whose record is in
    # ``curiosity_study`` (one run writes both).
    assert set(json.loads(RESULTS.read_text())) - {"curiosity"} == set(EXPERIMENTS)
