"""Checkpoints saved by release 0.1.0 (before the package layout changed) still load and act the same."""

from __future__ import annotations

import json

import pytest
import torch
from fixtures.old_checkpoints import HERE, NAMES, act, materialize


@pytest.mark.parametrize("name", NAMES)
def test_old_checkpoint_loads_and_acts_as_before(name, tmp_path):
    expected = torch.tensor(json.loads((HERE / name / "reference.json").read_text())["actions"])
    actions = act(materialize(name, tmp_path / name))
    assert actions.shape == expected.shape
    torch.testing.assert_close(actions, expected, rtol=1e-4, atol=1e-4)
