"""Vectorised navigation episodes for training and benchmarking the cerebellum.

Each environment holds one robot on one map with a start, a goal 3-10 m away
along a geodesic path for this body, optional people crossing that path, and
a sub-goal a few metres ahead along the path (what the navigator gives the
local planner) or the goal itself in open rooms. Observations are the
features of :mod:`navcore.cerebellum.features`; the reward is issue 5's
(prior experiment) shaped reward.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from navcore.cerebellum.features import (
    N_SECTORS,
    action_to_velocity,
    fill_missing,
    merge_beam_pairs,
    state_vector,
)
from navcore.cerebellum.maps import (
    GridMap,
    MapSpec,
    descend_path,
    geodesic_from,
    resample_polyline,
    route_field,
)
from navcore.cerebellum.world import DT, BatchWorld, ScanSpec, point_rect_distance, sample_edt


@dataclass(frozen=True)
class RewardConfig:
    """Issue 5's reward from the prior experiment (it trained to 0.98 success on medium clutter)."""

    progress: float = 2.0  # per metre of progress toward the (sub-)goal
    step: float = 0.01  # per step
    clearance: float = 0.2  # x clip((margin - c) / margin, 0, 1), c = scan clearance to the body
    clearance_margin: float = 0.25  # m
    turn: float = 0.005  # x |w|
    goal: float = 10.0
    collision: float = -10.0


def descent_successors(geo: np.ndarray) -> np.ndarray:
    """Flat index of each cell's steepest-descent 8-neighbour on a geodesic field (-1 where none is lower):
    :func:`navcore.cerebellum.maps.descend_path`'s step for every cell at once, so that paths from many
    robots are followed together."""
    h, w = geo.shape
    pad = np.pad(geo.astype(np.float64), 1, constant_values=np.inf)
    nbr = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
    vals = np.stack([pad[1 + di: 1 + di + h, 1 + dj: 1 + dj + w] for di, dj in nbr])
    k = vals.argmin(axis=0)
    best = np.take_along_axis(vals, k[None], axis=0)[0]
    d = np.array(nbr)
    ii, jj = np.indices((h, w))
    succ = (ii + d[k, 0]) * w + (jj + d[k, 1])
    return np.where(best < geo, succ, -1).astype(np.int32).ravel()


def extend_carrot(here: np.ndarray, carrot: np.ndarray, distance: np.ndarray | float,
                  grow: np.ndarray | bool = True) -> np.ndarray:
    """``carrot`` (..., 2) moved out to ``distance`` m from ``here`` along the same bearing where it is nearer
    (and ``grow``): the direction of a visible sub-goal at the distance the policy was trained on, which
    otherwise slows down for a sub-goal it takes for an arrival."""
    d = carrot - here
    length = np.linalg.norm(d, axis=-1)
    want = np.maximum(length, distance)
    ok = np.asarray(grow) & (length > 1e-6)
    scale = np.where(ok, want / np.maximum(length, 1e-6), 1.0)
    return here + d * scale[..., None]


@dataclass(frozen=True)
class EpisodeConfig:
    goal_tolerance: float = 0.3  # m from the drive centre to the goal counts as arrived
    distance: tuple[float, float] = (3.0, 10.0)  # m of geodesic path between start and goal (issue 5)
    lookahead: tuple[float, float] = (1.5, 3.5)  # m along the path: "a few metres", as the navigator does
    # a visible sub-goal (EpisodeSpec.visible_subgoal): the farthest path point up to the lookahead, but at
    # least visible_min m on, whose straight line from the robot keeps the body's half width from
    # obstacles (checked from visible_from m out, so that a robot beside a wall still sees ahead); short
    # of the goal it is handed on at the lookahead's distance in its direction (extend_carrot)
    visible_min: float = 1.0
    visible_from: float = 0.4
    # with a visible sub-goal, the path is re-descended from the robot every step on the goal's geodesic
    # field (from the nearest cell of it within replan_reach m when the drive centre is closer to a wall
    # than the field's clearance), as the navigator re-plans (planners.FMMFollower.subgoal): a robot that
    # has strayed into the next corridor is led back round, not at the goal through the wall between
    replan_subgoal: bool = True
    replan_reach: float = 0.3
    # ... on a field where a metre within route_reach m of the room the drive centre needs costs up to
    # 1 + route_weight metres (maps.route_field): the path keeps off walls and rounds corners wide, like a
    # costmap's inflation (the plain geodesic ran 3-5 cm beyond the drive centre's clearance along walls
    # and round inner corners). 0: the plain geodesic. Start, goal, timeout and the teacher's field still
    # come from the geodesic, so episode k is the same either way. Validation (procedural:1100-1300, 5
    # bodies x 200, static, both planners on the same sub-goals): DRL success 958 -> 970 of 1,000, no
    # collision, time to the old DWA's pooled 0.944 -> 0.940 and 1.011 -> 1.002; DWA 455 -> 458 on the first
    # set (docs/cerebellum.md, "The route")
    route_weight: float = 2.0
    route_reach: float = 0.3
    direct_prob: float = 0.25  # in open rooms, sometimes the goal itself with no path
    path_spacing: float = 0.25  # m between stored path points
    max_path_points: int = 160  # 40 m of path
    time_factor: float = 2.5  # timeout = time_factor * path / v_max + time_slack
    time_slack: float = 20.0  # s
    max_steps: int = 1500
    person_speed: tuple[float, float] = (0.3, 1.0)  # m/s; slow to brisk indoor walking
    person_radius: tuple[float, float] = (0.2, 0.3)  # m
    fov_random_prob: float = 0.25  # share of episodes with a narrower field of view (depth-camera bands)
    fov_deg: tuple[float, float] = (120.0, 360.0)


@dataclass
class EpisodeSpec:
    """What a sampler returns for one new episode."""

    grid: GridMap
    body: np.ndarray  # (7,) l_front, l_rear, half_width, v_max, w_max, a_v_max, a_w_max
    stage: int = 0
    group: int = 0
    dynamic: bool = False
    people: tuple[int, int] = (0, 0)
    fov_deg: float = 360.0
    direct: bool = False
    lookahead: float = 2.5
    v_min: float = 0.0  # m/s the body may reverse at (<= 0; training bodies drive forward only)
    visible_subgoal: bool = False  # the bench's sub-goal rule (EpisodeConfig.visible_min); training: TrainConfig.visible_subgoal_share


@dataclass
class Outcome:
    env: int
    group: int
    stage: int
    success: bool
    collision: bool
    timeout: bool
    steps: int
    path_length: float
    geodesic: float
    body: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(7))
    reached_1m: bool = False  # came within 1 m of the goal before any collision (the paper's success distance)
    dynamic: bool = False  # people were crossing


Sampler = Callable[[int, np.random.Generator], EpisodeSpec]


class NavEnv:
    def __init__(self, n_envs: int, sampler: Sampler, seed: int = 0, grid_shape: tuple[int, int] = (256, 256),
                 res: float = 0.05, episode: EpisodeConfig = EpisodeConfig(), reward: RewardConfig = RewardConfig(),
                 scan: ScanSpec = ScanSpec(), max_people: int = 4, noise: bool = True):
        self.n, self.sampler, self.cfg, self.rew = n_envs, sampler, episode, reward
        self.rng = np.random.default_rng(seed)
        self.noise = noise
        self.world = BatchWorld(n_envs, grid_shape, res, max_people, scan)
        self.geo = np.full((n_envs,) + tuple(grid_shape), np.inf, dtype=np.float32)  # m to the goal (training's teacher)
        e, p = n_envs, episode.max_path_points
        self.path = np.zeros((e, p, 2))
        self.path_n = np.ones(e, dtype=np.int64)
        self.path_idx = np.zeros(e, dtype=np.int64)
        self.goal = np.zeros((e, 2))
        self.subgoal = np.zeros((e, 2))
        self.steps = np.zeros(e, dtype=np.int64)
        self.max_steps = np.ones(e, dtype=np.int64)
        self.travelled = np.zeros(e)
        self.closest = np.full(e, np.inf)  # m, nearest approach to the goal so far this episode
        self.geodesic = np.zeros(e)
        self.fov = np.full(e, 2 * np.pi)
        self.lookahead = np.full(e, 2.5)
        self.direct = np.zeros(e, dtype=bool)
        self.visible = np.zeros(e, dtype=bool)
        self._next: np.ndarray | None = None  # (E, H*W) steepest-descent successor of each cell (-1: none)
        self.specs: list[EpisodeSpec | None] = [None] * e
        self.last_ranges = np.full((e, scan.beams), np.inf)
        # benchmarks set this so episode k is the same whatever the planner and env order
        self.rng_for_reset: Callable[[int], np.random.Generator] | None = None

    # ------------------------------------------------------------------ episodes

    def reset(self) -> dict[str, np.ndarray]:
        for i in range(self.n):
            self._reset_one(i)
        return self.observe()

    def _reset_one(self, i: int) -> None:
        if self.rng_for_reset is not None:
            self.rng = self.rng_for_reset(i)
        for _ in range(50):
            spec = self.sampler(i, self.rng)
            if self._place(i, spec):
                return
        raise RuntimeError("could not place a start and goal on 50 sampled maps")

    def _place(self, i: int, spec: EpisodeSpec) -> bool:
        cfg, rng, w = self.cfg, self.rng, self.world
        grid = spec.grid
        edt = grid.ensure_edt()
        if edt.shape != w.edt.shape[1:]:
            raise ValueError(f"map {grid.name} is {edt.shape}, this batch holds {w.edt.shape[1:]}")
        lf, lr, wh = spec.body[:3]
        pass_clear = wh + 0.03  # the drive centre of a body this wide needs this much room
        end_clear = max(wh, min(max(lf, lr), 0.6)) + 0.1  # room to stand at the start and goal
        free = np.argwhere(edt > end_clear)
        if len(free) < 2:
            return False
        w.edt[i], w.origin[i] = edt, grid.origin
        w.body[i], w.limits[i], w.v_min[i] = spec.body[:3], spec.body[3:], min(spec.v_min, 0.0)
        w.p_on[i] = False
        for _ in range(6):
            gi, gj = free[rng.integers(len(free))]
            geo = geodesic_from(grid, (int(gi), int(gj)), pass_clear)
            geo_ok = (geo >= cfg.distance[0]) & (geo <= cfg.distance[1]) & (edt > end_clear)
            cand = np.argwhere(geo_ok)
            if len(cand) == 0:
                continue
            si, sj = cand[rng.integers(len(cand))]
            cells = descend_path(geo, (int(si), int(sj)))
            if cells is None or len(cells) < 2:
                continue
            px, py = grid.cell_to_world(cells[:, 0], cells[:, 1])
            path = resample_polyline(np.stack([px, py], 1), cfg.path_spacing)[: cfg.max_path_points]
            sx, sy = grid.cell_to_world(si, sj)
            gx, gy = grid.cell_to_world(gi, gj)
            # a heading toward the path with a clear footprint, else any clear heading
            ahead = path[min(4, len(path) - 1)]
            base = math.atan2(ahead[1] - sy, ahead[0] - sx)
            for k in range(12):
                yaw = base + (0.0 if k == 0 else rng.uniform(-np.pi, np.pi))
                pose = np.array([[sx, sy, yaw]])
                if w.footprint_clearance(np.array([i]), pose)[0] > 0.05:
                    break
            else:
                continue
            w.pose[i] = pose[0]
            w.vel[i] = 0.0
            n = len(path)
            self.path[i, :n], self.path[i, n:] = path, path[-1]
            self.path_n[i], self.path_idx[i] = n, 0
            self.goal[i] = (gx, gy)
            self.geo[i] = geo
            self.geodesic[i] = float(geo[si, sj])
            self.steps[i], self.travelled[i] = 0, 0.0
            self.closest[i] = np.inf
            t_max = cfg.time_factor * self.geodesic[i] / spec.body[3] + cfg.time_slack
            self.max_steps[i] = min(cfg.max_steps, int(math.ceil(t_max / DT)))
            self.fov[i] = math.radians(spec.fov_deg)
            self.direct[i], self.lookahead[i] = spec.direct, spec.lookahead
            self.visible[i] = spec.visible_subgoal
            if spec.visible_subgoal and cfg.replan_subgoal:
                if self._next is None:
                    self._next = np.full((self.n, geo.size), -1, dtype=np.int32)
                route = geo if cfg.route_weight <= 0.0 else route_field(
                    grid, (int(gi), int(gj)), pass_clear, cfg.route_weight, cfg.route_reach)
                self._next[i] = descent_successors(route)
            if spec.dynamic:
                self._place_people(i, spec, grid)
            self.specs[i] = spec
            self._update_subgoal(np.array([i]))
            return True
        return False

    def _place_people(self, i: int, spec: EpisodeSpec, grid: GridMap) -> None:
        """People walk back and forth across the robot's path, staying on free floor."""
        cfg, rng, w = self.cfg, self.rng, self.world
        lo, hi = spec.people
        n = min(int(rng.integers(lo, hi + 1)), w.p_on.shape[1])
        path = self.path[i, : self.path_n[i]]
        edt = grid.ensure_edt()
        start = w.pose[i, :2]
        for k in range(n):
            r = rng.uniform(*cfg.person_radius)
            c = path[int(rng.uniform(0.25, 0.9) * (len(path) - 1))]
            ang = rng.uniform(-np.pi, np.pi)
            u = np.array([math.cos(ang), math.sin(ang)])
            ends = []
            for sgn in (-1.0, 1.0):
                t = np.arange(0.0, rng.uniform(1.5, 4.0), 0.1)
                pts = c[None] + sgn * t[:, None] * u[None]
                ii, jj = grid.world_to_cell(pts[:, 0], pts[:, 1])
                ok = (ii >= 0) & (ii < edt.shape[0]) & (jj >= 0) & (jj < edt.shape[1])
                ok[ok] &= edt[ii[ok], jj[ok]] > r + 0.05
                stop = int(np.argmin(ok)) if not ok.all() else len(t)
                ends.append(pts[max(stop - 1, 0)])
            a, b = ends
            if np.linalg.norm(b - a) < 0.8:
                continue
            s0 = rng.uniform(0, 1)
            pos = a + (b - a) * s0
            if np.linalg.norm(pos - start) < r + self.world.body[i, :2].max() + 1.0:
                s0 = 1.0 - s0 if np.linalg.norm(a + (b - a) * (1 - s0) - start) > np.linalg.norm(pos - start) else s0
                if np.linalg.norm(a + (b - a) * s0 - start) < r + 1.0:
                    continue
            w.p_a[i, k], w.p_b[i, k], w.p_s[i, k] = a, b, s0
            w.p_dir[i, k] = 1.0 if rng.random() < 0.5 else -1.0
            w.p_speed[i, k] = rng.uniform(*cfg.person_speed)
            w.p_r[i, k] = r
            w.p_on[i, k] = True

    def _update_subgoal(self, envs: np.ndarray) -> None:
        """Advance each robot's place on its path; the sub-goal is ``lookahead`` metres further on."""
        if len(envs) == 0:
            return
        if self.cfg.replan_subgoal and self._next is not None and self.visible[envs].any():
            self._replan(envs[self.visible[envs]])
        window = 12  # path points (3 m) searched ahead of the last place, so loops don't jump
        idx = self.path_idx[envs][:, None] + np.arange(window)[None]
        idx = np.minimum(idx, (self.path_n[envs] - 1)[:, None])
        pts = self.path[envs[:, None], idx]
        d = np.linalg.norm(pts - self.world.pose[envs, None, :2], axis=-1)
        self.path_idx[envs] = idx[np.arange(len(envs)), d.argmin(axis=1)]
        ahead = np.round(self.lookahead[envs] / self.cfg.path_spacing).astype(np.int64)
        sub = np.minimum(self.path_idx[envs] + ahead, self.path_n[envs] - 1)
        vis = self.visible[envs]
        if vis.any():
            sub[vis] = self._visible_subgoal(envs[vis], sub[vis])
        self.subgoal[envs] = self.path[envs, sub]
        if vis.any():  # the visible carrot's direction at the lookahead's distance (short of the goal)
            ev, sv = envs[vis], sub[vis]
            here = self.world.pose[ev, :2]
            self.subgoal[ev] = extend_carrot(here, self.subgoal[ev], self.lookahead[ev], sv < self.path_n[ev] - 1)
        direct = self.direct[envs]
        self.subgoal[envs[direct]] = self.goal[envs[direct]]

    def _replan(self, envs: np.ndarray) -> None:
        """Each robot's path re-descended from its cell on the goal's geodesic field (the nearest finite cell
        within ``replan_reach``); a robot with none that near keeps its path."""
        w = self.world
        h, wd = w.edt.shape[1:]
        r = max(1, int(round(self.cfg.replan_reach / w.res)))
        ci = np.floor((w.pose[envs, 1] - w.origin[envs, 1]) / w.res).astype(np.int64)
        cj = np.floor((w.pose[envs, 0] - w.origin[envs, 0]) / w.res).astype(np.int64)
        off = np.arange(-r, r + 1)
        ii = np.clip(ci[:, None, None] + off[None, :, None], 0, h - 1)
        jj = np.clip(cj[:, None, None] + off[None, None, :], 0, wd - 1)
        ii, jj = np.broadcast_arrays(ii, jj)
        vals = self.geo[envs[:, None, None], ii, jj]
        near = (off[:, None] ** 2 + off[None, :] ** 2).astype(np.float64)
        score = np.where(np.isfinite(vals), near[None] + 1e-6 * np.nan_to_num(vals, posinf=0.0), np.inf)
        k = score.reshape(len(envs), -1).argmin(axis=1)
        ok = np.isfinite(score.reshape(len(envs), -1)[np.arange(len(envs)), k])
        if not ok.any():
            return
        envs, k = envs[ok], k[ok]
        cur = ii.reshape(len(ok), -1)[ok, k] * wd + jj.reshape(len(ok), -1)[ok, k]
        cap = int(self.cfg.max_path_points * self.cfg.path_spacing / w.res) + 1
        cells = [cur]
        for _ in range(cap):
            nxt = self._next[envs, cur]
            moving = nxt >= 0
            if not moving.any():
                break
            cur = np.where(moving, nxt, cur)
            cells.append(cur)
        cells = np.stack(cells, axis=1)  # (e, steps); a finished path repeats its last cell
        for row, i in enumerate(envs):
            c = cells[row]
            c = c[np.concatenate([[True], c[1:] != c[:-1]])]
            xy = np.stack([w.origin[i, 0] + (c % wd + 0.5) * w.res, w.origin[i, 1] + (c // wd + 0.5) * w.res], axis=1)
            path = resample_polyline(xy, self.cfg.path_spacing)[: self.cfg.max_path_points]
            n = len(path)
            self.path[i, :n], self.path[i, n:] = path, path[-1]
            self.path_n[i], self.path_idx[i] = n, 0

    def _visible_subgoal(self, envs: np.ndarray, sub: np.ndarray) -> np.ndarray:
        """Path index of each robot's farthest point, from its place on the path up to ``sub``, that it sees
        along a corridor of its half width (a pure-pursuit carrot that does not cut through a door frame);
        never nearer than ``visible_min`` m down the path."""
        cfg, w = self.cfg, self.world
        k = int((sub - self.path_idx[envs]).max()) + 1
        cand = np.minimum(self.path_idx[envs][:, None] + np.arange(k)[None], sub[:, None])  # (E, k)
        pts = self.path[envs[:, None], cand]  # (E, k, 2)
        robot = w.pose[envs, None, None, :2]
        t = np.linspace(0.0, 1.0, 16)[None, None, :, None]
        seg = robot + (pts[:, :, None, :] - robot) * t  # (E, k, 16, 2) samples of each line of sight
        edt = sample_edt(w.edt[envs], w.origin[envs], w.res, seg[..., 0], seg[..., 1])
        near = np.linalg.norm(seg - robot, axis=-1) <= cfg.visible_from
        seen = ((edt > w.body[envs, 2][:, None, None]) | near).all(axis=2)  # (E, k)
        seen[:, : max(1, int(round(cfg.visible_min / cfg.path_spacing)) + 1)] = True
        blocked = ~seen
        first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), k)  # the first point out of sight
        return cand[np.arange(len(envs)), np.clip(first - 1, 0, k - 1)]

    # ------------------------------------------------------------------ observing

    def visible_ranges(self, envs: np.ndarray | None = None) -> np.ndarray:
        """Ranges (E, beams) with inf outside each robot's field of view (centred forward)."""
        envs = np.arange(self.n) if envs is None else envs
        r = self.world.scan(self.rng if self.noise else None, envs)
        hidden = np.abs(self.world.beam_angles)[None, :] > (self.fov[envs] / 2)[:, None]
        return np.where(hidden, np.inf, r)

    def points_xy(self, i: int) -> np.ndarray:
        """The last scan of robot i as (N, 2) robot-frame points (what a real lidar driver returns)."""
        r = self.last_ranges[i]
        ok = np.isfinite(r)
        a = self.world.beam_angles[ok]
        return np.stack([r[ok] * np.cos(a), r[ok] * np.sin(a)], axis=1)

    def goal_robot_frame(self, envs: np.ndarray, target: np.ndarray) -> np.ndarray:
        x, y, yaw = (self.world.pose[envs, k] for k in range(3))
        dx, dy = target[:, 0] - x, target[:, 1] - y
        c, s = np.cos(yaw), np.sin(yaw)
        return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)

    def _obs_from(self, envs: np.ndarray, ranges: np.ndarray) -> dict[str, np.ndarray]:
        phi, d = merge_beam_pairs(self.world.beam_angles, ranges)
        phi, d = fill_missing(phi, d)
        goal = self.goal_robot_frame(envs, self.subgoal[envs])
        w = self.world
        state = state_vector(goal, w.vel[envs], w.limits[envs], w.body[envs])
        return {"phi": phi.astype(np.float32), "d": d.astype(np.float32), "state": state.astype(np.float32)}

    def observe(self) -> dict[str, np.ndarray]:
        envs = np.arange(self.n)
        self.last_ranges = self.visible_ranges(envs)
        return self._obs_from(envs, self.last_ranges)

    # ------------------------------------------------------------------ stepping

    def step_velocity(self, desired: np.ndarray, auto_reset: bool = True):
        """Advance all robots by one period with desired (v, w) (clipped to limits and accelerations).

        Returns (obs, reward, terminated, truncated, final_obs, outcomes): for an
        env that finished, ``final_obs`` holds its last observation and ``obs``
        the first of its next episode (when ``auto_reset``).
        """
        w, rc, cfg = self.world, self.rew, self.cfg
        envs = np.arange(self.n)
        cmd = w.limit_command(desired)
        before = np.linalg.norm(w.pose[:, :2] - self.subgoal, axis=1)
        prev_xy = w.pose[:, :2].copy()
        w.step(cmd)
        self.travelled += np.linalg.norm(w.pose[:, :2] - prev_xy, axis=1)
        self.steps += 1
        progress = before - np.linalg.norm(w.pose[:, :2] - self.subgoal, axis=1)
        collided = w.footprint_clearance() <= 0.0
        goal_dist = np.linalg.norm(w.pose[:, :2] - self.goal, axis=1)
        reached = goal_dist < cfg.goal_tolerance
        # a collision ends the episode, so "closest" only ever counts approaches made without one
        self.closest = np.where(collided & ~reached, self.closest, np.minimum(self.closest, goal_dist))
        self._update_subgoal(envs)
        self.last_ranges = self.visible_ranges(envs)
        ang = w.beam_angles[None, :]
        px, py = self.last_ranges * np.cos(ang), self.last_ranges * np.sin(ang)
        ok = np.isfinite(self.last_ranges)
        dist = point_rect_distance(np.where(ok, px, 1e3), np.where(ok, py, 1e3), w.body[:, :1], w.body[:, 1:2], w.body[:, 2:3])
        clear = dist.min(axis=1)
        reward = (rc.progress * progress - rc.step
                  - rc.clearance * np.clip((rc.clearance_margin - clear) / rc.clearance_margin, 0.0, 1.0)
                  - rc.turn * np.abs(cmd[:, 1]))
        reward = reward + rc.goal * reached + rc.collision * (collided & ~reached)
        terminated = reached | collided
        truncated = (self.steps >= self.max_steps) & ~terminated
        obs = self._obs_from(envs, self.last_ranges)
        done = np.flatnonzero(terminated | truncated)
        final_obs = {k: v.copy() for k, v in obs.items()}
        outcomes = []
        for i in done:
            sp = self.specs[i]
            outcomes.append(Outcome(int(i), sp.group, sp.stage, bool(reached[i]), bool(collided[i] and not reached[i]),
                                    bool(truncated[i]), int(self.steps[i]), float(self.travelled[i]), float(self.geodesic[i]),
                                    w.body[i].tolist() + w.limits[i].tolist(), bool(self.closest[i] < 1.0),
                                    bool(sp.dynamic)))
        if auto_reset and len(done):
            for i in done:
                self._reset_one(int(i))
            self.last_ranges[done] = self.visible_ranges(done)
            fresh = self._obs_from(done, self.last_ranges[done])
            for k in obs:
                obs[k][done] = fresh[k]
        return obs, reward.astype(np.float32), terminated, truncated, final_obs, outcomes

    def step(self, action: np.ndarray, auto_reset: bool = True):
        """Normalised actions (E, 2) in [-1, 1] -> :meth:`step_velocity`."""
        return self.step_velocity(action_to_velocity(action, self.world.limits), auto_reset)


def stage_sampler(curriculum, stages: tuple[MapSpec, ...], body_range, dynamic_prob: float = 0.5,
                  episode: EpisodeConfig = EpisodeConfig(), fixed_stage: int | None = None,
                  map_cells: int = 256, house_prob: float = 0.0, house_seeds=None,
                  visible_share: float = 0.0) -> Sampler:
    """The trainer's sampler: a random group, its stage from the curriculum, a fresh map each time.

    From stage 1 on, a share ``house_prob`` of the maps are windows of the
    simulator's generated houses (``house_seeds``, rasterised once, lazily)
    instead of procedural ones: real room layouts, furniture and doors. A
    share ``visible_share`` of the episodes with a path gets the bench's and
    the navigator's sub-goal rule (``EpisodeSpec.visible_subgoal``).
    """
    from navcore.cerebellum.curriculum import sample_body
    from navcore.cerebellum.maps import TRAIN_HOUSE_SEEDS, house_grid, house_window, procedural_map

    houses: list = []

    def sample(i: int, rng: np.random.Generator) -> EpisodeSpec:
        group = int(rng.integers(curriculum.n_groups))
        stage = fixed_stage if fixed_stage is not None else curriculum.pick_stage(group, rng)
        body = sample_body(rng, group, body_range)
        spec = stages[stage]
        if stage > 0 and house_prob > 0 and rng.random() < house_prob:
            if not houses:
                houses.extend(house_grid(s) for s in (house_seeds or TRAIN_HOUSE_SEEDS))
            grid = house_window(rng, houses[int(rng.integers(len(houses)))], map_cells)
        else:
            grid = procedural_map(rng, spec, 2 * body[2], n=map_cells)
        fov = 360.0 if rng.random() >= episode.fov_random_prob else float(rng.uniform(*episode.fov_deg))
        direct = grid.name == "room" and rng.random() < episode.direct_prob  # house windows always get a path
        visible = visible_share > 0 and not direct and rng.random() < visible_share
        return EpisodeSpec(grid, body, stage, group, bool(rng.random() < dynamic_prob), spec.people, fov, direct,
                           float(rng.uniform(*episode.lookahead)), visible_subgoal=visible)

    return sample


__all__ = ["NavEnv", "EpisodeSpec", "EpisodeConfig", "RewardConfig", "Outcome", "stage_sampler", "N_SECTORS"]
