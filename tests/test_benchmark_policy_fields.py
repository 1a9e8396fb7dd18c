"""benchmarks/policy_fields.py: the FIELD=JSON items of --act-arg / --variant, refused before any run starts;
and bench_train_step's check of a variant against its preset's other fields."""

from __future__ import annotations

import pytest
from conftest import load_script


@pytest.fixture
def policy_fields(monkeypatch):
    return load_script("benchmarks/policy_fields.py", "policy_fields", monkeypatch)


def test_items_become_json_values_sorted_by_field(policy_fields):
    got = policy_fields.parse_policy_fields(["temporal_ensemble_coeff=0.01", "n_action_steps=1"], "--act-arg")
    assert list(got.items()) == [("n_action_steps", 1), ("temporal_ensemble_coeff", 0.01)]
    assert policy_fields.parse_policy_fields([], "--variant") == {}


@pytest.mark.parametrize(("item", "message"), [
    ("n_action_steps", "--variant takes FIELD=JSON .*got 'n_action_steps'"),
    ("n_action_steps=abc", "--variant takes FIELD=JSON .*got 'n_action_steps=abc'"),
    ("no_such_field=1", "--variant: no_such_field is not an egobridge policy field"),
])  # fmt: skip
def test_a_bad_item_is_one_error_naming_the_flag_and_the_item(policy_fields, item, message):
    with pytest.raises(ValueError, match=message):
        policy_fields.parse_policy_fields([item], "--variant")


def test_a_variant_is_checked_with_the_preset_fields_it_keeps(monkeypatch):
    bench = load_script("benchmarks/bench_train_step.py", "bench_train_step", monkeypatch)
    rig = bench.RIGS["viperx"]
    with pytest.raises(ValueError, match=r"n_action_steps \(75\) must be in \[1, chunk_size=50\]"):
        bench.config("egobridge_viperx_cpu", rig, {"chunk_size": 50})  # the preset executes 75
    cfg, batch = bench.config("egobridge_viperx_cpu", rig, {"chunk_size": 50, "n_action_steps": 25})
    assert (cfg.chunk_size, cfg.n_action_steps, batch) == (50, 25, 32)
    assert cfg.input_features["observation.state"].shape == (rig.robot_state,)
