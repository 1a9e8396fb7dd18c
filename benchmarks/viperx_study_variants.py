"""One ViperX quadrant study method trained again on the finished study's own demos, with another OT
weight ``alpha`` or another training seed, and tabled beside the study's rows.

The study trains each method once (seed 1000; EgoBridge and MSE pairing at the preset's alpha, 0.7, the
paper's real-robot value on GeomLoss's scale; Co-train is alpha = 0). A variant reruns one method with the
study's own command (``run_study.train``: its scale, demos and preset, plus ``--policy.alpha`` and/or
``--seed``), evaluates the checkpoint in both settings as the study does (``run_study.evaluate``,
``action_error``: the same episodes and protocol seeds), and writes ``variants.md``, ``variants.json`` and
``variants.png`` under ``<study>/<scale>/variants/`` over every finished variant. A rerun skips what exists.
One variant per invocation, so two can run side by side on two cores:

    MUJOCO_GL=osmesa python benchmarks/viperx_study_variants.py --study outputs/viperx_study \
        --method EgoBridge --alpha 0.2
    MUJOCO_GL=osmesa python benchmarks/viperx_study_variants.py --study outputs/viperx_study \
        --method "Target Only" --seed 1001
    python benchmarks/viperx_study_variants.py --study outputs/viperx_study   # the table and plot only
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def load_study():
    """examples/viperx_quadrants/run_study.py as a module (examples are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location("run_study", REPO / "examples" / "viperx_quadrants" / "run_study.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["run_study"] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def finished_study(study, study_dir: Path, scale_name: str) -> dict:
    """The study folder's pinned settings, checked against this checkout's scale."""
    settings = study_dir / "settings.json"
    pinned = json.loads(settings.read_text()) if settings.is_file() else {}
    scale = study.SCALES[scale_name]
    if any(pinned.get(k) != v for k, v in asdict(scale).items()) or not (study_dir / "results.json").is_file():
        sys.exit(f"{study_dir}: not a finished study at scale {scale_name!r} of this checkout (settings.json)")
    return pinned


def variant_name(study, method: str, alpha: float | None, seed: int | None) -> str:
    return study.slug(method) + (f"_alpha{alpha:g}" if alpha is not None else "") + (
        f"_seed{seed}" if seed is not None else "")


def row(cells: dict, errors: dict, final_log: dict, settings: dict) -> dict:
    """Per setting SR, interval, n and offline xyz error; the last logged training losses."""
    out = {"final_log": final_log}
    for setting in settings:
        cell = cells[setting]
        out[setting] = {"success_rate": cell["success_rate"], "success_rate_ci": cell["success_rate_ci"],
                        "n_episodes": cell["n_episodes"], "xyz_error_cm": errors[setting]["xyz_error_cm"]}  # fmt: skip
    return out


def run_variant(study, study_dir: Path, scale_name: str, method: str, alpha: float | None, seed: int | None) -> None:
    """Train ``method`` with the study's command plus the changed alpha / seed; evaluate it as the study does."""
    from lerobot_egobridge.datasets.atomic import write_json

    if alpha is None and seed is None:
        sys.exit("a variant changes --alpha, --seed or both")
    if alpha is not None and study.METHODS[method][0] == "none":
        sys.exit(f"{method} has no alignment term: --alpha would change nothing")
    pinned, scale = finished_study(study, study_dir, scale_name), study.SCALES[scale_name]
    out = study_dir / "variants" / variant_name(study, method, alpha, seed)
    data = {name: study_dir / "data" / name for name in ("robot", "human", *map(study.probe_name, study.SETTINGS))}
    extra = (f"--policy.alpha={alpha}",) if alpha is not None else ()
    ckpt = study.train(out, data, scale, method, pinned["seed"] if seed is None else seed, extra=extra)
    cells = {s: study.evaluate(out, ckpt, scale, method, s) for s in study.SETTINGS}
    errors = {s: study.action_error(out, ckpt, data, method, s) for s in study.SETTINGS}
    training = study.training(out, method)
    write_json(out / "result.json", {"method": method, "alpha": alpha, "seed": seed, "training": training,
                                      "row": row(cells, errors, training["final_log"], study.SETTINGS)})  # fmt: skip


def collect_rows(study, study_dir: Path, scale_name: str) -> list[dict]:
    """The study's own rows (seed and alpha as it trained them), then every finished variant."""
    pinned = finished_study(study, study_dir, scale_name)
    preset_alpha = float(json.loads(study.preset_file(study.SCALES[scale_name]).read_text())["policy"]["alpha"])
    results = json.loads((study_dir / "results.json").read_text())

    def alpha_of(method: str, folder: Path) -> float | None:  # Target Only: no human term to weigh
        """The OT weight a run in ``folder`` trained with: its checkpoint's config, else this checkout's preset."""
        alignment, _, with_human = study.METHODS[method]
        if not with_human:
            return None
        config = study.checkpoint(folder, method) / "config.json"
        alpha = json.loads(config.read_text())["alpha"] if config.is_file() else preset_alpha
        return 0.0 if alignment == "none" else float(alpha)

    rows = []
    for method in study.METHODS:
        if method in results["ours"]:
            rows.append({"method": method, "alpha": alpha_of(method, study_dir),
                         "seed": pinned["seed"], "source": "study",
                         **row(results["ours"][method], results["action_error"][method],
                               results["training"][method]["final_log"], study.SETTINGS)})  # fmt: skip
    for path in sorted((study_dir / "variants").glob("*/result.json")):
        found = json.loads(path.read_text())
        rows.append({"method": found["method"], "alpha": alpha_of(found["method"], path.parent),
                     "seed": pinned["seed"] if found["seed"] is None else found["seed"],
                     "source": "variant", **found["row"]})  # fmt: skip
    return rows


def markdown(study, rows: list[dict]) -> str:
    settings = study.SETTINGS
    lines = ["| Method | alpha | seed | source | " + " | ".join(f"{s} SR [95% CI] (n)" for s in settings) + " | "
             + " | ".join(f"{s} xyz err (cm)" for s in settings) + " | robot BC | latent W2 (scale-free) |",
             "|---|---|---|---|" + "---|" * (2 * len(settings) + 2)]  # fmt: skip
    for r in rows:
        cells = [study.sr_cell(r[s]) for s in settings] + [f"{r[s]['xyz_error_cm']:.2f}" for s in settings]
        bc = r["final_log"].get("robot_bc", float("nan"))
        alpha = "-" if r["alpha"] is None else f"{r['alpha']:g}"
        lines.append(f"| {r['method']} | {alpha} | {r['seed']} | {r['source']} | " + " | ".join(cells)
                     + f" | {bc:.3g} | {study.w2_cell(r['final_log'])} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], settings: dict, path: Path) -> None:
    """Each run's success rate per setting with its Wilson interval, one line per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(8, 0.45 * len(rows) + 1.5))
    y = np.arange(len(rows))[::-1]
    for k, setting in enumerate(settings):
        sr = np.array([r[setting]["success_rate"] for r in rows])
        ci = np.array([r[setting]["success_rate_ci"] for r in rows]).T
        ax.errorbar(sr, y + 0.15 * (k - 0.5), xerr=np.abs(ci - sr), fmt="o", capsize=3, label=setting)
    labels = [f"{r['method']} ({'' if r['alpha'] is None else f'alpha {r['alpha']:g}, '}seed {r['seed']}, "
              f"{r['source']})" for r in rows]  # fmt: skip
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_xlabel("success rate (95% Wilson)")
    ax.set_xlim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title("ViperX quadrants: the study's runs and variants, one training each", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_report(study, study_dir: Path, scale_name: str) -> str:
    """variants.json / .md / .png over the study's rows and every finished variant; returns the table."""
    from lerobot_egobridge.datasets.atomic import write_json

    rows = collect_rows(study, study_dir, scale_name)
    folder = study_dir / "variants"
    folder.mkdir(exist_ok=True)
    write_json(folder / "variants.json", rows)
    (folder / "variants.md").write_text(markdown(study, rows))
    plot(rows, study.SETTINGS, folder / "variants.png")
    return (folder / "variants.md").read_text()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, required=True, help="run_study.py's --out (a finished study)")
    parser.add_argument("--scale", default="cpu")
    parser.add_argument("--method", default=None, help="a study method to train again (none: only the table)")
    parser.add_argument("--alpha", type=float, default=None, help="its OT weight (EgoBridge, MSE pairing)")
    parser.add_argument("--seed", type=int, default=None, help="its training seed (default: the study's)")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "osmesa")  # before the evaluation imports mujoco
    os.environ.update(HF_HUB_OFFLINE="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    import torch

    torch.set_num_threads(1)
    study, study_dir = load_study(), (args.study / args.scale).resolve()
    if args.method is not None:
        if args.method not in study.METHODS:
            sys.exit(f"--method must be one of {sorted(study.METHODS)}, got {args.method!r}")
        run_variant(study, study_dir, args.scale, args.method, args.alpha, args.seed)
    print(write_report(study, study_dir, args.scale))
    return 0


if __name__ == "__main__":
    sys.exit(main())
