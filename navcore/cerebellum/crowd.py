"""Moving obstacles: track them in the scan, and get out of their way.

A reactive planner sees one scan at a time, so a person walking toward the
robot looks like a post. The safety filter then brakes, and a robot that
stands still in a walker's line is hit anyway: in the benchmark's crossing
people nearly every collision is a person walking into a robot that had
slowed or stopped (the person closing at up to 0.95 m/s, the robot at
under 0.25). Two parts, for any local planner:

``ScanTracker`` follows small objects across scans with the odometry pose.
The scan is cut into segments at range jumps (the adaptive breakpoint rule:
a gap wider than ``segment_gap`` plus ``breakpoint_k`` times the beam spacing
at that range) and at runs of beams with no return; a segment of at least
``min_points`` points and no longer than ``max_extent`` is an object
candidate: its half-width r is half the distance between its end points
plus half a beam spacing at its range, and its centre lies r beyond its
nearest point (a disc's nearest point is on the ray to its centre).
Candidates are matched to the tracks' predicted positions (greedy nearest,
within ``gate``); each track's velocity is the least-squares slope of its
world positions over the last ``history_s``. A track seen in ``min_hits``
scans, seen now, moving faster than ``moving_speed``, and whose points
disagreed with the scan of ``evidence_lag`` before within the last
``evidence_hold`` (see ``CrowdConfig``) is a moving obstacle. Walls are
never candidates; furniture is, and stays still.

``CrowdGuard`` checks the planner's command against the moving obstacles'
constant-velocity predictions: the command held for ``exec_s`` and then a
full brake, over ``horizon``. If the footprint stays ``safe`` metres from
every predicted obstacle the command passes unchanged (the common case).
Otherwise it tries a small grid of commands (forward at three speeds,
standing, reversing where the body may; five turn rates), keeps those that
hold the safety filter's margin from the rest of the scan over the same
look-ahead, and takes the one that stays farthest from the predicted
obstacles (capped at twice ``safe``) with progress toward the target as the
tie-break. Standing still is one of the candidates, so the guard yields when
that is safest; it steps aside when a walker would reach a standing robot.
This is the velocity-obstacle idea (Fiorini and Shiller, 1998) on a sampled
window, as DWA variants for dynamic scenes do. The planners pass a command
the guard picked through the footprint safety filter on the whole scan
(``navcore.cerebellum.planner``): "the rest of the scan" leaves out what is
tracked as moving, and a piece of wall mistaken for a walker is predicted
to walk out of the way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navcore.cerebellum.shield import ShieldConfig
from navcore.cerebellum.world import execute_then_brake, footprint_distance


@dataclass(frozen=True)
class CrowdConfig:
    segment_gap: float = 0.15  # m: consecutive points farther apart than this (+ the beam spacing term) split
    breakpoint_k: float = 2.5  # times the arc between two neighbouring beams at their range
    max_extent: float = 0.9  # m: longer segments are structure and never tracked
    # fewer points are not tracked: a wall seen at a grazing angle breaks into single points that slide
    # along it with the robot; 3 points of a 2 deg lidar see a 0.5 m wide person out to ~4 m
    min_points: int = 3
    min_radius: float = 0.1  # m: the smallest half-width an object is given
    gate: float = 0.5  # m between a track's predicted position and the object that continues it
    history_s: float = 0.8  # s of positions the velocity is fitted over
    min_hits: int = 4  # scans before a track's velocity is trusted
    moving_speed: float = 0.25  # m/s: a trusted track faster than this is a moving obstacle
    max_speed: float = 2.5  # m/s: a faster fit is a wrong match and is ignored
    max_misses: int = 3  # scans a track survives unseen
    # evidence: an object moves only if its points disagree with the scan of evidence_lag s ago: that
    # scan's beam through the point ran on past it (free space then) or stopped well short of it (the
    # object itself stood in front, a walker coming along the line of sight), by at least evidence_tol.
    # A static box's face, whose nearest point and visible outline slide as the robot drives past, agrees
    evidence_lag: float = 0.4  # s
    evidence_tol: float = 0.1  # m
    evidence_share: float = 0.3  # of the object's points
    evidence_hold: float = 1.0  # s a track stays moving after its last evidence (a walker's few points flicker)
    horizon: float = 2.0  # s the guard looks ahead
    exec_s: float = 1.0  # s a command is held in the look-ahead before the full brake
    safe: float = 0.15  # m the look-ahead keeps from every predicted moving obstacle
    margin: float = ShieldConfig.margin  # m kept from the rest of the scan: the safety filter's margin
    progress_weight: float = 0.05  # score per m of progress toward the target (clearance scores 1 per m)


def segment_scan(points: np.ndarray, cfg: CrowdConfig, full: bool = False):
    """Robot-frame points -> (the point indices in angle order, each segment's first position in that
    order, the beam spacing in rad). Segments are contiguous runs of the order; when the first and last
    meet across the back of a 360 deg scan the order is rotated so that they form one run. ``full`` adds
    the bearings and ranges in ascending bearing order."""
    if len(points) == 0:
        empty = (np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), 0.0)
        return empty + (np.zeros(0), np.zeros(0)) if full else empty
    ang = np.arctan2(points[:, 1], points[:, 0])
    order = np.argsort(ang, kind="stable")
    p, a = points[order], ang[order]
    rng = np.hypot(p[:, 0], p[:, 1])
    gap = np.hypot(p[1:, 0] - p[:-1, 0], p[1:, 1] - p[:-1, 1])
    da = a[1:] - a[:-1]
    pos = da > 1e-9
    if pos.any():  # the beam spacing: the median angle between neighbours (np.median costs ~10x more)
        dp = da[pos]
        step = float(np.partition(dp, len(dp) // 2)[len(dp) // 2])
    else:
        step = 0.0
    limit = cfg.segment_gap + cfg.breakpoint_k * np.minimum(rng[1:], rng[:-1]) * step
    # a run of beams with no return between two points also separates them
    cuts = np.flatnonzero((gap > limit) | (da > 1.5 * step)) + 1
    starts = np.concatenate([[0], cuts]).astype(np.int64)
    if len(cuts):
        wrap = math.hypot(p[0, 0] - p[-1, 0], p[0, 1] - p[-1, 1])
        dphi = (a[0] + 2 * math.pi) - a[-1]
        if dphi <= 1.5 * step and wrap <= cfg.segment_gap + cfg.breakpoint_k * min(rng[0], rng[-1]) * step:
            shift = int(cuts[-1])  # the last run moves to the front and joins the first
            order = np.roll(order, len(order) - shift)
            starts = np.concatenate([[0], cuts[:-1] + (len(order) - shift)]).astype(np.int64)
    return (order, starts, step, a, rng) if full else (order, starts, step)


def segments(points: np.ndarray, cfg: CrowdConfig) -> list[np.ndarray]:
    """The segments of :func:`segment_scan` as index arrays (for tests and plots)."""
    order, starts, _ = segment_scan(points, cfg)
    return np.split(order, starts[1:]) if len(order) else []


class ScanTracker:
    """Follows small objects across scans (world frame, from the odometry pose); see the module docstring.
    Tracks are rows of fixed-size arrays: a ring of the last ``history`` positions and times, a miss count."""

    history = 16  # positions kept per track (the fit uses those within ``history_s``)

    def __init__(self, cfg: CrowdConfig = CrowdConfig()):
        self.cfg = cfg
        self.reset()

    def reset(self) -> None:
        h = self.history
        self.xy = np.zeros((0, h, 2))
        self.t = np.full((0, h), -np.inf)
        self.radius = np.zeros(0)
        self.misses = np.zeros(0, dtype=np.int64)
        self.velocity = np.zeros((0, 2))
        self.head = np.zeros(0, dtype=np.int64)  # where each track's next position goes (a ring)
        self.evidence_t = np.zeros(0)  # when each track last disagreed with the older scan
        self.last_time: float | None = None
        self.past: list[tuple[float, tuple[float, float, float], np.ndarray, np.ndarray]] = []  # t, pose, angles, ranges

    def _changed(self, pts: np.ndarray, pose: tuple[float, float, float], t: float) -> np.ndarray:
        """(N,) True where a robot-frame point disagrees with the scan of ``evidence_lag`` ago: that scan's
        beam through it ended more than ``evidence_tol`` before or after it, or saw nothing in range."""
        cfg = self.cfg
        out = np.zeros(len(pts), dtype=bool)
        old = [p for p in self.past if p[0] <= t - cfg.evidence_lag + 1e-6]
        if not old or len(pts) == 0:
            return out
        _, (ox, oy, oyaw), ang, rng = old[-1]
        x0, y0, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        wx, wy = x0 + c * pts[:, 0] - s * pts[:, 1], y0 + s * pts[:, 0] + c * pts[:, 1]
        dx, dy = wx - ox, wy - oy
        oc, os_ = math.cos(oyaw), math.sin(oyaw)
        qx, qy = oc * dx + os_ * dy, -os_ * dx + oc * dy
        qa, qr = np.arctan2(qy, qx), np.hypot(qx, qy)
        if len(ang) < 2:
            return out
        i = np.clip(np.searchsorted(ang, qa), 1, len(ang) - 1)
        j = np.where(np.abs(ang[i] - qa) < np.abs(qa - ang[i - 1]), i, i - 1)
        da = np.diff(ang)
        da = da[da > 1e-9]
        step = float(np.partition(da, len(da) // 2)[len(da) // 2]) if len(da) else 0.0
        near = np.abs(ang[j] - qa) <= max(step, 1e-6)  # an old beam ran (almost) through this point
        # no old return near this bearing but inside the sensor's field of view: that beam saw nothing
        # within range (a scan given as points leaves out the beams without a return)
        if ang[-1] - ang[0] > math.radians(300.0):
            in_view = np.ones(len(qa), dtype=bool)
        else:
            in_view = (qa >= ang[0]) & (qa <= ang[-1])
        return np.where(near, np.abs(rng[j] - qr) > cfg.evidence_tol, in_view)

    def objects(self, pts: np.ndarray, pose: tuple[float, float, float], seg=None) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """Object candidates of one scan: world centres (K, 2), half-widths (K,), each one's point indices
        (``seg``: this scan's :func:`segment_scan`, if already cut)."""
        cfg = self.cfg
        order, starts, step = segment_scan(pts, cfg) if seg is None else seg[:3]
        if len(order) == 0:
            return np.zeros((0, 2)), np.zeros(0), []
        ends = np.append(starts[1:], len(order))
        count = ends - starts
        p = pts[order]
        ext = np.hypot(p[ends - 1, 0] - p[starts, 0], p[ends - 1, 1] - p[starts, 1])
        ks = np.flatnonzero((count >= cfg.min_points) & (ext <= cfg.max_extent))
        if len(ks) == 0:
            return np.zeros((0, 2)), np.zeros(0), []
        rng = np.hypot(p[:, 0], p[:, 1])
        # each segment's nearest point: sorted by (segment, range), a segment's first entry is its nearest
        first = np.lexsort((rng, np.repeat(np.arange(len(starts)), count)))[starts[ks]]
        near_pt, nearest = p[first], rng[first]
        # the beams stop short of the outline's ends by about half a beam spacing on each side
        r = np.maximum(0.5 * ext[ks] + 0.5 * nearest * step, cfg.min_radius)
        m = near_pt * (1.0 + r / np.maximum(nearest, 1e-6))[:, None]  # a disc's nearest point is on its centre's ray
        x0, y0, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        cen = np.stack([x0 + c * m[:, 0] - s * m[:, 1], y0 + s * m[:, 0] + c * m[:, 1]], axis=1)
        return cen, r, [order[starts[k]:ends[k]] for k in ks]

    def update(self, points: np.ndarray | None, pose: tuple[float, float, float], t: float,
               dt_default: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
        """One scan -> (moving obstacles (M, 5): robot-frame x, y, vx, vy, radius; a (N,) mask of the
        points that belong to them)."""
        cfg = self.cfg
        pts = np.zeros((0, 2)) if points is None else np.asarray(points, dtype=np.float64).reshape(-1, 2)
        mask = np.zeros(len(pts), dtype=bool)
        finite = np.isfinite(pts).all(axis=1)
        if self.last_time is not None and t <= self.last_time:  # a clock that did not move: assume one period
            t = self.last_time + dt_default
        self.last_time = t
        idx_all = np.flatnonzero(finite)
        fin = pts[finite]
        seg = segment_scan(fin, cfg, full=True)
        cen, radii, members = self.objects(fin, pose, seg)
        match = self._associate(cen, t)
        new = match < 0
        if new.any():  # a track for each object that continues none
            k = int(new.sum())
            h = self.history
            self.xy = np.concatenate([self.xy, np.zeros((k, h, 2))])
            self.t = np.concatenate([self.t, np.full((k, h), -np.inf)])
            self.radius = np.concatenate([self.radius, radii[new]])
            self.misses = np.concatenate([self.misses, np.zeros(k, dtype=np.int64)])
            self.velocity = np.concatenate([self.velocity, np.zeros((k, 2))])
            self.head = np.concatenate([self.head, np.zeros(k, dtype=np.int64)])
            self.evidence_t = np.concatenate([self.evidence_t, np.full(k, -np.inf)])
            match[new] = np.arange(len(self.radius) - k, len(self.radius))
        self.misses += 1
        since = t - cfg.history_s - 1e-9
        moving_obj = np.zeros(0, dtype=np.int64)
        if len(match):
            slot = self.head[match]
            self.xy[match, slot] = cen
            self.t[match, slot] = t
            self.head[match] = (slot + 1) % self.history
            old = ~new
            self.radius[match[old]] = 0.7 * self.radius[match[old]] + 0.3 * radii[old]
            self.misses[match] = 0
            recent = self.t[match] >= since
            vel = self._fit(self.xy[match], self.t[match], recent)
            self.velocity[match] = vel
            speed = np.hypot(vel[:, 0], vel[:, 1])
            fast = np.flatnonzero((recent.sum(axis=1) >= cfg.min_hits) & (speed > cfg.moving_speed) & (speed < cfg.max_speed))
            if len(fast):  # the evidence is only needed for the objects whose track moves
                changed = self._changed(fin[np.concatenate([members[j] for j in fast])], pose, t)
                counts = np.array([len(members[j]) for j in fast])
                share = np.add.reduceat(changed.astype(np.float64), np.concatenate([[0], np.cumsum(counts)[:-1]])) / counts
                self.evidence_t[match[fast[share >= cfg.evidence_share]]] = t
                moving_obj = fast[self.evidence_t[match[fast]] >= t - cfg.evidence_hold]
        x0, y0, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        k = match[moving_obj]
        dx, dy = cen[moving_obj, 0] - x0, cen[moving_obj, 1] - y0
        vx, vy = self.velocity[k, 0], self.velocity[k, 1]
        out = np.stack([c * dx + s * dy, -s * dx + c * dy, c * vx + s * vy, -s * vx + c * vy, self.radius[k]], axis=1)
        for j in moving_obj:
            mask[idx_all[members[j]]] = True
        self.past.append((t, tuple(pose), seg[3], seg[4]))
        del self.past[: max(0, len(self.past) - int(round(cfg.evidence_lag / dt_default)) - 2)]
        alive = self.misses <= cfg.max_misses
        if not alive.all():
            self.xy, self.t, self.radius = self.xy[alive], self.t[alive], self.radius[alive]
            self.misses, self.velocity, self.head = self.misses[alive], self.velocity[alive], self.head[alive]
            self.evidence_t = self.evidence_t[alive]
        return out, mask

    def _associate(self, cen: np.ndarray, t: float) -> np.ndarray:
        """Each object's track index (greedy nearest to the tracks' predictions within the gate), or -1."""
        out = np.full(len(cen), -1, dtype=np.int64)
        if len(self.radius) == 0 or len(cen) == 0:
            return out
        last = (self.head - 1) % self.history
        rows = np.arange(len(last))
        pred = self.xy[rows, last] + self.velocity * (t - self.t[rows, last])[:, None]
        dist = np.hypot(cen[:, None, 0] - pred[None, :, 0], cen[:, None, 1] - pred[None, :, 1]).ravel()
        n_tr = len(self.radius)
        flat = np.flatnonzero(dist <= self.cfg.gate)
        used_tr = np.zeros(n_tr, dtype=bool)
        for f in flat[np.argsort(dist[flat], kind="stable")]:
            j, k = divmod(int(f), n_tr)
            if out[j] < 0 and not used_tr[k]:
                out[j] = k
                used_tr[k] = True
        return out

    @staticmethod
    def _fit(xy: np.ndarray, t: np.ndarray, recent: np.ndarray) -> np.ndarray:
        """Least-squares velocity (K, 2) of each track's ``recent`` positions (K, H)."""
        w = recent.astype(np.float64)
        n = np.maximum(w.sum(axis=1), 1.0)
        tt = np.where(w > 0, t, 0.0)
        tm = (w * tt).sum(axis=1) / n
        tc = (tt - tm[:, None]) * w
        den = (tc * tc).sum(axis=1)
        xm = (w[..., None] * xy).sum(axis=1) / n[:, None]
        num = (tc[..., None] * (xy - xm[:, None, :])).sum(axis=1)
        return np.where((den > 1e-12)[:, None], num / np.maximum(den, 1e-12)[:, None], 0.0)


class CrowdGuard:
    """Tracks moving obstacles in the scan and changes a command that would meet one (module docstring)."""

    def __init__(self, dims: np.ndarray, limits: np.ndarray, dt: float, cfg: CrowdConfig = CrowdConfig(),
                 disc: float | None = None, v_min: float = 0.0):
        self.lf, self.lr, self.wh = (float(x) for x in dims)
        self.limits = np.asarray(limits, dtype=np.float64)
        self.dt, self.cfg, self.disc = dt, cfg, disc
        self.v_min = min(float(v_min), 0.0)
        self.tracker = ScanTracker(cfg)
        self.moving = np.zeros((0, 5))
        self.static = np.zeros((0, 2))
        self.interventions = 0  # commands changed since construction
        speeds = [1.0, 0.6, 0.3, 0.0]
        vs = [f * self.limits[0] for f in speeds] + ([max(self.v_min, -0.5 * self.limits[0])] if self.v_min < 0 else [])
        ws = [f * self.limits[1] for f in (-1.0, -0.5, 0.0, 0.5, 1.0)]
        self.candidates = np.array([(v, w) for v in vs for w in ws])

    def reset(self) -> None:
        self.tracker.reset()
        self.moving = np.zeros((0, 5))
        self.static = np.zeros((0, 2))

    def observe(self, points: np.ndarray | None, pose: tuple[float, float, float], t: float) -> None:
        pts = np.zeros((0, 2)) if points is None else np.asarray(points, dtype=np.float64).reshape(-1, 2)
        self.moving, mask = self.tracker.update(pts, pose, t, self.dt)
        rest = pts[~mask]
        self.static = rest[np.isfinite(rest).all(axis=1)]

    def _footprint(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        return footprint_distance(px, py, self.lf, self.lr, self.wh, self.disc)

    def _moving_clearance(self, xs, ys, ths) -> np.ndarray:
        m = self.moving
        t = (np.arange(xs.shape[1]) + 1) * self.dt
        px = m[None, None, :, 0] + m[None, None, :, 2] * t[None, :, None]
        py = m[None, None, :, 1] + m[None, None, :, 3] * t[None, :, None]
        dx, dy = px - xs[..., None], py - ys[..., None]
        c, s = np.cos(ths)[..., None], np.sin(ths)[..., None]
        return (self._footprint(c * dx + s * dy, -s * dx + c * dy) - m[None, None, :, 4]).min(axis=(1, 2))

    def _static_clearance(self, xs, ys, ths) -> tuple[float, np.ndarray]:
        pts = self.static
        if len(pts) == 0:
            return math.inf, np.full(xs.shape[0], math.inf)
        reach = max(self.lf, self.lr, self.wh) + float(np.hypot(xs, ys).max()) + 0.5
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) < reach]
        if len(pts) == 0:
            return math.inf, np.full(xs.shape[0], math.inf)
        now = float(self._footprint(pts[:, 0], pts[:, 1]).min())
        dx, dy = pts[None, None, :, 0] - xs[..., None], pts[None, None, :, 1] - ys[..., None]
        c, s = np.cos(ths)[..., None], np.sin(ths)[..., None]
        return now, self._footprint(c * dx + s * dy, -s * dx + c * dy).min(axis=(1, 2))

    def guard(self, desired: np.ndarray, vel: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The planner's desired (v, w) -> the same, or the sampled command that keeps farthest from the
        predicted moving obstacles (see the module docstring). ``goal`` is the robot-frame target."""
        if len(self.moving) == 0:
            return desired
        cfg = self.cfg
        desired = np.asarray(desired, dtype=np.float64)
        vel = np.asarray(vel, dtype=np.float64)
        xs, ys, ths = execute_then_brake(desired[None], vel, self.limits, self.dt, self.v_min, cfg.horizon, cfg.exec_s)
        base = float(self._moving_clearance(xs, ys, ths)[0])
        if base >= cfg.safe:
            return desired
        cands = self.candidates
        xs, ys, ths = execute_then_brake(cands, vel, self.limits, self.dt, self.v_min, cfg.horizon, cfg.exec_s)
        moving = self._moving_clearance(xs, ys, ths)
        now, static = self._static_clearance(xs, ys, ths)
        need = now + 1e-3 if now < 0.0 else min(cfg.margin, now - 1e-3)
        ok = static > need
        if not ok.any():
            return desired
        g = np.asarray(goal, dtype=np.float64)
        gn = g / (float(np.hypot(*g)) + 1e-9)
        progress = xs[:, -1] * gn[0] + ys[:, -1] * gn[1]
        score = np.minimum(moving, 2 * cfg.safe) + cfg.progress_weight * progress
        score[~ok] = -np.inf
        k = int(np.argmax(score))
        if moving[k] <= base:
            return desired
        self.interventions += 1
        return cands[k].copy()
