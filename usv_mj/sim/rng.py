"""Counter-based random numbers, vectorized over sims.

Every stochastic quantity of the batched core (domain randomisation, sensor noise, gusts, current
variation) is a pure function of ``(seed, stream, sim id, counter)``, hashed with SplitMix64 (Steele
et al. 2014). Sim i therefore sees the same numbers whether it runs alone (B = 1) or inside a batch of
1024, and no Python loop over sims is needed to keep per-sim streams apart.

Number ``l`` (a "lane": the flat index into the requested shape) of sim i at counter c is

    x = mix(key ^ mix(i * 0x100000001B3 + c)),    bits = mix(x + l * GOLDEN),    U = (bits >> 11) / 2^53

with ``mix`` the SplitMix64 finaliser (all arithmetic modulo 2^64). A standard normal of shape S is
Box-Muller on the uniforms of shape (2, *S): N = sqrt(-2 log(1 - U_l)) cos(2 pi U_{size(S) + l}).
The draws run in compiled loops (:func:`usv_mj.jit.njit`); ``stream_key`` stays numpy.
"""

from __future__ import annotations

import zlib

import numpy as np

from usv_mj.jit import njit, njit_inline

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_SIM_STRIDE = np.uint64(0x100000001B3)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2^-53


def _splitmix64(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        z = x + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        return z ^ (z >> np.uint64(31))


@njit_inline
def _mix(x):
    """SplitMix64 of one uint64 (the same arithmetic as :func:`_splitmix64`)."""
    z = x + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


@njit
def _uniform_kernel(key, sim_ids, counters, lanes, out):
    """out[i, k] = U of lane lanes[k] for sim sim_ids[i] at counter counters[i] (uint64 inputs)."""
    for i in range(sim_ids.shape[0]):
        x = _mix(key ^ _mix(sim_ids[i] * _SIM_STRIDE + counters[i]))
        for k in range(lanes.shape[0]):
            out[i, k] = np.float64(_mix(x + lanes[k] * _GOLDEN) >> np.uint64(11)) * _TO_UNIT


@njit
def _normal_kernel(key, sim_ids, counters, size, lanes, out):
    """out[i, k] = Box-Muller normal of lane lanes[k] of a draw of ``size`` numbers (uint64 inputs)."""
    for i in range(sim_ids.shape[0]):
        x = _mix(key ^ _mix(sim_ids[i] * _SIM_STRIDE + counters[i]))
        for k in range(lanes.shape[0]):
            u1 = 1.0 - np.float64(_mix(x + lanes[k] * _GOLDEN) >> np.uint64(11)) * _TO_UNIT  # (0, 1]
            u2 = np.float64(_mix(x + (size + lanes[k]) * _GOLDEN) >> np.uint64(11)) * _TO_UNIT
            out[i, k] = np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


#: Seeds are integers in ``[0, SEED_BOUND)``: :func:`stream_key` puts the seed in the low 32 bits of the key and
#: the stream's CRC-32 in the high 32, so two (seed, stream) pairs never share a key. Every command takes this range.
SEED_BOUND = 2**32


def stream_key(seed: int, stream: str) -> np.uint64:
    """A 64-bit key for the named stream of a seed, ``0 <= seed < SEED_BOUND``."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < SEED_BOUND:
        raise ValueError(f"seed = {seed!r} must be an integer in [0, 2**32)")
    return _splitmix64(np.uint64(seed) ^ np.uint64(zlib.crc32(stream.encode()) << 32))


def _streams(sim_ids, counter) -> tuple[np.ndarray, np.ndarray]:
    sim_ids = np.ascontiguousarray(sim_ids, dtype=np.uint64).reshape(-1)
    counters = np.ascontiguousarray(np.broadcast_to(np.asarray(counter).astype(np.uint64), sim_ids.shape))
    return sim_ids, counters


def uniform(key: np.uint64, sim_ids: np.ndarray, counter: int | np.ndarray, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Uniform numbers in [0, 1), shape (len(sim_ids), *shape), one independent stream per sim.

    ``counter`` is a scalar or one counter per sim (e.g. the sim's episode or step index).
    """
    sim_ids, counters = _streams(sim_ids, counter)
    size = int(np.prod(shape, dtype=np.int64)) if shape else 1
    out = np.empty((len(sim_ids), size))
    _uniform_kernel(np.uint64(key), sim_ids, counters, np.arange(size, dtype=np.uint64), out)
    return out.reshape((len(sim_ids), *shape))


def normal(key: np.uint64, sim_ids: np.ndarray, counter: int | np.ndarray, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Standard normal numbers (Box-Muller), shape (len(sim_ids), *shape)."""
    size = int(np.prod(shape, dtype=np.int64)) if shape else 1
    out = np.empty((len(np.atleast_1d(sim_ids)), size))
    normal_into(key, sim_ids, counter, shape, np.arange(size), out)
    return out.reshape((len(out), *shape))


def normal_into(key: np.uint64, sim_ids: np.ndarray, counter: int | np.ndarray, shape: tuple[int, ...],
                lanes: np.ndarray, out: np.ndarray) -> None:
    """The lanes ``lanes`` (flat indices into ``shape``) of :func:`normal` only, into ``out`` (len(sim_ids),
    len(lanes)).

    Each number equals the one the full draw gives at that lane: a caller that needs part of a draw (e.g.
    the noise of the channels whose sigma is not zero) computes only that part.
    """
    sim_ids, counters = _streams(sim_ids, counter)
    size = int(np.prod(shape, dtype=np.int64)) if shape else 1
    _normal_kernel(np.uint64(key), sim_ids, counters, np.uint64(size),
                   np.ascontiguousarray(lanes, dtype=np.uint64), out)
