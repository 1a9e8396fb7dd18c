"""The paper's alignment pictures, drawn from :class:`~lerobot_egobridge.analysis.latents.Latents`:
t-SNE of both latent sets, a robot frame beside its nearest human frames with their action chunks,
and robot chunks beside their DTW and MSE pseudo-pairs. One column per checkpoint."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.spatial.distance import cdist  # noqa: E402

from lerobot_egobridge.alignment import find_pseudo_pairs  # noqa: E402
from lerobot_egobridge.analysis.latents import Latents  # noqa: E402
from lerobot_egobridge.analysis.metrics import standardize_pooled  # noqa: E402

ROBOT, HUMAN = "tab:orange", "tab:blue"
PUSHT_WORKSPACE = 512.0  # Push-T's action space is the 512 x 512 px workspace; frames show all of it


def tsne(runs: dict[str, Latents], path: Path, seed: int = 0) -> None:
    """t-SNE (scikit-learn) of the pooled standardised latents, coloured by embodiment; a second
    row colours by task when the datasets have several."""
    from sklearn.manifold import TSNE

    tasks = sorted({t for lat in runs.values() for t in (*lat.robot_tasks, *lat.human_tasks)})
    rows = 2 if len(tasks) > 1 else 1
    fig, axes = plt.subplots(rows, len(runs), figsize=(5 * len(runs), 4.5 * rows), squeeze=False)
    for col, (name, lat) in enumerate(runs.items()):
        zr, zh = standardize_pooled(lat.robot, lat.human)
        pooled = np.concatenate([zr, zh])
        xy = TSNE(2, perplexity=min(30.0, (len(pooled) - 1) / 3), random_state=seed, init="pca").fit_transform(pooled)
        n = len(zr)
        ax = axes[0, col]
        ax.scatter(*xy[:n].T, s=8, c=ROBOT, label="robot", alpha=0.7)
        ax.scatter(*xy[n:].T, s=8, c=HUMAN, label="human", alpha=0.7)
        ax.set_title(f"{name}: latents by embodiment")
        ax.legend(loc="best", fontsize=8)
        if rows == 2:
            ax = axes[1, col]
            labels = [*lat.robot_tasks, *lat.human_tasks]
            cmap = plt.get_cmap("tab10")
            for t, task in enumerate(tasks):
                sel = np.array([lab == task for lab in labels])
                marker = np.r_[np.zeros(n, bool), np.ones(len(zh), bool)]
                ax.scatter(*xy[sel & ~marker].T, s=8, color=cmap(t % 10), marker="o", label=f"{task} (robot)")
                ax.scatter(*xy[sel & marker].T, s=10, color=cmap(t % 10), marker="x", label=f"{task} (human)")
            ax.set_title(f"{name}: by task (o robot, x human)")
            ax.legend(loc="best", fontsize=6)
        for a in axes[:, col]:
            a.set_xticks([]), a.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _chunk_pixels(chunk: np.ndarray, shape: tuple[int, int], intrinsics: np.ndarray | None) -> np.ndarray | None:
    """(k, 2) pixel positions of a (k, d) action chunk: Push-T's xy workspace scaled to the frame,
    or 3-D camera-frame points (the first hand/arm) through the camera intrinsics."""
    h, w = shape
    if chunk.shape[-1] == 2:
        return chunk * np.array([w, h]) / PUSHT_WORKSPACE
    if intrinsics is None or chunk.shape[-1] < 3:
        return None
    xyz = chunk[:, :3]
    z = np.where(xyz[:, 2] > 1e-6, xyz[:, 2], np.nan)
    return np.stack([intrinsics[0, 0] * xyz[:, 0] / z + intrinsics[0, 2], intrinsics[1, 1] * xyz[:, 1] / z + intrinsics[1, 2]], 1)


def _draw_frame(ax, frame: np.ndarray, chunk: np.ndarray, intrinsics: np.ndarray | None, color: str, title: str) -> None:
    ax.imshow(frame)
    px = _chunk_pixels(chunk, frame.shape[:2], intrinsics)
    if px is not None:
        ax.plot(px[:, 0], px[:, 1], "-", color=color, lw=1.5)
        ax.plot(px[:1, 0], px[:1, 1], "o", color=color, ms=4)
    ax.set_title(title, fontsize=7)
    ax.set_xticks([]), ax.set_yticks([])


def knn(
    runs: dict[str, Latents],
    path: Path,
    intrinsics: tuple[np.ndarray | None, np.ndarray | None] = (None, None),
    rows: int = 3,
    k: int = 4,
) -> None:
    """A few robot frames, each beside its k nearest human frames in latent space; every frame
    with its action chunk drawn on it (``intrinsics``: robot's and human's camera K, where known)."""
    first = next(iter(runs.values()))
    picks = np.linspace(0, len(first.robot) - 1, rows).astype(int)
    fig, axes = plt.subplots(rows * len(runs), k + 1, figsize=(1.9 * (k + 1), 1.9 * rows * len(runs)), squeeze=False)
    for r, (name, lat) in enumerate(runs.items()):
        zr, zh = standardize_pooled(lat.robot, lat.human)
        dist = cdist(zr[picks], zh, "sqeuclidean")
        for i, j in enumerate(picks):
            row = axes[r * rows + i]
            _draw_frame(row[0], lat.robot_frames[j], lat.robot_raw_chunks[j], intrinsics[0], ROBOT, f"{name}: robot #{j}")
            for c, h in enumerate(np.argsort(dist[i])[:k]):
                _draw_frame(row[c + 1], lat.human_frames[h], lat.human_raw_chunks[h], intrinsics[1], HUMAN,
                            f"human nn{c + 1} (d={dist[i, h]:.1f})")  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def pairing(runs: dict[str, Latents], path: Path, rows: int = 4) -> None:
    """For one sampled batch: each robot chunk (first two human dims against time) beside its DTW
    and its MSE pseudo-pair, in the normalised space where pairs are found."""
    lat = next(iter(runs.values()))  # pseudo-pairs depend on the data only, not the checkpoint
    batch = slice(0, min(32, len(lat.robot)))
    a_r, a_h = lat.robot_chunks[batch], lat.human_chunks[batch]
    dtw, mse = find_pseudo_pairs(a_h, a_r, "dtw").numpy(), find_pseudo_pairs(a_h, a_r, "mse").numpy()
    fig, axes = plt.subplots(rows, 3, figsize=(10, 2.2 * rows), squeeze=False, sharey="row")
    for i in range(min(rows, a_r.shape[0])):
        for c, (chunk, title, color) in enumerate(
            [(a_r[i], f"robot chunk #{i}", ROBOT), (a_h[dtw[i]], f"DTW pseudo-pair: human #{dtw[i]}", HUMAN),
             (a_h[mse[i]], f"MSE pseudo-pair: human #{mse[i]}", "tab:green")]  # fmt: skip
        ):
            ax = axes[i, c]
            for d in range(min(2, chunk.shape[-1])):
                ax.plot(chunk[:, d].numpy(), color=color, ls="-" if d == 0 else "--", label=f"dim {d}")
            if c > 0:
                for d in range(min(2, a_r.shape[-1])):
                    ax.plot(a_r[i, :, d].numpy(), color=ROBOT, alpha=0.35, ls="-" if d == 0 else "--")
            ax.set_title(title, fontsize=8)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("pseudo-pairs (normalised action chunks; faint: the robot chunk)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
