"""bf16 network passes over fp32 master weights (``--precision bf16``, docs/learners.md).

A network's passes multiply by :meth:`MasterWeights.pass_weights`: its fp32 parameters,
or, inside :func:`bf16_passes`, persistent bf16 copies of them. The copies are made once
and refreshed in place after every change of the parameters (an optimiser step, the
Polyak step, a loaded checkpoint), so a pass casts no weights: autocast would cast every
weight at every use and every gradient back. The copies' gradients move to the fp32
parameters before the optimiser's step, which, like the Adam moments, the targets and
the losses, stays fp32. Without copies (``fp32``) the passes read the parameters
themselves: the same kernels as before, bit for bit.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import TypeVar

import torch
from torch import nn

LOW_PRECISION = torch.bfloat16
_Network = TypeVar("_Network", bound="MasterWeights")


def full_precision(x: torch.Tensor) -> torch.Tensor:
    """A bf16 network output as fp32, for the squashing, densities, targets and losses;
    any other tensor unchanged."""
    return x.float() if x.dtype == LOW_PRECISION else x


class MasterWeights(nn.Module):
    """A network whose passes can run on bf16 copies of its fp32 parameters."""

    def __init__(self) -> None:
        super().__init__()
        self._copies: list[torch.Tensor] = []
        self.use_copies = False
        """Set by :func:`bf16_passes`: passes read the bf16 copies."""

    def keep_bf16_copies(self) -> None:
        """Makes the persistent bf16 copies (after the network is on its device)."""
        self._copies = [p.detach().to(LOW_PRECISION).requires_grad_(p.requires_grad) for p in self.parameters()]

    def pass_weights(self) -> list[torch.Tensor]:
        """What the passes multiply by, in :meth:`parameters` order."""
        return self._copies if self.use_copies else list(self.parameters())

    def gradient_weights(self) -> list[torch.Tensor]:
        """What the update's passes take weight gradients for: the bf16 copies where they are
        kept, else the parameters (in :meth:`parameters` order)."""
        return self._copies or list(self.parameters())

    @torch.no_grad()
    def refresh_bf16_copies(self) -> None:
        """The copies rounded again from the parameters, in place (no-op without copies)."""
        if self._copies:
            torch._foreach_copy_(self._copies, list(self.parameters()))

    def move_grads_to_master(self) -> None:
        """The copies' gradients, as fp32, become the parameters' (no-op without copies)."""
        for p, c in zip(self.parameters(), self._copies):
            if c.grad is not None:
                p.grad = c.grad.float()
                c.grad = None

    def requires_grad_(self: _Network, requires_grad: bool = True) -> _Network:
        """Freezes or unfreezes the parameters and their copies together."""
        super().requires_grad_(requires_grad)
        for c in self._copies:
            c.requires_grad_(requires_grad)
        return self


@contextmanager
def bf16_passes(*networks: MasterWeights) -> Iterator[None]:
    """The networks' passes inside run on their bf16 copies; activations are bf16 too."""
    for n in networks:
        n.use_copies = True
    try:
        yield
    finally:
        for n in networks:
            n.use_copies = False
