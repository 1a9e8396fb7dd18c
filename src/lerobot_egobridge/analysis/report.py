"""``analyze``: metrics.json and the three figures for one checkpoint, or two side by side."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from lerobot_egobridge.analysis import figures
from lerobot_egobridge.analysis.latents import Latents, encode
from lerobot_egobridge.analysis.metrics import exact_w2, knn_mixing, pseudo_pair_agreement, scale_free_w2
from lerobot_egobridge.datasets.writer import CONVERSION_RECORD


def latent_metrics(lat: Latents, k: int = 10) -> dict:
    return {
        "n_robot": len(lat.robot),
        "n_human": len(lat.human),
        "latent_dim": int(lat.robot.shape[1]),
        "w2": exact_w2(lat.robot, lat.human),
        "w2_scale_free": scale_free_w2(lat.robot, lat.human),
        "knn_mixing": knn_mixing(lat.robot, lat.human, k=k),
        "dtw_pair_agreement": pseudo_pair_agreement(
            lat.robot, lat.human, lat.robot_chunks, lat.human_chunks, lat.pairing, lat.dtw_window
        ),
        "mean_norm": {"robot": float(np.linalg.norm(lat.robot, axis=1).mean()),
                      "human": float(np.linalg.norm(lat.human, axis=1).mean())},  # fmt: skip
    }


def intrinsics(root: Path) -> np.ndarray | None:
    """The pinhole K of an Aria-converted dataset's ego image (the linear camera convert-aria
    undistorts to), from its conversion record; None where the dataset does not say."""
    from lerobot_egobridge.aria.vrs import FOCAL_AT_480

    record = root / CONVERSION_RECORD
    if not record.is_file():
        return None
    content = json.loads(record.read_text())
    if content.get("converter") != "convert-aria":
        return None
    h, w = content["options"]["image_hw"]
    focal = content["options"].get("focal_px") or FOCAL_AT_480 * h / 480.0
    return np.array([[focal, 0, (w - 1) / 2], [0, focal, (h - 1) / 2], [0, 0, 1.0]])


def _label(path: Path) -> str:
    """``<run>/checkpoints/<step>/pretrained_model`` -> ``<run>``: what lerobot-train's --output_dir named."""
    parts = path.resolve().parts
    return parts[-4] if len(parts) >= 4 and parts[-3] == "checkpoints" else path.name


def analyze(
    policy_path: Path,
    robot_root: Path,
    human_root: Path,
    out: Path,
    *,
    compare: Path | None = None,
    samples: int = 256,
    names: tuple[str, str] | None = None,
) -> dict:
    """Encode, measure and draw; writes ``out/{metrics.json,tsne.png,knn.png,pairing.png}``."""
    paths = [policy_path] if compare is None else [policy_path, compare]
    labels = list(names or [_label(p) for p in paths])
    if len(labels) == 2 and labels[0] == labels[1]:
        labels = [f"{labels[0]} (1)", f"{labels[1]} (2)"]
    runs = {label: encode(path, robot_root, human_root, samples=samples) for label, path in zip(labels, paths, strict=True)}
    out.mkdir(parents=True, exist_ok=True)
    metrics = {
        "robot_dataset": str(robot_root),
        "human_dataset": str(human_root),
        "checkpoints": {label: str(p) for label, p in zip(labels, paths, strict=True)},
        "metrics": {name: latent_metrics(lat) for name, lat in runs.items()},
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    figures.tsne(runs, out / "tsne.png")
    figures.knn(runs, out / "knn.png", (intrinsics(robot_root), intrinsics(human_root)))
    figures.pairing(runs, out / "pairing.png")
    return metrics


def markdown(result: dict, figures_dir: str) -> str:
    """The metrics of :func:`analyze` as a Markdown section, with links to its figures."""
    lines = [
        "## Alignment (`lerobot-egobridge analyze`)",
        "",
        "| Checkpoint | W2 | W2 scale-free | kNN mixing (1 = mixed) | DTW pair is nearest human (chance) | n |",
        "|---|---|---|---|---|---|",
    ]
    for name, m in result["metrics"].items():
        agree = m["dtw_pair_agreement"]
        lines.append(
            f"| {name} | {m['w2']:.4g} | {m['w2_scale_free']:.3f} | {m['knn_mixing']['mixing']:.2f} | "
            f"{agree['agreement']:.1%} ({agree['chance']:.1%}) | {m['n_robot']} + {m['n_human']} |"
        )
    lines += ["", f"![t-SNE]({figures_dir}/tsne.png) ![nearest human frames]({figures_dir}/knn.png) "
              f"![pseudo-pairs]({figures_dir}/pairing.png)", ""]  # fmt: skip
    return "\n".join(lines)
