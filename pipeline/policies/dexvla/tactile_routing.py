"""Tactile tokens (f^{tac-f}, f^{tac-s} per fingertip) and their routing into the trunk: uniform or gated."""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torch.nn import functional as F  # noqa: N812


class TactileTokenEncoder(nn.Module):
    """One token per fingertip from its resultant force and, optionally, its spatial tactile latent.

    force: (B, F, 3) normalised f^{tac-f}; latent: (B, F, D) normalised f^{tac-s} -> (B, F, dim).
    """

    def __init__(self, n_fingertips: int, latent_dim: int | None, dim: int) -> None:
        super().__init__()
        self.force_proj = nn.Sequential(nn.Linear(3, dim), nn.GELU(), nn.Linear(dim, dim))
        self.latent_proj = nn.Linear(latent_dim, dim) if latent_dim else None
        self.fingertip_embedding = nn.Parameter(torch.randn(1, n_fingertips, dim) * 0.02)

    def forward(self, force: Tensor, latent: Tensor | None = None) -> Tensor:
        tokens = self.force_proj(force) + self.fingertip_embedding
        if self.latent_proj is not None:
            if latent is None:
                raise ValueError("this tactile encoder was built with spatial latents; pass them")
            tokens = tokens + self.latent_proj(latent)
        return tokens


class PhaseGate(nn.Module):
    """A learned scalar gate g in (0, 1) per sample from state and fingertip force.

    The paper found that feeding tactile uniformly into the arm-hand policy hurt (95% -> 82%), and read it
    as phase misalignment: touch matters while grasping and is noise while reaching. The gate sees what
    tells the phases apart without labels (joint state, force vectors and their magnitudes) and is
    trained end to end with the policy loss.
    """

    def __init__(self, state_dim: int, n_fingertips: int, hidden_dim: int, init_logit: float) -> None:
        super().__init__()
        in_dim = state_dim + 4 * n_fingertips  # state, force (F, 3) flattened, |force| (F,)
        self.net = nn.Sequential(nn.Linear(in_dim, hidden_dim), nn.GELU(), nn.Linear(hidden_dim, 1))
        nn.init.constant_(self.net[-1].bias, init_logit)

    def forward(self, force: Tensor, state: Tensor | None) -> Tensor:
        """force: (B, F, 3); state: (B, S) or None -> gate logit (B,)."""
        parts = [force.flatten(1), force.norm(dim=-1)]
        if state is not None:
            parts.insert(0, state)
        return self.net(torch.cat(parts, dim=-1)).squeeze(-1)


class TactileRouting(nn.Module):
    """Turns the routing choice into per-token attention biases for the F tactile tokens.

    uniform: bias 0, tactile tokens are read like any other token (the paper's uniform fusion).
    phase_gated: bias log g, so every reader's attention to tactile tokens is scaled by g;
    g -> 0 removes tactile information from the policy, g = 1 is uniform fusion.
    """

    def __init__(
        self, mode: str, state_dim: int, n_fingertips: int, hidden_dim: int, init_logit: float
    ) -> None:
        super().__init__()
        if mode not in ("uniform", "phase_gated"):
            raise ValueError(f"tactile routing {mode!r}; choose 'uniform' or 'phase_gated'")
        self.mode = mode
        self.n_fingertips = n_fingertips
        self.gate = (
            PhaseGate(state_dim, n_fingertips, hidden_dim, init_logit) if mode == "phase_gated" else None
        )

    def forward(self, force: Tensor, state: Tensor | None) -> tuple[Tensor, Tensor]:
        """force: (B, F, 3); state: (B, S) | None -> key bias (B, F) and gate value (B,) in (0, 1]."""
        b = force.shape[0]
        if self.gate is None:
            return force.new_zeros(b, self.n_fingertips), force.new_ones(b)
        logit = self.gate(force, state)
        return F.logsigmoid(logit)[:, None].expand(b, self.n_fingertips), torch.sigmoid(logit)
