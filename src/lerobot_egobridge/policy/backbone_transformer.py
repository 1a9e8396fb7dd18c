"""The paper's real-world network: stems -> trunk (f_phi) and a DETR-style head (pi_theta).

Every block is a plain ``nn.Module`` so it can be tested alone. ``EgoBridgeTransformer`` offers
the backbone interface the policy routes embodiments through (``encode_robot``,
``encode_human``, ``robot_bc``, ``human_bc``, ``act``), shared with the diffusion backbone.
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.nn.functional as F
import torchvision
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor, nn

from lerobot_egobridge.policy.bc_loss import human_bc_loss, robot_bc_loss
from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig, human_key
from lerobot_egobridge.policy.random_shift import RandomShift
from lerobot_egobridge.policy.small_conv import SmallConvTrunk


def load_resnet18_weights(trunk: nn.Sequential, weights_path: str) -> None:
    """Load a local torchvision ResNet-18 state dict into its conv trunk (children minus pool and fc)."""
    path = Path(weights_path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: ResNet-18 weights file not found")
    resnet = torchvision.models.resnet18(weights=None)
    resnet.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
    trunk.load_state_dict(nn.Sequential(*list(resnet.children())[:-2]).state_dict())


class MultiHeadAttention(nn.Module):
    """Attention whose per-head width is a free parameter (the paper sets d_attn apart from d)."""

    def __init__(self, query_dim: int, context_dim: int, heads: int, head_dim: int, dropout: float = 0.0):
        super().__init__()
        self.heads, self.head_dim, self.dropout = heads, head_dim, dropout
        inner = heads * head_dim
        self.to_q = nn.Linear(query_dim, inner)
        self.to_kv = nn.Linear(context_dim, 2 * inner)
        self.out = nn.Linear(inner, query_dim)

    def forward(self, query: Tensor, context: Tensor) -> Tensor:
        b, nq, _ = query.shape
        q = self.to_q(query).view(b, nq, self.heads, self.head_dim).transpose(1, 2)
        k, v = self.to_kv(context).view(b, context.shape[1], 2, self.heads, self.head_dim).unbind(2)
        attended = F.scaled_dot_product_attention(
            q, k.transpose(1, 2), v.transpose(1, 2), dropout_p=self.dropout if self.training else 0.0
        )
        return self.out(attended.transpose(1, 2).reshape(b, nq, self.heads * self.head_dim))


class QueryStem(nn.Module):
    """L learnable queries cross-attend to a modality's tokens, giving L tokens of width d."""

    def __init__(self, token_dim: int, d_model: int, n_queries: int, heads: int, head_dim: int):
        super().__init__()
        self.queries = nn.Parameter(torch.randn(n_queries, d_model) * 0.02)
        self.attn = MultiHeadAttention(d_model, token_dim, heads, head_dim)
        self.norm = nn.LayerNorm(d_model)

    def forward(self, tokens: Tensor) -> Tensor:
        queries = self.queries.expand(tokens.shape[0], -1, -1)
        return self.norm(queries + self.attn(queries, tokens))


class VisionStem(nn.Module):
    """An image trunk, patches -> d_proj, then a QueryStem.

    The trunk is ResNet-18 up to its last conv block (the paper's), or with ``image_encoder="small_conv"``
    the CPU-sized :class:`SmallConvTrunk`. ResNet weights start random unless ``weights_path`` names a
    local torchvision ResNet-18 state dict: nothing is downloaded. ``image_shift`` > 0 shifts training
    frames at random (:class:`RandomShift`) before the trunk.
    """

    def __init__(
        self,
        d_proj: int,
        d_model: int,
        n_queries: int,
        heads: int,
        head_dim: int,
        weights_path: str | None = None,
        image_encoder: str = "resnet",
        image_shift: int = 0,
    ):
        super().__init__()
        self.shift = RandomShift(image_shift)
        if image_encoder == "small_conv":
            self.backbone = SmallConvTrunk()
            channels = self.backbone.out_channels
        else:
            self.backbone = nn.Sequential(*list(torchvision.models.resnet18(weights=None).children())[:-2])
            channels = 512
            if weights_path is not None:
                load_resnet18_weights(self.backbone, weights_path)
        self.proj = nn.Linear(channels, d_proj)
        self.stem = QueryStem(d_proj, d_model, n_queries, heads, head_dim)

    def forward(self, images: Tensor) -> Tensor:
        fmap = self.backbone(self.shift(images))  # (B, C, h, w)
        patches = fmap.flatten(2).transpose(1, 2)
        return self.stem(self.proj(patches))


class ProprioStem(nn.Module):
    """One proprio token (single-layer MLP to d_proj), read by L queries."""

    def __init__(self, state_dim: int, d_proj: int, d_model: int, n_queries: int, heads: int, head_dim: int):
        super().__init__()
        self.proj = nn.Sequential(nn.Linear(state_dim, d_proj), nn.GELU())
        self.stem = QueryStem(d_proj, d_model, n_queries, heads, head_dim)

    def forward(self, state: Tensor) -> Tensor:
        return self.stem(self.proj(state).unsqueeze(1))


class Trunk(nn.Module):
    """Transformer encoder over [M context tokens, stem tokens]; its first M outputs are z."""

    def __init__(self, d_model: int, heads: int, layers: int, n_context: int, dropout: float):
        super().__init__()
        self.context = nn.Parameter(torch.randn(n_context, d_model) * 0.02)
        layer = nn.TransformerEncoderLayer(
            d_model, heads, 4 * d_model, dropout, activation="gelu", batch_first=True, norm_first=True
        )
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(d_model)

    def forward(self, tokens: Tensor) -> Tensor:
        context = self.context.expand(tokens.shape[0], -1, -1)
        out = self.encoder(torch.cat([context, tokens], dim=1))
        return self.norm(out[:, : self.context.shape[0]])


class HeadBlock(nn.Module):
    """Self-attention over the action queries, then cross-attention into z, then an MLP."""

    def __init__(self, head_dim: int, context_dim: int, heads: int, dropout: float):
        super().__init__()
        self.norm1, self.norm2, self.norm3 = (nn.LayerNorm(head_dim) for _ in range(3))
        self.self_attn = MultiHeadAttention(head_dim, head_dim, heads, max(head_dim // heads, 1), dropout)
        self.cross_attn = MultiHeadAttention(head_dim, context_dim, heads, head_dim, dropout)
        self.mlp = nn.Sequential(
            nn.Linear(head_dim, 4 * head_dim), nn.GELU(), nn.Dropout(dropout), nn.Linear(4 * head_dim, head_dim)
        )

    def forward(self, x: Tensor, z: Tensor) -> Tensor:
        h = self.norm1(x)
        x = x + self.self_attn(h, h)
        x = x + self.cross_attn(self.norm2(x), z)
        return x + self.mlp(self.norm3(x))


class ActionHead(nn.Module):
    """DETR-style decoder: k learnable action queries read z; a linear layer maps them to d_a."""

    def __init__(self, chunk_size: int, head_dim: int, context_dim: int, heads: int, layers: int, action_dim: int,
                 dropout: float):
        super().__init__()
        self.queries = nn.Parameter(torch.randn(chunk_size, head_dim) * 0.02)
        self.blocks = nn.ModuleList(HeadBlock(head_dim, context_dim, heads, dropout) for _ in range(layers))
        self.norm = nn.LayerNorm(head_dim)
        self.out = nn.Linear(head_dim, action_dim)

    def forward(self, z: Tensor) -> Tensor:
        x = self.queries.expand(z.shape[0], -1, -1)
        for block in self.blocks:
            x = block(x, z)
        return self.out(self.norm(x))


class EgoBridgeTransformer(nn.Module):
    """f_phi (stems + trunk) and pi_theta (head) for both embodiments, built from the config.

    Shared: the ego-camera vision stem, the trunk and the head. Embodiment-specific: the proprio
    stems and the robot's wrist-camera stems. Each stem's tokens get a learned type embedding so
    the trunk knows which modality a token came from. z is (B, M, d).
    """

    def __init__(self, config: EgoBridgeConfig):
        super().__init__()
        robot_state = config.robot_state_feature
        human_state = config.human_features.get(human_key(OBS_STATE))
        weights = config.pretrained_backbone_weights
        stem_args = (config.d_model, config.n_stem_queries, config.stem_heads, config.attn_head_dim)
        self.ego_camera = config.resolved_ego_camera()
        self.wrist_cameras = config.wrist_cameras()
        self.action_layout = config.resolved_action_layout()
        self.human_dims = config.resolved_human_action_dims()
        vision = {"weights_path": weights, "image_encoder": config.image_encoder, "image_shift": config.image_shift}
        self.ego_stem = VisionStem(config.d_proj, *stem_args, **vision)
        self.wrist_stems = nn.ModuleList(VisionStem(config.d_proj, *stem_args, **vision) for _ in self.wrist_cameras)
        self.robot_proprio = ProprioStem(robot_state.shape[0], config.d_proj, *stem_args) if robot_state else None
        self.human_proprio = ProprioStem(human_state.shape[0], config.d_proj, *stem_args) if human_state else None
        # type embeddings: 0 ego, 1 robot proprio, 2 human proprio, 3.. wrist cameras
        self.token_type = nn.Embedding(3 + len(self.wrist_cameras), config.d_model)
        self.trunk = Trunk(config.d_model, config.trunk_heads, config.trunk_layers, config.n_context_tokens, config.dropout)
        self.head = ActionHead(
            config.chunk_size, config.head_dim, config.d_model, config.head_heads, config.head_layers,
            config.action_dim, config.dropout,
        )  # fmt: skip

    def _typed(self, tokens: Tensor, type_id: int) -> Tensor:
        return tokens + self.token_type.weight[type_id]

    def encode_robot(self, batch: dict[str, Tensor]) -> Tensor:
        """z_R = f_phi(o_R): ego stem, robot proprio and wrist stems through the trunk."""
        tokens = [self._typed(self.ego_stem(batch[self.ego_camera]), 0)]
        if self.robot_proprio is not None:
            tokens.append(self._typed(self.robot_proprio(batch[OBS_STATE]), 1))
        for i, (stem, key) in enumerate(zip(self.wrist_stems, self.wrist_cameras, strict=True)):
            tokens.append(self._typed(stem(batch[key]), 3 + i))
        return self.trunk(torch.cat(tokens, dim=1))

    def encode_human(self, batch: dict[str, Tensor]) -> Tensor:
        """z_H = f_phi(o_H): through the same ego stem and trunk as the robot."""
        tokens = [self._typed(self.ego_stem(batch[human_key(self.ego_camera)]), 0)]
        if self.human_proprio is not None:
            tokens.append(self._typed(self.human_proprio(batch[human_key(OBS_STATE)]), 2))
        return self.trunk(torch.cat(tokens, dim=1))

    def act(self, z: Tensor) -> Tensor:
        """pi_theta(z): (B, k, d_a) in the robot's normalised action space."""
        return self.head(z)

    def robot_bc(self, z: Tensor, batch: dict[str, Tensor]) -> Tensor:
        return robot_bc_loss(self.act(z), batch[ACTION], batch.get(f"{ACTION}_is_pad"), self.action_layout)

    def human_bc(self, z: Tensor, batch: dict[str, Tensor]) -> Tensor:
        pad = batch.get(human_key(f"{ACTION}_is_pad"))
        return human_bc_loss(self.act(z)[..., self.human_dims], batch[human_key(ACTION)], pad)
