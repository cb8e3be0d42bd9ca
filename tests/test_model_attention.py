"""Graph-gated attention and the scene encoders (training.attention, training.encoders; paper §3.4.2, §3.4.4).

References: torch's own ``scaled_dot_product_attention`` and ``TransformerEncoderLayer`` with the same weights and
mask; a brute-force loop for the mask; boolean reachability on the graph for what an edge can influence; a
one-token scene for the zero-entity case.
"""

import itertools

import pytest
import torch
import torch.nn.functional as F

from training.attention import TransformerLayer, attention_bias, graph_attention_mask, masked_attention
from training.encoders import FlatEncoder, GraphGatedEncoder, MessagePassingEncoder
from training.model_config import ModelConfig

torch.set_num_threads(1)

N, ENTITY, STATE = 7, 16, 12
SMALL = ModelConfig(d_model=16, num_heads=2, d_ff=32, obs_hidden=8, flat_hidden=16)


def random_mask(generator: torch.Generator, batch: int, n: int, p: float = 0.4) -> torch.Tensor:
    """A random (B, N, N) bool mask with self-loops (every row allows a key)."""
    return (torch.rand(batch, n, n, generator=generator) < p) | torch.eye(n, dtype=torch.bool)


def scene(generator: torch.Generator, batch: int = 3, dtype=torch.float64):
    """z_state, entities, entity_mask (slot 0 valid, two invalid slots), a symmetric adjacency with self-loops."""
    z_state = torch.randn(batch, STATE, generator=generator, dtype=dtype)
    entities = torch.randn(batch, N, ENTITY, generator=generator, dtype=dtype)
    mask = torch.ones(batch, N, dtype=torch.bool)
    mask[:, [3, 5]] = False
    entities[~mask] = 0.0  # as the core writes empty slots
    upper = torch.rand(batch, N, N, generator=generator) < 0.35
    adjacency = (upper | upper.transpose(1, 2)) & mask[:, :, None] & mask[:, None, :]
    return z_state, entities, mask, adjacency | torch.eye(N, dtype=torch.bool)


def encoder(kind: str, config: ModelConfig = SMALL, dtype=torch.float64):
    torch.manual_seed(0)
    cls = {"ggt": GraphGatedEncoder, "gnn": MessagePassingEncoder}[kind]
    return cls(ENTITY, STATE, config).to(dtype)


@pytest.mark.parametrize("dtype, tol", [(torch.float32, 1e-6), (torch.float64, 1e-12)])
def test_explicit_attention_equals_scaled_dot_product_attention(dtype, tol):
    g = torch.Generator().manual_seed(1)
    q, k, v = (torch.randn(3, 4, 9, 8, generator=g, dtype=dtype) for _ in range(3))
    allowed = random_mask(g, 3, 9)
    out, weights = masked_attention(q, k, v, attention_bias(allowed, dtype))
    reference = F.scaled_dot_product_attention(q, k, v, attn_mask=allowed.unsqueeze(1))  # True = may attend
    torch.testing.assert_close(out, reference, atol=tol, rtol=0)
    assert (weights[~allowed.unsqueeze(1).expand_as(weights)] == 0).all()  # exactly 0 off the graph
    torch.testing.assert_close(weights.sum(-1), torch.ones(3, 4, 9, dtype=dtype), atol=tol, rtol=0)


@pytest.mark.parametrize("norm_first", [True, False])
def test_transformer_layer_equals_torch_encoder_layer(norm_first):
    """Same weights, same mask: our explicit layer and torch.nn.TransformerEncoderLayer (ReLU, no dropout)."""
    torch.manual_seed(2)
    d, heads, d_ff = 16, 4, 24
    ours = TransformerLayer(d, heads, d_ff, norm_first).double()
    theirs = torch.nn.TransformerEncoderLayer(d, heads, d_ff, dropout=0.0, batch_first=True,
                                              norm_first=norm_first).double()
    with torch.no_grad():
        theirs.self_attn.in_proj_weight.copy_(ours.attention.in_proj.weight)
        theirs.self_attn.in_proj_bias.copy_(ours.attention.in_proj.bias)
        theirs.self_attn.out_proj.load_state_dict(ours.attention.out_proj.state_dict())
        theirs.linear1.load_state_dict(ours.feed_forward[0].state_dict())
        theirs.linear2.load_state_dict(ours.feed_forward[2].state_dict())
        theirs.norm1.load_state_dict(ours.norm1.state_dict())
        theirs.norm2.load_state_dict(ours.norm2.state_dict())
    g = torch.Generator().manual_seed(3)
    x = torch.randn(2, 6, d, generator=g, dtype=torch.float64)
    allowed = random_mask(g, 2, 6)
    out, _ = ours(x, attention_bias(allowed, torch.float64))
    # torch's float mask is added to the scores, one (N, N) per batch x head
    reference = theirs(x, src_mask=attention_bias(allowed, torch.float64).repeat(1, heads, 1, 1).flatten(0, 1))
    torch.testing.assert_close(out, reference, atol=1e-12, rtol=0)


def test_graph_attention_mask_against_a_loop():
    g = torch.Generator().manual_seed(4)
    adjacency = torch.rand(2, N, N, generator=g) < 0.5
    valid = torch.rand(2, N, generator=g) < 0.6
    for full in (False, True):
        allowed = graph_attention_mask(adjacency, valid, full)
        for b, i, j in itertools.product(range(2), range(N), range(N)):
            expected = i == j or (bool(valid[b, i]) and bool(valid[b, j]) and (full or bool(adjacency[b, i, j])))
            assert bool(allowed[b, i, j]) == expected, (full, b, i, j)


def reach(allowed: torch.Tensor, hops: int) -> torch.Tensor:
    """reach[k, i]: token i is within ``hops`` steps of query k along allowed edges (self-loops included)."""
    result = torch.eye(allowed.shape[-1], dtype=torch.bool)
    for _ in range(hops):
        result = (result.double() @ allowed.double() > 0) | result
    return result


@pytest.mark.parametrize("kind", ["ggt", "gnn"])
@pytest.mark.parametrize("layers", [1, 2])
def test_removing_an_edge_changes_only_the_tokens_it_reaches(kind, layers):
    """Drop the directed edge i -> j (query i no longer reads key j): after L layers only the tokens that reach i
    within L - 1 hops may change, and token i must (the gate is not a no-op, nor transposed)."""
    model = encoder(kind, SMALL.replace(num_layers=layers))
    g = torch.Generator().manual_seed(5)
    z_state, entities, mask, adjacency = scene(g, batch=1)
    i, j = next((i, j) for i, j in itertools.product(range(1, N), range(N))
                if i != j and adjacency[0, i, j] and reach(adjacency[0], 1)[:, i].sum() < N)
    cut = adjacency.clone()
    cut[0, i, j] = False
    with torch.no_grad():
        before, _, valid = model.encode_tokens(z_state, entities, mask, adjacency)
        after, _, _ = model.encode_tokens(z_state, entities, mask, cut)
    changed = ((before - after).abs().amax(-1) > 1e-9)[0]
    may_change = reach(graph_attention_mask(cut, valid)[0], layers - 1)[:, i]
    assert changed[i], "the edge was removed but token i did not change"
    assert not (changed & ~may_change).any(), f"tokens {torch.where(changed & ~may_change)[0].tolist()} changed"
    unchanged = ~may_change
    torch.testing.assert_close(before[0, unchanged], after[0, unchanged], atol=1e-12, rtol=0)


@pytest.mark.parametrize("kind", ["ggt", "gnn"])
def test_full_attention_ignores_the_adjacency(kind):
    model = encoder(kind, SMALL.replace(attention="full"))
    g = torch.Generator().manual_seed(6)
    z_state, entities, mask, adjacency = scene(g)
    with torch.no_grad():
        a, _ = model(z_state, entities, mask, adjacency)
        b, _ = model(z_state, entities, mask, torch.eye(N, dtype=torch.bool).expand(3, N, N))
    torch.testing.assert_close(a, b, atol=1e-12, rtol=0)


@pytest.mark.parametrize("kind, attention", [("ggt", "trg"), ("ggt", "full"), ("gnn", "trg"), ("mlp", "trg")])
def test_padded_tokens_never_affect_the_output(kind, attention):
    """Garbage (huge values, NaN) in empty slots and edges to them in the adjacency change nothing."""
    config = SMALL.replace(attention=attention)
    model = FlatEncoder(N, ENTITY, config).double() if kind == "mlp" else encoder(kind, config)
    g = torch.Generator().manual_seed(7)
    z_state, entities, mask, adjacency = scene(g)
    dirty_entities = entities.clone()
    dirty_entities[~mask] = 1e6 * torch.randn(int((~mask).sum()), ENTITY, generator=g, dtype=torch.float64)
    dirty_entities[0, 3, 2] = float("nan")
    dirty_adjacency = adjacency | ~mask[:, :, None] | ~mask[:, None, :]  # every empty slot linked to everything
    with torch.no_grad():
        clean, _ = model(z_state, entities, mask, adjacency)
        dirty, _ = model(z_state, dirty_entities, mask, dirty_adjacency)
    assert torch.isfinite(dirty).all()
    torch.testing.assert_close(clean, dirty, atol=1e-12, rtol=0)


@pytest.mark.parametrize("kind", ["ggt", "gnn", "mlp"])
def test_zero_entity_scene_is_finite_and_equals_the_ego_alone(kind):
    """No valid slot at all (not even the ego flag, as in rsl-rl's zero-padded steps): slot 0 is forced valid, so
    the output is finite and equals that of a one-token scene of the ego; gradients are finite."""
    g = torch.Generator().manual_seed(8)
    z_state, entities, _, _ = scene(g)
    entities.requires_grad_(True)
    none = torch.zeros(3, N, dtype=torch.bool)
    if kind == "mlp":
        model = FlatEncoder(N, ENTITY, SMALL).double()
        out, _ = model(z_state, entities, none, none[:, :, None] & none[:, None, :])
    else:
        model = encoder(kind)
        out, _ = model(z_state, entities, none, torch.zeros(3, N, N, dtype=torch.bool))
        ego = torch.ones(3, 1, dtype=torch.bool)  # the ego flagged valid, as the core flags it
        alone, _ = model(z_state, entities[:, :1], ego, ego[:, :, None])
        torch.testing.assert_close(out, alone, atol=1e-12, rtol=0)
    assert torch.isfinite(out).all()
    out.sum().backward()
    assert torch.isfinite(entities.grad).all()
    assert (entities.grad[:, 1:] == 0).all()  # empty slots get no gradient
