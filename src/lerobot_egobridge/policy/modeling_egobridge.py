"""EgoBridgePolicy: routes human and robot batches through one backbone and adds the alignment loss."""

from __future__ import annotations

from collections import deque

import torch
from lerobot.policies.act.modeling_act import ACTTemporalEnsembler
from lerobot.policies.pretrained import PreTrainedPolicy
from lerobot.utils.constants import ACTION
from torch import Tensor, nn

from lerobot_egobridge.alignment import AlignmentLoss, latent_w2, pair_agreement, scale_free_latent_w2
from lerobot_egobridge.policy.backbone_diffusion import DiffusionBackbone
from lerobot_egobridge.policy.backbone_transformer import EgoBridgeTransformer
from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, human_key
from lerobot_egobridge.policy.ema import EMA

# Every backbone offers encode_robot(batch), encode_human(batch) -> z; robot_bc(z, batch),
# human_bc(z, batch) -> loss; act(z) -> (B, k, d_a) normalised action chunk.
BACKBONE_CLASSES: dict[str, type[nn.Module]] = {"transformer": EgoBridgeTransformer, "diffusion": DiffusionBackbone}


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
        self.human_dims = config.resolved_human_action_dims()
        self.model = BACKBONE_CLASSES[config.backbone](config)
        self.ema = EMA(self.model, config.ema_power) if config.ema_power else None
        self.alignment = AlignmentLoss(
            config.alignment,
            alpha=config.alpha,
            mmd_weight=config.mmd_weight,
            discount=config.dtw_discount,
            blur=config.sinkhorn_blur,
            pairing=config.pairing,
            window=config.dtw_window,
            mmd_sigma=config.mmd_sigma,
        )
        self.reset()

    def get_optim_params(self):
        return self.model.parameters()

    def update(self) -> None:
        """Called by lerobot-train after every optimizer step."""
        if self.ema is not None:
            self.ema.update(self.model)

    def reset(self) -> None:
        """Forget the episode's actions: a queue of the chunk's next actions, or ACT's ensembler of chunks."""
        coeff = self.config.temporal_ensemble_coeff
        self._ensemble = None if coeff is None else ACTTemporalEnsembler(coeff, self.config.chunk_size)
        self._action_queue: deque[Tensor] | None = (
            deque(maxlen=self.config.n_action_steps) if self._ensemble is None else None
        )

    @property
    def _acting_model(self) -> nn.Module:
        """The EMA weights when there are any (evaluation), else the trained ones."""
        return self.ema.average if self.ema is not None else self.model

    def encode_robot(self, batch: dict[str, Tensor]) -> Tensor:
        """z_R through the trained network."""
        return self.model.encode_robot(batch)

    def encode_human(self, batch: dict[str, Tensor]) -> Tensor:
        """z_H through the same shared encoder."""
        return self.model.encode_human(batch)

    # ---- acting -------------------------------------------------------------------------------------
    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        model = self._acting_model
        return model.act(model.encode_robot(batch))

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs) -> Tensor:
        if self._ensemble is not None:
            return self._ensemble.update(self.predict_action_chunk(batch))
        if not self._action_queue:
            chunk = self.predict_action_chunk(batch)[:, : self.config.n_action_steps]
            self._action_queue.extend(chunk.transpose(0, 1))
        return self._action_queue.popleft()

    # ---- training -----------------------------------------------------------------------------------
    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        if reduction != "mean":
            raise ValueError("egobridge couples samples through the alignment loss; only reduction='mean'")
        z_r = self.model.encode_robot(batch)
        robot_bc = self.model.robot_bc(z_r, batch)
        log = {"robot_bc": robot_bc.item()}
        if human_key(ACTION) not in batch:
            return robot_bc, log

        z_h = self.model.encode_human(batch)
        human_bc = self.model.human_bc(z_h, batch)
        loss = robot_bc + human_bc
        align = self.alignment(z_h, z_r, batch[human_key(ACTION)], batch[ACTION][..., self.human_dims])
        if align is not None:
            loss = loss + self.alignment.weight * align.loss
            log["align_loss"] = align.loss.item()
            if align.plan is not None and align.pseudo_pairs is not None:
                log["pair_agreement"] = pair_agreement(align.plan, align.pseudo_pairs)
        log["human_bc"] = human_bc.item()
        log["latent_w2"] = latent_w2(z_h.detach(), z_r.detach()).item()
        log["latent_w2_scale_free"] = scale_free_latent_w2(z_h.detach(), z_r.detach()).item()
        return loss, log
