"""A vectorised 2-D world: many rectangular robots, each on its own grid, at once.

Every array has the environment index first. Static obstacles are occupancy
grids, known through their signed distance field (metres to the nearest
obstacle surface); people are discs walking back and forth across the room.
Robots follow unicycle kinematics with acceleration limits. Scans are ray
casts by sphere tracing on the distance field, finished exactly on the edge
of the first occupied cell, plus exact ray-disc hits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DT = 0.1  # s, the navigator's 10 Hz control period


@dataclass(frozen=True)
class ScanSpec:
    beams: int = 180  # the embodiments' default 2-D lidar (navcore.embodiment)
    range: float = 8.0  # m, same
    iterations: int = 40  # sphere-tracing steps; rays that do not converge end next to a wall
    noise: float = 0.01  # m, range noise (1 sigma) of an indoor 2-D lidar
    exact: bool = True  # finish each hit on the occupied cell's edge (False: stop in the last free cell, 0-5 cm short)


def point_rect_distance(px: np.ndarray, py: np.ndarray, lf: np.ndarray, lr: np.ndarray, wh: np.ndarray) -> np.ndarray:
    """Distance (m) from robot-frame points to the body rectangle [-lr, lf] x [-wh, wh]; negative inside."""
    dx = np.maximum(np.maximum(-lr - px, px - lf), 0.0)
    dy = np.maximum(np.abs(py) - wh, 0.0)
    outside = np.hypot(dx, dy)
    inside = np.minimum(np.minimum(px + lr, lf - px), wh - np.abs(py))
    return np.where((dx > 0) | (dy > 0), outside, -inside)


def footprint_distance(px: np.ndarray, py: np.ndarray, lf: float, lr: float, wh: float,
                       disc: float | None = None) -> np.ndarray:
    """Distance (m) from robot-frame points to the footprint: the rectangle, or a disc of radius ``disc``
    about the drive centre (the habitat body); negative inside."""
    if disc is not None:
        return np.hypot(px, py) - disc
    return point_rect_distance(px, py, lf, lr, wh)


def footprint_samples(body: np.ndarray, fractions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame points (E, K + 1) on each rectangle's perimeter at ``fractions`` (0..1) of its
    length, walked front, left, rear, right, plus the drive centre. ``body`` is (E, 3): l_front, l_rear, w/2."""
    lf, lr, wh = (body[:, k][:, None] for k in range(3))
    length, width = lf + lr, 2 * wh
    s = fractions[None, :] * 2 * (length + width)
    bx = np.where(s < width, lf, np.where(s < width + length, lf - (s - width),
                                          np.where(s < 2 * width + length, -lr, -lr + (s - 2 * width - length))))
    by = np.where(s < width, -wh + s, np.where(s < width + length, wh,
                                               np.where(s < 2 * width + length, wh - (s - width - length), -wh)))
    z = np.zeros_like(lf)
    return np.concatenate([bx, z], axis=1), np.concatenate([by, z], axis=1)


def sample_edt(edt: np.ndarray, origin: np.ndarray, res: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Nearest-cell lookup of per-env distance fields. edt (E, H, W); x, y (E, ...). Outside the grid = -1."""
    e, h, w = edt.shape
    j = np.floor((x - origin[:, 0].reshape((e,) + (1,) * (x.ndim - 1))) / res).astype(np.int64)
    i = np.floor((y - origin[:, 1].reshape((e,) + (1,) * (y.ndim - 1))) / res).astype(np.int64)
    inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
    idx = np.arange(e).reshape((e,) + (1,) * (x.ndim - 1))
    vals = edt[idx, np.clip(i, 0, h - 1), np.clip(j, 0, w - 1)]
    return np.where(inside, vals, -1.0)


def grid_ray_entry(edt: np.ndarray, grid: np.ndarray, origin: np.ndarray, res: float, x: np.ndarray,
                   y: np.ndarray, cx: np.ndarray, cy: np.ndarray, start: np.ndarray, max_cells: int = 12,
                   return_end: bool = False):
    """Where rays enter their first occupied cell (``edt < 0``, or off the grid), walking the cells they cross.

    ``edt`` is (G, H, W); one ray per row of the rest: the index of its grid, its origin x, y, unit direction
    cx, cy and the range ``start`` where the walk begins (a point in free space); ``origin`` (G, 2). Returns
    ranges from the ray origin; inf for rays that meet no occupied cell within ``max_cells`` cells (with
    ``return_end``, also the range where each walk ended: where a ray that met nothing may go on from).
    """
    n, (_, h, w) = len(grid), edt.shape
    gx = (x + start * cx - origin[grid, 0]) / res  # start point in cell units
    gy = (y + start * cy - origin[grid, 1]) / res
    j, i = np.floor(gx).astype(np.int64), np.floor(gy).astype(np.int64)
    step_j, step_i = np.where(cx >= 0, 1, -1), np.where(cy >= 0, 1, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        next_x = np.where(cx > 0, (j + 1 - gx) / cx, np.where(cx < 0, (j - gx) / cx, np.inf)) * res + start
        next_y = np.where(cy > 0, (i + 1 - gy) / cy, np.where(cy < 0, (i - gy) / cy, np.inf)) * res + start
        dx = np.where(cx != 0, res / np.abs(cx), np.inf)
        dy = np.where(cy != 0, res / np.abs(cy), np.inf)
    entry = start.astype(np.float64)
    hit = np.full(n, np.inf)
    for _ in range(max_cells):
        inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        occupied = ~inside | (edt[grid, np.clip(i, 0, h - 1), np.clip(j, 0, w - 1)] < 0)
        hit = np.where(np.isinf(hit) & occupied, entry, hit)
        if np.isfinite(hit).all():
            break
        go_x = next_x <= next_y
        entry = np.where(go_x, next_x, next_y)
        j = np.where(go_x, j + step_j, j)
        i = np.where(go_x, i, i + step_i)
        next_x = np.where(go_x, next_x + dx, next_x)
        next_y = np.where(go_x, next_y, next_y + dy)
    return (hit, entry) if return_end else hit


class BatchWorld:
    """State of E robots (and their people) on E grids of the same shape."""

    def __init__(self, n_envs: int, grid_shape: tuple[int, int], res: float, max_people: int = 4,
                 scan: ScanSpec = ScanSpec()):
        e = n_envs
        self.n, self.res, self.scan_spec = e, res, scan
        self.edt = np.zeros((e,) + tuple(grid_shape), dtype=np.float32)
        self.origin = np.zeros((e, 2))
        self.pose = np.zeros((e, 3))  # x, y, yaw
        self.vel = np.zeros((e, 2))  # v, w
        self.body = np.ones((e, 3)) * 0.2  # l_front, l_rear, w/2
        self.limits = np.ones((e, 4))  # v_max, w_max, a_v_max, a_w_max
        self.v_min = np.zeros(e)  # m/s, <= 0: how fast each body may reverse (0: forward only)
        p = max_people
        self.p_a = np.zeros((e, p, 2))  # person walks between a and b
        self.p_b = np.zeros((e, p, 2))
        self.p_s = np.zeros((e, p))  # position along a->b, 0..1
        self.p_dir = np.ones((e, p))
        self.p_speed = np.zeros((e, p))  # m/s
        self.p_r = np.full((e, p), 0.25)  # m, a person seen by a lidar at ~0.3 m height
        self.p_on = np.zeros((e, p), dtype=bool)
        self.beam_angles = np.linspace(-np.pi, np.pi, scan.beams, endpoint=False) + np.pi / scan.beams

    # ----------------------------------------------------------------- people

    def people_xy(self) -> np.ndarray:
        s = self.p_s[..., None]
        return self.p_a + (self.p_b - self.p_a) * s

    def _move_people(self, dt: float) -> None:
        length = np.linalg.norm(self.p_b - self.p_a, axis=-1) + 1e-9
        self.p_s += self.p_dir * self.p_speed * dt / length
        over, under = self.p_s > 1.0, self.p_s < 0.0
        self.p_s = np.clip(self.p_s, 0.0, 1.0)
        self.p_dir = np.where(over | under, -self.p_dir, self.p_dir)

    # ----------------------------------------------------------------- sensing

    def scan(self, rng: np.random.Generator | None = None, envs: np.ndarray | None = None) -> np.ndarray:
        """Ranges (E, beams) in metres from the drive centre; inf where nothing is within range."""
        envs = np.arange(self.n) if envs is None else envs
        sp = self.scan_spec
        x, y, yaw = (self.pose[envs, k][:, None] for k in range(3))
        ang = yaw + self.beam_angles[None, :]
        cx, cy = np.cos(ang), np.sin(ang)
        # every beam as one flat ray: its world (index into self.edt), origin and direction
        beams = ang.shape[1]
        env = np.repeat(envs, beams)
        ox, oy = np.repeat(x[:, 0], beams), np.repeat(y[:, 0], beams)
        fx, fy = cx.ravel(), cy.ravel()
        out = np.full(env.shape, np.inf)
        active = np.arange(env.size)  # rays still being traced
        t = np.zeros(env.size)
        rounds = 3 if sp.exact else 1
        for rnd in range(rounds):
            a = active
            ta, t_free = self._trace(env[a], ox[a], oy[a], fx[a], fy[a], t[a])
            near = ta < sp.range
            if not sp.exact:
                out[a[near]] = ta[near]
                break
            # sphere tracing stops anywhere in the last free cell (up to a cell short of the wall): walk the
            # cells from just behind that point and take where the ray enters the first occupied one
            k = a[near]
            if not len(k):
                break
            start = np.maximum(t_free[near], ta[near] - 2.0 * self.res)
            last = rnd == rounds - 1
            # the last round walks as far as the range reaches (a segment of length L crosses at most
            # sqrt(2) L / res + 2 cells), so a ray still without a cell there has no return
            cells = int(np.ceil(1.5 * sp.range / self.res)) + 2 if last else 12
            exact, end = grid_ray_entry(self.edt, env[k], self.origin, self.res, ox[k], oy[k], fx[k], fy[k], start,
                                        max_cells=cells, return_end=True)
            found = np.isfinite(exact)
            out[k[found]] = exact[found]
            # the trace stopped beside a corner the ray only grazes (the distance field is under 0.6 cell
            # there, but no cell on the ray is occupied): trace on from where the walk ended (only those
            # rays). Keeping the short reading put phantom points up to 5 cm inside door openings (3 % of
            # the beams in the generated houses)
            miss = ~found & (end < sp.range)
            active, t[k[miss]] = k[miss], end[miss]
            if not len(active):
                break
        t = out.reshape(ang.shape)
        ranges = np.where(t < sp.range, t, np.inf)
        # people: exact ray-disc intersection
        if self.p_on[envs].any():
            pxy = self.people_xy()[envs]  # (e, P, 2)
            ox, oy = pxy[:, None, :, 0] - x[..., None], pxy[:, None, :, 1] - y[..., None]  # (e, 1, P)
            b = ox * cx[..., None] + oy * cy[..., None]  # (e, B, P)
            c2 = ox**2 + oy**2 - self.p_r[envs][:, None, :] ** 2
            disc = b * b - c2
            th = b - np.sqrt(np.maximum(disc, 0.0))
            valid = (disc >= 0) & (th > 0) & self.p_on[envs][:, None, :]
            th = np.where(valid, th, np.inf).min(axis=-1)
            ranges = np.minimum(ranges, np.where(th < sp.range, th, np.inf))
        if rng is not None and sp.noise > 0:
            ranges = ranges + rng.normal(0.0, sp.noise, ranges.shape)
            ranges = np.maximum(ranges, 0.0)
        return ranges

    def _trace(self, env: np.ndarray, x: np.ndarray, y: np.ndarray, cx: np.ndarray, cy: np.ndarray,
               t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sphere-trace flat rays (world ``env``, origin x, y, unit direction cx, cy) from range ``t`` until the
        distance field is under 0.6 cell or the scan's range is passed; (where each stopped, the last range
        known to be in free space). Unconverged rays stop where the step budget ran out."""
        sp = self.scan_spec
        _, h, w = self.edt.shape
        ox, oy = self.origin[env, 0], self.origin[env, 1]
        stop = 0.6 * self.res
        t = t.copy()
        t_free = t.copy()
        done = t >= sp.range
        for _ in range(sp.iterations):
            j = np.floor((x + t * cx - ox) / self.res).astype(np.int64)
            i = np.floor((y + t * cy - oy) / self.res).astype(np.int64)
            inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
            d = np.where(inside, self.edt[env, np.clip(i, 0, h - 1), np.clip(j, 0, w - 1)], -1.0)  # as sample_edt
            done |= d < stop
            t_free = np.where(done, t_free, t)
            # a nearest-cell lookup can be off by ~0.7 cell: step a little less than the distance
            t = np.where(done, t, t + np.maximum(d - 0.7 * self.res, 0.5 * self.res))
            done |= t >= sp.range
            if done.all():
                break
        return t, t_free

    def scan_points(self, ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Robot-frame (phi, d) of the beams; d = inf where no return."""
        return np.broadcast_to(self.beam_angles, ranges.shape), ranges

    # ----------------------------------------------------------------- contact

    _PERIM = np.linspace(0.0, 1.0, 72, endpoint=False)  # footprint samples: <= 7 cm apart for a 5 m perimeter

    def footprint_clearance(self, envs: np.ndarray | None = None, pose: np.ndarray | None = None) -> np.ndarray:
        """True clearance (m) between each body rectangle and the nearest obstacle or person; < 0 = contact."""
        envs = np.arange(self.n) if envs is None else envs
        pose = self.pose[envs] if pose is None else pose
        lf, lr, wh = (self.body[envs, k][:, None] for k in range(3))
        bx, by = footprint_samples(self.body[envs], self._PERIM)
        x, y, yaw = (pose[:, k][:, None] for k in range(3))
        c, sn = np.cos(yaw), np.sin(yaw)
        wx, wy = x + c * bx - sn * by, y + sn * bx + c * by
        clear = sample_edt(self.edt[envs], self.origin[envs], self.res, wx, wy).min(axis=1)
        if self.p_on[envs].any():
            pxy = self.people_xy()[envs]
            dx, dy = pxy[..., 0] - x, pxy[..., 1] - y
            rx, ry = c * dx + sn * dy, -sn * dx + c * dy
            dp = point_rect_distance(rx, ry, lf, lr, wh) - self.p_r[envs]
            dp = np.where(self.p_on[envs], dp, np.inf).min(axis=1)
            clear = np.minimum(clear, dp)
        return clear

    # ----------------------------------------------------------------- motion

    def limit_command(self, desired: np.ndarray, envs: np.ndarray | None = None, dt: float = DT) -> np.ndarray:
        """Desired (v, w) -> the command the body can reach in one period from its current (v, w)."""
        envs = np.arange(self.n) if envs is None else envs
        return accel_limited(desired, self.vel[envs], self.limits[envs], dt, v_min=self.v_min[envs])

    def step(self, command: np.ndarray, dt: float = DT) -> None:
        """Apply (v, w) commands already within the limits (see :meth:`limit_command`) for ``dt``."""
        v, w = command[:, 0], command[:, 1]
        yaw = self.pose[:, 2]
        mid = yaw + 0.5 * w * dt  # midpoint heading: exact enough for 0.1 s arcs
        self.pose[:, 0] += v * dt * np.cos(mid)
        self.pose[:, 1] += v * dt * np.sin(mid)
        self.pose[:, 2] = (yaw + w * dt + np.pi) % (2 * np.pi) - np.pi
        self.vel[:] = command
        self._move_people(dt)


def accel_limited(desired: np.ndarray, vel: np.ndarray, limits: np.ndarray, dt: float = DT,
                  v_min: float | np.ndarray = 0.0) -> np.ndarray:
    """Clip desired (v, w) (..., 2) to the speed limits (v in [v_min, v_max]) and to what the accelerations
    reach in ``dt``."""
    v_max, w_max, a_v, a_w = limits[..., 0], limits[..., 1], limits[..., 2], limits[..., 3]
    v = np.clip(desired[..., 0], vel[..., 0] - a_v * dt, vel[..., 0] + a_v * dt)
    w = np.clip(desired[..., 1], vel[..., 1] - a_w * dt, vel[..., 1] + a_w * dt)
    return np.stack([np.clip(v, v_min, v_max), np.clip(w, -w_max, w_max)], axis=-1)


def _toward(v0: np.ndarray, target: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Speed after changing from ``v0`` toward ``target`` by at most ``dv`` (broadcast)."""
    return target + np.sign(v0 - target) * np.maximum(np.abs(v0 - target) - dv, 0.0)


def execute_then_brake(cmds: np.ndarray, vel: np.ndarray, limits: np.ndarray, dt: float, v_min: float,
                       horizon: float, exec_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses (C, n) x, y, yaw in the current robot frame, every ``dt`` for ``horizon`` s: each command (within
    the speed limits) approached at the body's accelerations for ``exec_s``, then a full brake; the same
    speeds as stepping :func:`accel_limited`, in closed form. The safety filter's rollout (held for one
    control period) and the moving-obstacle guard's (held for ``CrowdConfig.exec_s``) are both this."""
    n = max(1, int(round(horizon / dt)))
    v_max, w_max, a_v, a_w = (float(x) for x in limits)
    cmds = np.asarray(cmds, dtype=np.float64)
    cv = np.clip(cmds[:, :1], v_min, v_max)
    cw = np.clip(cmds[:, 1:], -w_max, w_max)
    v0 = np.clip(float(vel[0]), v_min, v_max)
    w0 = np.clip(float(vel[1]), -w_max, w_max)
    k = np.arange(1, n + 1)[None, :]
    n_exec = max(0, int(round(exec_s / dt)))
    ke = np.minimum(k, n_exec)
    after = np.maximum(k - n_exec, 0)
    v_e = _toward(v0, cv, a_v * dt * ke)  # (C, n): speeds while the command is held
    w_e = _toward(w0, cw, a_w * dt * ke)
    v_end = _toward(v0, cv, a_v * dt * n_exec)  # (C, 1) at the brake
    w_end = _toward(w0, cw, a_w * dt * n_exec)
    v = np.where(k <= n_exec, v_e, _toward(v_end, 0.0, a_v * dt * after))
    w = np.where(k <= n_exec, w_e, _toward(w_end, 0.0, a_w * dt * after))
    th = np.cumsum(w * dt, axis=1)
    mid = th - 0.5 * w * dt
    xs = np.cumsum(v * dt * np.cos(mid), axis=1)
    ys = np.cumsum(v * dt * np.sin(mid), axis=1)
    return xs, ys, th
