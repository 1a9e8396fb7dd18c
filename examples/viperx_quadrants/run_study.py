"""The paper's behaviour-generalisation study (drawer task) on the simulated bimanual ViperX rig.

    python examples/viperx_quadrants/run_study.py --scale smoke|cpu --out outputs/viperx_study

1. ``lerobot-egobridge collect-viperx --task quadrants``: robot demos of quadrants 0, 1, 2 only;
   human demos (floating hands, ego camera only) of all four quadrants, from the scripted experts.
   The human demos move at their own pace (1.3-2x faster, with pauses and wandering hover points,
   ``viperx.experts.HumanStyle``) from seeds disjoint from the robot's, so DTW has a timing gap to bridge.
2. ``lerobot-train`` four times with one config (the scale's preset, ``configs/policy/<preset>.json``):
   EgoBridge (``--policy.alignment=joint_ot`` + human data), Co-train (``none`` + human data),
   Target-only (``none``, no ``--policy.human_repo_id``) and the paper's MSE-pairing ablation
   (EgoBridge with ``--policy.pairing=mse``).
3. In-process evaluation of each checkpoint on ``--env.type=egobridge_viperx`` (robot embodiment)
   with lerobot-eval's own ``rollout``: success rate (``info["is_success"]`` at any step) over
   protocol seeds in the held-out quadrant 3, and in the seen quadrants 0-2 for contrast, with 95%
   Wilson intervals.
4. ``results.json``, ``results.md`` (table, the paper's real-robot drawer numbers beside ours,
   the scale used) and ``results.png`` (bar plot).

Every step is skipped when its output already exists, so an interrupted study resumes; ``--jobs 2``
runs two one-thread workers that share the cells (``cotrain.study_folder``).

Scales: ``smoke`` is a pipeline check of a few minutes on a 2-core CPU (1 demo per dataset, 2
training steps, 1 short evaluation episode), not a result. ``cpu`` evaluates 50 episodes per cell
(enough to tell 33% from 0%) and trains ``egobridge_viperx_cpu`` (small conv trunk, frame cache, the
paper's chunk of 100 steps, 75 of them executed before replanning) on 180 robot + 80 human demos for
5000 steps. Its run of record (2-core CPU, 2026-12-20, ``--jobs 2``, 84.6 min; n = 50 per cell, 95% Wilson):
0 / 50 [0, 7] for every method in the held-out quadrant; in the seen quadrants Target Only 74% [60, 84],
Co-train 48% [35, 61], EgoBridge 20% [11, 33], MSE pairing 6% [2, 16] (docs/benchmarks.md, "ViperX quadrant
study").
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
from lerobot_egobridge.cotrain.runs import parse_step_logs
from lerobot_egobridge.datasets.atomic import write_json
from lerobot_egobridge.errors import EgoBridgeError
from lerobot_egobridge.evaluation import DEMO_SEED as DEFAULT_SEED
from lerobot_egobridge.viperx.collect import HUMAN_SEED_OFFSET  # human demos: scenes of their own

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
ROBOT_QUADRANTS = (0, 1, 2)
HUMAN_QUADRANTS = (0, 1, 2, 3)
HELD_OUT = 3


@dataclass(frozen=True)
class Scale:
    preset: str  # configs/policy/<preset>.json
    robot_episodes: int  # spread evenly over quadrants 0, 1, 2
    human_episodes: int  # spread evenly over quadrants 0..3
    height: int  # render size of every camera (native 480x640)
    width: int
    steps: int
    batch_size: int
    n_seeds_heldout: int  # evaluation episodes in quadrant 3
    n_seeds_seen: int  # evaluation episodes in quadrants 0-2
    episode_length: int  # evaluation episode length (the expert needs about 200 steps)
    probe_episodes: int  # held-out robot expert demos per setting for the offline action error


SCALES = {
    "smoke": Scale("egobridge_tiny", 1, 1, 48, 64, steps=2, batch_size=2, n_seeds_heldout=1, n_seeds_seen=1,
                   episode_length=8, probe_episodes=1),
    # sized by measurement (docs/benchmarks.md, "ViperX learning curve" and "ViperX quadrant study"): the paper's
    # chunk of 100 steps; 5000 steps, inside the 2-hour budget (84.6 min end to end with --jobs 2, 2026-12-20);
    # 180 robot demos (Target Only, three seeds: pooled 79% seen against 61% with 60)
    "cpu": Scale("egobridge_viperx_cpu", 180, 80, 48, 64, steps=5000, batch_size=32, n_seeds_heldout=50,
                 n_seeds_seen=50, episode_length=250, probe_episodes=3),
}
METHODS = {  # name -> (alignment, pairing, uses human data)
    "EgoBridge": ("joint_ot", "dtw", True),
    "Co-train": ("none", "dtw", True),
    "Target Only": ("none", "dtw", False),
    "MSE pairing": ("joint_ot", "mse", True),
}
SETTINGS = {  # column -> eval quadrants
    "Held-out quadrant 3": (HELD_OUT,),
    "Seen quadrants 0-2": ROBOT_QUADRANTS,
}
PROBE_SEED_OFFSET = 50_000  # probe demos use seeds disjoint from the training demos
LOGGED = ("loss", "robot_bc", "human_bc", "align_loss", "latent_w2", "latent_w2_scale_free")  # lerobot-train log keys
PAPER = {  # real-robot drawer task: (all drawers SR, Beh. Gen. SR) in %, tables "overall-performance" and ablations
    "EgoBridge": (47.0, 33.0),
    "Co-train": (22.0, 0.0),
    "Target Only": (9.0, 0.0),  # "Robot-only BC"
    "MSE pairing": (14.0, 17.0),
}


def slug(name: str) -> str:
    return name.lower().replace(" ", "_").replace("-", "")


def probe_name(setting: str) -> str:
    return "probe_q" + "".join(map(str, SETTINGS[setting]))


def collect(out: Path, scale: Scale, workers: int, seed: int) -> dict[str, Path]:
    """Robot (quadrants 0-2) and human (0-3) demos; with workers > 1 both collections run at once and the robot
    demos roll out in ``workers`` processes."""
    data = out / "data"
    data.mkdir(parents=True, exist_ok=True)
    jobs = {  # dataset -> (embodiment, episodes, quadrants, first seed)
        "robot": ("robot", scale.robot_episodes, ROBOT_QUADRANTS, seed),
        "human": ("human", scale.human_episodes, HUMAN_QUADRANTS, seed + HUMAN_SEED_OFFSET),
    }
    for setting, quadrants in SETTINGS.items():  # robot demos never trained on, for the offline action error
        jobs[probe_name(setting)] = ("robot", scale.probe_episodes, quadrants, seed + PROBE_SEED_OFFSET)
    pending = []
    for name, (embodiment, episodes, quadrants, first_seed) in jobs.items():
        if (data / name).is_dir():
            continue
        cmd = [
            str(BIN / "lerobot-egobridge"), "collect-viperx", "--task", "quadrants", "--embodiment", embodiment,
            "--quadrants", ",".join(map(str, quadrants)), "--episodes", str(episodes),
            "--out", str(data / name), "--repo-id", f"local/viperx_{name}",
            "--height", str(scale.height), "--width", str(scale.width), "--seed", str(first_seed),
        ]
        if name == "robot":  # the long one (6.2 s a demo in one process, 0.9 s a human demo)
            cmd += ["--workers", str(max(1, workers))]
        pending.append((cmd, out / f"collect_{name}.log"))
    while pending:  # at most `workers` collections at once
        batch, pending = pending[: max(1, workers)], pending[max(1, workers) :]
        procs = []
        for cmd, log in batch:
            print("$", " ".join(cmd), flush=True)
            procs.append((subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT), log))
        for proc, log in procs:
            if proc.wait() != 0:
                sys.exit(f"study step failed (exit {proc.returncode}); see {log}")
    return {e: data / e for e in jobs}


def preset_file(scale: Scale) -> Path:
    return REPO / "configs" / "policy" / f"{scale.preset}.json"


def checkpoint(out: Path, method: str) -> Path:
    return out / "train" / slug(method) / "checkpoints" / "last" / "pretrained_model"


def train(out: Path, data: dict[str, Path], scale: Scale, method: str, seed: int, extra: tuple[str, ...] = ()) -> Path:
    """One method's ``lerobot-train`` run at the scale's preset (``extra``: more of its arguments, for ablations
    such as benchmarks/viperx_study_variants.py); skipped when its checkpoint exists."""
    alignment, pairing, with_human = METHODS[method]
    run_dir = checkpoint(out, method).parents[2]
    cmd = [
        str(BIN / "lerobot-train"), f"--config_path={preset_file(scale)}",
        "--dataset.repo_id=local/viperx_robot", f"--dataset.root={data['robot']}",
        f"--policy.alignment={alignment}", f"--policy.pairing={pairing}", f"--steps={scale.steps}",
        f"--save_freq={scale.steps}",
        f"--log_freq={max(1, scale.steps // 30)}", f"--batch_size={scale.batch_size}", f"--seed={seed}",
        f"--output_dir={run_dir}", *extra,
    ]  # fmt: skip
    if with_human:
        cmd += ["--policy.human_repo_id=local/viperx_human", f"--policy.human_root={data['human']}"]
    stale = list((out / "eval").glob(f"{slug(method)}__*.json"))  # results of a checkpoint about to be replaced
    log, timing = out / f"train_{slug(method)}.log", out / "train" / f"{slug(method)}.time.json"
    return study_folder.train_once(cmd, run_dir, log, timing, stale, scale.steps)


def training(out: Path, method: str) -> dict:
    """Wall time, steps/s and the last logged training losses, as lerobot-train printed them."""
    timing = out / "train" / f"{slug(method)}.time.json"
    last = parse_step_logs((out / f"train_{slug(method)}.log").read_text())[-1]
    times = json.loads(timing.read_text()) if timing.is_file() else {}  # none: trained elsewhere
    return {"train_wall_s": times.get("train_wall_s"), "steps_per_s": times.get("steps_per_s"),
            "final_log": {k: float(last[k]) for k in LOGGED if k in last}}  # fmt: skip


def evaluate(out: Path, ckpt: Path, scale: Scale, method: str, setting: str) -> dict:
    """Success rate of one checkpoint in one quadrant set, in this process (lerobot-eval's rollout)."""
    from lerobot_egobridge.evaluation import evaluate_policy, protocol_seeds, wilson_interval
    from lerobot_egobridge.viperx.config import EgoBridgeViperXEnvConfig

    n = scale.n_seeds_heldout if setting.startswith("Held-out") else scale.n_seeds_seen
    quadrants = SETTINGS[setting]
    report = out / "eval" / f"{slug(method)}__q{''.join(map(str, quadrants))}.json"
    if not report.is_file():
        print(f"evaluating {method} in quadrants {quadrants} ({n} seeds, {scale.episode_length} steps)", flush=True)
        env_cfg = EgoBridgeViperXEnvConfig(quadrants=list(quadrants), observation_height=scale.height,
                                     observation_width=scale.width, episode_length=scale.episode_length)
        start = time.time()
        result = evaluate_policy(str(ckpt), env_cfg, protocol_seeds(n), batch_size=min(10, n))
        cell = {
            "n_episodes": len(result.seeds),
            "success_rate": result.success_95,  # share of episodes with info["is_success"] at some step
            "success_rate_ci": wilson_interval(int(sum(result.successes_95)), len(result.seeds)),
            "mean_steps": float(sum(result.steps) / len(result.steps)),
            "quadrants": list(quadrants),
            "eval_wall_s": round(time.time() - start, 1),
        }
        write_json(report, {"policy_path": str(ckpt), **cell, "episodes": asdict(result)})
    full = json.loads(report.read_text())
    return {k: full[k] for k in ("n_episodes", "success_rate", "success_rate_ci", "mean_steps", "quadrants",
                                 "eval_wall_s")}  # fmt: skip


def action_error(out: Path, ckpt: Path, data: dict[str, Path], method: str, setting: str) -> dict:
    """Offline: the policy's first predicted action on robot expert demos it never saw, against the expert's
    action; mean end-effector xyz distance per arm (cm). Informative where success rates are all zero."""
    report = out / "eval" / f"{slug(method)}__{probe_name(setting)}_action_error.json"
    if not report.is_file():
        import torch
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        from lerobot_egobridge.evaluation import load_checkpoint

        name = probe_name(setting)
        dataset = LeRobotDataset(f"local/viperx_{name}", root=data[name])
        policy, _, pre, post = load_checkpoint(str(ckpt), ds_meta=dataset.meta)
        names = dataset.meta.features["action"]["names"]  # left_x .. left_gripper, right_x .. right_gripper
        dims = [i for i, n in enumerate(names) if n.rsplit("_", 1)[-1] in ("x", "y", "z")]
        errors = []
        indices = list(range(0, len(dataset), 2))
        for start in range(0, len(indices), 32):
            items = [dataset[i] for i in indices[start : start + 32]]
            obs = {k: torch.stack([it[k] for it in items]) for k in items[0] if k.startswith("observation.")}
            obs["task"] = [it["task"] for it in items]
            with torch.no_grad():
                predicted = post(policy.predict_action_chunk(pre(obs))[:, 0])
            expert = torch.stack([it["action"] for it in items])
            diff = (predicted[:, dims] - expert[:, dims]).reshape(len(items), 2, 3)
            errors.append(diff.norm(dim=-1).mean(dim=-1))
        errors = torch.cat(errors)
        write_json(report, {"policy_path": str(ckpt), "dataset": str(data[name]), "n_frames": len(errors),
                            "n_episodes": dataset.num_episodes, "xyz_error_cm": 100 * float(errors.mean())})
    full = json.loads(report.read_text())
    return {k: full[k] for k in ("n_frames", "n_episodes", "xyz_error_cm")}


def sr_cell(cell: dict) -> str:
    """A success rate as every ViperX table writes it: ``36.0% [24, 50] (50)``, its 95% Wilson interval and n."""
    lo, hi = cell["success_rate_ci"]
    return f"{100 * cell['success_rate']:.1f}% [{100 * lo:.0f}, {100 * hi:.0f}] ({cell['n_episodes']})"


def w2_cell(final_log: dict) -> str:
    """Raw latent W2 with the scale-free figure in brackets; ``-`` for a run that logs no alignment figures."""
    if "latent_w2_scale_free" not in final_log:
        return "-"
    return f"{final_log['latent_w2']:.3g} ({final_log['latent_w2_scale_free']:.3g})"


def markdown(summary: dict, scale_name: str, scale: Scale) -> str:
    lines = [
        f"# ViperX quadrant (behaviour generalisation) study, scale `{scale_name}`",
        "",
        f"Ours: {scale.robot_episodes} robot demos (quadrants 0-2) + {scale.human_episodes} human demos "
        f"(quadrants 0-3) at {scale.height}x{scale.width}, preset `{scale.preset}`, {scale.steps} training steps "
        f"at batch {scale.batch_size}, episodes of {scale.episode_length} steps, success = `info[\"is_success\"]` "
        f"at any step; xyz err = offline mean per-arm end-effector distance (cm) between the first predicted "
        f"action and the expert's on {scale.probe_episodes} unseen robot demos per setting, every 2nd frame. "
        f"SR [lo, hi] = 95% Wilson interval, n = episodes. Wall time of this invocation {summary['wall_s']} s "
        "(steps found done are skipped). Paper: real-robot drawer task, SR over all drawers and 'Beh. Gen.' SR "
        "(robot-unseen quadrant; 144 robot demos, 1 h human data, 100k steps) - a reference, not a like-for-like "
        "number.",
        "",
        "| Method | " + " | ".join(f"{s} SR [95% CI] (n)" for s in SETTINGS) + " | "
        + " | ".join(f"{s} xyz err (cm)" for s in SETTINGS)
        + " | Paper Drawer SR | Paper Beh. Gen. SR | latent W2 (scale-free) | Train wall (s) | steps/s |",
        "|---|" + "---|" * (2 * len(SETTINGS) + 5),
    ]
    for method in METHODS:
        cells = [sr_cell(summary["ours"][method][setting]) for setting in SETTINGS]
        cells += [f"{summary['action_error'][method][setting]['xyz_error_cm']:.2f}" for setting in SETTINGS]
        w2 = w2_cell(summary["training"][method]["final_log"])
        drawer, generalisation = PAPER[method]
        lines.append(f"| {method} | " + " | ".join(cells) + f" | {drawer:.0f}% | {generalisation:.0f}% | {w2} | "
                     f"{summary['training'][method]['train_wall_s']} | {summary['training'][method]['steps_per_s']} |")
    return "\n".join(lines) + "\n"


def plot(summary: dict, path: Path, scale_name: str) -> None:
    """Success rate per setting, and beside it the offline xyz error (what separates methods at CPU scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(SETTINGS))
    width = 0.8 / len(METHODS)
    panels = (
        (axes[0], "success rate (95% Wilson)", lambda m, s: summary["ours"][m][s]["success_rate"], "{:.0%}",
         lambda m, s: summary["ours"][m][s]["success_rate_ci"]),
        (axes[1], "first-action xyz error (cm)", lambda m, s: summary["action_error"][m][s]["xyz_error_cm"], "{:.1f}",
         None),
    )  # fmt: skip
    for ax, label, value, fmt, interval in panels:
        for i, method in enumerate(METHODS):
            values = np.array([value(method, s) for s in SETTINGS])
            err = None if interval is None else np.abs(np.array([interval(method, s) for s in SETTINGS]).T - values)
            bars = ax.bar(x + (i - len(METHODS) / 2 + 0.5) * width, values, width, label=method, yerr=err, capsize=2)
            ax.bar_label(bars, labels=[fmt.format(v) for v in values], fontsize=7)
            if interval is not None:  # the paper's behaviour-generalisation SR, over the held-out column
                ax.scatter([x[0] + (i - len(METHODS) / 2 + 0.5) * width], [PAPER[method][1] / 100], marker="_",
                           s=120, color="black", zorder=3, label="paper (Beh. Gen.)" if i == 0 else None)
        ax.set_xticks(x, list(SETTINGS), fontsize=9)
        ax.set_ylabel(label)
    axes[0].set_ylim(0, 1)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"ViperX quadrants: robot demos q0-2, human q0-3 (scale {scale_name})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def work(out: Path, data: dict[str, Path], scale: Scale, seed: int) -> None:
    """One of ``--jobs`` workers: trainings in order of cost (the human-data ones before Target Only), each
    method's evaluations and offline action errors as soon as its checkpoint exists and before the next
    training starts (a training takes 18-41 min on a CPU, so a study stopped part-way leaves whole rows)."""
    cells = []
    for m in sorted(METHODS, key=lambda m: not METHODS[m][2]):
        cells += [("train", m, "")] + [(kind, m, s) for s in SETTINGS for kind in ("eval", "error")]

    def do(cell: tuple) -> None:
        kind, method, setting = cell
        if kind == "train":
            train(out, data, scale, method, seed)
        elif kind == "eval":
            evaluate(out, checkpoint(out, method), scale, method, setting)
        else:
            action_error(out, checkpoint(out, method), data, method, setting)

    study_folder.work_cells(out, cells, lambda cell: cell[0] == "train" or checkpoint(out, cell[1]).is_dir(), do)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=list(SCALES), default="smoke")
    parser.add_argument("--out", type=Path, default=Path("outputs/viperx_study"))
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="> 1: collect the robot and human demos at once, the robot's in this many processes")
    parser.add_argument("--jobs", type=int, default=1,
                        help="worker processes of one thread each that share the cells (2 on a 2-core machine)")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads per step (1 is fastest on a small shared CPU: more threads only contend)")
    parser.add_argument("--seed", type=int, default=1000, help="training seed")
    parser.add_argument("--data-seed", type=int, default=DEFAULT_SEED,
                        help="first demo seed (eval seeds are 101..9999)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)  # one of --jobs' processes
    args = parser.parse_args(argv)
    # every step (the lerobot subprocesses and the in-process evaluation) inherits these
    os.environ.setdefault("MUJOCO_GL", "osmesa")  # before mujoco is imported by the evaluation
    os.environ.update(HF_HUB_OFFLINE="1", OMP_NUM_THREADS=str(args.threads), MKL_NUM_THREADS=str(args.threads))
    try:
        return study(args)
    except EgoBridgeError as err:  # a locked or mismatched folder, a failed training: one line, exit 1
        sys.exit(str(err))


def study(args: argparse.Namespace) -> int:
    import torch

    from lerobot_egobridge.viperx.experts import HumanStyle  # imports mujoco, so after MUJOCO_GL

    torch.set_num_threads(args.threads)
    study_folder.exit_on_signals()
    scale = SCALES[args.scale]
    out = (args.out / args.scale).resolve()  # collection, training and evaluation agree on it
    out.mkdir(parents=True, exist_ok=True)
    study_folder.pin_settings(out, {**asdict(scale), "seed": args.seed, "data_seed": args.data_seed,
                                    "human_seed_offset": HUMAN_SEED_OFFSET, "human_style": asdict(HumanStyle()),
                                    "preset_sha256": hashlib.sha256(preset_file(scale).read_bytes()).hexdigest()[:16]})  # fmt: skip
    lock = None if args.worker else study_folder.lock_folder(out)  # workers run under their parent's lock
    start = time.time()
    data = collect(out, scale, args.workers, args.data_seed)
    if args.worker:
        work(out, data, scale, args.seed)
        return 0
    if args.jobs > 1:
        worker = [sys.executable, __file__, "--scale", args.scale, "--out", str(args.out), "--seed", str(args.seed),
                  "--data-seed", str(args.data_seed), "--worker"]  # fmt: skip
        study_folder.run_workers(worker, args.jobs, out, lock)
    results: dict[str, dict] = {}
    errors: dict[str, dict] = {}
    ckpts: dict[str, Path] = {}
    for method in METHODS:
        ckpt = ckpts[method] = train(out, data, scale, method, args.seed)
        results[method] = {setting: evaluate(out, ckpt, scale, method, setting) for setting in SETTINGS}
        errors[method] = {setting: action_error(out, ckpt, data, method, setting) for setting in SETTINGS}
    summary = {
        "scale": args.scale,
        "settings": asdict(scale),
        "robot_quadrants": list(ROBOT_QUADRANTS),
        "human_quadrants": list(HUMAN_QUADRANTS),
        "held_out_quadrant": HELD_OUT,
        "wall_s": round(time.time() - start, 1),  # this invocation (a resumed run counts only its own part)
        "ours": results,
        "action_error": errors,
        "training": {method: training(out, method) for method in METHODS},
        "paper": {m: {"drawer_sr": d / 100, "behaviour_generalisation_sr": g / 100} for m, (d, g) in PAPER.items()},
    }
    from lerobot_egobridge.analysis import report

    alignment = report.analyze(ckpts["EgoBridge"], data["robot"], data["human"], out / "alignment",
                               compare=ckpts["Co-train"], samples=256, names=("EgoBridge", "Co-train"))
    summary["alignment"] = alignment["metrics"]
    write_json(out / "results.json", summary)
    (out / "results.md").write_text(markdown(summary, args.scale, scale) + "\n" + report.markdown(alignment, "alignment"))
    plot(summary, out / "results.png", args.scale)
    print((out / "results.md").read_text())
    print(f"wrote {out / 'results.md'}, {out / 'results.json'}, {out / 'results.png'} in {summary['wall_s']} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
