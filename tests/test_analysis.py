"""`lerobot-egobridge analyze`: the alignment numbers against cases with known answers, and the
command end to end on a co-trained checkpoint (metrics and non-blank figures)."""

from __future__ import annotations

import json

import matplotlib.image
import numpy as np
import pytest
import torch

from conftest import TINY_PRESET
from lerobot_egobridge import cli
from lerobot_egobridge.analysis.metrics import exact_w2, knn_mixing, pseudo_pair_agreement, scale_free_w2


def _cloud(n=120, d=6, seed=0):
    return np.random.default_rng(seed).normal(size=(n, d))


def test_w2_of_a_set_with_itself_is_zero_and_with_its_translate_the_translation_norm():
    x = _cloud()
    assert exact_w2(x, x) == 0.0
    assert exact_w2(x, x[::-1]) == pytest.approx(0.0, abs=1e-12)  # order does not matter
    t = np.array([3.0, -4.0, 0, 0, 0, 12.0])
    assert exact_w2(x, x + t) == pytest.approx(13.0, rel=1e-12)


def test_w2_matches_a_brute_force_assignment_on_a_small_set():
    import itertools

    x, y = _cloud(6, 3, 1), _cloud(6, 3, 2)
    best = min(np.mean([np.sum((x[i] - y[p[i]]) ** 2) for i in range(6)]) for p in itertools.permutations(range(6)))
    assert exact_w2(x, y) == pytest.approx(np.sqrt(best), rel=1e-12)


def test_scale_free_w2_ignores_a_common_scale_but_not_a_gap():
    x, y = _cloud(seed=3), _cloud(seed=4) + 0.5
    assert scale_free_w2(10 * x, 10 * y) == pytest.approx(scale_free_w2(x, y), rel=1e-9)
    assert scale_free_w2(1e-3 * x, 1e-3 * y) == pytest.approx(scale_free_w2(x, y), rel=1e-9)
    assert exact_w2(1e-3 * x, 1e-3 * y) < 1e-2 * exact_w2(x, y)  # raw W2 falls when latents shrink
    assert scale_free_w2(x, y + 50.0) > 2 * scale_free_w2(x, y)  # saturates near 2 sqrt(d): a standardised gap


def test_knn_mixing_is_one_for_one_distribution_and_zero_for_far_apart_clusters():
    mixed = knn_mixing(_cloud(300, 5, 5), _cloud(300, 5, 6), k=10)
    assert mixed["mixing"] == pytest.approx(1.0, abs=0.1)
    assert mixed["expected_share"] == pytest.approx(300 / 599)
    apart = knn_mixing(_cloud(300, 5, 5), _cloud(300, 5, 6) + 40.0, k=10)
    assert apart["mixing"] == 0.0


def test_pseudo_pair_agreement_counts_robot_samples_whose_nearest_human_is_their_pair():
    rng = np.random.default_rng(7)
    chunks = torch.tensor(rng.normal(size=(8, 5, 3)), dtype=torch.float32)
    z = rng.normal(size=(8, 4))
    perfect = pseudo_pair_agreement(z, z, chunks, chunks)  # identical chunks pair i with i; z nearest is i too
    assert perfect == {"agreement": 1.0, "chance": 1 / 8}
    shuffled = pseudo_pair_agreement(z, z[::-1], chunks, chunks)
    assert shuffled["agreement"] == 0.0


@pytest.fixture(scope="module")
def cotrained(tmp_path_factory):
    from lerobot_egobridge.cotrain.runs import train_on_synthetic

    out = tmp_path_factory.mktemp("analyze")
    train_on_synthetic(out, TINY_PRESET, steps=2, alignment="joint_ot")
    return out


@pytest.mark.slow
def test_analyze_writes_metrics_and_non_blank_figures_for_two_checkpoints(cotrained, tmp_path, capsys):
    ckpt = cotrained / "train" / "checkpoints" / "last" / "pretrained_model"
    out = tmp_path / "report"
    code = cli.main(["analyze", "--policy.path", str(ckpt), "--robot", str(cotrained / "robot"), "--human",
                     str(cotrained / "human"), "--out", str(out), "--compare", str(ckpt), "--samples", "40"])  # fmt: skip
    assert code == 0
    assert "W2" in capsys.readouterr().out
    report = json.loads((out / "metrics.json").read_text())
    runs = list(report["metrics"].values())
    assert len(runs) == 2 and list(report["metrics"]) == ["train (1)", "train (2)"]
    for m in runs:
        assert m["n_robot"] == m["n_human"] == 40
        assert m["w2"] > 0 and m["w2_scale_free"] > 0
        assert 0 <= m["knn_mixing"]["mixing"] and 0 <= m["dtw_pair_agreement"]["agreement"] <= 1
    for name in ("tsne.png", "knn.png", "pairing.png"):
        image = matplotlib.image.imread(out / name)
        assert image.shape[0] > 200 and image.shape[1] > 200
        assert image[..., :3].std() > 0.05, name  # something is drawn


def test_analyze_refuses_a_checkpoint_folder_that_is_not_one(tmp_path, capsys):
    code = cli.main(["analyze", "--policy.path", str(tmp_path), "--robot", str(tmp_path), "--human", str(tmp_path),
                     "--out", str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and str(tmp_path) in err[0] and "no config.json" in err[0]
