"""The simulation variant: LeRobot's own diffusion policy network, with z = its global conditioning.

Paper appendix "Sim PushT": a ResNet-18 image encoder whose features are concatenated with the
agent position form the global conditioning of a conditional 1-D UNet; the joint-OT loss is applied
on that concatenated vector. We build LeRobot's ``DiffusionModel`` (encoder, UNet, noise scheduler)
and only split its ``compute_loss`` in two, so that z is computed once and shared by the alignment
loss and the denoising loss.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import DiffusionModel
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE
from torch import Tensor, nn

from lerobot_egobridge.policy.backbone_transformer import load_resnet18_weights
from lerobot_egobridge.policy.configuration_egobridge import DIFFUSION_FIELDS, EgoBridgeConfig, human_key
from lerobot_egobridge.policy.small_conv import SmallConvTrunk


def diffusion_config(config: EgoBridgeConfig) -> DiffusionConfig:
    """LeRobot's DiffusionConfig for this policy: the ``DIFFUSION_FIELDS`` of the config pass
    through by name, so each knob means what LeRobot's DiffusionConfig says. One observation step;
    ResNet-18 weights are loaded from a local file by the backbone, never named to torchvision
    (nothing is downloaded)."""
    knobs = {name: getattr(config, name) for name in DIFFUSION_FIELDS}
    for name in ("down_dims", "crop_shape"):  # JSON gives lists; DiffusionConfig wants tuples
        if knobs[name] is not None:
            knobs[name] = tuple(knobs[name])
    ego = config.resolved_ego_camera()
    return DiffusionConfig(
        **{
            **knobs,
            "n_obs_steps": 1,
            "horizon": config.chunk_size,
            "drop_n_last_frames": 0,
            "input_features": {ego: config.input_features[ego], OBS_STATE: config.robot_state_feature},
            "output_features": dict(config.output_features),
            "pretrained_backbone_weights": None,
            "do_mask_loss_for_padding": True,
            "device": "cpu",
            "push_to_hub": False,
        }
    )


def _rgb_encoders(net: DiffusionModel) -> list[nn.Module]:
    encoder = net.rgb_encoder
    return list(encoder) if isinstance(encoder, nn.ModuleList) else [encoder]


def _use_small_conv(encoder: nn.Module, config: DiffusionConfig) -> None:
    """Swap an encoder's ResNet trunk for :class:`SmallConvTrunk`, and size its keypoint pool anew."""
    from lerobot.policies.diffusion.modeling_diffusion import SpatialSoftmax
    from lerobot.policies.utils import get_output_shape

    channels, *hw = next(iter(config.image_features.values())).shape
    hw = config.crop_shape or hw
    encoder.backbone = SmallConvTrunk()
    feature_map = get_output_shape(encoder.backbone, (1, channels, *hw))[1:]
    encoder.pool = SpatialSoftmax(feature_map, num_kp=config.spatial_softmax_num_keypoints)


class DiffusionBackbone(nn.Module):
    """f_phi = image encoder || state (shared by both embodiments), pi_theta = the UNet denoiser.

    The human must share the robot's camera, state and action sizes (checked by the config).
    """

    def __init__(self, config: EgoBridgeConfig):
        super().__init__()
        self.config = diffusion_config(config)
        self.ego_camera = config.resolved_ego_camera()
        self.net = DiffusionModel(self.config)
        for encoder in _rgb_encoders(self.net):
            if config.image_encoder == "small_conv":
                _use_small_conv(encoder, self.config)
            elif config.pretrained_backbone_weights:
                load_resnet18_weights(encoder.backbone, config.pretrained_backbone_weights)

    def _encode(self, image: Tensor, state: Tensor) -> Tensor:
        """z: (B, global_cond_dim) from a (B, C, H, W) image and a (B, d) state."""
        batch = {OBS_STATE: state.unsqueeze(1), OBS_IMAGES: image.unsqueeze(1).unsqueeze(1)}
        return self.net._prepare_global_conditioning(batch)

    def encode_robot(self, batch: dict[str, Tensor]) -> Tensor:
        return self._encode(batch[self.ego_camera], batch[OBS_STATE])

    def encode_human(self, batch: dict[str, Tensor]) -> Tensor:
        return self._encode(batch[human_key(self.ego_camera)], batch[human_key(OBS_STATE)])

    def robot_bc(self, z: Tensor, batch: dict[str, Tensor]) -> Tensor:
        return self.denoising_loss(z, batch[ACTION], batch.get(f"{ACTION}_is_pad"))

    def human_bc(self, z: Tensor, batch: dict[str, Tensor]) -> Tensor:
        return self.denoising_loss(z, batch[human_key(ACTION)], batch.get(human_key(f"{ACTION}_is_pad")))

    def denoising_loss(self, z: Tensor, action: Tensor, is_pad: Tensor | None) -> Tensor:
        """Denoising loss of (B, horizon, d_a) action chunks conditioned on z (LeRobot's recipe),
        masked on padded steps so that padded human samples never supervise."""
        scheduler = self.net.noise_scheduler
        noise = torch.randn(action.shape, device=action.device, dtype=action.dtype)
        steps = torch.randint(0, scheduler.config.num_train_timesteps, (action.shape[0],), device=action.device)
        pred = self.net.unet(scheduler.add_noise(action, noise, steps), steps, global_cond=z)
        target = noise if self.config.prediction_type == "epsilon" else action
        per_step = F.mse_loss(pred, target, reduction="none").mean(-1)
        if is_pad is None:
            return per_step.mean()
        valid = (~is_pad).to(per_step.dtype)
        return (per_step * valid).sum() / valid.sum().clamp(min=1.0)

    @torch.no_grad()
    def act(self, z: Tensor) -> Tensor:
        """Denoise a (B, horizon, d_a) action chunk from Gaussian noise, conditioned on z."""
        return self.net.conditional_sample(z.shape[0], global_cond=z)
