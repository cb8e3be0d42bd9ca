"""Scene encoders over the entity tokens: the Graph-Gated Transformer and the two comparison variants.

Token layout (:mod:`usv_mj.tasks.observations`, :mod:`usv_mj.tasks.trg`): ``entities`` (B, N, 16) with N = 1 + T + S,
slot 0 the ego itself, then T traffic-vessel slots, then S static-obstacle slots; ``entity_mask`` (B, N) says which
slots hold an entity; ``adjacency`` (B, N, N) bool is the TRG adjacency, row = query / receiver, column = key /
sender, with self-loops (symmetric in the core, but the encoders honour any direction).

**The ego token.** The TRG already holds the ego as node 0 with its collision-risk, situational and proximity
edges (§3.4.1), so the ego token is that node, not an extra one: its embedding is MLP_obs(o_0) + W z_state, the
own-ship and task state injected into the token the TRG connects to the ego's neighbours. The encoders force
slot 0 valid (padded steps of rsl-rl's recurrent mini-batches are all zeros, and a scene with no other entity
still has the ego), so every attention row has a key and masked mean pooling always has a token.

**Masks.** Query i may attend key j iff ``adjacency[i, j]`` and both tokens are valid, or i == j
(:func:`training.attention.graph_attention_mask`); ``attention = "full"`` drops the adjacency (all valid tokens to
all valid tokens). Invalid slots are zeroed before the embedding and excluded as keys and from pooling, so
whatever they hold never reaches the output.

Encoders map ``(z_state (B, S), entities, entity_mask, adjacency)`` to ``(c_env (B, d_model), weights)``, where
``weights`` is what the renderer draws on the TRG edges: each layer's attention (B, H, N, N) for ``ggt``, each
layer's learned edge weights (B, 1, N, N) for ``gnn``, ``None`` for ``mlp``.
"""

from __future__ import annotations

import torch
import torch.nn as nn
from rsl_rl.modules import MLP
from rsl_rl.utils import resolve_nn_activation

from training.attention import GraphTransformer, graph_attention_mask
from training.model_config import ModelConfig


def token_validity(entity_mask: torch.Tensor) -> torch.Tensor:
    """``entity_mask`` (B, N) as bool with slot 0, the ego, always valid."""
    mask = entity_mask.bool()
    return torch.cat([torch.ones_like(mask[..., :1]), mask[..., 1:]], dim=-1)


def masked_mean(tokens: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Mean of ``tokens`` (B, N, d) over the ``valid`` (B, N) ones (at least one per row): c_env (B, d)."""
    weight = valid.to(tokens.dtype).unsqueeze(-1)
    return (tokens * weight).sum(-2) / weight.sum(-2).clamp_min(1.0)


class TokenEmbedding(nn.Module):
    """MLP_obs (§3.4.4: 16 -> 64 -> d_model) on every valid token, plus W z_state on the ego token (slot 0)."""

    def __init__(self, entity_dim: int, state_dim: int, config: ModelConfig):
        super().__init__()
        self.mlp_obs = MLP(entity_dim, config.d_model, [config.obs_hidden], config.activation)
        self.ego_state = nn.Linear(state_dim, config.d_model)

    def forward(self, z_state: torch.Tensor, entities: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        tokens = self.mlp_obs(torch.where(valid.unsqueeze(-1), entities, 0.0))
        ego = tokens[:, :1] + self.ego_state(z_state).unsqueeze(1)
        return torch.cat([ego, tokens[:, 1:]], dim=1)


class GraphGatedEncoder(nn.Module):
    """The Graph-Gated Transformer (§3.4.2, §3.4.4): tokens, L masked transformer layers, masked mean pooling."""

    def __init__(self, entity_dim: int, state_dim: int, config: ModelConfig):
        super().__init__()
        self.full = config.attention == "full"
        self.embedding = TokenEmbedding(entity_dim, state_dim, config)
        self.transformer = GraphTransformer(config.num_layers, config.d_model, config.num_heads, config.d_ff,
                                            config.norm_first)

    def encode_tokens(self, z_state: torch.Tensor, entities: torch.Tensor, entity_mask: torch.Tensor,
                      adjacency: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor]:
        """The output tokens (B, N, d), each layer's attention weights (B, H, N, N) and the validity (B, N)."""
        valid = token_validity(entity_mask)
        tokens = self.embedding(z_state, entities, valid)
        out, weights = self.transformer(tokens, graph_attention_mask(adjacency, valid, self.full))
        return out, weights, valid

    def forward(self, z_state: torch.Tensor, entities: torch.Tensor, entity_mask: torch.Tensor,
                adjacency: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        out, weights, valid = self.encode_tokens(z_state, entities, entity_mask, adjacency)
        return masked_mean(out, valid), weights


class MessagePassingLayer(nn.Module):
    """h_i' = LN(h_i + act(W_r h_i + sum_j A_ij w_ij W_m h_j / deg_i)), w_ij = sigmoid(a.h_i + b.h_j + c).

    The edge weights w_ij are learned per edge (not normalised over a row as attention is), the stand-in for
    GNN-COLREGs' learned edge importance (paper §5.6.2, Fig. 11a). ``edges`` (B, N, N) bool excludes self-loops: the
    root term W_r h_i carries the node itself.
    """

    def __init__(self, d_model: int, activation: str):
        super().__init__()
        self.gate_receiver = nn.Linear(d_model, 1)
        self.gate_sender = nn.Linear(d_model, 1, bias=False)
        self.message = nn.Linear(d_model, d_model)
        self.root = nn.Linear(d_model, d_model)
        self.activation = resolve_nn_activation(activation)
        self.norm = nn.LayerNorm(d_model)

    def forward(self, h: torch.Tensor, edges: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """h (B, N, d), edges (B, N, N) bool -> (B, N, d) and the edge weights (B, N, N), 0 off the edges."""
        gate = torch.sigmoid(self.gate_receiver(h) + self.gate_sender(h).transpose(-1, -2))
        weights = gate * edges.to(h.dtype)
        degree = edges.sum(-1, keepdim=True).clamp_min(1).to(h.dtype)
        messages = torch.matmul(weights, self.message(h)) / degree
        return self.norm(h + self.activation(self.root(h) + messages)), weights


class MessagePassingEncoder(nn.Module):
    """A message-passing GNN over the same tokens and graph as :class:`GraphGatedEncoder` (``encoder = "gnn"``)."""

    def __init__(self, entity_dim: int, state_dim: int, config: ModelConfig):
        super().__init__()
        self.full = config.attention == "full"
        self.embedding = TokenEmbedding(entity_dim, state_dim, config)
        self.layers = nn.ModuleList(MessagePassingLayer(config.d_model, config.activation)
                                    for _ in range(config.num_layers))

    def encode_tokens(self, z_state: torch.Tensor, entities: torch.Tensor, entity_mask: torch.Tensor,
                      adjacency: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor], torch.Tensor]:
        """The output tokens (B, N, d), each layer's edge weights (B, 1, N, N) and the validity (B, N)."""
        valid = token_validity(entity_mask)
        h = self.embedding(z_state, entities, valid)
        n = valid.shape[-1]
        edges = graph_attention_mask(adjacency, valid, self.full) & ~torch.eye(n, dtype=torch.bool,
                                                                                device=valid.device)
        weights = []
        for layer in self.layers:
            h, w = layer(h, edges)
            weights.append(w.unsqueeze(1))
        return h, weights, valid

    def forward(self, z_state: torch.Tensor, entities: torch.Tensor, entity_mask: torch.Tensor,
                adjacency: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        out, weights, valid = self.encode_tokens(z_state, entities, entity_mask, adjacency)
        return masked_mean(out, valid), weights


class FlatEncoder(nn.Module):
    """The paper's "PPO (Flat)": an MLP on the N padded tokens flattened with their validity; no graph, no
    permutation invariance. N is fixed at construction (the observation's slot count)."""

    def __init__(self, num_tokens: int, entity_dim: int, config: ModelConfig):
        super().__init__()
        self.num_tokens = num_tokens
        self.mlp = MLP(num_tokens * (entity_dim + 1), config.d_model, [config.flat_hidden], config.activation,
                       last_activation=config.activation)

    def forward(self, z_state: torch.Tensor, entities: torch.Tensor, entity_mask: torch.Tensor,
                adjacency: torch.Tensor) -> tuple[torch.Tensor, None]:
        valid = token_validity(entity_mask)
        tokens = torch.where(valid.unsqueeze(-1), entities, 0.0)
        return self.mlp(torch.cat([tokens.flatten(-2), valid.to(entities.dtype)], dim=-1)), None


def make_encoder(config: ModelConfig, num_tokens: int, entity_dim: int, state_dim: int) -> nn.Module:
    """The scene encoder ``config.encoder`` for N = ``num_tokens`` tokens of ``entity_dim`` features."""
    if config.encoder == "ggt":
        return GraphGatedEncoder(entity_dim, state_dim, config)
    if config.encoder == "gnn":
        return MessagePassingEncoder(entity_dim, state_dim, config)
    return FlatEncoder(num_tokens, entity_dim, config)
