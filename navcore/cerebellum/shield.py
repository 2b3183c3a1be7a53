"""A safety filter between a local planner and the motors: slow down before the footprint would touch.

Deployed robots put a collision monitor under whatever drives them (Nav2's
``collision_monitor`` "approach" mode is one: it scales the commanded speed so
that the robot would stop before a collision). This is the same idea for our
rectangular bodies and their acceleration limits. For a desired (v, w), it
rolls out what the robot would really do: one control period of the
acceleration-limited command, then a full brake (both v and w) at the body's
accelerations. If the footprint along that rollout comes closer than
``margin`` (3 cm) to any obstacle point of the current scan, it tries the same turn
rate at lower speeds, then turning in place, then the speeds without the turn,
then standing still, and returns the first command that keeps the margin. When the robot is already
closer than the margin, a command passes if it does not bring the footprint
any closer (but for a slack that shrinks with the clearance, so that sliding
along a wall passes and repeated steps cannot ratchet in), so the filter
never freezes a robot that can back out of a squeeze by turning; closer
than 6 mm only a command that moves away passes (a 2 deg scan can hide a
wall corner between its beams by a few mm). With a scan
point already inside the footprint (contact: the scan is exact), only a
command whose rollout moves the body away passes, not one that slides along
the obstacle at the same overlap.

It only ever lowers speeds (linear or angular) and never steers toward anything: the planner
above it still decides where to go. The cost is one vectorised rollout of a
few candidates over the nearby scan points; one rollout when the command is safe.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from navcore.cerebellum.world import accel_limited, execute_then_brake, footprint_distance


@dataclass(frozen=True)
class ShieldConfig:
    # m the braking rollout keeps. With the short scan (walls read 0-5 cm near) 0.03 -> 0.75 validation
    # success, 0.015 -> 0.78, 0.008 -> 0.80 with 1 % collisions. With the exact scan the shortfall no longer
    # pads it, and a 2 deg lidar leaves gaps of ~2.5 cm at a large body's corners (0.7 m out) that an
    # obstacle's corner can reach into: 0.015 let a 1.2x0.8 body touch furniture in a house; 0.03
    # validated the same as 0.015 (procedural:1000-1030)
    margin: float = 0.03
    extra_time: float = 0.2  # s simulated after the robot has stopped (sensor and actuation lag)
    sim_dt: float = 0.1  # s between rollout poses
    # ... and when the footprint is already inside the margin (not in contact), where a command passes if it
    # comes no closer: between 0.1 s samples a turning corner sweeps ~2 cm, and a go2 started 3 mm from
    # furniture grazed it there (closed loop, ObjectNav episode 1022); at 0.005 s it sweeps 1 mm
    fine_dt: float = 0.005
    speed_fractions: tuple[float, ...] = (1.0, 0.7, 0.45, 0.25, 0.1)  # of the desired v, tried in order
    reach: float = 1.0  # m beyond the rollout's travel within which points are checked
    # a scan point inside the footprint is contact (the scan is exact to the map's cells): then only a
    # command whose whole rollout gains this much passes, not one that slides along the obstacle
    contact_gain: float = 0.001
    # Inside the margin a command may come closer than the footprint is now by ``slack`` m times its
    # clearance over the margin (1 mm at the margin, 0.5 mm at 15 mm: the scan's points are discrete, and
    # sliding along a wall must pass), so that repeated steps close in geometrically and never reach it.
    # A fixed 1 mm let a shallow creep along a wall come 0.6 mm closer every step, from 16 mm to contact in
    # 2.5 s (g1 on validation map procedural:1264); 1 mm down to 15 mm and none below froze robots there
    slack: float = 0.001
    # Closer than ``floor`` (but not in contact) a command passes only if, besides coming no closer along the
    # way (sampled every fine_dt, with the slack), it stops at least contact_gain farther out than it is
    # now: sliding along a wall a few mm off, a 2 deg scan shows a wall corner
    # between two beams a little more at every step, and each step passed against the scan it had (a
    # 0.5x0.7 robot crept into one on validation, procedural:1265, its true clearance 2-3 mm below the
    # scan's). Validation (procedural:1100-1400, static): g1 unchanged, 1.2x0.8 three episodes fewer of 300,
    # the creep into the corner a timeout instead (docs/cerebellum.md, "The recovery's timing")
    floor: float = 0.006
    # With neither the desired turn at any of the speeds nor the turn in place passing, try the desired
    # speeds without the turn (still only lowering speeds: |w| to 0) before standing still. A rectangle
    # beside a wall swings a corner into it on every turn, so a policy that kept asking to turn away from
    # the wall, toward its goal, was stopped at every step and crawled on in the stall recovery's creeps
    # (g1 along a wall 2.4 cm off, procedural:1165 on validation: 13 s at 0.15 m/s)
    straight: bool = True


class SafetyShield:
    """``disc``: the body is a disc of this radius instead of the rectangle (the ``habitat`` body, whose
    simulated and habitat-lab footprint is a cylinder: a square model's corners would forbid turns in
    place that the disc makes freely)."""

    def __init__(self, dims: np.ndarray, limits: np.ndarray, dt: float, cfg: ShieldConfig = ShieldConfig(),
                 disc: float | None = None, v_min: float = 0.0):
        self.lf, self.lr, self.wh = (float(x) for x in dims)
        self.disc = disc
        self.v_min = min(float(v_min), 0.0)  # a reversing command (v < 0) is rolled out backwards
        self.limits = np.asarray(limits, dtype=np.float64)
        self.dt, self.cfg = dt, cfg
        # points farther than the body's extent + its braking distance from v_max + ``reach`` cannot matter
        self.reach = max(self.lf, self.lr, self.wh) + self.limits[0] ** 2 / (2 * self.limits[2]) + cfg.reach
        self.interventions = 0  # commands changed since construction (for logs and tests)

    def _clearance(self, pts: np.ndarray, cmds: np.ndarray, vel: np.ndarray, step: float | None = None) -> np.ndarray:
        """Minimum footprint clearance (C,) along each candidate's execute-then-brake rollout, sampled every
        ``step`` s (default ``sim_dt``)."""
        return self._profile(pts, cmds, vel, step).min(axis=1)

    def _profile(self, pts: np.ndarray, cmds: np.ndarray, vel: np.ndarray, step: float | None = None) -> np.ndarray:
        """Footprint clearance (C, n) at each pose of each candidate's rollout; the last is where it stops."""
        cfg = self.cfg
        step = cfg.sim_dt if step is None else step
        a_v, a_w = self.limits[2], self.limits[3]
        first = accel_limited(cmds, np.broadcast_to(vel, cmds.shape), self.limits, self.dt, self.v_min)  # (C, 2)
        t_stop = np.maximum(np.abs(first[:, 0]) / a_v, np.abs(first[:, 1]) / a_w)
        n = int(np.ceil((self.dt + float(t_stop.max()) + cfg.extra_time) / step)) + 1
        x, y, th = execute_then_brake(cmds, vel, self.limits, step, self.v_min, n * step, self.dt)  # (C, n)
        # points in each rollout pose's frame: (C, n, P)
        dx, dy = pts[None, None, :, 0] - x[..., None], pts[None, None, :, 1] - y[..., None]
        c, s = np.cos(th)[..., None], np.sin(th)[..., None]
        px, py = c * dx + s * dy, -s * dx + c * dy
        return self._distance(px, py).min(axis=2)

    def _distance(self, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        return footprint_distance(px, py, self.lf, self.lr, self.wh, self.disc)

    def _nearby(self, points: np.ndarray | None) -> np.ndarray:
        """The scan's finite points within ``reach`` (the only ones a rollout can meet), (P, 2)."""
        if points is None or len(points) == 0:
            return np.zeros((0, 2))
        pts = np.asarray(points, dtype=np.float64)
        pts = pts[np.isfinite(pts).all(axis=1)]
        return pts[np.hypot(pts[:, 0], pts[:, 1]) < self.reach]

    def clearances(self, points: np.ndarray | None, cmds: np.ndarray, vel: np.ndarray) -> tuple[float, np.ndarray] | None:
        """(footprint clearance now, minimum clearance along each (v, w) candidate's braking rollout), or
        None when no scan point is near enough to matter."""
        found = self.rollouts(points, cmds, vel)
        return None if found is None else found[:2]

    def rollouts(self, points: np.ndarray | None, cmds: np.ndarray,
                 vel: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray] | None:
        """(clearance now, minimum clearance along each candidate's braking rollout, clearance where each
        stops, whether ``filter`` passes each), sampled as ``filter`` samples (every 5 ms inside the
        margin), or None when no scan point is near enough to matter. At 0.1 s a turning corner passing a
        point 17 mm away reads 31 mm along the rollout; at 5 ms, 17 mm."""
        pts = self._nearby(points)
        if len(pts) == 0:
            return None
        now = float(self._distance(pts[:, 0], pts[:, 1]).min())
        prof = self._profile(pts, np.asarray(cmds, dtype=np.float64), np.asarray(vel, dtype=np.float64), self._step(now))
        return now, prof.min(axis=1), prof[:, -1], self._passes(prof, now)

    def _step(self, now: float) -> float:
        """Rollout sampling for a footprint ``now`` m from the scan: finer inside the margin."""
        return self.cfg.fine_dt if 0.0 <= now < self.cfg.margin else self.cfg.sim_dt

    def _need(self, now: float) -> float:
        """Clearance a non-strict rollout must keep from ``now``: the margin; inside it, not closer by more
        than ``slack`` x now / margin; and with a scan point already inside the footprint (contact), only
        moving away by ``contact_gain`` passes (see also ``_end_need``)."""
        if now < 0.0:
            return now + self.cfg.contact_gain
        return min(self.cfg.margin, now - self.cfg.slack * now / self.cfg.margin)

    def _end_need(self, now: float) -> float:
        """Clearance a non-strict rollout must stop at: closer than ``floor`` (not in contact), ``contact_gain``
        farther out than now; otherwise no condition."""
        return now + self.cfg.contact_gain if 0.0 <= now < self.cfg.floor else -np.inf

    def _passes(self, prof: np.ndarray, now: float, strict: bool = False) -> np.ndarray:
        """Which rollouts (rows of a ``_profile``) the filter passes for a footprint ``now`` m from the scan."""
        if strict:
            return prof.min(axis=1) > self.cfg.margin
        return (prof.min(axis=1) > self._need(now)) & (prof[:, -1] >= self._end_need(now))

    def filter(self, points: np.ndarray | None, desired: np.ndarray, vel: np.ndarray, strict: bool = False) -> np.ndarray:
        """Desired (v, w) -> the fastest candidate whose braking rollout keeps the margin (``strict``: even
        when the robot is already inside it, so that nothing but standing still passes there)."""
        desired = np.asarray(desired, dtype=np.float64)
        pts = self._nearby(points)
        if len(pts) == 0:
            return desired
        now = float(self._distance(pts[:, 0], pts[:, 1]).min())
        vel = np.asarray(vel, dtype=np.float64)
        step = self._step(now)
        if self._passes(self._profile(pts, desired[None, :], vel, step), now, strict)[0]:  # the common case
            return desired
        v_des, w_des = float(desired[0]), float(desired[1])
        self.interventions += 1
        # the first candidate that passes, in order; the speeds without the turn are rolled out only when
        # none of the turning ones passes, and standing still is what is left
        batches = [[(f * v_des, w_des) for f in self.cfg.speed_fractions[1:]] + [(0.0, w_des)]]
        if self.cfg.straight and v_des != 0.0 and w_des != 0.0:
            batches.append([(f * v_des, 0.0) for f in self.cfg.speed_fractions])
        for cands in batches:
            ok = np.flatnonzero(self._passes(self._profile(pts, np.array(cands), vel, step), now, strict))
            if len(ok):
                return np.array(cands[int(ok[0])])
        return np.zeros(2)
