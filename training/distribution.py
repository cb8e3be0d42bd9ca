"""The Gaussian actor's distribution with a learned, bounded, state-independent std (paper §3.4.4: Gaussian actor).

std = std_min + (std_max - std_min) * sigmoid(theta), one theta per action: smooth in theta, never outside
(std_min, std_max), and, unlike a clamp, never stuck at a bound with a zero gradient. Everything else (sampling,
log-probabilities, entropy, KL, the deterministic mean for export) is rsl-rl's ``GaussianDistribution``.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
from rsl_rl.modules.distribution import Distribution, GaussianDistribution
from torch.distributions import Normal

from usv_mj.validation import check_range


class BoundedGaussianDistribution(GaussianDistribution):
    """Diagonal Gaussian over the actions; plugged into an rsl-rl model by ``distribution_cfg["class_name"]``.

    Args:
        output_dim: Number of actions.
        init_std: Initial std, strictly inside ``std_range``.
        std_range: ``(std_min, std_max)``, ``0 < std_min < std_max``.
        learn_std: Learn theta (else the std stays ``init_std``).
    """

    def __init__(self, output_dim: int, init_std: float = 0.5,
                 std_range: tuple[float, float] | list[float] = (0.05, 1.0), learn_std: bool = True) -> None:
        Distribution.__init__(self, output_dim)  # not GaussianDistribution's: it would add an unused std parameter
        low, high = (float(v) for v in std_range)
        check_range("BoundedGaussianDistribution", "std_range[0]", low, 0.0, math.inf, low_open=True)
        check_range("BoundedGaussianDistribution", "std_range[1]", high, low, math.inf, low_open=True)
        check_range("BoundedGaussianDistribution", "init_std", init_std, low, high, low_open=True, high_open=True)
        self.std_range = [low, high]
        fraction = (init_std - low) / (high - low)
        theta = math.log(fraction / (1.0 - fraction))
        self.std_logit = nn.Parameter(torch.full((output_dim,), theta), requires_grad=learn_std)
        self._distribution: Normal | None = None
        Normal.set_default_validate_args(False)

    def current_std(self) -> torch.Tensor:
        """The std (output_dim,) the parameters give now."""
        low, high = self.std_range
        return low + (high - low) * torch.sigmoid(self.std_logit)

    def update(self, mlp_output: torch.Tensor) -> None:
        """The distribution for the head's output, the mean (..., output_dim)."""
        self._distribution = Normal(mlp_output, self.current_std().expand_as(mlp_output))
