"""EgoBridgePolicy: routes human and robot batches through one network and adds the alignment loss."""

from __future__ import annotations

from collections import deque

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_egobridge.alignment import (
    blur_to_epsilon,
    joint_ot_loss,
    latent_w2,
    mmd_loss,
    ot_loss,
    pair_agreement,
)
from lerobot_egobridge.policy.bc_loss import human_bc_loss, robot_bc_loss
from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, human_key
from lerobot_egobridge.policy.diffusion_backbone import DiffusionBackbone, diffusion_config
from lerobot_egobridge.policy.ema import EMA
from lerobot_egobridge.policy.transformer import EgoBridgeTransformer, load_resnet18_weights


class EgoBridgePolicy(PreTrainedPolicy):
    """Algorithm 1 of the paper as a LeRobot policy.

    ``forward`` takes one co-training batch: B robot samples under LeRobot's keys and, when the
    config has a human dataset, B human samples under ``observation.human.*``. It returns
    L = BC_robot + BC_human + alpha * L_align and the diagnostics a user needs to watch alignment.
    Acting (``select_action``) is always the robot embodiment.
    """

    config_class = EgoBridgeConfig
    name = "egobridge"

    def __init__(self, config: EgoBridgeConfig, dataset_stats=None, dataset_meta=None, **kwargs):
        super().__init__(config)
        config.validate_features()
        self.config = config
        self.ego_camera = config.resolved_ego_camera()
        self.wrist_cameras = config.wrist_cameras()
        self.human_dims = config.resolved_human_action_dims()
        self.model = _build_transformer(config) if config.backbone == "transformer" else _build_diffusion(config)
        self.ema = EMA(self.model, config.ema_power) if config.ema_power else None
        self.reset()

    def get_optim_params(self):
        return self.model.parameters()

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step."""
        if self.ema is not None:
            self.ema.update(self.model)

    def reset(self) -> None:
        self._action_queue: deque[Tensor] = deque(maxlen=self.config.n_action_steps)

    # ---- f_phi and pi_theta of either backbone ----------------------------------------------------
    @property
    def _is_diffusion(self) -> bool:
        return isinstance(self.model, DiffusionBackbone)

    @property
    def _acting_model(self):
        """The EMA weights when there are any (evaluation), else the trained ones."""
        return self.ema.average if self.ema is not None else self.model

    def encode_robot(self, batch: dict[str, Tensor], model=None) -> Tensor:
        """z_R: (B, M, d) for the transformer, (B, global_cond_dim) for diffusion (``model``: the
        trained network by default, or its EMA copy)."""
        model = model if model is not None else self.model
        if self._is_diffusion:
            return model.encode([batch[self.ego_camera]], batch[OBS_STATE])
        return model.encode_robot(batch[self.ego_camera], batch.get(OBS_STATE), [batch[k] for k in self.wrist_cameras])

    def encode_human(self, batch: dict[str, Tensor]) -> Tensor:
        """z_H through the same shared encoder (the human has only the ego camera)."""
        if self._is_diffusion:
            return self.model.encode([batch[human_key(self.ego_camera)]], batch[human_key(OBS_STATE)])
        return self.model.encode_human(batch[human_key(self.ego_camera)], batch.get(human_key(OBS_STATE)))

    def _robot_bc(self, z_r: Tensor, batch: dict[str, Tensor]) -> Tensor:
        pad = batch.get(f"{ACTION}_is_pad")
        if self._is_diffusion:
            return self.model.loss(z_r, batch[ACTION], pad)
        return robot_bc_loss(self.model.decode(z_r), batch[ACTION], pad, self.config.resolved_action_layout())

    def _human_bc(self, z_h: Tensor, batch: dict[str, Tensor]) -> Tensor:
        action, pad = batch[human_key(ACTION)], batch.get(human_key(f"{ACTION}_is_pad"))
        if self._is_diffusion:
            return self.model.loss(z_h, action, pad)
        return human_bc_loss(self.model.decode(z_h)[..., self.human_dims], action, pad)

    # ---- acting -------------------------------------------------------------------------------------
    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        model = self._acting_model
        z = self.encode_robot(batch, model)
        return model.sample(z) if self._is_diffusion else model.decode(z)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        if not self._action_queue:
            chunk = self.predict_action_chunk(batch)[:, : self.config.n_action_steps]
            self._action_queue.extend(chunk.transpose(0, 1))
        return self._action_queue.popleft()

    # ---- training -----------------------------------------------------------------------------------
    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        if reduction != "mean":
            raise ValueError("egobridge couples samples through the alignment loss; only reduction='mean'")
        cfg = self.config
        z_r = self.encode_robot(batch)
        robot_bc = self._robot_bc(z_r, batch)
        log = {"robot_bc": robot_bc.item()}
        if human_key(ACTION) not in batch:
            return robot_bc, log

        z_h = self.encode_human(batch)
        human_bc = self._human_bc(z_h, batch)
        align = self._alignment(z_h, z_r, batch[human_key(ACTION)], batch[ACTION][..., self.human_dims])
        loss = robot_bc + human_bc
        if align is not None:
            loss = loss + cfg.alpha * align.loss
            log["align_loss"] = align.loss.item()
            if align.plan is not None and align.pseudo_pairs is not None:
                log["pair_agreement"] = pair_agreement(align.plan, align.pseudo_pairs)
        log["human_bc"] = human_bc.item()
        log["latent_w2"] = latent_w2(z_h.detach(), z_r.detach()).item()
        return loss, log

    def _alignment(self, z_h: Tensor, z_r: Tensor, a_h: Tensor, a_r: Tensor):
        cfg = self.config
        if cfg.alignment == "none":
            return None
        if cfg.alignment == "mmd":
            return mmd_loss(z_h, z_r, sigma=cfg.mmd_sigma)
        epsilon = blur_to_epsilon(cfg.sinkhorn_blur)
        if cfg.alignment == "ot":
            return ot_loss(z_h, z_r, epsilon=epsilon)
        return joint_ot_loss(
            z_h, z_r, a_h, a_r, discount=cfg.dtw_discount, epsilon=epsilon, pairing=cfg.pairing, window=cfg.dtw_window
        )


def _build_transformer(config: EgoBridgeConfig) -> EgoBridgeTransformer:
    robot_state = config.robot_state_feature
    human_state = config.human_features.get(human_key(OBS_STATE))
    return EgoBridgeTransformer(
        robot_state_dim=robot_state.shape[0] if robot_state else None,
        human_state_dim=human_state.shape[0] if human_state else None,
        wrist_cameras=config.wrist_cameras(),
        action_dim=config.action_dim,
        chunk_size=config.chunk_size,
        d_model=config.d_model,
        d_proj=config.d_proj,
        stem_heads=config.stem_heads,
        attn_head_dim=config.attn_head_dim,
        n_stem_queries=config.n_stem_queries,
        n_context_tokens=config.n_context_tokens,
        trunk_heads=config.trunk_heads,
        trunk_layers=config.trunk_layers,
        head_heads=config.head_heads,
        head_layers=config.head_layers,
        head_dim=config.head_dim,
        dropout=config.dropout,
        pretrained_backbone_weights=config.pretrained_backbone_weights,
    )


def _build_diffusion(config: EgoBridgeConfig) -> DiffusionBackbone:
    ego = config.resolved_ego_camera()
    inputs = {ego: config.input_features[ego], OBS_STATE: config.robot_state_feature}
    backbone = DiffusionBackbone(
        diffusion_config(
            inputs,
            config.output_features,
            horizon=config.chunk_size,
            n_action_steps=config.n_action_steps,
            vision_backbone=config.vision_backbone,
            crop_shape=config.crop_shape,
            crop_is_random=config.crop_is_random,
            pretrained_backbone_weights=None,
            use_group_norm=config.use_group_norm,
            spatial_softmax_num_keypoints=config.spatial_softmax_num_keypoints,
            down_dims=tuple(config.down_dims),
            kernel_size=config.kernel_size,
            n_groups=config.n_groups,
            diffusion_step_embed_dim=config.diffusion_step_embed_dim,
            noise_scheduler_type=config.noise_scheduler_type,
            num_train_timesteps=config.num_train_timesteps,
            num_inference_steps=config.num_inference_steps,
            do_mask_loss_for_padding=True,
        )
    )
    if config.pretrained_backbone_weights:
        load_resnet18_weights(backbone.net.rgb_encoder[0].backbone, config.pretrained_backbone_weights)
    return backbone
