"""Graph-gated multi-head attention and the transformer encoder of GGT-TPPO (paper §3.4.2, §3.4.4), written out.

Attention(Q, K, V) = softmax(Q K^T / sqrt(d_head) + M_graph) V, with M_graph = 0 where the query token may
attend the key token and -inf elsewhere (§3.4.2; the paper writes sqrt(d_k) with d_k = 128 = d_model, we scale
per head as Vaswani et al. 2017 and ``torch.nn.MultiheadAttention`` do). The matmuls, the additive bias and the
softmax are explicit, so the attention weights of every layer come out for rendering (paper Fig. 12) and no
fused kernel's conventions leak in; tests check them against ``torch.nn.functional.scaled_dot_product_attention``
and ``torch.nn.TransformerEncoderLayer``.

Shapes: B batch, N tokens, H heads, d = d_model, d_head = d / H. A mask ``allowed`` (B, N, N) bool says which
keys (last axis) each query (middle axis) may attend; every row must allow at least one key (the callers add
self-loops), otherwise the softmax of that row is NaN.
"""

from __future__ import annotations

import torch
import torch.nn as nn


def graph_attention_mask(adjacency: torch.Tensor, valid: torch.Tensor, full: bool = False) -> torch.Tensor:
    """Which key j each query i may attend: ``(A_ij and valid_i and valid_j) or i == j``, (B, N, N) bool.

    Args:
        adjacency: (B, N, N) bool, the TRG adjacency (row = query, column = key); ignored if ``full``.
        valid: (B, N) bool, the tokens that hold an entity.
        full: all valid tokens attend all valid tokens (no graph gating).

    Edges to or from invalid tokens are dropped whatever the adjacency says, so padded slots never reach a
    valid token; the self-loop keeps every row (invalid ones too) finite.
    """
    pair = valid[..., :, None] & valid[..., None, :]
    allowed = pair if full else adjacency.bool() & pair
    return allowed | torch.eye(valid.shape[-1], dtype=torch.bool, device=valid.device)


def attention_bias(allowed: torch.Tensor, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """The additive bias M_graph (§3.4.2): 0 where ``allowed``, -inf elsewhere, shaped (B, 1, N, N) for the heads."""
    bias = torch.zeros(allowed.shape, dtype=dtype, device=allowed.device).masked_fill(~allowed, float("-inf"))
    return bias.unsqueeze(-3)


def masked_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor,
                     bias: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """softmax(q k^T / sqrt(d_head) + bias) v and the weights.

    Args:
        q, k, v: (B, H, N, d_head).
        bias: additive bias broadcastable to (B, H, N, N), e.g. :func:`attention_bias`.

    Returns:
        The output (B, H, N, d_head) and the attention weights (B, H, N, N), each row summing to 1.
    """
    scores = torch.matmul(q, k.transpose(-2, -1)) * (q.shape[-1] ** -0.5) + bias
    weights = torch.softmax(scores, dim=-1)
    return torch.matmul(weights, v), weights


class MultiHeadAttention(nn.Module):
    """MultiHead(X) = Concat(head_1, ..., head_H) W_O with head_h = Attention(X W_Q^h, X W_K^h, X W_V^h) (§3.4.4).

    The Q, K, V projections are one (3d, d) matrix laid out as ``torch.nn.MultiheadAttention``'s ``in_proj``.
    """

    def __init__(self, d_model: int, num_heads: int):
        super().__init__()
        if d_model % num_heads:
            raise ValueError(f"MultiHeadAttention: d_model = {d_model} is not a multiple of num_heads = {num_heads}")
        self.num_heads = num_heads
        self.in_proj = nn.Linear(d_model, 3 * d_model)
        self.out_proj = nn.Linear(d_model, d_model)

    def forward(self, x: torch.Tensor, bias: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, N, d), bias (B, 1, N, N) -> output (B, N, d), weights (B, H, N, N)."""
        b, n, d = x.shape
        qkv = self.in_proj(x).view(b, n, 3, self.num_heads, d // self.num_heads).permute(2, 0, 3, 1, 4)
        out, weights = masked_attention(qkv[0], qkv[1], qkv[2], bias)
        return self.out_proj(out.transpose(1, 2).reshape(b, n, d)), weights


class TransformerLayer(nn.Module):
    """One encoder layer: attention and a ReLU feed-forward, each with a residual and a LayerNorm (§3.4.4).

    Pre-LN (``norm_first``): x + Attn(LN(x)), then x + FF(LN(x)). Post-LN: LN(x + Attn(x)), then LN(x + FF(x)).
    No dropout, no positional encoding (the tokens are an unordered set).
    """

    def __init__(self, d_model: int, num_heads: int, d_ff: int, norm_first: bool = True):
        super().__init__()
        self.norm_first = norm_first
        self.attention = MultiHeadAttention(d_model, num_heads)
        self.feed_forward = nn.Sequential(nn.Linear(d_model, d_ff), nn.ReLU(), nn.Linear(d_ff, d_model))
        self.norm1, self.norm2 = nn.LayerNorm(d_model), nn.LayerNorm(d_model)

    def forward(self, x: torch.Tensor, bias: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """x (B, N, d), bias (B, 1, N, N) -> (B, N, d) and the layer's attention weights (B, H, N, N)."""
        if self.norm_first:
            attended, weights = self.attention(self.norm1(x), bias)
            x = x + attended
            return x + self.feed_forward(self.norm2(x)), weights
        attended, weights = self.attention(x, bias)
        x = self.norm1(x + attended)
        return self.norm2(x + self.feed_forward(x)), weights


class GraphTransformer(nn.Module):
    """L :class:`TransformerLayer` s over a token set, every layer gated by the same mask (§3.4.2).

    With ``norm_first`` a final LayerNorm follows the stack (the usual pre-LN arrangement).
    """

    def __init__(self, num_layers: int, d_model: int, num_heads: int, d_ff: int, norm_first: bool = True):
        super().__init__()
        self.layers = nn.ModuleList(TransformerLayer(d_model, num_heads, d_ff, norm_first) for _ in range(num_layers))
        self.final_norm = nn.LayerNorm(d_model) if norm_first else nn.Identity()

    def forward(self, x: torch.Tensor, allowed: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """x (B, N, d), allowed (B, N, N) bool -> tokens (B, N, d) and each layer's weights (B, H, N, N)."""
        bias = attention_bias(allowed, x.dtype)
        weights = []
        for layer in self.layers:
            x, w = layer(x, bias)
            weights.append(w)
        return self.final_norm(x), weights
