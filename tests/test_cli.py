"""The `lerobot-egobridge` entry point: every verb registers, errors are one line with exit 2."""

from __future__ import annotations

import json

import pytest
from conftest import REPO

from lerobot_egobridge import cli
from lerobot_egobridge.cli.demo import markdown_table
from lerobot_egobridge.cotrain.runs import parse_step_logs

VERBS = {"demo", "collect-pusht", "collect-pusht-mixture", "eval-pusht", "convert-aria", "make-sample",
         "convert-viperx", "push", "collect-viperx", "presets", "analyze"}


def test_every_verb_is_registered():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "verb")
    assert set(sub.choices) == VERBS


def test_cli_error_is_one_line_and_exit_2(tmp_path, capsys):
    code = cli.main(["demo", "--config-path", str(tmp_path / "missing.json")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err == f"lerobot-egobridge demo: error: {tmp_path / 'missing.json'}: train preset not found"


def test_demo_table_reads_lerobot_train_log_lines():
    line = ("INFO 2026-12-12 07:48:49 ot_train.py:641 step:2 smpl:8 ep:0 epch:0.11 loss:24.473 grdn:826.358 "
            "lr:5.0e-05 robot_bc:1.763 align_loss:31.758 pair_agreement:0.250 human_bc:0.480 latent_w2:6.851")
    rows = parse_step_logs(f"noise\n{line}\nmore noise")
    assert rows == [{"step": "2", "smpl": "8", "ep": "0", "epch": "0.11", "loss": "24.473", "grdn": "826.358",
                     "lr": "5.0e-05", "robot_bc": "1.763", "align_loss": "31.758", "pair_agreement": "0.250",
                     "human_bc": "0.480", "latent_w2": "6.851"}]
    assert markdown_table(rows).splitlines()[2] == "| 2 | 24.473 | 1.763 | 0.480 | 31.758 | 6.851 | 0.250 |"


@pytest.mark.parametrize("argv", [["--help"], ["push", "--help"]])
def test_help_exits_cleanly(argv):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    assert exc.value.code == 0


def test_presets_lists_every_shipped_preset_with_a_path_lerobot_train_can_read(capsys):
    from lerobot_egobridge.presets import preset_path

    assert cli.main(["presets"]) == 0
    out = capsys.readouterr().out
    for name in ("egobridge_tiny", "egobridge_real", "egobridge_pusht_cpu", "egobridge_pusht_paper", "egobridge_viperx_cpu"):
        path = preset_path(name)
        assert f"{name}" in out and str(path) in out
        assert json.loads(path.read_text())["policy"]["type"] == "egobridge"
    assert preset_path("egobridge_tiny").read_bytes() == (REPO / "configs/policy/egobridge_tiny.json").read_bytes()


def test_unknown_preset_is_a_one_line_error_naming_the_known_ones():
    from lerobot_egobridge.errors import EgoBridgeError
    from lerobot_egobridge.presets import preset_path

    with pytest.raises(EgoBridgeError, match="known: .*egobridge_tiny"):
        preset_path("nope")
