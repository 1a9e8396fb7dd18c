"""Where a Push-T co-training step's time goes, at the cpu and paper presets side by side.

Per part, each timed alone, median of ``--repeats`` after a warm-up, B robot + B human samples:
data (the co-training dataset's items, decoded from video, and again from the frame cache),
encoder (f_phi forward + backward, both embodiments), head (the UNet's denoising losses on fixed
latents, forward + backward), alignment (joint OT with DTW pairing on fixed latents, forward +
backward), optimizer (AdamW step), and the whole model step (forward + backward).
Prints a Markdown table.

    OMP_NUM_THREADS=1 python benchmarks/bench_train_step.py --data outputs/pusht_study/cpu/data --threads 1
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, human_key
from lerobot_egobridge.policy.modeling_egobridge import EgoBridgePolicy
from lerobot_egobridge.presets import preset_path

IMAGE = (3, 96, 96)


def build(preset: str) -> tuple[EgoBridgePolicy, int]:
    raw = json.loads(preset_path(preset).read_text())
    fields = {k: v for k, v in raw["policy"].items() if k not in ("type", "normalization_mapping")}
    cfg = EgoBridgeConfig(**fields)
    cfg.input_features = {"observation.image": PolicyFeature(FeatureType.VISUAL, IMAGE),
                          "observation.state": PolicyFeature(FeatureType.STATE, (2,))}  # fmt: skip
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (2,))}
    cfg.human_features = {human_key("observation.image"): PolicyFeature(FeatureType.VISUAL, IMAGE),
                          human_key("observation.state"): PolicyFeature(FeatureType.STATE, (2,)),
                          human_key("action"): PolicyFeature(FeatureType.ACTION, (2,))}  # fmt: skip
    return EgoBridgePolicy(cfg), raw["batch_size"]


def batch(policy: EgoBridgePolicy, b: int) -> dict[str, torch.Tensor]:
    k = policy.config.chunk_size
    out = {}
    for prefix in ("", "observation.human."):
        image = "observation.image" if not prefix else human_key("observation.image")
        state = "observation.state" if not prefix else human_key("observation.state")
        action = "action" if not prefix else human_key("action")
        out |= {image: torch.rand(b, *IMAGE), state: torch.rand(b, 2) * 2 - 1,
                action: torch.rand(b, k, 2) * 2 - 1, f"{action}_is_pad": torch.zeros(b, k, dtype=torch.bool)}  # fmt: skip
    return out


def timed(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def model_parts(preset: str, repeats: int) -> dict[str, float]:
    policy, b = build(preset)
    policy.train()
    model, data = policy.model, batch(policy, b)
    opt = torch.optim.AdamW(policy.parameters(), lr=1e-4)

    def encoder():
        opt.zero_grad()
        (model.encode_robot(data).sum() + model.encode_human(data).sum()).backward()

    with torch.no_grad():
        z_r, z_h = model.encode_robot(data), model.encode_human(data)

    def head():
        zr, zh = z_r.clone().requires_grad_(), z_h.clone().requires_grad_()
        (model.robot_bc(zr, data) + model.human_bc(zh, data)).backward()

    dims = policy.human_dims

    def alignment():
        zr, zh = z_r.clone().requires_grad_(), z_h.clone().requires_grad_()
        policy.alignment(zh, zr, data[human_key("action")], data["action"][..., dims]).loss.backward()

    def full():
        opt.zero_grad()
        policy.forward(data)[0].backward()

    return {"batch": b, "encoder": timed(encoder, repeats), "head": timed(head, repeats),
            "alignment": timed(alignment, repeats), "optimizer": timed(opt.step, repeats),
            "model_step": timed(full, repeats)}  # fmt: skip


def data_parts(root: Path, chunk_size: int, b: int, repeats: int) -> dict[str, float]:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_egobridge.cotrain.dataset import CoTrainingDataset, load_human_dataset
    from lerobot_egobridge.cotrain.frame_cache import CachedItems

    meta_fps = json.loads((root / "robot/meta/info.json").read_text())["fps"]
    robot = LeRobotDataset("local/pusht_robot", root=root / "robot",
                           delta_timestamps={"action": [i / meta_fps for i in range(chunk_size)]})  # fmt: skip
    human = load_human_dataset("local/pusht_human", str(root / "human"), episodes=None, chunk_size=chunk_size,
                               video_backend=None, tolerance_s=1e-4)  # fmt: skip
    plain = CoTrainingDataset(robot, human, ego_camera="observation.image", chunk_size=chunk_size)
    cached = CoTrainingDataset(CachedItems(robot, robot.meta.camera_keys), CachedItems(human, human.meta.camera_keys),
                               ego_camera="observation.image", chunk_size=chunk_size)  # fmt: skip
    pairs = [(i % len(robot), (7 * i) % len(human)) for i in range(b)]
    for pair in pairs:
        cached[pair]  # the first read fills the cache
    return {"data (decode)": timed(lambda: [plain[p] for p in pairs], repeats),
            "data (cached)": timed(lambda: [cached[p] for p in pairs], repeats)}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", default="egobridge_pusht_cpu,egobridge_pusht_paper")
    parser.add_argument("--data", type=Path, default=None, help="a collect-pusht-mixture folder (robot/, human/)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rows = {}
    for preset in args.presets.split(","):
        rows[preset] = model_parts(preset, args.repeats)
        if args.data is not None:
            policy, b = build(preset)
            rows[preset] |= data_parts(args.data, policy.config.chunk_size, b, args.repeats)
    parts = ["data (decode)", "data (cached)", "encoder", "head", "alignment", "optimizer", "model_step"]
    parts = [p for p in parts if all(p in r for r in rows.values())]
    print(f"| preset (B robot + B human) | {' | '.join(parts)} |")
    print("|---|" + "---|" * len(parts))
    for preset, r in rows.items():
        print(f"| {preset} (B={r['batch']}) | " + " | ".join(f"{1000 * r[p]:.0f} ms" for p in parts) + " |")
    print(f"\n{args.threads} thread(s), median of {args.repeats} steps, each part timed alone (forward + backward; "
          "head and alignment on fixed latents); model_step = the whole forward + backward, the optimizer step apart.")


if __name__ == "__main__":
    main()
