"""The paper's Push-T simulation study (table "adaptation") with stock LeRobot tools and this plugin.

    python examples/pusht_sim/run_study.py --scale smoke|cpu|paper --out outputs/pusht_study

1. ``lerobot-egobridge collect-pusht-mixture``: robot = triangle pusher; human = circle pusher in
   four variants (white/purple background x original/mirrored T), from the scripted expert.
2. ``lerobot-train`` five times: EgoBridge, Target-only, Co-train, Standard OT, MMD (one config,
   only ``--policy.alignment`` and the human dataset differ).
3. The paper's seed protocol (what ``lerobot-egobridge eval-pusht`` runs) for each checkpoint with
   the triangle pusher in three settings (white/original, purple/original, purple/mirrored).
4. ``results.json``, ``results.md`` (the paper's table layout, the paper's numbers beside ours, the
   scale and steps used) and ``results.png`` (bar plot).

Scales: ``smoke`` runs in minutes on a laptop CPU (a check that the pipeline works, not a result);
``cpu`` has the paper's demos (100 + 250) and its 100 seeds, with the cheap ``egobridge_pusht_cpu``
network at the paper's batch (32 + 32) and the preset's learning rate (1e-3), for 4000 steps: 80.5 min on a
2-core CPU with ``--jobs 2`` (124.5 min in a first run with load beside it), where every method beats holding
still in-distribution and none reaches the paper's rewards (docs/benchmarks.md); ``paper`` is the
paper's sizes (130k steps) and needs a GPU.

``--jobs N`` runs N worker processes of one thread each (two one-thread processes beat one
two-thread process on small tensors); they take trainings first, then evaluations, from a shared
list (the hold-still reference fills a wait for a checkpoint). Every training and every
evaluation is a cell saved when it finishes, so a rerun of the same command continues from the
finished cells (an interrupted training restarts from scratch).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from lerobot_egobridge.cotrain import study_folder
from lerobot_egobridge.datasets.atomic import write_json
from lerobot_egobridge.errors import EgoBridgeError

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


@dataclass(frozen=True)
class Scale:
    data_scale: float  # x the paper's 100 robot / 250 human demos
    preset: str  # configs/policy/<preset>.json
    steps: int
    batch_size: int
    n_seeds: int
    episode_length: int
    analyze_samples: int = 256  # frames per embodiment encoded for the alignment figures


SCALES = {
    "smoke": Scale(0.02, "egobridge_pusht_tiny", steps=3, batch_size=4, n_seeds=2, episode_length=20,
                   analyze_samples=48),
    # 50 demos learn nothing; at batch 16 + 16 Target Only learnt less than at 32 + 32 (docs/benchmarks.md)
    "cpu": Scale(1.0, "egobridge_pusht_cpu", steps=4000, batch_size=32, n_seeds=100, episode_length=300),
    "paper": Scale(1.0, "egobridge_pusht_paper", steps=130_000, batch_size=32, n_seeds=100, episode_length=300),
}
METHODS = {  # name -> (alignment, uses human data)
    "EgoBridge": ("joint_ot", True),
    "Target Only": ("none", False),
    "Cotrain": ("none", True),
    "Standard OT": ("ot", True),
    "MMD": ("mmd", True),
}
SETTINGS = {  # column -> triangle-pusher eval env
    "In-distribution": ("white", "original"),
    "Purple Bg": ("purple", "original"),
    "Purple Bg + Mirrored T": ("purple", "mirrored"),
}
PAPER = {  # table "adaptation": (mean reward, SR %) per setting
    "EgoBridge": [(0.7605, 53.0), (0.7206, 48.0), (0.6520, 39.0)],
    "Target Only": [(0.5555, 39.0), (0.0904, 0.0), (0.0992, 0.0)],
    "Cotrain": [(0.7062, 48.0), (0.6899, 42.0), (0.6214, 31.0)],
    "Standard OT": [(0.7009, 38.0), (0.5303, 15.0), (0.5109, 8.0)],
    "MMD": [(0.6439, 45.0), (0.4867, 22.0), (0.5876, 14.0)],
}


def run(cmd: list[str], log: Path) -> None:
    """Run one step of the study; its output goes to a log file, a failure stops the study."""
    print("$", " ".join(cmd), flush=True)
    with log.open("w") as f:
        code = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, env={**os.environ, "HF_HUB_OFFLINE": "1"}).returncode
    if code != 0:
        sys.exit(f"study step failed (exit {code}); see {log}")


def collect(out: Path, scale: Scale, workers: int) -> Path:
    data = out / "data"
    if not data.exists():
        run([str(BIN / "lerobot-egobridge"), "collect-pusht-mixture", "--out", str(data), "--scale",
             str(scale.data_scale), "--workers", str(workers), "--repo-prefix", "local/pusht"], out / "collect.log")
    return data


def preset_digest(preset: str) -> str:
    """The preset file's content: a changed network under the same preset name is another study."""
    return hashlib.sha256((REPO / "configs/policy" / f"{preset}.json").read_bytes()).hexdigest()[:16]


def checkpoint(out: Path, method: str) -> Path:
    return out / "train" / method.lower().replace(" ", "_") / "checkpoints" / "last" / "pretrained_model"


def train(out: Path, data: Path, scale: Scale, method: str, seed: int) -> Path:
    alignment, with_human = METHODS[method]
    run_dir = checkpoint(out, method).parents[2]
    cmd = [
        str(BIN / "lerobot-train"), f"--config_path={REPO / 'configs/policy' / (scale.preset + '.json')}",
        "--dataset.repo_id=local/pusht_robot", f"--dataset.root={data / 'robot'}",
        f"--policy.alignment={alignment}", f"--steps={scale.steps}", f"--save_freq={scale.steps}",
        f"--batch_size={scale.batch_size}", f"--seed={seed}", f"--output_dir={run_dir}",
    ]
    if with_human:
        cmd += ["--policy.human_repo_id=local/pusht_human", f"--policy.human_root={data / 'human'}"]
    stale = list((out / "eval").glob(f"{run_dir.name}__*.json"))  # evaluations of a checkpoint to be replaced
    log, timing = out / f"train_{run_dir.name}.log", out / f"train_{run_dir.name}.time.json"
    return study_folder.train_once(cmd, run_dir, log, timing, stale, scale.steps)


def training_time(out: Path, method: str) -> dict:
    """Wall time and steps/s of the training run (start-up and checkpointing included)."""
    timing = out / f"train_{method.lower().replace(' ', '_')}.time.json"
    times = json.loads(timing.read_text()) if timing.is_file() else {}
    return {k: times[k] for k in ("train_wall_s", "steps", "steps_per_s") if k in times}  # not the command


def hold_still(out: Path, scale: Scale, setting: str) -> dict:
    """The reference row: a pusher that never moves, on the same seeds and episode length."""
    from lerobot_egobridge.evaluation import protocol_seeds
    from lerobot_egobridge.pusht.protocol import HoldStill, run_actor_episodes

    background, t_shape = SETTINGS[setting]
    report = out / "eval" / f"hold_still__{background}_{t_shape}.json"
    if not report.is_file():
        env = {"pusher": "triangle", "background": background, "t_shape": t_shape}
        result = run_actor_episodes(env, protocol_seeds(scale.n_seeds), HoldStill, scale.episode_length, progress=False)
        write_json(report, {"env": [background, t_shape], **result.to_dict()})
    return _summary(json.loads(report.read_text()))


def evaluate(out: Path, ckpt: Path, scale: Scale, method: str, setting: str) -> dict:
    """Protocol evaluation of one checkpoint, in this process (what ``eval-pusht`` runs, minus a start-up)."""
    from lerobot_egobridge.evaluation import evaluate_policy, protocol_seeds
    from lerobot_egobridge.pusht.config import EgoBridgePushtEnvConfig

    background, t_shape = SETTINGS[setting]
    report = out / "eval" / f"{method.lower().replace(' ', '_')}__{background}_{t_shape}.json"
    if not report.is_file():
        print(f"evaluating {method} on triangle/{background}/{t_shape} ({scale.n_seeds} seeds)", flush=True)
        env = EgoBridgePushtEnvConfig(pusher="triangle", background=background, t_shape=t_shape,
                                episode_length=scale.episode_length)
        result = evaluate_policy(str(ckpt), env, protocol_seeds(scale.n_seeds), batch_size=min(50, scale.n_seeds))
        write_json(report, {"policy_path": str(ckpt), "env": [background, t_shape], **result.to_dict()})
    return _summary(json.loads(report.read_text()))


def work(out: Path, data: Path, scale: Scale, methods: list[str], seed: int) -> None:
    """One of ``--jobs`` workers: trainings first (the human-data ones before Target Only, as they cost twice
    as much), then the evaluations whose checkpoint exists, until none is left; the hold-still reference
    fills a wait for a checkpoint."""
    cells = [("train", m, "") for m in sorted(methods, key=lambda m: not METHODS[m][1])]
    cells += [("eval", m, s) for m in methods for s in SETTINGS]
    cells += [("hold", "hold_still", s) for s in SETTINGS]

    def do(cell: tuple) -> None:
        kind, method, setting = cell
        if kind == "train":
            train(out, data, scale, method, seed)
        elif kind == "eval":
            evaluate(out, checkpoint(out, method), scale, method, setting)
        else:
            hold_still(out, scale, setting)

    study_folder.work_cells(out, cells, lambda cell: cell[0] != "eval" or checkpoint(out, cell[1]).is_dir(), do)


def _summary(report: dict) -> dict:
    """The protocol numbers from a report's per-episode values (reports cached by earlier versions too)."""
    from lerobot_egobridge.evaluation import ProtocolResult

    return {**report, **ProtocolResult(**report["episodes"]).summary()}


def _cell(r: dict) -> str:
    lo, hi = r["mean_reward_ci"]
    slo, shi = r["success_rate_ci"]
    return (f"{r['mean_reward']:.3f} [{lo:.3f}, {hi:.3f}] \\| {100 * r['success_rate']:.0f}% "
            f"[{100 * slo:.0f}, {100 * shi:.0f}]")  # fmt: skip


def markdown(results: dict, scale_name: str, scale: Scale, reference: dict | None = None) -> str:
    head = "| Method | " + " | ".join(f"{s} (Mean Reward \\| SR, 95% CI)" for s in SETTINGS) + " |"
    lines = [
        f"# Push-T cross-embodiment study, scale `{scale_name}`",
        "",
        f"Ours: {scale.data_scale:g} x the paper's demos, preset `{scale.preset}`, {scale.steps} training steps at "
        f"batch {scale.batch_size}, {scale.n_seeds} protocol seeds (n = {scale.n_seeds} per cell), episodes of "
        f"{scale.episode_length} steps; [lo, hi] = 95% bootstrap interval over the seeds. "
        "Paper: table 'adaptation' (130k steps, 100 seeds).",
        "",
        head,
        "|---|" + "---|" * len(SETTINGS),
    ]
    for method in METHODS:
        cells = []
        for i, setting in enumerate(SETTINGS):
            ours = results[method][setting]
            paper_reward, paper_sr = PAPER[method][i]
            cells.append(f"{_cell(ours)} (paper {paper_reward:.4f} \\| {paper_sr:.2f}%)")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    if reference is not None:
        lines.append("| Hold still (reference) | " + " | ".join(_cell(reference[s]) for s in SETTINGS) + " |")
    return "\n".join(lines) + "\n"


def plot(results: dict, path: Path, scale_name: str, reference: dict | None = None) -> None:
    """Bars are ours with their 95% intervals; a black tick over each bar marks the paper's value for
    that cell, a dotted line the hold-still reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=False)
    x = np.arange(len(SETTINGS))
    width = 0.8 / len(METHODS)
    for ax, metric, label in ((axes[0], "mean_reward", "Mean Reward"), (axes[1], "success_rate", "SR (> 0.9)")):
        for i, method in enumerate(METHODS):
            values = np.array([results[method][s][metric] for s in SETTINGS])
            ci = np.array([results[method][s][f"{metric}_ci"] for s in SETTINGS]).T
            at = x + (i - len(METHODS) / 2 + 0.5) * width
            ax.bar(at, values, width, label=method, yerr=np.abs(ci - values), capsize=2)
            paper = [v[0] if metric == "mean_reward" else v[1] / 100 for v in PAPER[method]]
            ax.scatter(at, paper, marker="_", s=120, color="black", label="paper" if i == 0 else None, zorder=3)
        if reference is not None:
            for j, s in enumerate(SETTINGS):
                ax.hlines(reference[s][metric], j - 0.45, j + 0.45, colors="gray", linestyles=":",
                          label="hold still" if j == 0 else None)  # fmt: skip
        ax.set_xticks(x, list(SETTINGS), fontsize=8)
        ax.set_ylim(0, 1)
        ax.set_title(f"{label} (scale {scale_name})")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=list(SCALES), default="smoke")
    parser.add_argument("--out", type=Path, default=Path("outputs/pusht_study"))
    parser.add_argument("--workers", type=int, default=min(4, os.cpu_count() or 1))
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--methods", type=lambda s: s.split(","), default=list(METHODS),
                        help="comma-separated subset to train and evaluate; the table is written once every method "
                             "has its results (to share cores, use --jobs)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="worker processes of one thread each that share the cells (2 on a 2-core machine)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # one of --jobs' processes
    args = parser.parse_args(argv)
    unknown = sorted(set(args.methods) - set(METHODS))
    if unknown:
        parser.error(f"unknown method(s) {unknown}; choose from {list(METHODS)}")
    try:
        return study(args)
    except EgoBridgeError as err:  # a locked or mismatched folder, a failed training: one line, exit 1
        sys.exit(str(err))


def study(args: argparse.Namespace) -> int:
    study_folder.exit_on_signals()
    scale = SCALES[args.scale]
    out = (args.out / args.scale).resolve()  # collection, training and evaluation agree on it
    out.mkdir(parents=True, exist_ok=True)
    study_folder.pin_settings(out, {**asdict(scale), "seed": args.seed, "preset_sha256": preset_digest(scale.preset)})
    lock = None if args.worker else study_folder.lock_folder(out)  # workers run under their parent's lock
    start = time.time()
    data = collect(out, scale, args.workers)
    if args.worker:
        work(out, data, scale, args.methods, args.seed)
        return 0
    if args.jobs > 1:
        worker = [sys.executable, __file__, "--scale", args.scale, "--out", str(args.out), "--seed", str(args.seed),
                  "--methods", ",".join(args.methods), "--worker"]  # fmt: skip
        study_folder.run_workers(worker, args.jobs, out, lock)
    results: dict[str, dict] = {}
    ckpts: dict[str, Path] = {}
    for method in args.methods:
        ckpt = ckpts[method] = train(out, data, scale, method, args.seed)
        results[method] = {setting: evaluate(out, ckpt, scale, method, setting) for setting in SETTINGS}
    if set(results) != set(METHODS):
        print(f"done: {', '.join(results)}; rerun without --methods for the full table", flush=True)
        return 0
    results = {method: results[method] for method in METHODS}
    reference = {setting: hold_still(out, scale, setting) for setting in SETTINGS}
    keys = ("mean_reward", "mean_reward_ci", "success_rate", "success_rate_ci", "success_95", "n_episodes")
    summary = {
        "scale": args.scale,
        "settings": asdict(scale),
        "wall_s": round(time.time() - start, 1),
        "ours": {m: {s: {k: r[k] for k in keys} for s, r in per.items()} for m, per in results.items()},
        "hold_still": {s: {k: r[k] for k in keys} for s, r in reference.items()},
        "training": {m: training_time(out, m) for m in METHODS},
        "paper": {m: {s: {"mean_reward": v[0], "success_rate": v[1] / 100} for s, v in zip(SETTINGS, vals)}
                  for m, vals in PAPER.items()},
    }
    from lerobot_egobridge.analysis import report

    alignment = report.analyze(ckpts["EgoBridge"], data / "robot", data / "human", out / "alignment",
                               compare=ckpts["Cotrain"], samples=scale.analyze_samples, names=("EgoBridge", "Cotrain"))
    summary["alignment"] = alignment["metrics"]
    write_json(out / "results.json", summary)
    (out / "results.md").write_text(markdown(summary["ours"], args.scale, scale, summary["hold_still"]) + "\n"
                                    + report.markdown(alignment, "alignment"))  # fmt: skip
    plot(summary["ours"], out / "results.png", args.scale, summary["hold_still"])
    print((out / "results.md").read_text())
    print(f"wrote {out / 'results.md'}, {out / 'results.json'}, {out / 'results.png'} in {summary['wall_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
