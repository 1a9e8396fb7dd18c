"""Where a co-training step's time goes, per rig, at its cpu and paper presets side by side.

Per part, each timed alone, median of ``--repeats`` after a warm-up, B robot + B human samples:
data (the co-training dataset's items, decoded from video, and again from the frame cache; Push-T
only), encoder (f_phi forward + backward, both embodiments), head (the action head's losses on fixed
latents, forward + backward), alignment (joint OT with DTW pairing on fixed latents, forward +
backward), optimizer (AdamW step), the whole model step (forward + backward), and the same for a
Target Only batch (B robot samples, no human). Inputs are random tensors of each rig's shapes.
Prints a Markdown table.

    OMP_NUM_THREADS=1 python benchmarks/bench_train_step.py --data outputs/pusht_study/cpu/data --threads 1
    OMP_NUM_THREADS=1 python benchmarks/bench_train_step.py --rig viperx --threads 1
    OMP_NUM_THREADS=1 python benchmarks/bench_train_step.py --rig viperx --presets egobridge_viperx_cpu \\
        --variant chunk_size=50 --variant n_action_steps=25

``--variant FIELD=JSON`` (repeatable) times each preset a second time with those policy fields changed, in the
same run, so the two rows share the machine's state.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature

from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, human_key
from lerobot_egobridge.policy.modeling_egobridge import EgoBridgePolicy
from lerobot_egobridge.presets import preset_path


@dataclass(frozen=True)
class Rig:
    """Input and output shapes of one rig's datasets (robot; the human sees only the ego camera)."""

    presets: str
    image: tuple[int, int, int]
    robot_cameras: tuple[str, ...]
    ego_camera: str
    robot_state: int
    robot_action: int
    human_state: int
    human_action: int


RIGS = {
    "pusht": Rig("egobridge_pusht_cpu,egobridge_pusht_paper", (3, 96, 96), ("observation.image",),
                 "observation.image", 2, 2, 2, 2),
    "viperx": Rig("egobridge_viperx_cpu,egobridge_real", (3, 48, 64),
                  ("observation.images.ego", "observation.images.wrist_left", "observation.images.wrist_right"),
                  "observation.images.ego", 14, 14, 6, 6),
}  # fmt: skip


def config(preset: str, rig: Rig, changes: dict | None = None) -> tuple[EgoBridgeConfig, int]:
    """The preset's policy config with ``changes`` and the rig's features, and its batch size; the config
    checks the fields together (a ValueError), so a bad ``--variant`` stops before any timing."""
    raw = json.loads(preset_path(preset).read_text())
    policy_fields = {k: v for k, v in raw["policy"].items() if k not in ("type", "normalization_mapping")}
    policy_fields |= changes or {}
    cfg = EgoBridgeConfig(**policy_fields)
    cfg.input_features = {cam: PolicyFeature(FeatureType.VISUAL, rig.image) for cam in rig.robot_cameras}
    cfg.input_features["observation.state"] = PolicyFeature(FeatureType.STATE, (rig.robot_state,))
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (rig.robot_action,))}
    cfg.human_features = {human_key(rig.ego_camera): PolicyFeature(FeatureType.VISUAL, rig.image),
                          human_key("observation.state"): PolicyFeature(FeatureType.STATE, (rig.human_state,)),
                          human_key("action"): PolicyFeature(FeatureType.ACTION, (rig.human_action,))}  # fmt: skip
    return cfg, raw["batch_size"]


def build(preset: str, rig: Rig, changes: dict | None = None) -> tuple[EgoBridgePolicy, int]:
    cfg, b = config(preset, rig, changes)
    return EgoBridgePolicy(cfg), b


def batch(policy: EgoBridgePolicy, rig: Rig, b: int) -> dict[str, torch.Tensor]:
    k = policy.config.chunk_size
    out = {cam: torch.rand(b, *rig.image) for cam in rig.robot_cameras}
    out[human_key(rig.ego_camera)] = torch.rand(b, *rig.image)
    for prefix, state, action in (("", rig.robot_state, rig.robot_action),
                                  ("observation.human.", rig.human_state, rig.human_action)):  # fmt: skip
        state_key = human_key("observation.state") if prefix else "observation.state"
        action_key = human_key("action") if prefix else "action"
        out |= {state_key: torch.rand(b, state) * 2 - 1, action_key: torch.rand(b, k, action) * 2 - 1,
                f"{action_key}_is_pad": torch.zeros(b, k, dtype=torch.bool)}  # fmt: skip
    return out


def timed(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def model_parts(preset: str, rig: Rig, repeats: int, changes: dict | None = None) -> dict[str, float]:
    policy, b = build(preset, rig, changes)
    policy.train()
    model, data = policy.model, batch(policy, rig, b)
    robot_only = {k: v for k, v in data.items() if not k.startswith("observation.human.")}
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

    def full(inputs: dict[str, torch.Tensor] = data) -> None:
        opt.zero_grad()
        policy.forward(inputs)[0].backward()

    return {"batch": b, "chunk_size": policy.config.chunk_size, "encoder": timed(encoder, repeats),
            "head": timed(head, repeats), "alignment": timed(alignment, repeats), "optimizer": timed(opt.step, repeats),
            "model_step": timed(full, repeats),
            "model_step (Target Only)": timed(lambda: full(robot_only), repeats)}  # fmt: skip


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
    parser.add_argument("--rig", choices=sorted(RIGS), default="pusht")
    parser.add_argument("--presets", default=None, help="comma-separated presets (default: the rig's cpu and paper)")
    parser.add_argument("--data", type=Path, default=None, help="Push-T: a collect-pusht-mixture folder (robot/, human/)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--variant", action="append", default=[],
                        help="FIELD=JSON, a policy field to change in a second row per preset (repeatable)")
    args = parser.parse_args()
    if args.data is not None and args.rig != "pusht":
        parser.error("--data: the data parts are measured on Push-T datasets only")
    if args.data is not None and args.variant:
        parser.error("--variant times the model parts only; leave out --data")
    from policy_fields import parse_policy_fields  # benchmarks/ is on sys.path when a script of it runs

    rig = RIGS[args.rig]
    presets = (args.presets or rig.presets).split(",")
    try:
        changes = parse_policy_fields(args.variant, "--variant")
    except ValueError as err:
        parser.error(str(err))
    for preset in presets:
        try:
            config(preset, rig, changes)
        except ValueError as err:
            parser.error(f"--variant on {preset}: {err}")
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rows = {}
    for preset in presets:
        rows[preset] = model_parts(preset, rig, args.repeats)
        if args.data is not None:
            rows[preset] |= data_parts(args.data, rows[preset]["chunk_size"], rows[preset]["batch"], args.repeats)
        if changes:
            rows[f"{preset} + {', '.join(args.variant)}"] = model_parts(preset, rig, args.repeats, changes)
    parts = ["data (decode)", "data (cached)", "encoder", "head", "alignment", "optimizer", "model_step",
             "model_step (Target Only)"]
    parts = [p for p in parts if all(p in r for r in rows.values())]
    print(f"| preset (B robot + B human) | {' | '.join(parts)} |")
    print("|---|" + "---|" * len(parts))
    for preset, r in rows.items():
        print(f"| {preset} (B={r['batch']}) | " + " | ".join(f"{1000 * r[p]:.0f} ms" for p in parts) + " |")
    print(f"\n{args.threads} thread(s), median of {args.repeats} steps, each part timed alone (forward + backward; "
          "head and alignment on fixed latents); model_step = the whole forward + backward, the optimizer step apart; "
          "Target Only = the same on the robot samples alone.")


if __name__ == "__main__":
    main()
