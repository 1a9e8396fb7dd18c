"""benchmarks/policy_fields.py: the FIELD=JSON items of --act-arg / --variant, refused before any run starts."""

from __future__ import annotations

import importlib.util

import pytest
from conftest import REPO

spec = importlib.util.spec_from_file_location("policy_fields", REPO / "benchmarks/policy_fields.py")
policy_fields = importlib.util.module_from_spec(spec)
spec.loader.exec_module(policy_fields)


def test_items_become_json_values_sorted_by_field():
    got = policy_fields.parse_policy_fields(["temporal_ensemble_coeff=0.01", "n_action_steps=1"], "--act-arg")
    assert list(got.items()) == [("n_action_steps", 1), ("temporal_ensemble_coeff", 0.01)]
    assert policy_fields.parse_policy_fields([], "--variant") == {}


@pytest.mark.parametrize(("item", "message"), [
    ("n_action_steps", "--variant takes FIELD=JSON .*got 'n_action_steps'"),
    ("n_action_steps=abc", "--variant takes FIELD=JSON .*got 'n_action_steps=abc'"),
    ("no_such_field=1", "--variant: no_such_field is not an egobridge policy field"),
])  # fmt: skip
def test_a_bad_item_is_one_error_naming_the_flag_and_the_item(item, message):
    with pytest.raises(ValueError, match=message):
        policy_fields.parse_policy_fields([item], "--variant")
