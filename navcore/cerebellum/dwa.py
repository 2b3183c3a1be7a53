"""The Dynamic Window Approach (Fox, Burgard & Thrun 1997): the paper's classical baseline.

Written to be a strong baseline, not a straw man:

- **full velocity window**: target velocities are sampled over the whole
  [0, v_max] x [-w_max, w_max] box, not only what one period reaches;
- **acceleration-aware trajectories**: each rollout ramps from the current
  (v, w) toward its target at a_v_max / a_w_max, so a fast body that must
  brake sees where braking really ends;
- **look-ahead that scales with speed**: each rollout lasts ``horizon_base``
  plus its own stopping time, so faster candidates look further;
- **footprint-aware clearance**: distances are to the body rectangle
  [L_front, L_rear, W], not to a circle around it;
- vectorised over all samples, time steps and obstacle points at once.

Scoring (larger is better) over admissible rollouts (clearance > ``safety``
along the whole rollout): ``w_progress`` x distance gained toward the goal,
``w_heading`` x alignment of the final heading with the goal, ``w_clearance``
x min(clearance, ``clearance_cap``), ``w_speed`` x v / v_max.
Weights were tuned on validation maps (procedural seeds 1000-1019, see
docs/cerebellum.md), not on the benchmark maps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navcore.cerebellum.world import DT, accel_limited


@dataclass(frozen=True)
class DWAConfig:
    v_samples: int = 7  # target speeds over [0, v_max]
    w_samples: int = 15  # target turn rates over [-w_max, w_max]
    sim_dt: float = 0.25  # s between rollout poses (12 cm apart at 0.5 m/s, under the footprint sampling)
    horizon_base: float = 1.5  # s, plus each rollout's stopping time
    horizon_max: float = 3.5  # s
    # m, minimum admissible clearance. Tuned: 0.03 beat 0.06 (0.85 vs 0.60 success); with the exact scan
    # (benchmarks/tune_dwa.py --safety, 5 bodies x 20 episodes) 0.015 got 0.93 success (1 collision),
    # 0.02 and 0.03 0.89 (none); again after the scan stopped reading short beside grazed corners: 0.015 0.91
    # (none), 0.02 0.87, 0.03 0.85 (benchmarks/results/dwa_tuning_corner_scan.json)
    safety: float = 0.015
    clearance_cap: float = 0.5  # m; more clearance than this earns nothing
    w_progress: float = 1.0
    w_heading: float = 0.1  # tuned over {0.1, 0.4}
    w_clearance: float = 0.6  # tuned over {0.2, 0.6}: 0.95 vs 0.85 validation success, no collisions
    w_speed: float = 0.2
    max_points: int = 180  # nearest point per 2 deg sector (the DRL planner pools 4 deg sectors)
    grid_res: float = 0.04  # m, cell of the local distance field the footprint is checked against


class DWA:
    """Vectorised DWA for one rectangular body. ``plan`` returns the next (v, w)."""

    def __init__(self, dims: np.ndarray, limits: np.ndarray, cfg: DWAConfig = DWAConfig(), dt: float = DT,
                 disc: float | None = None):
        self.lf, self.lr, self.wh = (float(x) for x in dims)
        self.disc = disc  # a disc body of this radius (the habitat body) instead of the rectangle
        self.limits = np.asarray(limits, dtype=np.float64)
        self.cfg, self.dt = cfg, dt
        v_max, w_max = self.limits[0], self.limits[1]
        vs = np.linspace(0.0, v_max, cfg.v_samples)
        ws = np.linspace(-w_max, w_max, cfg.w_samples)
        self.targets = np.stack(np.meshgrid(vs, ws, indexing="ij"), -1).reshape(-1, 2)
        self.n_steps = int(np.ceil(cfg.horizon_max / cfg.sim_dt))
        self._samples: np.ndarray | None = None

    def rollouts(self, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Poses (S, T, 3) in the current robot frame, a (S, T) mask of steps inside each horizon, first commands (S, 2)."""
        cfg, lim = self.cfg, self.limits
        vel = np.asarray(vel, dtype=np.float64)
        first = accel_limited(self.targets, np.broadcast_to(vel, self.targets.shape), lim, self.dt)
        # the velocity ramps from the first command toward the target at the acceleration limits:
        # after k rollout steps it has moved by at most a * k * sim_dt (closed form of repeated clipping)
        k = np.arange(self.n_steps)[None, :] * cfg.sim_dt
        v = first[:, :1] + np.clip(self.targets[:, :1] - first[:, :1], -lim[2] * k, lim[2] * k)
        w = first[:, 1:] + np.clip(self.targets[:, 1:] - first[:, 1:], -lim[3] * k, lim[3] * k)
        th_end = np.cumsum(w * cfg.sim_dt, axis=1)
        th_mid = th_end - 0.5 * w * cfg.sim_dt  # midpoint heading of each step
        x = np.cumsum(v * cfg.sim_dt * np.cos(th_mid), axis=1)
        y = np.cumsum(v * cfg.sim_dt * np.sin(th_mid), axis=1)
        poses = np.stack([x, y, th_end], -1)
        horizon = np.minimum(cfg.horizon_base + self.targets[:, 0] / lim[2], cfg.horizon_max)
        mask = (np.arange(1, self.n_steps + 1)[None] * cfg.sim_dt) <= horizon[:, None] + 1e-9
        return poses, mask, first

    def _body_samples(self) -> np.ndarray:
        """Footprint sample points (K, 2): the perimeter every <= 2 x safety and an interior lattice."""
        step = 2.0 * self.cfg.safety
        length, width = self.lf + self.lr, 2 * self.wh
        nx, ny = max(2, int(np.ceil(length / step)) + 1), max(2, int(np.ceil(width / step)) + 1)
        xs, ys = np.linspace(-self.lr, self.lf, nx), np.linspace(-self.wh, self.wh, ny)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], 1)
        if self.disc is not None:
            r = self.disc
            ang = np.linspace(0.0, 2 * np.pi, max(16, int(np.ceil(2 * np.pi * r / step))), endpoint=False)
            inner = pts[np.hypot(pts[:, 0], pts[:, 1]) <= r]
            pts = np.vstack([inner, np.stack([r * np.cos(ang), r * np.sin(ang)], 1)])
        return pts

    def clearance(self, poses: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(S, T) approximate distance from the body at each rollout pose to the nearest point.

        The points are rasterised into a robot-centred distance field (cell
        ``grid_res``) and the footprint samples look it up: ~10x cheaper than
        rectangle distances to every point, within ~grid_res of them.
        """
        if len(points) == 0:
            return np.full(poses.shape[:2], np.inf)
        import cv2

        res = self.cfg.grid_res
        half = float(np.abs(poses[..., :2]).max()) + max(self.lf, self.lr, self.wh) + self.cfg.clearance_cap + 2 * res
        n = int(np.ceil(2 * half / res))
        ij = np.floor((points + half) / res).astype(np.int64)
        ok = (ij >= 0).all(1) & (ij < n).all(1)
        free = np.ones((n, n), np.uint8)
        free[ij[ok, 1], ij[ok, 0]] = 0
        if free.all():
            return np.full(poses.shape[:2], np.inf)
        dist = (cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) * res - 0.5 * res).ravel()
        if self._samples is None:
            self._samples = self._body_samples().astype(np.float32)
        bx, by = self._samples[:, 0], self._samples[:, 1]
        p = poses.astype(np.float32)
        x, y, th = p[..., 0:1], p[..., 1:2], p[..., 2:3]
        c, s = np.cos(th), np.sin(th)
        inv = np.float32(1.0 / res)
        # cell indices of every footprint sample at every rollout pose, (S, T, K)
        j = ((x + c * bx - s * by + half) * inv).astype(np.int32)
        i = ((y + s * bx + c * by + half) * inv).astype(np.int32)
        np.clip(j, 0, n - 1, out=j)
        np.clip(i, 0, n - 1, out=i)
        return dist[i * n + j].min(axis=-1)

    def plan(self, points: np.ndarray, goal: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Robot-frame obstacle points (N, 2), robot-frame goal (2,), current (v, w) -> command (v, w)."""
        cfg = self.cfg
        poses, mask, first = self.rollouts(vel)
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        reach = self.limits[0] * cfg.horizon_max + max(self.lf, self.lr, self.wh) + cfg.clearance_cap
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < reach]
        clear = np.where(mask, self.clearance(poses, pts), np.inf).min(axis=1)
        last = np.maximum(mask.sum(axis=1) - 1, 0)
        end = poses[np.arange(len(poses)), last]
        g_dist0 = float(np.hypot(goal[0], goal[1]))
        g_dist = np.hypot(goal[0] - end[:, 0], goal[1] - end[:, 1])
        heading_err = np.abs(np.angle(np.exp(1j * (np.arctan2(goal[1] - end[:, 1], goal[0] - end[:, 0]) - end[:, 2]))))
        score = (cfg.w_progress * (g_dist0 - g_dist)
                 + cfg.w_heading * (1.0 - heading_err / np.pi)
                 + cfg.w_clearance * np.minimum(clear, cfg.clearance_cap)
                 + cfg.w_speed * self.targets[:, 0] / self.limits[0])
        ok = clear > cfg.safety
        # standing still is never the answer while anything else is safe: it is DWA's classic trap
        parked = (self.targets[:, 0] == 0.0) & (self.targets[:, 1] == 0.0)
        if (ok & ~parked).any():
            ok &= ~parked
        if not ok.any():
            # boxed in: turn in place toward the freer side if that is safe, else brake
            turn = self.targets[:, 0] == 0.0
            best = int(np.argmax(np.where(turn, clear, -np.inf)))
            if clear[best] > 0.0:
                return first[best]
            return accel_limited(np.zeros(2), np.asarray(vel, dtype=np.float64), self.limits, self.dt)
        return first[int(np.argmax(np.where(ok, score, -np.inf)))]
