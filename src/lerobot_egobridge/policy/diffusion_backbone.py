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
from lerobot.configs.types import PolicyFeature
from lerobot.policies.diffusion.configuration_diffusion import DiffusionConfig
from lerobot.policies.diffusion.modeling_diffusion import DiffusionModel
from lerobot.utils.constants import OBS_IMAGES, OBS_STATE
from torch import Tensor, nn


def diffusion_config(
    input_features: dict[str, PolicyFeature],
    output_features: dict[str, PolicyFeature],
    *,
    horizon: int,
    n_action_steps: int,
    **knobs,
) -> DiffusionConfig:
    """A one-observation-step LeRobot DiffusionConfig; nothing is downloaded (random ResNet-18
    unless ``pretrained_backbone_weights`` is given)."""
    return DiffusionConfig(
        n_obs_steps=1,
        horizon=horizon,
        n_action_steps=n_action_steps,
        drop_n_last_frames=0,
        input_features=dict(input_features),
        output_features=dict(output_features),
        device="cpu",
        push_to_hub=False,
        **knobs,
    )


class DiffusionBackbone(nn.Module):
    """f_phi = image encoder || state (shared by both embodiments), pi_theta = the UNet denoiser."""

    def __init__(self, config: DiffusionConfig):
        super().__init__()
        self.config = config
        self.cameras = list(config.image_features)
        self.net = DiffusionModel(config)

    def encode(self, images: list[Tensor], state: Tensor) -> Tensor:
        """z: (B, global_cond_dim) from one (B, C, H, W) image per camera and a (B, d) state."""
        batch = {OBS_STATE: state.unsqueeze(1), OBS_IMAGES: torch.stack(images, dim=1).unsqueeze(1)}
        return self.net._prepare_global_conditioning(batch)

    def loss(self, z: Tensor, action: Tensor, is_pad: Tensor | None) -> Tensor:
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
    def sample(self, z: Tensor) -> Tensor:
        """Denoise a (B, horizon, d_a) action chunk from Gaussian noise, conditioned on z."""
        return self.net.conditional_sample(z.shape[0], global_cond=z)
