"""A privileged teacher for training the cerebellum: rollouts scored on the true map.

Training only. The teacher sees what the policy never does: the whole map's
distance field and the geodesic distance to the goal (Fast Marching, stored by
:class:`navcore.cerebellum.env.NavEnv` for each episode). It samples
(v, w) targets like DWA, rolls each out with the body's acceleration limits,
rejects rollouts whose footprint comes within ``safety`` of a wall or of a
person (people predicted walking on at their speed), and picks the one that ends
geodesically closest to the goal, with a small bonus for clearance.

Its actions label every state in the replay buffer and the actor gets a
behaviour-cloning term toward them (``TrainConfig.bc_weight``; optionally
only where the critic rates the teacher's action above the actor's own, the
Q-filter of Nair et al. 2018, "Overcoming Exploration in Reinforcement
Learning with Demonstrations"). That gets SAC past the "stand still near
obstacles" optimum; the critic's term stays in the actor's loss, so the
policy is not bound to copy the teacher.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navcore.cerebellum.world import (
    DT,
    accel_limited,
    footprint_samples,
    point_rect_distance,
    sample_edt,
)


@dataclass(frozen=True)
class ExpertConfig:
    v_samples: int = 5  # target speeds over [0, v_max]
    w_samples: int = 9  # target turn rates over [-w_max, w_max]
    sim_dt: float = 0.3  # s between rollout poses
    horizon_base: float = 1.5  # s, plus each rollout's stopping time (as DWA)
    horizon_max: float = 4.2  # s
    safety: float = 0.04  # m, minimum admissible footprint clearance along the rollout
    clearance_cap: float = 0.3  # m; more clearance earns nothing
    w_clearance: float = 0.6  # m of geodesic progress traded per m of clearance
    speed_margin: float = 0.0  # m of extra clearance at full speed (scaled by the rollout's v / v_max)
    people_margin: float = 0.1  # m kept from people on top of ``safety``
    perimeter_points: int = 24  # footprint samples (plus the drive centre)
    # m of score per m of geodesic descent in the direction the rollout ends facing (probed ``heading_probe``
    # ahead): a turn in place toward the way on beats one away from it, so the labels in tight spots turn
    # consistently toward the path instead of flipping sign (which a regressing student averages to zero).
    # Off by default: the shipped DAgger run trained without it; a run continued with 0.3 validated lower
    # (0.78 vs 0.83, though from a different start; docs/cerebellum.md)
    w_heading: float = 0.0
    heading_probe: float = 0.3  # m


class GeodesicExpert:
    """Vectorised over all environments of a :class:`NavEnv`; ``act(env)`` -> normalised actions (E, 2)."""

    def __init__(self, cfg: ExpertConfig = ExpertConfig()):
        self.cfg = cfg
        tv = np.linspace(0.0, 1.0, cfg.v_samples)
        tw = np.linspace(-1.0, 1.0, cfg.w_samples)
        self.grid = np.stack(np.meshgrid(tv, tw, indexing="ij"), -1).reshape(-1, 2)  # (S, 2) in [0,1] x [-1,1]
        self.n_steps = int(np.ceil(cfg.horizon_max / cfg.sim_dt))
        self._perim = np.linspace(0.0, 1.0, cfg.perimeter_points, endpoint=False)

    def act(self, env) -> np.ndarray:
        cfg, w = self.cfg, env.world
        lim = w.limits  # (E, 4)
        targets = np.stack([self.grid[None, :, 0] * lim[:, :1], self.grid[None, :, 1] * lim[:, 1:2]], -1)  # (E, S, 2)
        vel = np.broadcast_to(w.vel[:, None, :], targets.shape)
        first = accel_limited(targets, vel, lim[:, None, :], DT)
        k = np.arange(self.n_steps)[None, None, :] * cfg.sim_dt
        av, aw = lim[:, 2][:, None, None], lim[:, 3][:, None, None]
        v = first[..., :1] + np.clip(targets[..., :1] - first[..., :1], -av * k, av * k)  # (E, S, n)
        om = first[..., 1:] + np.clip(targets[..., 1:] - first[..., 1:], -aw * k, aw * k)
        yaw0 = w.pose[:, 2][:, None, None]
        th_end = yaw0 + np.cumsum(om * cfg.sim_dt, axis=2)
        th_mid = th_end - 0.5 * om * cfg.sim_dt
        x = w.pose[:, 0][:, None, None] + np.cumsum(v * cfg.sim_dt * np.cos(th_mid), axis=2)
        y = w.pose[:, 1][:, None, None] + np.cumsum(v * cfg.sim_dt * np.sin(th_mid), axis=2)
        horizon = np.minimum(cfg.horizon_base + targets[..., 0] / lim[:, 2][:, None], cfg.horizon_max)  # (E, S)
        mask = (np.arange(1, self.n_steps + 1)[None, None] * cfg.sim_dt) <= horizon[..., None] + 1e-9

        # footprint clearance to the map at every rollout pose
        bx, by = footprint_samples(w.body, self._perim)  # (E, K + 1)
        c, s = np.cos(th_end)[..., None], np.sin(th_end)[..., None]
        wx = x[..., None] + c * bx[:, None, None, :] - s * by[:, None, None, :]
        wy = y[..., None] + s * bx[:, None, None, :] + c * by[:, None, None, :]
        clear = sample_edt(w.edt, w.origin, w.res, wx, wy).min(axis=-1)  # (E, S, n)
        if w.p_on.any():  # people walk on along their lines at their speed (bounces ignored)
            t = np.arange(1, self.n_steps + 1) * cfg.sim_dt  # (n,)
            length = np.linalg.norm(w.p_b - w.p_a, axis=-1) + 1e-9  # (E, P)
            ps = np.clip(w.p_s[:, None, :] + (w.p_dir * w.p_speed / length)[:, None, :] * t[None, :, None], 0.0, 1.0)
            pxy = w.p_a[:, None] + (w.p_b - w.p_a)[:, None] * ps[..., None]  # (E, n, P, 2)
            dx = pxy[:, None, :, :, 0] - x[..., None]  # (E, S, n, P)
            dy = pxy[:, None, :, :, 1] - y[..., None]
            ct, st = np.cos(th_end)[..., None], np.sin(th_end)[..., None]
            rx, ry = ct * dx + st * dy, -st * dx + ct * dy
            b = w.body[:, None, None, None, :]
            dp = point_rect_distance(rx, ry, b[..., 0], b[..., 1], b[..., 2]) - w.p_r[:, None, None, :] - cfg.people_margin
            dp = np.where(w.p_on[:, None, None, :], dp, np.inf).min(axis=-1)
            clear = np.minimum(clear, dp)
        clear = np.where(mask, clear, np.inf).min(axis=2)  # (E, S)

        last = np.maximum(mask.sum(axis=2) - 1, 0)
        ex = np.take_along_axis(x, last[..., None], 2)[..., 0]
        ey = np.take_along_axis(y, last[..., None], 2)[..., 0]
        geo = sample_edt(env.geo, w.origin, w.res, ex, ey)  # the geodesic field, looked up like a distance field
        geo = np.where(np.isfinite(geo) & (geo >= 0), geo, 1e3)
        score = -geo + cfg.w_clearance * np.minimum(clear, cfg.clearance_cap)
        if cfg.w_heading > 0.0:  # a second field lookup per rollout: only when the term is on
            eth = np.take_along_axis(th_end, last[..., None], 2)[..., 0]
            ahead = sample_edt(env.geo, w.origin, w.res, ex + cfg.heading_probe * np.cos(eth), ey + cfg.heading_probe * np.sin(eth))
            ahead = np.where(np.isfinite(ahead) & (ahead >= 0), ahead, 1e3)
            descent = np.clip(ahead - geo, -cfg.heading_probe, cfg.heading_probe)  # -probe: facing straight down the field
            descent = descent * np.clip(geo / (2 * cfg.heading_probe), 0.0, 1.0)  # fades out at the goal (no way on there)
            score = score - cfg.w_heading * descent
        # faster rollouts must keep more room: a learner copying the teacher brakes a little late
        ok = clear > cfg.safety + cfg.speed_margin * self.grid[None, :, 0]
        parked = (self.grid[:, 0] == 0.0) & (self.grid[:, 1] == 0.0)
        moving_ok = (ok & ~parked[None]).any(axis=1)
        ok = np.where(moving_ok[:, None], ok & ~parked[None], ok)
        best = np.argmax(np.where(ok, score, -np.inf), axis=1)
        # boxed in: the in-place turn with the most clearance
        turn = self.grid[:, 0] == 0.0
        boxed = np.argmax(np.where(turn[None], clear, -np.inf), axis=1)
        pick = np.where(ok.any(axis=1), best, boxed)
        g = self.grid[pick]
        return np.stack([2.0 * g[:, 0] - 1.0, g[:, 1]], axis=1).astype(np.float32)
