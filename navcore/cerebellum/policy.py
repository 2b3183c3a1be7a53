"""PointNet encoder, SAC actor and twin critics; a numpy forward pass for inference.

One encoder is shared by the actor and both critics. It learns through the
critic loss only; the actor reads its features without gradient. The issue's
prior experiment found this ~3x faster than separate encoders at the same
success, which is what lets the training fit on two shared CPU cores.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from navcore.cerebellum.features import BETA_MAX, DENOM_MIN, POINT_DIM, STATE_DIM

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0  # the usual SAC clamp (CleanRL / SpinningUp)


@dataclass(frozen=True)
class NetConfig:
    point_hidden: int = 32  # 6-32-64 per-point MLP: issue 5's prior experiment
    point_out: int = 64
    hidden: int = 256  # actor / critic MLP width (SAC's standard 256)
    beta_init: float = 0.05  # m


class PointEncoder(nn.Module):
    """(B, K) bearings + distances and (B, 3) body dims -> (B, point_out), invariant to order and K."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        # beta = BETA_MAX * sigmoid(raw): always in (0, BETA_MAX)
        p = cfg.beta_init / BETA_MAX
        self.beta_raw = nn.Parameter(torch.tensor(math.log(p / (1 - p))))
        self.mlp = nn.Sequential(
            nn.Linear(POINT_DIM, cfg.point_hidden), nn.ReLU(),
            nn.Linear(cfg.point_hidden, cfg.point_out), nn.ReLU(),
        )

    @property
    def beta(self) -> torch.Tensor:
        return BETA_MAX * torch.sigmoid(self.beta_raw)

    def point_features(self, phi: torch.Tensor, d: torch.Tensor, dims: torch.Tensor) -> torch.Tensor:
        inv = 1.0 / torch.clamp(d - self.beta, min=DENOM_MIN)
        dims_b = dims[:, None, :].expand(-1, phi.shape[1], -1)
        return torch.cat([torch.sin(phi)[..., None], torch.cos(phi)[..., None], inv[..., None], dims_b], dim=-1)

    def forward(self, phi: torch.Tensor, d: torch.Tensor, dims: torch.Tensor) -> torch.Tensor:
        return self.mlp(self.point_features(phi, d, dims)).max(dim=1).values


def _mlp(n_in: int, hidden: int, n_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(n_in, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, n_out))


class Actor(nn.Module):
    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.net = _mlp(cfg.point_out + STATE_DIM, cfg.hidden, 4)

    def forward(self, feat: torch.Tensor, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.net(torch.cat([feat, state], dim=-1))
        mean, log_std = out[:, :2], out[:, 2:]
        return mean, torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, feat: torch.Tensor, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A tanh-squashed Gaussian action in [-1, 1]^2 and its log-probability."""
        mean, log_std = self(feat, state)
        std = log_std.exp()
        u = mean + std * torch.randn_like(mean)
        a = torch.tanh(u)
        logp = (-0.5 * ((u - mean) / std) ** 2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        logp = logp - (2 * (math.log(2) - u - nn.functional.softplus(-2 * u))).sum(-1)
        return a, logp


class TwinCritic(nn.Module):
    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.q1 = _mlp(cfg.point_out + STATE_DIM + 2, cfg.hidden, 1)
        self.q2 = _mlp(cfg.point_out + STATE_DIM + 2, cfg.hidden, 1)

    def forward(self, feat: torch.Tensor, state: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = torch.cat([feat, state, action], dim=-1)
        return self.q1(x)[:, 0], self.q2(x)[:, 0]


# --------------------------------------------------------------------------- inference


def export_actor(encoder: PointEncoder, actor: Actor, path: Path, cfg: NetConfig) -> None:
    """Save what inference needs (encoder + actor mean) as float32 .npz."""
    arrays = {"beta": np.array(float(encoder.beta.detach()), dtype=np.float32)}
    linears = [m for m in encoder.mlp if isinstance(m, nn.Linear)] + [m for m in actor.net if isinstance(m, nn.Linear)]
    for k, lin in enumerate(linears):
        arrays[f"W{k}"] = lin.weight.detach().numpy().T.astype(np.float32).copy()
        arrays[f"b{k}"] = lin.bias.detach().numpy().astype(np.float32).copy()
    arrays["config"] = np.array(str(asdict(cfg)))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)


class WeightsError(ValueError):
    """An ``.npz`` that is not an exported actor of this network's shape."""


def load_actor(encoder: PointEncoder, actor: Actor, path: Path) -> None:
    """The inverse of :func:`export_actor`: load an exported ``.npz`` into a torch encoder and actor of the
    same shape (a fine-tune's starting point); a clear error when the shapes differ."""
    linears = [m for m in encoder.mlp if isinstance(m, nn.Linear)] + [m for m in actor.net if isinstance(m, nn.Linear)]
    try:
        with np.load(path) as z:
            arrays = [(z[f"W{k}"].T, z[f"b{k}"]) for k in range(len(linears))]
            beta = float(z["beta"])
    except (OSError, ValueError, KeyError, AttributeError) as exc:  # not an npz, or not an exported actor
        raise WeightsError(f"{path}: not an exported policy.npz ({exc})") from None
    for k, (lin, (w, b)) in enumerate(zip(linears, arrays, strict=True)):  # check every layer before changing any
        if w.shape != tuple(lin.weight.shape) or b.shape != tuple(lin.bias.shape):
            raise WeightsError(f"{path}: layer {k} is {w.shape}, the network's is {tuple(lin.weight.shape)}")
    with torch.no_grad():
        for lin, (w, b) in zip(linears, arrays, strict=True):
            lin.weight.copy_(torch.from_numpy(np.ascontiguousarray(w, dtype=np.float32)))
            lin.bias.copy_(torch.from_numpy(b.astype(np.float32)))
    p = min(max(beta / BETA_MAX, 1e-6), 1 - 1e-6)
    with torch.no_grad():
        encoder.beta_raw.copy_(torch.tensor(math.log(p / (1 - p))))


class NumpyPolicy:
    """The deterministic actor (tanh of the mean) in plain numpy: ~0.1 ms per call on one thread."""

    def __init__(self, path: str | Path):
        with np.load(path) as z:
            self.beta = float(z["beta"])
            self.W = [z[f"W{k}"].astype(np.float64) for k in range(5)]
            self.b = [z[f"b{k}"].astype(np.float64) for k in range(5)]

    def encode(self, phi: np.ndarray, d: np.ndarray, dims: np.ndarray) -> np.ndarray:
        """One robot: (K,) points, (3,) dims -> (point_out,) pooled feature."""
        inv = 1.0 / np.maximum(d - self.beta, DENOM_MIN)
        # the three body columns are the same for every point: fold them into the bias
        w0 = self.W[0]
        bias0 = self.b[0] + dims @ w0[3:]
        h = np.sin(phi)[:, None] * w0[0] + np.cos(phi)[:, None] * w0[1] + inv[:, None] * w0[2] + bias0
        np.maximum(h, 0.0, out=h)
        h = h @ self.W[1] + self.b[1]
        np.maximum(h, 0.0, out=h)
        return h.max(axis=0)

    def act(self, phi: np.ndarray, d: np.ndarray, dims: np.ndarray, state: np.ndarray) -> np.ndarray:
        x = np.concatenate([self.encode(phi, d, dims), state])
        x = np.maximum(x @ self.W[2] + self.b[2], 0.0)
        x = np.maximum(x @ self.W[3] + self.b[3], 0.0)
        out = x @ self.W[4] + self.b[4]
        return np.tanh(out[:2])
