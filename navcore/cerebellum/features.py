"""Dimension-aware observation features of the cerebellum (the paper's o_t).

Each obstacle point, given in the robot frame by its bearing ``phi`` and its
distance ``d`` from the drive centre, becomes

    (sin phi, cos phi, 1 / (d - beta), L_front, L_rear, W / 2)

with ``beta`` a trainable offset (kept in [0, BETA_MAX] and the denominator
kept >= DENOM_MIN so ``d - beta > 0`` always holds, even for a point inside
the body). The rest of the observation is the goal in the robot frame, the
current (v, w) and the limits (v_max, w_max, a_v_max, a_w_max).

Point sets of any size and field of view are reduced to at most
``N_SECTORS`` points, the nearest in each angular sector: the prior
experiment merged 180 beams into 90 points, so a 720-beam lidar, a 90-beam
one and a depth camera's 120 deg band all look alike to the network.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

N_SECTORS = 90  # 4 deg sectors: 180 beams merged by pairs (issue 5's prior experiment)
BETA_MAX = 0.15  # m; beta is a small learned offset, not a second body size
DENOM_MIN = 0.05  # m; caps 1 / (d - beta) at 20 for points touching or inside the body
GOAL_RANGE = 8.0  # m; goal distances beyond this look the same (sub-goals are a few metres ahead)
NO_POINT_RANGE = 8.0  # m; an empty scan is encoded as one point this far behind the robot
STOP_BAND = 0.05  # share of the speed range below which a commanded speed means "stop"
POINT_DIM = 6
STATE_DIM = 12


@dataclass(frozen=True)
class BodyLimits:
    """The body (m) and its limits (m/s, rad/s, m/s^2, rad/s^2) as the network sees them."""

    l_front: float
    l_rear: float
    half_width: float
    v_max: float
    w_max: float
    a_v_max: float
    a_w_max: float

    @classmethod
    def from_embodiment(cls, body) -> BodyLimits:
        return cls(body.l_front, body.l_rear, body.width / 2, body.v_max, body.w_max, body.a_v_max, body.a_w_max)

    @property
    def dims(self) -> np.ndarray:
        return np.array([self.l_front, self.l_rear, self.half_width])

    @property
    def limits(self) -> np.ndarray:
        return np.array([self.v_max, self.w_max, self.a_v_max, self.a_w_max])


def sector_points(points_xy: np.ndarray | None, n_sectors: int = N_SECTORS) -> tuple[np.ndarray, np.ndarray]:
    """Robot-frame points (N, 2) -> (phi, d) of the nearest point in each occupied angular sector.

    Any N and any field of view; order of the input does not matter. An empty
    or missing set gives one far point behind the robot, so the encoder always
    has something to pool.
    """
    if points_xy is None or len(points_xy) == 0:
        return np.array([np.pi - 1e-6]), np.array([NO_POINT_RANGE])
    p = np.asarray(points_xy, dtype=np.float64)
    p = p[np.isfinite(p).all(axis=1)]
    if len(p) == 0:
        return np.array([np.pi - 1e-6]), np.array([NO_POINT_RANGE])
    phi = np.arctan2(p[:, 1], p[:, 0])
    d = np.hypot(p[:, 0], p[:, 1])
    sec = np.minimum(((phi + np.pi) * (n_sectors / (2 * np.pi))).astype(np.int64), n_sectors - 1)
    order = np.lexsort((d, sec))
    _, first = np.unique(sec[order], return_index=True)
    keep = order[first]
    return phi[keep], d[keep]


def merge_beam_pairs(phi: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E, 2K) beams -> (E, K): the nearer of each adjacent pair (training's fast path of sector_points)."""
    e, b = d.shape
    d2 = d.reshape(e, b // 2, 2)
    k = d2.argmin(axis=2)
    phi2 = np.broadcast_to(phi, d.shape).reshape(e, b // 2, 2)
    return np.take_along_axis(phi2, k[..., None], 2)[..., 0], np.take_along_axis(d2, k[..., None], 2)[..., 0]


def fill_missing(phi: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-size batches (E, K) with d = inf for no return: copy the nearest point into the gaps.

    Max-pooling ignores duplicates, so a filled row encodes exactly its real
    points; a row with no point at all gets the far point behind the robot.
    """
    phi, d = np.array(phi, dtype=np.float64), np.array(d, dtype=np.float64)
    bad = ~np.isfinite(d)
    if not bad.any():
        return phi, d
    k = np.argmin(np.where(bad, np.inf, d), axis=1)
    rows = np.arange(d.shape[0])
    fill_phi, fill_d = phi[rows, k], d[rows, k]
    empty = bad.all(axis=1)
    fill_phi[empty], fill_d[empty] = np.pi - 1e-6, NO_POINT_RANGE
    phi = np.where(bad, fill_phi[:, None], phi)
    d = np.where(bad, fill_d[:, None], d)
    return phi, d


def point_features(phi: np.ndarray, d: np.ndarray, dims: np.ndarray, beta: float) -> np.ndarray:
    """(..., K) bearings and distances + (..., 3) body dims -> (..., K, 6) point features (numpy)."""
    inv = 1.0 / np.maximum(d - beta, DENOM_MIN)
    dims_b = np.broadcast_to(dims[..., None, :], phi.shape + (3,))
    return np.concatenate([np.sin(phi)[..., None], np.cos(phi)[..., None], inv[..., None], dims_b], axis=-1)


def state_vector(goal_xy: np.ndarray, vel: np.ndarray, limits: np.ndarray, dims: np.ndarray) -> np.ndarray:
    """(..., 2) robot-frame goal, (..., 2) current (v, w), (..., 4) limits, (..., 3) dims -> (..., 12)."""
    gd = np.hypot(goal_xy[..., 0], goal_xy[..., 1])
    ga = np.arctan2(goal_xy[..., 1], goal_xy[..., 0])
    parts = [
        np.minimum(gd, GOAL_RANGE)[..., None] / GOAL_RANGE,
        np.sin(ga)[..., None],
        np.cos(ga)[..., None],
        (vel[..., 0] / limits[..., 0])[..., None],
        (vel[..., 1] / limits[..., 1])[..., None],
        limits,
        dims,
    ]
    return np.concatenate(parts, axis=-1)


def action_to_velocity(action: np.ndarray, limits: np.ndarray, v_min: float = 0.0) -> np.ndarray:
    """Normalised actions in [-1, 1]^2 -> desired (v, w) inside this body's speed limits.

    a_v = -1 is ``v_min`` (0: the planners drive forward), +1 is ``v_max``, and
    anything under ``STOP_BAND`` of the range is ``v_min`` exactly;
    a_w scales ``w_max`` symmetrically. Acceleration limits are applied
    afterwards, from the current velocity (``world.accel_limited``).
    """
    a = np.clip(action, -1.0, 1.0)
    frac = (a[..., 0] + 1.0) * 0.5
    frac = np.where(frac < STOP_BAND, 0.0, frac)  # a tanh output never reaches -1: without this it can never stop
    v = v_min + frac * (limits[..., 0] - v_min)
    w = a[..., 1] * limits[..., 1]
    return np.stack([v, w], axis=-1)
