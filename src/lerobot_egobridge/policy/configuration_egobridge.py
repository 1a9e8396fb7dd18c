"""Configuration of the EgoBridge policy (``--policy.type=egobridge``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.optim import AdamWConfig
from lerobot.optim.schedulers import DiffuserSchedulerConfig

from lerobot_egobridge.alignment import ALIGNMENTS, PAIRINGS

BACKBONES = ("transformer", "diffusion")
IMAGE_ENCODERS = ("resnet", "small_conv")
ACTION_LAYOUTS = ("auto", "arms", "plain")
# The "# Diffusion backbone." fields below: LeRobot's DiffusionConfig fields of the same names,
# handed to it as they are (with n_action_steps).
DIFFUSION_FIELDS = (
    "n_action_steps",
    "vision_backbone",
    "crop_shape",
    "crop_is_random",
    "spatial_softmax_num_keypoints",
    "use_group_norm",
    "down_dims",
    "kernel_size",
    "n_groups",
    "diffusion_step_embed_dim",
    "noise_scheduler_type",
    "num_train_timesteps",
    "num_inference_steps",
)
HUMAN_PREFIX = "observation.human."
"""Human (source) batch keys live under this namespace so LeRobot's preprocessor keeps them."""


def human_key(key: str) -> str:
    """Batch key of a human dataset feature: ``observation.state`` -> ``observation.human.state``,
    ``action`` -> ``observation.human.action``."""
    return HUMAN_PREFIX + key.removeprefix("observation.")


def pick_ego_camera(cameras: list[str], explicit: str | None) -> str:
    """The robot camera that shares the vision stem with the human's head camera."""
    if explicit is not None:
        if explicit not in cameras:
            raise ValueError(f"egobridge: ego_camera {explicit!r} is not a robot camera ({cameras})")
        return explicit
    if "observation.images.ego" in cameras:
        return "observation.images.ego"
    if len(cameras) == 1:
        return cameras[0]
    raise ValueError(
        f"egobridge: cannot tell which of {cameras} is the ego camera shared with the human; set --policy.ego_camera"
    )


@PreTrainedConfig.register_subclass("egobridge")
@dataclass
class EgoBridgeConfig(PreTrainedConfig):
    """EgoBridge: one policy co-trained on human (source) and robot (target) data.

    Defaults are the paper's real-world sizes and hyper-parameters (table hyperparam_real);
    ``configs/policy/`` holds train presets, including a tiny one for CPU tests.

    Data:
        human_repo_id / human_root / human_episodes: the human dataset, loaded next to the robot
            dataset given by ``--dataset.*``. Unset = target-only training (the same code path).
        human_features: shapes of the human inputs, filled in by the co-training hook at the start
            of training (keys under ``observation.human.``) and saved with the checkpoint so the
            human stems can be rebuilt; users never set it.
        human_action_dims: for each human action dim, the robot action dim it supervises (the human
            only records hand xyz). None infers it: human 3 -> robot 7 gives [0, 1, 2]; 6 -> 14 gives
            [0, 1, 2, 7, 8, 9]; equal sizes give the identity (Push-T).
        cache_frames: keep every decoded item in memory after its first read (both datasets), so
            video is decoded once per run; for datasets that fit in RAM (the CPU presets).
        ego_camera: the camera key shared by both embodiments (shared vision stem). None picks
            ``observation.images.ego`` or the only camera. Every other robot camera gets its own
            wrist stem.
    Acting:
        n_action_steps: how many actions of each predicted chunk are executed before predicting again.
        temporal_ensemble_coeff: None = execute chunks as above; a number = ACT's temporal ensembling
            (LeRobot's ``ACTTemporalEnsembler``, ACT's default 0.01): predict a chunk every step (needs
            n_action_steps=1) and act with the mean of every prediction for this step, weighted
            exp(-coeff * i) with i = 0 the oldest. Acting only: set it on a trained checkpoint with
            ``--policy.temporal_ensemble_coeff=0.01 --policy.n_action_steps=1``.
    Inputs:
        state_std_floor, state_freeze_ratio: z-scoring (the paper's) divides each state dimension by
            its std, so one the demos barely move (a wrist joint a scripted expert holds still) would
            turn closed-loop drift into huge inputs. A dimension whose std is below
            ``state_freeze_ratio`` x its feature's largest is frozen (z = 0: the demos never vary it,
            so it has nothing to teach); every other one has its std raised to at least
            ``state_std_floor`` x the largest (``processor_egobridge.condition_state_stats``). Under
            MIN_MAX and the quantile modes the same holds for the half width of the [lo, hi] interval
            the normaliser divides by.
            Both 0 = the paper's plain z-scores.
    Model (transformer backbone, appendix "Network Architecture"):
        chunk_size (k), n_action_steps, d_model (d), d_proj, stem_heads (D_stem), attn_head_dim
        (d_attn), n_stem_queries (L), n_context_tokens (M), trunk_heads (D_trunk), trunk_layers
        (N_trunk), head_heads (D_head), head_layers (N_head), head_dim (d_head), dropout.
        image_encoder: "resnet" (ResNet-18's conv stages, the paper's) or "small_conv" (a CPU-sized
            trunk, ``policy.small_conv``); for both backbones.
        pretrained_backbone_weights: a local ResNet-18 state-dict file; None = random init (nothing
            is ever downloaded).
        action_layout: "arms" = per-arm [xyz, euler, gripper] blocks of 7 (robot loss SmoothL1 xyz +
            SmoothL1 gripper + 0.5 MSE euler); "plain" = SmoothL1 on every dim; "auto" = "arms"
            when the action size is a multiple of 7.
        image_shift: while training, shift every camera frame by up to this many pixels in x and y
            (replicate padding, one random offset per frame; ``policy.random_shift``); 0 = off. The
            diffusion backbone has LeRobot's random crop instead (``crop_shape``).
    Model (diffusion backbone, appendix "Sim PushT"): LeRobot's own DiffusionModel; z is its global
        conditioning (image features || state). image_encoder "resnet" is LeRobot's encoder on
        ``vision_backbone``, "small_conv" puts the CPU-sized trunk under the same keypoint pool.
        vision_backbone, crop_shape, crop_is_random,
        spatial_softmax_num_keypoints, use_group_norm, down_dims, kernel_size, n_groups,
        diffusion_step_embed_dim, noise_scheduler_type (DDPM or DDIM), num_train_timesteps,
        num_inference_steps (None = num_train_timesteps) mean what they mean in LeRobot's
        DiffusionConfig. The human must share the robot's cameras, state and action sizes.
    Alignment (Algorithm 1):
        alignment: joint_ot (EgoBridge), ot (Standard OT), mmd, none (co-train).
        pairing: dtw or mse (ablation) for the joint_ot pseudo-pairs.
        alpha: weight of the OT alignment losses (joint_ot, ot), on GeomLoss's scale (cost
            |x - y|^2 / 2), as the paper sets it. mmd_weight: weight of MMD (paper: lambda_MMD = 1.0).
        dtw_discount: lambda on pseudo-pair costs.
        sinkhorn_blur: GeomLoss-style blur; epsilon = 2 * blur**2 on our |x - y|^2 cost.
        dtw_window: optional Sakoe-Chiba band (steps). mmd_sigma: RBF bandwidth, None = median.
    ema_power: keep an exponential moving average of the weights with this warm-up power (paper sim:
        0.75) and act with it; None = no EMA.
    Optimisation: optimizer_lr, optimizer_weight_decay, scheduler_name (a diffusers schedule:
        "linear", "cosine", "constant", ...), scheduler_warmup_steps.
    """

    # Inputs / outputs.
    n_obs_steps: int = 1
    chunk_size: int = 100
    n_action_steps: int = 100
    temporal_ensemble_coeff: float | None = None

    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.MEAN_STD,
            "STATE": NormalizationMode.MEAN_STD,
            "ACTION": NormalizationMode.MEAN_STD,
        }
    )
    state_std_floor: float = 0.1
    state_freeze_ratio: float = 0.01

    # Human dataset (co-training).
    human_repo_id: str | None = None
    human_root: str | None = None
    human_episodes: list[int] | None = None
    human_features: dict[str, PolicyFeature] = field(default_factory=dict)
    human_action_dims: list[int] | None = None
    ego_camera: str | None = None
    cache_frames: bool = False

    # Backbone.
    backbone: str = "transformer"
    image_encoder: str = "resnet"
    pretrained_backbone_weights: str | None = None

    # Transformer backbone.
    d_model: int = 256
    d_proj: int = 256
    stem_heads: int = 8
    attn_head_dim: int = 64
    n_stem_queries: int = 16
    n_context_tokens: int = 8
    trunk_heads: int = 8
    trunk_layers: int = 16
    head_heads: int = 8
    head_layers: int = 8
    head_dim: int = 64
    dropout: float = 0.1
    action_layout: str = "auto"
    image_shift: int = 0

    # Diffusion backbone (LeRobot's DiffusionConfig fields of the same names).
    vision_backbone: str = "resnet18"
    crop_shape: tuple[int, int] | None = None
    crop_is_random: bool = True
    spatial_softmax_num_keypoints: int = 32
    use_group_norm: bool = True
    down_dims: tuple[int, ...] = (512, 1024, 2048)
    kernel_size: int = 5
    n_groups: int = 8
    diffusion_step_embed_dim: int = 128
    noise_scheduler_type: str = "DDPM"
    num_train_timesteps: int = 100
    num_inference_steps: int | None = None

    # Alignment.
    alignment: str = "joint_ot"
    pairing: str = "dtw"
    alpha: float = 0.7
    mmd_weight: float = 1.0
    dtw_discount: float = 0.1
    sinkhorn_blur: float = 0.05
    dtw_window: int | None = None
    mmd_sigma: float | None = None

    # EMA.
    ema_power: float | None = None

    # Optimisation.
    optimizer_lr: float = 5e-5
    optimizer_weight_decay: float = 1e-4
    optimizer_grad_clip_norm: float = 10.0
    scheduler_name: str = "linear"
    scheduler_warmup_steps: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_choice("alignment", ALIGNMENTS)
        self._check_choice("pairing", PAIRINGS)
        self._check_choice("backbone", BACKBONES)
        self._check_choice("image_encoder", IMAGE_ENCODERS)
        if self.image_encoder == "small_conv" and self.pretrained_backbone_weights:
            raise ValueError("egobridge: pretrained_backbone_weights are ResNet-18 weights; image_encoder=small_conv has none")
        self._check_choice("action_layout", ACTION_LAYOUTS)
        for name in ("state_std_floor", "state_freeze_ratio"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"egobridge: {name} is a fraction in [0, 1], got {getattr(self, name)}")
        if self.image_shift < 0:
            raise ValueError(f"egobridge: image_shift is a number of pixels >= 0, got {self.image_shift}")
        if self.image_shift and self.backbone != "transformer":
            raise ValueError("egobridge: image_shift is the transformer backbone's; the diffusion backbone has crop_shape")
        if self.n_obs_steps != 1:
            raise ValueError(f"egobridge uses one observation step (paper); got n_obs_steps={self.n_obs_steps}")
        if not 1 <= self.n_action_steps <= self.chunk_size:
            raise ValueError(
                f"n_action_steps ({self.n_action_steps}) must be in [1, chunk_size={self.chunk_size}]"
            )
        if self.temporal_ensemble_coeff is not None and self.n_action_steps != 1:
            raise ValueError("egobridge: temporal ensembling predicts a chunk every step; set n_action_steps=1")
        if not 0.0 < self.dtw_discount <= 1.0:
            raise ValueError(f"dtw_discount must be in (0, 1]; got {self.dtw_discount}")
        if self.backbone == "diffusion" and self.pretrained_backbone_weights and self.use_group_norm:
            raise ValueError("egobridge: ResNet-18 weights need use_group_norm=false (they hold BatchNorm statistics)")
        if self.sinkhorn_blur <= 0:
            raise ValueError(f"sinkhorn_blur must be > 0; got {self.sinkhorn_blur}")
        # draccus hands JSON dicts back for human_features; rebuild the dataclasses.
        self.human_features = {
            key: ft if isinstance(ft, PolicyFeature) else PolicyFeature(FeatureType(ft["type"]), tuple(ft["shape"]))
            for key, ft in self.human_features.items()
        }

    def _check_choice(self, name: str, choices: tuple[str, ...]) -> None:
        value = getattr(self, name)
        if value not in choices:
            raise ValueError(f"egobridge: {name}={value!r} is not one of {', '.join(choices)}")

    # ---- what LeRobot asks of every policy config -------------------------------------------------
    @property
    def observation_delta_indices(self) -> None:
        return None

    @property
    def action_delta_indices(self) -> list[int]:
        return list(range(self.chunk_size))

    @property
    def reward_delta_indices(self) -> None:
        return None

    def get_optimizer_preset(self) -> AdamWConfig:
        return AdamWConfig(
            lr=self.optimizer_lr,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> DiffuserSchedulerConfig:
        return DiffuserSchedulerConfig(name=self.scheduler_name, num_warmup_steps=self.scheduler_warmup_steps)

    def validate_features(self) -> None:
        if not self.image_features:
            raise ValueError("egobridge needs at least one camera (observation.image or observation.images.*)")
        if self.action_feature is None or len(self.action_feature.shape) != 1:
            raise ValueError("egobridge needs a 1-D 'action' feature")
        self.resolved_ego_camera()
        dims = self.resolved_human_action_dims()
        if self.backbone == "diffusion":
            self._validate_diffusion_features(dims)

    def _validate_diffusion_features(self, human_dims: list[int] | None) -> None:
        if self.robot_state_feature is None:
            raise ValueError("egobridge diffusion backbone needs an 'observation.state' feature")
        if not self.is_cotraining:
            return
        if human_dims != list(range(self.action_dim)):
            raise ValueError("egobridge diffusion backbone: the human action must have the robot's action size")
        if self.wrist_cameras():
            raise ValueError(
                f"egobridge diffusion backbone co-trains on the shared camera only; the robot also has "
                f"{self.wrist_cameras()}"
            )
        human_state = self.human_features.get(human_key("observation.state"))
        if human_state is None or human_state.shape != self.robot_state_feature.shape:
            raise ValueError("egobridge diffusion backbone: the human 'observation.state' must match the robot's")

    # ---- derived layout ---------------------------------------------------------------------------
    @property
    def is_cotraining(self) -> bool:
        return bool(self.human_features)

    @property
    def action_dim(self) -> int:
        return self.action_feature.shape[0]

    def resolved_ego_camera(self) -> str:
        return pick_ego_camera(list(self.image_features), self.ego_camera)

    def wrist_cameras(self) -> list[str]:
        ego = self.resolved_ego_camera()
        return [key for key in self.image_features if key != ego]

    def resolved_action_layout(self) -> str:
        if self.action_layout != "auto":
            return self.action_layout
        return "arms" if self.action_dim % 7 == 0 else "plain"

    def resolved_human_action_dims(self) -> list[int] | None:
        """Robot action dims supervised by the human action, or None when there is no human."""
        human_action = self.human_features.get(human_key("action"))
        if human_action is None:
            return None
        d_h, d_r = human_action.shape[-1], self.action_dim
        if self.human_action_dims is not None:
            dims = list(self.human_action_dims)
            if len(dims) != d_h or not all(0 <= d < d_r for d in dims):
                raise ValueError(
                    f"egobridge: human_action_dims={dims} must list {d_h} robot action dims in [0, {d_r})"
                )
            return dims
        if d_h == d_r:
            return list(range(d_r))
        if d_h % 3 == 0 and d_r == 7 * (d_h // 3):
            return [7 * arm + axis for arm in range(d_h // 3) for axis in range(3)]
        raise ValueError(
            f"egobridge: cannot place a {d_h}-d human action onto the {d_r}-d robot action "
            "(known layouts: 3->7, 6->14, equal sizes); set --policy.human_action_dims"
        )
