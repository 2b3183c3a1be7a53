"""A running episode in the simulator: robot state, actions, collisions, sensors, truth.

The robot's footprint is its embodiment's rectangle [L_front, L_rear, W]
around the drive centre (the ``habitat`` body is a disc of radius W/2, as
habitat-lab's cylinder agent), tested against the scene's occupancy grid.

A blocked move stops at the last collision-free sub-step (5 cm / 5 deg) and
counts one collision; Habitat's sliding along walls is not modelled.
Continuous commands are a unicycle with speed and acceleration limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from navcore.embodiment import Embodiment
from navcore.sim.meshing import occupancy_rectangles
from navcore.sim.navgrid import DEFAULT_RESOLUTION, NavGrid, OccupancyGrid, build_occupancy
from navcore.sim.render import Renderer, RenderResult
from navcore.sim.scene import Scene
from navcore.sim.truth import GroundTruth
from navcore.types import (
    ActResult,
    CameraSpec,
    Command,
    DiscreteAction,
    Observation,
    Pose2D,
    VelocityCommand,
    wrap_angle,
)


@dataclass(frozen=True)
class WorldConfig:
    forward_step: float = 0.25  # m, Habitat's MOVE_FORWARD
    turn_angle: float = math.radians(30.0)  # Habitat ObjectNav TURN_LEFT/RIGHT
    resolution: float = DEFAULT_RESOLUTION  # m per occupancy cell
    move_substep: float = 0.05  # m between collision checks along a move (one cell)
    turn_substep: float = math.radians(5.0)  # rad between collision checks while turning
    lidar_obstacle_height: float = 2.0  # m, the occupancy is extruded this high for the lidar
    # habitat-lab's default lets a blocked step slide along the wall; the paper's
    # collision counts and our tests use plain blocking, so sliding is opt-in
    allow_sliding: bool = False
    # sensor noise, off by default: depth *= 1 + N(0, depth_noise) (RealSense D455 is
    # ~2 % at 4 m), RGB += N(0, rgb_noise) grey levels; seeded by the world's seed
    depth_noise: float = 0.0
    rgb_noise: float = 0.0


class _SceneCache:
    """Renderer, occupancy grid, lidar geometry and nav grids, built once per scene."""

    def __init__(self, scene: Scene, resolution: float) -> None:
        self.scene = scene
        self.occupancy = build_occupancy(scene, resolution)
        self._renderer: Renderer | None = None
        self._lidar: o3d.t.geometry.RaycastingScene | None = None
        self._nav: dict[float, NavGrid] = {}

    @property
    def renderer(self) -> Renderer:
        if self._renderer is None:
            self._renderer = Renderer(self.scene)
        return self._renderer

    def nav(self, radius: float) -> NavGrid:
        key = round(radius, 4)
        if key not in self._nav:
            self._nav[key] = NavGrid(self.occupancy, key)
        return self._nav[key]

    def lidar(self, height: float) -> o3d.t.geometry.RaycastingScene:
        if self._lidar is None:
            occ = self.occupancy
            rects = occupancy_rectangles(occ.blocked)
            res, (ox, oy) = occ.resolution, occ.origin
            verts, tris = [], []
            for k, (r0, c0, r1, c1) in enumerate(rects):
                x0, x1 = ox + c0 * res, ox + c1 * res
                y0, y1 = oy + r0 * res, oy + r1 * res
                verts.append([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0], [x0, y0, height], [x1, y0, height], [x1, y1, height], [x0, y1, height]])
                base = 8 * k
                tris.append(np.array([[0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]]) + base)
            rs = o3d.t.geometry.RaycastingScene(nthreads=1)
            if rects:
                rs.add_triangles(o3d.core.Tensor(np.asarray(verts, np.float32).reshape(-1, 3)),
                                 o3d.core.Tensor(np.vstack(tris).astype(np.uint32)))
            self._lidar = rs
        return self._lidar


_CACHE: dict[int, _SceneCache] = {}
_CACHE_MAX = 6


def scene_cache(scene: Scene, resolution: float = DEFAULT_RESOLUTION) -> _SceneCache:
    """The per-scene cache (keyed by the Scene object; scenes are treated as immutable once run)."""
    key = id(scene)
    c = _CACHE.get(key)
    if c is None or c.scene is not scene or abs(c.occupancy.resolution - resolution) > 1e-9:
        c = _SceneCache(scene, resolution)
        _CACHE[key] = c
        while len(_CACHE) > _CACHE_MAX:
            _CACHE.pop(next(iter(_CACHE)))
    return c


def footprint_samples(body: Embodiment, spacing: float) -> np.ndarray:
    """Body-frame points (N, 2) covering the footprint densely enough to hit any blocked cell."""
    if body.disc_radius is not None:
        r = body.disc_radius
        n = int(math.ceil(2 * r / spacing)) + 1
        g = np.linspace(-r, r, n)
        xx, yy = np.meshgrid(g, g)
        pts = np.stack([xx.ravel(), yy.ravel()], 1)
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= r + 1e-9]
        ang = np.linspace(0, 2 * math.pi, max(16, int(2 * math.pi * r / spacing)), endpoint=False)
        return np.vstack([pts, np.stack([r * np.cos(ang), r * np.sin(ang)], 1)])
    nx = int(math.ceil(body.length / spacing)) + 1
    ny = int(math.ceil(body.width / spacing)) + 1
    xx, yy = np.meshgrid(np.linspace(-body.l_rear, body.l_front, nx), np.linspace(-body.width / 2, body.width / 2, ny))
    return np.stack([xx.ravel(), yy.ravel()], 1)


class World:
    """One robot in one scene. Ground truth is reachable only through ``.truth``."""

    def __init__(self, scene: Scene, embodiment: Embodiment, start: Pose2D, dt: float = 0.1, seed: int = 0,
                 config: WorldConfig | None = None) -> None:
        self.scene = scene
        self.embodiment = embodiment
        self.config = config or WorldConfig()
        self.dt = float(dt)
        self.rng = np.random.default_rng(seed)
        self._cache = scene_cache(scene, self.config.resolution)
        self._footprint = footprint_samples(embodiment, self.config.resolution / 2)
        self.nav = self._cache.nav(embodiment.inscribed_radius)
        self.pose = Pose2D(float(start.x), float(start.y), wrap_angle(float(start.yaw)))
        self.velocity: tuple[float, float] = (0.0, 0.0)
        self.time = 0.0
        self.collisions = 0
        self.path_length = 0.0
        self.steps = 0
        self.stopped = False
        self.frame_id = 0
        self.truth = GroundTruth(scene, geodesic=self.geodesic_distance)
        self._update_truth()

    # ---------------------------------------------------------------- maps
    @property
    def occupancy(self) -> OccupancyGrid:
        return self._cache.occupancy

    @property
    def renderer(self) -> Renderer:
        return self._cache.renderer

    def is_navigable(self, x: float, y: float) -> bool:
        return self.nav.is_navigable(x, y)

    def sample_navigable(self, rng: np.random.Generator | None = None) -> tuple[float, float]:
        return self.nav.sample(rng if rng is not None else self.rng)

    def geodesic_distance(self, a_xy: tuple[float, float], b_xy: tuple[float, float]) -> float:
        return self.nav.distance(tuple(a_xy), tuple(b_xy))

    def geodesic_field(self, goal_xys: list[tuple[float, float]]) -> tuple[np.ndarray, dict]:
        """Distance (m) from every cell to the nearest goal; inf where unreachable.

        ``meta``: origin (x, y) of cell (0, 0)'s corner, resolution (m), and the
        layout note (row = +y, col = +x).
        """
        cells = [c for c in (self.nav.snap(x, y) for x, y in goal_xys) if c is not None]
        grid = self.nav.field(cells)
        return grid, {"origin": self.occupancy.origin, "resolution": self.occupancy.resolution, "layout": "row=+y, col=+x"}

    # ---------------------------------------------------------------- collisions
    def _blocked_samples(self, pose: Pose2D) -> int:
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        fp = self._footprint
        x = pose.x + c * fp[:, 0] - s * fp[:, 1]
        y = pose.y + s * fp[:, 0] + c * fp[:, 1]
        return int(self.occupancy.is_blocked(x, y).sum())

    def collides(self, pose: Pose2D) -> bool:
        """Does the footprint at ``pose`` overlap a blocked cell?"""
        return self._blocked_samples(pose) > 0

    def _advance(self, poses: list[Pose2D]) -> tuple[Pose2D, bool]:
        """Walk through intermediate poses; stop before the first that collides.

        A robot that already overlaps an obstacle (placed there, or a long body
        started at a bad heading) may take any sub-step that overlaps less, so it
        can always back out instead of being stuck for good.
        """
        last = self.pose
        overlap = self._blocked_samples(last)
        for p in poses:
            n = self._blocked_samples(p)
            if n > 0 and not (overlap > 0 and n < overlap):
                return last, True
            last, overlap = p, n
        return last, False

    def _slide(self, start: Pose2D, stopped_at: Pose2D, dx: float, dy: float, n: int) -> Pose2D:
        """Continue a blocked move along the wall: the longer free part of its x-only or y-only motion."""
        best, best_d = stopped_at, math.hypot(stopped_at.x - start.x, stopped_at.y - start.y)
        for ax, ay in ((dx, 0.0), (0.0, dy)):
            if math.hypot(ax, ay) < 1e-9:
                continue
            saved = self.pose
            self.pose = stopped_at
            rest = [Pose2D(stopped_at.x + ax * k / n, stopped_at.y + ay * k / n, start.yaw) for k in range(1, n + 1)]
            cand, _ = self._advance(rest)
            self.pose = saved
            d = math.hypot(cand.x - start.x, cand.y - start.y)
            if d > best_d + 1e-9 and math.hypot(cand.x - start.x, cand.y - start.y) <= math.hypot(dx, dy) + 1e-9:
                best, best_d = cand, d
        return best

    def sample_free_pose(self, rng: np.random.Generator | None = None, tries: int = 200) -> Pose2D:
        """A pose on the main navigable floor where the whole footprint is free (any body shape)."""
        rng = rng if rng is not None else self.rng
        for _ in range(tries):
            x, y = self.nav.sample(rng)
            yaw0 = float(rng.uniform(-math.pi, math.pi))
            for k in range(8):
                pose = Pose2D(x, y, wrap_angle(yaw0 + k * math.pi / 4))
                if not self.collides(pose):
                    return pose
        raise ValueError(f"no collision-free pose for the {self.embodiment.name} body in scene {self.scene.scene_id}")

    def _commit(self, new: Pose2D, collided: bool) -> ActResult:
        moved = math.hypot(new.x - self.pose.x, new.y - self.pose.y)
        self.path_length += moved
        if collided:
            self.collisions += 1
        self.pose = new
        self.steps += 1
        self.time += self.dt
        self._update_truth()
        return ActResult(collided=collided, moved=moved)

    def _update_truth(self) -> None:
        self.truth.robot_pose = self.pose
        room = self.scene.room_at(self.pose.x, self.pose.y)
        if room is not None:
            self.truth.visited_rooms.add(room.room_id)

    # ---------------------------------------------------------------- actions
    def step_discrete(self, action: DiscreteAction) -> ActResult:
        cfg = self.config
        self.velocity = (0.0, 0.0)
        if action == DiscreteAction.STOP:
            self.stopped = True
            self.steps += 1
            return ActResult()
        p = self.pose
        if action == DiscreteAction.MOVE_FORWARD:
            n = max(1, int(math.ceil(cfg.forward_step / cfg.move_substep)))
            c, s = math.cos(p.yaw), math.sin(p.yaw)
            poses = [Pose2D(p.x + c * cfg.forward_step * k / n, p.y + s * cfg.forward_step * k / n, p.yaw) for k in range(1, n + 1)]
            new, hit = self._advance(poses)
            if hit and cfg.allow_sliding:
                new = self._slide(p, new, cfg.forward_step * c, cfg.forward_step * s, n)
            return self._commit(new, hit)
        if action in (DiscreteAction.TURN_LEFT, DiscreteAction.TURN_RIGHT):
            sign = 1.0 if action == DiscreteAction.TURN_LEFT else -1.0
            n = max(1, int(math.ceil(cfg.turn_angle / cfg.turn_substep)))
            poses = [Pose2D(p.x, p.y, wrap_angle(p.yaw + sign * cfg.turn_angle * k / n)) for k in range(1, n + 1)]
            new, hit = self._advance(poses)
            if hit:  # a turn that would scrape is not taken at all
                new = p
            return self._commit(new, hit)
        raise ValueError(f"unknown discrete action {action!r}")

    def step_velocity(self, v: float, w: float) -> ActResult:
        """Hold (v, w) for dt, after clipping to the body's speed and acceleration limits."""
        b, dt, cfg = self.embodiment, self.dt, self.config
        v0, w0 = self.velocity
        v = float(np.clip(v, b.v_min, b.v_max))
        w = float(np.clip(w, -b.w_max, b.w_max))
        v = float(np.clip(v, v0 - b.a_v_max * dt, v0 + b.a_v_max * dt))
        w = float(np.clip(w, w0 - b.a_w_max * dt, w0 + b.a_w_max * dt))
        n = max(1, int(math.ceil(abs(v) * dt / cfg.move_substep)), int(math.ceil(abs(w) * dt / cfg.turn_substep)))
        p = self.pose
        poses = []
        for k in range(1, n + 1):
            tau = dt * k / n
            if abs(w) < 1e-9:
                x, y = p.x + v * tau * math.cos(p.yaw), p.y + v * tau * math.sin(p.yaw)
            else:  # exact unicycle arc
                x = p.x + v / w * (math.sin(p.yaw + w * tau) - math.sin(p.yaw))
                y = p.y - v / w * (math.cos(p.yaw + w * tau) - math.cos(p.yaw))
            poses.append(Pose2D(x, y, wrap_angle(p.yaw + w * tau)))
        new, hit = self._advance(poses)
        self.velocity = (0.0, 0.0) if hit else (v, w)
        return self._commit(new, hit)

    # ---------------------------------------------------------------- sensors
    def lidar_scan(self) -> tuple[np.ndarray, np.ndarray]:
        """(angles, ranges) in the robot frame; a beam with no return reads ``lidar_range``."""
        b = self.embodiment
        fov = math.radians(b.lidar_fov_deg)
        full = b.lidar_fov_deg >= 359.999
        angles = np.linspace(-fov / 2, fov / 2, b.lidar_beams, endpoint=not full).astype(np.float32)
        if full:
            angles = (np.arange(b.lidar_beams, dtype=np.float32) * (2 * math.pi / b.lidar_beams) - math.pi).astype(np.float32)
        world = angles + self.pose.yaw
        rays = np.zeros((len(angles), 6), np.float32)
        rays[:, 0], rays[:, 1], rays[:, 2] = self.pose.x, self.pose.y, min(b.lidar_height, self.config.lidar_obstacle_height - 0.01)
        rays[:, 3], rays[:, 4] = np.cos(world), np.sin(world)
        t = self._cache.lidar(self.config.lidar_obstacle_height).cast_rays(o3d.core.Tensor.from_numpy(rays), nthreads=1)["t_hit"].numpy()
        ranges = np.where(np.isfinite(t) & (t <= b.lidar_range), t, b.lidar_range).astype(np.float32)
        return angles, ranges

    def lidar_points(self) -> np.ndarray:
        """Obstacle points (N, 2) in the robot frame (x forward, y left) from beams with a return."""
        angles, ranges = self.lidar_scan()
        keep = ranges < self.embodiment.lidar_range
        return np.stack([ranges[keep] * np.cos(angles[keep]), ranges[keep] * np.sin(angles[keep])], 1).astype(np.float32)

    def render(self, pose: Pose2D | None = None, camera: CameraSpec | None = None, register: bool = True,
               pin: bool = False) -> RenderResult:
        """Render a view (default: the robot's camera at its pose) and register it with the truth
        (``pin``: keep it registered for the whole episode, as goal images must be)."""
        pose = pose or self.pose
        camera = camera or self.embodiment.camera()
        res = self.renderer.render(pose, camera)
        if register:
            self.truth.register_frame(res.rgb, res.instance_ids, pose, camera, res.depth, self.frame_id, pinned=pin)
        return res

    def observe(self) -> Observation:
        camera = self.embodiment.camera()
        self.frame_id += 1
        cfg = self.config
        res = self.render(self.pose, camera, register=cfg.rgb_noise <= 0)  # noisy frames register below
        rgb, depth = res.rgb, res.depth
        if cfg.depth_noise > 0:
            depth = (depth * (1.0 + self.rng.normal(0.0, cfg.depth_noise, depth.shape))).astype(np.float32)
            depth[res.depth <= 0] = 0.0
        if cfg.rgb_noise > 0:
            noisy = rgb.astype(np.float32) + self.rng.normal(0.0, cfg.rgb_noise, rgb.shape)
            rgb = np.clip(noisy, 0, 255).astype(np.uint8)
            # the truth must know the image the robot reports
            self.truth.register_frame(rgb, res.instance_ids, self.pose, camera, depth, self.frame_id)
        return Observation(
            rgb=rgb, depth=depth, pose=self.pose, camera=camera, time=self.time,
            points=self.lidar_points(), velocity=self.velocity, frame_id=self.frame_id,
        )


class SimRobot:
    """The simulator behind the ``navcore.types.Robot`` protocol."""

    def __init__(self, world: World) -> None:
        self.world = world

    @property
    def embodiment(self) -> Embodiment:
        return self.world.embodiment

    def observe(self) -> Observation:
        return self.world.observe()

    def act(self, command: Command) -> ActResult:
        if isinstance(command, DiscreteAction):
            return self.world.step_discrete(command)
        if isinstance(command, VelocityCommand):
            if command.stop:
                self.world.stopped = True
                return self.world.step_velocity(0.0, 0.0)
            return self.world.step_velocity(command.v, command.w)
        raise TypeError(f"a robot command is a DiscreteAction or a VelocityCommand, not {type(command).__name__}")
