"""Counter-based random numbers, vectorized over sims.

Every stochastic quantity of the batched core (domain randomisation, sensor noise, gusts, current
variation) is a pure function of ``(seed, stream, sim id, counter)``, hashed with SplitMix64 (Steele
et al. 2014). Sim i therefore sees the same numbers whether it runs alone (B = 1) or inside a batch of
1024, and no Python loop over sims is needed to keep per-sim streams apart.
"""

from __future__ import annotations

import zlib

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _splitmix64(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        z = x + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        return z ^ (z >> np.uint64(31))


def stream_key(seed: int, stream: str) -> np.uint64:
    """A 64-bit key for the named stream of a seed."""
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed = {seed!r} must be a non-negative integer")
    return _splitmix64(np.uint64(seed) ^ np.uint64(zlib.crc32(stream.encode()) << 32))


def uniform(key: np.uint64, sim_ids: np.ndarray, counter: int | np.ndarray, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Uniform numbers in [0, 1), shape (len(sim_ids), *shape), one independent stream per sim.

    ``counter`` is a scalar or one counter per sim (e.g. the sim's episode or step index).
    """
    sim_ids = np.asarray(sim_ids, dtype=np.uint64)
    counter = np.asarray(counter, dtype=np.uint64)
    size = int(np.prod(shape, dtype=np.int64)) if shape else 1
    lanes = np.arange(size, dtype=np.uint64)
    with np.errstate(over="ignore"):
        x = _splitmix64(key ^ _splitmix64(sim_ids * np.uint64(0x100000001B3) + counter))
        bits = _splitmix64(x[:, None] + lanes[None, :] * _GOLDEN)
    values = (bits >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)
    return values.reshape((len(sim_ids), *shape))


def normal(key: np.uint64, sim_ids: np.ndarray, counter: int | np.ndarray, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Standard normal numbers (Box-Muller), shape (len(sim_ids), *shape)."""
    u = uniform(key, sim_ids, counter, (2, *shape))
    u1 = 1.0 - u[:, 0]  # (0, 1]
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u[:, 1])
