"""Local planners behind the navigator's interface: ``plan(observation, target_xy, bev_map) -> VelocityCommand``.

``observation.points`` are (N, 2) robot-frame obstacle points (any count,
any field of view), ``observation.pose`` the odometry pose, and
``observation.velocity`` the current (v, w); ``target_xy`` is a world-frame
(sub-)goal a few metres ahead. The map is not used: these planners react to
points only. Commands respect the body's speed and acceleration limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navcore.cerebellum.crowd import CrowdConfig, CrowdGuard
from navcore.cerebellum.dwa import DWA, DWAConfig
from navcore.cerebellum.feasibility import feasibility
from navcore.cerebellum.features import BodyLimits, action_to_velocity, sector_points, state_vector
from navcore.cerebellum.maps import GridMap
from navcore.cerebellum.policy import NumpyPolicy
from navcore.cerebellum.shield import SafetyShield
from navcore.cerebellum.world import DT, accel_limited
from navcore.embodiment import Embodiment
from navcore.types import Observation, VelocityCommand

DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "weights" / "policy.npz"


def weights_sha256(path: str | Path | None = None) -> str | None:
    """First 16 hex digits of the weights file's sha256 (the shipped weights by default; None if absent):
    what result files record so that a row can be traced to the weights that produced it."""
    import hashlib

    p = Path(path) if path is not None else DEFAULT_WEIGHTS
    return hashlib.sha256(p.read_bytes()).hexdigest()[:16] if p.is_file() else None


@dataclass(frozen=True)
class PlannerConfig:
    dt: float = DT  # s, the navigator's 10 Hz control period (the policy was trained at it)
    goal_tolerance: float = 0.3  # m; within this of the target the planner brakes (training's arrival radius)
    # Arrival: a target nearer than arrival_extend m is handed to the policy at that distance on its bearing,
    # and the forward speed is capped by the braking profile v <= sqrt(2 a_v_max (d - goal_tolerance / 2))
    # instead. The policy learned from a teacher that scores where its rollouts end after braking, so it
    # slows over the last metre and a half, and handed a goal round a door frame at 1-1.4 m it stood
    # turning (traced on validation). None: the target as given.
    arrival_extend: float | None = 1.5  # m; the shortest sub-goal distance of training (EpisodeConfig.lookahead)
    # ... but never through an obstacle: the extension ends arrival_free m short of where the scan's free run
    # along the target's bearing ends (the body's corridor, as for the recovery's open heading), and not
    # before the target itself. A goal 0.4 m from a wall used to be handed on 1 m behind it, and the policy
    # circled away from it (g1 on validation: 10 s loops beside the goal). None: extend regardless.
    arrival_free: float | None = 0.1  # m
    # DRL stall recovery (with the shield): moved < stall_distance and turned < stall_turn over the last
    # stall_s short of the target -> pick the open heading nearest the target's bearing (the scan's free
    # run along the body's corridor, >= escape_free m), turn in place toward it at recovery_w x w_max for
    # at most recovery_s, or as long as that turn takes plus 0.5 s if longer (g1 at 1 rad/s needs 3.1 s
    # for half a turn), then drive it for creep_s at creep_v x v_max; all through the shield. With no
    # open heading: turn toward the target's side (the other way if the shield blocks it). Then the policy.
    # validation (procedural:1000-1030), short scan: 2.0 s 0.953 / 0.920 / 0.860, 1.5 s 0.960 / 0.927 / 0.873,
    # 1.0 s a collision; exact scan + contact rule: 1.5 s 0.973 / 0.953 / 0.920, 1.0 s 0.987 / 0.953 / 0.967.
    # 0.7 s and 0.07 m (the same 0.1 m/s), with the turn at the full w_max instead of 0.7 of it: validation
    # (procedural:1100-1300, 5 bodies x 200, static) success 956 -> 961 of 1,000, no collision, g1 1.079 /
    # 1.047 -> 1.032 / 1.040 of DWA's time; 0.5 s / 0.05 m lost 3 of 600 (g1, go2, 0.5x0.7), 0.5 s / 0.1 m
    # stalled robots that were only driving slowly (2,000+ recoveries per 100 episodes), 0.8 s / 0.1 m let a
    # 0.5x0.7 creep into a corner between lidar beams once (docs/cerebellum.md, "The recovery's timing")
    stall_s: float = 0.7
    stall_distance: float = 0.07  # m
    stall_turn: float = 0.35  # rad
    recovery_s: float = 2.0
    recovery_w: float = 1.0  # share of w_max
    creep_s: float = 1.0
    creep_v: float = 0.3  # share of v_max
    escape_free: float = 0.4  # m of free run ahead that makes a heading open
    # m of free run (capped at 1.5 m) traded per rad away from the target's bearing. 0.5 picked the long
    # empty corridor the robot had come down over the short open way on past a wall's end (traced: g1 on
    # procedural:1199, 17 s lost); validation (procedural:1100-1200, 5 bodies x 100) in docs/cerebellum.md
    escape_bias: float = 1.0
    # The open heading is searched every escape_step_deg over the full turn, and then moved up to
    # escape_inset_deg into the run of open headings it lies in (toward the run's middle); the turn ends
    # facing it within escape_facing_deg, or within its distance to the run's nearer end if that is less.
    # Searched every 15 deg with no inset, a door the body fits at a few degrees only was missed: a 0.5x0.7
    # robot stalled in one at 0.4 rad from its way through turned round to the corridor behind (bench
    # procedural:145, 33.5 s against DWA's 10.7 s); and the nearest open heading is the run's edge, where
    # the drive out along it, begun 10 deg off, meets the door frame (docs/cerebellum.md, "The open heading")
    escape_step_deg: float = 3.0
    escape_inset_deg: float = 10.0
    escape_facing_deg: float = 10.0
    # A rectangle whose best open heading lies more than 90 deg from the target's bearing (or that has
    # none) first plans on a lattice over a local grid of the scan (navcore.cerebellum.feasibility: turns
    # in place and straight drives, lattice_res m cells within lattice_reach m, the body grown by
    # lattice_inflate m) a way toward the target, and drives the plan's first lattice_segments turn-and-drive
    # segments (at the creep's speed, every command through the filter) before the policy drives again;
    # with no such way, or when the filter refuses a step of it, the recovery goes on as before. Off:
    # lattice_reach = 0. A robot stalled in front of a door it is not lined up with has no straight open
    # heading through it, so the open heading was the way back (1.2x0.8 in the generated houses looped
    # turning round and back every 8-9 s until the timeout).
    lattice_reach: float = 2.0  # m
    lattice_res: float = 0.025  # m
    lattice_inflate: float = 0.0  # m
    lattice_segments: int = 3
    # The recovery's turn keeps the shield's full margin (rectangles; a disc's turn sweeps nothing). When
    # the shield blocks it, a body that may reverse (Embodiment.v_min < 0; wedged: a corner at the front,
    # no room to swing) backs straight out for at most backup_s at backup_v m/s (capped by |v_min|), the
    # scan behind the drive centre keeping the full margin, then turns again with a fresh recovery_s; at
    # most max_backups times per recovery (Nav2's BackUp behaviour). Otherwise, or after that, it turns the
    # other way for the rest of the recovery; with that way blocked too (a post beside a corner), now or
    # after it has turned some way (it does not turn back again: that swung it to and fro on the spot for
    # 12 s, traced on procedural:1174), it drives straight ahead for creep_s if the shield lets it (the way
    # a robot wedged beside a post slides out).
    backup_s: float = 1.5
    backup_v: float = 0.2  # m/s
    # A rectangle whose turn to the open heading sweeps a corner into the scan (either way round) first
    # drives straight, forward at creep_v x v_max or back at backup_v where it may reverse, to the nearest
    # point along its axis, at most reposition_max m away, from which the whole turn keeps the shield's
    # margin (the sweep sampled every 2 deg; driving there keeps it too), then turns (the way found, even
    # the long way round) and drives out as usual. 0: no such manoeuvre. Validation (procedural:1100-1200,
    # 5 bodies x 100, static): success 0.954 -> 0.966 at 0.3 m (0.960 at 0.6), no collision, 1.2 % quicker
    # on the episodes both finish, a fifth fewer recoveries.
    reposition_max: float = 0.3  # m
    max_backups: int = 2
    backup_min_fov_deg: float = 300.0  # a sensor narrower than this cannot see behind the body: no back-up
    # Wedged (both turns, the back-up and the creep refused: the scan a few mm from the footprint on two
    # sides), it edges out: each step takes the slow arc (creep_v forward, or backup_v back where the body may reverse,
    # at +-0.5 or 1 x recovery_w x w_max) that the filter passes and whose braking rollout stops farthest
    # from the scan, if that is at least escape_gain m farther than now (the rollouts measured as the filter
    # measures them); otherwise it waits as before. 1 mm, the filter's own gain for a body in contact
    # (ShieldConfig.contact_gain): at 2 mm a 1.2x0.8 robot with a scan point 4 mm inside its side (a post
    # between lidar beams, seen late) had no arc and stood until the episode timed out (bench episode 0);
    # validation (procedural:1100:1300, 5 bodies x 200): +2 episodes, the rest identical, no collision.
    escape_gain: float = 0.001
    escape_s: float = 1.0  # at most this long, and only until the scan is escape_clear m off the footprint;
    escape_clear: float = 0.05  # then the recovery turns again with a fresh recovery_s


class _Base:
    def __init__(self, embodiment: Embodiment, cfg: PlannerConfig = PlannerConfig(), crowd: CrowdConfig | None = None):
        self.embodiment, self.cfg = embodiment, cfg
        self.body = BodyLimits.from_embodiment(embodiment)
        self.dims, self.limits = self.body.dims, self.body.limits
        # the habitat body is a disc (habitat-lab's cylinder agent, and the simulator's footprint): the
        # safety filter and DWA test the disc; the policy still sees its bounding square (trained on rectangles)
        self.disc = embodiment.disc_radius
        self._last = np.zeros(2)
        self._spin_shield: SafetyShield | None = None  # checks spin_command's turns; built on first use
        # moving obstacles tracked in the scan; a command that would meet one is changed (navcore.cerebellum.crowd)
        self.crowd = (CrowdGuard(self.dims, self.limits, cfg.dt, crowd, disc=self.disc, v_min=embodiment.v_min)
                      if crowd is not None else None)
        self._goal = np.zeros(2)
        self._points: np.ndarray | None = None  # this period's scan (what the guard's command is filtered against)
        self._guard_shield: SafetyShield | None = None  # built on the guard's first intervention

    def reset(self) -> None:
        self._last = np.zeros(2)
        if self.crowd is not None:
            self.crowd.reset()

    def _inputs(self, observation: Observation, target_xy) -> tuple[np.ndarray, np.ndarray, float]:
        pose = observation.pose
        gx, gy = pose.to_robot_frame(float(target_xy[0]), float(target_xy[1]))
        vel = np.asarray(observation.velocity, dtype=np.float64)  # odometry; the sim zeroes it on a bump
        if self.crowd is not None:
            self.crowd.observe(observation.points, (pose.x, pose.y, pose.yaw), float(observation.time))
        self._goal = np.array([gx, gy])
        self._points = observation.points
        return np.array([gx, gy]), vel, math.hypot(gx, gy)

    def _finish(self, desired: np.ndarray, vel: np.ndarray, guard: bool = True) -> VelocityCommand:
        if guard and self.crowd is not None:
            before = self.crowd.interventions
            desired = self.crowd.guard(desired, vel, self._goal)
            if self.crowd.interventions != before:
                # The guard's own static check leaves out the points it tracks as moving, so a piece of wall
                # mistaken for a walker (predicted to walk on) could be driven into: its command passes the
                # footprint filter on the whole scan, like every other command (seen on 1.2x0.8, procedural:122)
                if self._guard_shield is None:
                    self._guard_shield = SafetyShield(self.dims, self.limits, self.cfg.dt, disc=self.disc,
                                                      v_min=self.embodiment.v_min)
                desired = self._guard_shield.filter(self._points, desired, vel)
        cmd = accel_limited(desired, vel, self.limits, self.cfg.dt, v_min=min(self.embodiment.v_min, 0.0))
        self._last = cmd
        return VelocityCommand(float(cmd[0]), float(cmd[1]))

    def _stop(self, vel: np.ndarray) -> VelocityCommand:
        # brake within the acceleration limits; ``stop=True`` is the navigator's call (it ends the episode)
        return self._finish(np.zeros(2), vel)

    def spin_command(self, observation: Observation, w: float) -> VelocityCommand | None:
        """A turn in place at ``w`` (the navigator's look-around), or None when the footprint would come
        within the safety filter's margin of the scan doing it (a rectangle's corners sweep; a disc's do
        not), so that the caller turns the other way instead of scraping the wall."""
        if self._spin_shield is None:
            self._spin_shield = SafetyShield(self.dims, self.limits, self.cfg.dt, disc=self.disc)
        vel = np.asarray(observation.velocity, dtype=np.float64)
        desired = np.array([0.0, float(w)])
        safe = self._spin_shield.filter(observation.points, desired, vel, strict=self.disc is None)
        if safe[1] == 0.0 and w != 0.0:
            return None
        return self._finish(safe, vel, guard=False)  # a look-around turn, not a move: the guard is for plan()


class DRLPlanner(_Base):
    """The cerebellum: PointNet + SAC actor, numpy forward pass (one thread, ~0.1-0.2 ms).

    With ``shield`` (the default) the policy's command passes the footprint
    safety filter of :mod:`navcore.cerebellum.shield`, which only lowers speed,
    and a robot that has stalled short of its target for ``stall_s`` recovers
    (``PlannerConfig``): it turns to the open heading nearest the target and
    drives it briefly before the policy drives again (Nav2's and move_base's
    spin recovery plus a drive out): the policy alone can park in front of an
    obstacle it would have to turn away from, and the filter keeps it there.
    When the filter blocks that turn (a corner in front, no room to swing), a
    body that may reverse backs straight out first (Nav2's BackUp); with both
    turns and the back-up blocked it creeps straight ahead where the filter
    allows, and jammed so that the creep is refused too it edges out along the
    slow arc that gains the most clearance. The policy itself only ever drives
    forward.
    With the filter it also runs the moving-obstacle guard of
    :mod:`navcore.cerebellum.crowd` (``crowd=None`` turns it off): walkers
    tracked in the scan, and a command that would meet one's predicted path
    replaced by the sampled command that keeps farthest from it.
    ``shield=False`` is the policy alone (the benchmark's ``drl-raw``).
    """

    def __init__(self, embodiment: Embodiment, weights_path: str | Path | None = None, cfg: PlannerConfig = PlannerConfig(),
                 shield: bool = True, crowd: CrowdConfig | None = CrowdConfig()):
        super().__init__(embodiment, cfg, crowd if shield else None)
        path = Path(weights_path) if weights_path is not None else DEFAULT_WEIGHTS
        if not path.is_file():
            raise FileNotFoundError(f"no cerebellum weights at {path}; train with `fsunav cerebellum train`")
        self.policy = NumpyPolicy(path)
        self.shield = SafetyShield(self.dims, self.limits, cfg.dt, disc=self.disc, v_min=embodiment.v_min) if shield else None
        self._spin_shield = self.shield  # the look-around's turns are checked by the same filter
        self.recover = shield  # the recovery turn comes with the shield (it is what keeps the turn safe)
        self.recoveries = 0
        self._poses: list[tuple[float, float, float]] = []
        self._plan: list[tuple[float, float]] = []  # (world yaw, m) segments of the lattice plan still to drive
        self._drive: tuple[float, float, float] | None = None  # the plan's current drive: start x, y and length
        self.lattice_plans = 0  # recoveries that drove a lattice plan (for logs and tests)
        self._recovery_left = 0
        self._base_left = 0  # what is left of recovery_s (the allowance without the extension for a long turn)
        self._recovery_sign = 1.0
        self._escape_yaw: float | None = None  # world heading the recovery turns to, then drives
        self._escape_tol = math.radians(self.cfg.escape_facing_deg)  # how near it counts as facing it
        self._creep_left = 0
        self._backup_left = 0
        self._escape_left = 0
        self._backups = 0  # back-ups in the current recovery
        self._forced_sign: float | None = None  # the recovery turns this way after the other was blocked
        self.backups = 0  # back-ups since construction (for logs and tests)
        self.repositions = 0  # planned moves to where a blocked turn fits (likewise)
        self._repo_left = 0  # steps left of the move along the axis before the turn
        self._repo_goal = 0.0  # signed m along the axis from where the recovery began
        self._repo_from: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.escapes = 0  # escapes from a wedge started since construction (likewise)
        # backing up needs the body's permission and a scan that sees behind it (a forward depth band does not)
        self.can_back_up = embodiment.v_min < 0.0 and embodiment.lidar_fov_deg >= cfg.backup_min_fov_deg

    def reset(self) -> None:
        super().reset()
        self._poses.clear()
        self._recovery_left = 0
        self._creep_left = 0
        self._backup_left = 0
        self._escape_left = 0
        self._repo_left = 0
        self._plan, self._drive = [], None

    def _stalled(self, observation: Observation) -> bool:
        p = observation.pose
        self._poses.append((p.x, p.y, p.yaw))
        window = max(2, int(round(self.cfg.stall_s / self.cfg.dt)))
        del self._poses[:-window]
        if len(self._poses) < window:
            return False
        x0, y0, _ = self._poses[0]
        yaws = np.unwrap([q[2] for q in self._poses])
        return math.hypot(p.x - x0, p.y - y0) < self.cfg.stall_distance and np.ptp(yaws) < self.cfg.stall_turn

    def plan(self, observation: Observation, target_xy, bev_map=None) -> VelocityCommand:
        goal, vel, dist = self._inputs(observation, target_xy)
        if dist < self.cfg.goal_tolerance:
            self._recovery_left = self._creep_left = self._backup_left = self._escape_left = self._repo_left = 0
            self._plan, self._drive = [], None
            return self._stop(vel)
        stalled = self._stalled(observation) if self.recover else False
        yaw = observation.pose.yaw
        if stalled and self._recovery_left == 0 and self._creep_left == 0 and self._backup_left == 0 and self._escape_left == 0:
            self._recovery_left = self._base_left = int(round(self.cfg.recovery_s / self.cfg.dt))
            self._backups, self._forced_sign = 0, None
            bearing = math.atan2(goal[1], goal[0])
            heading, half = self.open_way(observation.points, bearing)
            self._plan, self._drive = [], None
            if (self.cfg.lattice_reach > 0.0 and self.disc is None and self.shield is not None
                    and (heading is None or abs(math.remainder(heading - bearing, 2 * math.pi)) > math.pi / 2)):
                segs = self.lattice_plan(observation.points, goal)
                if segs:
                    self.lattice_plans += 1
                    self._plan = [(yaw + h, d) for h, d in segs]
                    heading, half = math.remainder(segs[0][0], 2 * math.pi), math.radians(2.0)
            self._escape_yaw = None if heading is None else yaw + heading
            self._escape_tol = min(math.radians(self.cfg.escape_facing_deg), half)
            if heading is not None:  # time for the whole turn to the open heading
                need = abs(heading) / (self.cfg.recovery_w * self.limits[1]) + 0.5
                self._recovery_left = max(self._recovery_left, int(math.ceil(need / self.cfg.dt)))
            rel = bearing if heading is None else heading
            self._recovery_sign = 1.0 if rel >= 0 else -1.0
            self.recoveries += 1
            self._poses.clear()
            if (heading is not None and not self._plan and self.cfg.reposition_max > 0.0 and self.shield is not None
                    and self.disc is None):
                found = self.turn_plan(observation.points, heading)
                if found is not None and found != (0.0, heading):  # else the turn is free from here: as before
                    offset, turn = found
                    self._recovery_sign = self._forced_sign = 1.0 if turn > 0 else -1.0
                    need = abs(turn) / (self.cfg.recovery_w * self.limits[1]) + 0.5
                    self._recovery_left = max(self._recovery_left, int(math.ceil(need / self.cfg.dt)))
                    if offset != 0.0:
                        self.repositions += 1
                        speed = self.cfg.creep_v * self.limits[0] if offset > 0 else min(self.cfg.backup_v, -self.embodiment.v_min)
                        self._repo_goal, self._repo_from = offset, (observation.pose.x, observation.pose.y, yaw)
                        self._repo_left = int(math.ceil((abs(offset) / speed + 1.0) / self.cfg.dt))
        if self._repo_left > 0:
            move = self._reposition(observation, vel)
            if move is not None:
                return self._finish(move, vel)
        if self._backup_left > 0:
            back = self._backup(observation, vel)
            if back is not None:
                return self._finish(back, vel)
        if self._escape_left > 0:
            self._escape_left -= 1
            arc = self._escape_arc(observation.points, vel)
            if arc is not None:
                return self._finish(arc, vel)
            self._escape_left = 0
        if self._drive is not None:
            move = self._plan_drive(observation, vel)
            if move is not None:
                return self._finish(move, vel)
            if self._plan:  # driven: turn to the next segment's heading (the recovery's turn, below)
                self._escape_yaw, self._escape_tol = self._plan[0][0], math.radians(2.0)
                err = math.remainder(self._escape_yaw - yaw, 2 * math.pi)
                need = abs(err) / (self.cfg.recovery_w * self.limits[1]) + 0.5
                self._recovery_left = self._base_left = int(math.ceil(need / self.cfg.dt))
                self._recovery_sign, self._forced_sign = (1.0 if err >= 0 else -1.0), None
        if self._recovery_left > 0:
            self._recovery_left -= 1
            self._base_left -= 1
            w = self.cfg.recovery_w * self.limits[1]
            if self._escape_yaw is not None:
                err = math.remainder(self._escape_yaw - yaw, 2 * math.pi)
                if abs(err) < self._escape_tol:  # facing the open heading: drive it
                    self._recovery_left = 0
                    if self._plan:  # the lattice plan's drive, by distance, from this step on
                        p = observation.pose
                        self._drive = (p.x, p.y, self._plan.pop(0)[1])
                        move = self._plan_drive(observation, vel)
                        if move is not None:
                            return self._finish(move, vel)
                    else:
                        self._creep_left = int(round(self.cfg.creep_s / self.cfg.dt))
                else:
                    if self._forced_sign is None:
                        self._recovery_sign = 1.0 if err > 0 else -1.0
                    w = min(w, abs(err) / self.cfg.dt * 0.5)  # slow down onto the heading
            ended = False
            if self._recovery_left > 0:
                desired = np.array([0.0, self._recovery_sign * w])
                if self.shield is not None:
                    # a rectangle turns only with the full margin: a turn in place sweeps its corners through
                    # what the scan may not show inside the margin (a body that can reverse backs up
                    # instead); a disc's turn sweeps nothing
                    strict = self.disc is None
                    safe = self.shield.filter(observation.points, desired, vel, strict=strict)
                    if safe[1] == 0.0 and self._base_left <= 0:
                        # blocked in the time past recovery_s (what a long turn gets): the recovery ends as it
                        # did before that extension, and the policy drives on from here. Backing up and turning
                        # the long way round then left a go2 by a wall in the closed loop, where the policy
                        # drove out
                        ended = True
                        self._recovery_left = 0
                    elif safe[1] == 0.0:  # this way round is blocked
                        self._plan = []  # (a lattice plan's turn too: the recovery goes on as before)
                        if self.can_back_up and self._backups < self.cfg.max_backups:
                            # back out, then turn again with a fresh allowance
                            self._backups += 1
                            self.backups += 1
                            self._forced_sign = None
                            self._backup_left = int(round(self.cfg.backup_s / self.cfg.dt))
                            self._recovery_left = self._base_left = int(round(self.cfg.recovery_s / self.cfg.dt))
                            back = self._backup(observation, vel)
                            if back is not None:
                                return self._finish(back, vel)
                        # the other way round, for the rest of this recovery; if it already turned the other
                        # way after a block, that way is blocked now too
                        if self._forced_sign is None:
                            self._recovery_sign = -self._recovery_sign
                            self._forced_sign = self._recovery_sign
                            safe = self.shield.filter(observation.points, -desired, vel, strict=strict)
                        if safe[1] == 0.0:  # both ways blocked and no back-up: drive out ahead if that is free
                            ahead = self.shield.filter(observation.points, np.array([self.cfg.creep_v * self.limits[0], 0.0]), vel)
                            if ahead[0] > 0.0:  # the recovery ends in its creep
                                self._recovery_left = 0
                                self._creep_left = int(round(self.cfg.creep_s / self.cfg.dt)) - 1
                                return self._finish(ahead, vel)
                            arc = self._escape_arc(observation.points, vel)
                            if arc is not None:  # wedged: edge out along the arcs that gain clearance,
                                self.escapes += 1  # then turn again with a fresh allowance
                                self._escape_left = int(round(self.cfg.escape_s / self.cfg.dt)) - 1
                                self._recovery_left = self._base_left = int(round(self.cfg.recovery_s / self.cfg.dt))
                                self._forced_sign = None
                                return self._finish(arc, vel)
                            # nothing gains: it waits on
                    desired = safe
                if not ended:
                    return self._finish(desired, vel)
        if self._creep_left > 0:
            self._creep_left -= 1
            desired = np.array([self.cfg.creep_v * self.limits[0], 0.0])
            if self.shield is not None:
                desired = self.shield.filter(observation.points, desired, vel)
            if desired[0] > 0.0:
                return self._finish(desired, vel)
            self._creep_left = 0  # blocked after all: back to the policy
        desired = self.policy_command(observation.points, goal, vel, dist)
        if self.shield is not None:
            desired = self.shield.filter(observation.points, desired, vel)
        return self._finish(desired, vel)

    def policy_command(self, points: np.ndarray | None, goal: np.ndarray, vel: np.ndarray, dist: float) -> np.ndarray:
        """The policy's command for a target ``dist`` m away, with the arrival rule (``arrival_extend``)."""
        reach = self.cfg.arrival_extend
        if reach is None or dist >= reach:
            return self.command(points, goal, vel)
        if self.cfg.arrival_free is not None and points is not None and len(points):
            free = float(self.free_runs(points, np.array([math.atan2(goal[1], goal[0])]))[0])
            reach = max(dist, min(reach, free - self.cfg.arrival_free))
        desired = self.command(points, goal * (reach / dist), vel)
        cap = math.sqrt(2.0 * self.limits[2] * max(dist - 0.5 * self.cfg.goal_tolerance, 0.0))
        desired[0] = min(desired[0], cap)
        return desired

    def _escape_arc(self, points: np.ndarray | None, vel: np.ndarray) -> np.ndarray | None:
        """Wedged (both turns, the back-up and the creep refused): of the slow arcs, forward or (for a body
        that may reverse and sees behind it) backward, that the filter passes, the one whose braking rollout
        stops with the footprint farthest from the scan, if that is at least ``escape_gain`` farther than it
        is now; else None. The rollouts are measured as the filter measures them (every 5 ms inside its
        margin), so what is sent is what it would pass: measured every 0.1 s, an arc whose corner dipped
        toward a point between samples could look like a gain (a wheeled robot's back-up arc read 3.6 mm
        out and gains none). Each step passes the filter, whose slack shrinks with the clearance, so it
        cannot ratchet toward a wall."""
        if self.shield is None:
            return None
        speeds = [self.cfg.creep_v * self.limits[0]]
        if self.can_back_up:
            speeds.append(-min(self.cfg.backup_v, -self.embodiment.v_min))
        turns = self.cfg.recovery_w * self.limits[1] * np.array([-1.0, -0.5, 0.5, 1.0])
        cands = np.array([(v, w) for v in speeds for w in turns])
        measured = self.shield.rollouts(points, cands, vel)
        if measured is None:
            return None
        now, _, end, passes = measured
        if now >= self.cfg.escape_clear:
            return None
        # the arcs the filter passes (sampled as it samples), and of those the one that stops farthest out
        end = np.where(passes, end, -np.inf)
        k = int(np.argmax(end))
        return cands[k] if end[k] >= now + self.cfg.escape_gain else None

    def turn_clear(self, points: np.ndarray | None, offset: float, turn: float) -> bool:
        """Whether a turn in place by ``turn`` rad (signed) about the drive centre moved ``offset`` m along the
        body's axis keeps the shield's margin from every scan point (the sweep sampled every 2 deg)."""
        if points is None or len(points) == 0:
            return True
        m = self.shield.cfg.margin if self.shield is not None else 0.0
        lf, lr, hw = self.dims
        pts = np.asarray(points, dtype=np.float64) - np.array([offset, 0.0])
        reach = math.hypot(max(lf, lr), hw) + m
        pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= reach]
        if len(pts) == 0:
            return True
        phi = np.linspace(0.0, turn, max(2, int(math.ceil(abs(turn) / math.radians(2.0))) + 1))
        c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
        x = c * pts[None, :, 0] + s * pts[None, :, 1]  # the points in the body frame turned by phi
        y = -s * pts[None, :, 0] + c * pts[None, :, 1]
        inside = (x > -lr - m) & (x < lf + m) & (np.abs(y) < hw + m)
        return not bool(inside.any())

    def turn_plan(self, points: np.ndarray | None, heading: float) -> tuple[float, float] | None:
        """Where along its axis (signed m, 0 = here) and which way round (signed rad) the body can turn to
        the robot-frame ``heading`` with the margin kept, nearest first; the short way before the long one
        at each place. None when no place within ``reposition_max`` (and the straight run to it) works."""
        turns = [heading, heading - math.copysign(2 * math.pi, heading)]
        m = self.shield.cfg.margin if self.shield is not None else 0.0
        lf, lr, _ = self.dims
        pts = np.zeros((0, 2)) if points is None else np.asarray(points, dtype=np.float64)
        ahead = float(self.free_runs(pts, np.array([0.0]))[0]) if len(pts) else math.inf
        if self.can_back_up and len(pts):
            back = float(self.free_runs(-pts, np.array([0.0]))[0]) + lf - lr
        else:
            back = 0.0 if not self.can_back_up else math.inf
        step = 0.05
        for k in range(int(round(self.cfg.reposition_max / step)) + 1):
            for offset in ((0.0,) if k == 0 else (k * step, -k * step)):
                if offset > 0 and offset > ahead - m or offset < 0 and -offset > back - m:
                    continue
                for turn in turns:
                    if self.turn_clear(points, offset, turn):
                        return offset, turn
        return None

    def lattice_plan(self, points: np.ndarray | None, goal: np.ndarray) -> list[tuple[float, float]] | None:
        """Up to ``lattice_segments`` (robot-frame heading, m) turn-then-drive segments of a way from here
        toward ``goal`` (robot frame; a goal beyond the grid is taken on its bearing at the grid's edge) on the
        feasibility lattice over a local grid of the scan points; None when there is none."""
        if points is None or len(points) == 0:
            return None
        pts = np.asarray(points, dtype=np.float64)
        pts = pts[np.isfinite(pts).all(axis=1)]
        r, res = self.cfg.lattice_reach, self.cfg.lattice_res
        n = int(round(2 * r / res))
        occ = np.zeros((n, n), dtype=bool)
        j = np.floor((pts[:, 0] + r) / res).astype(np.int64)
        i = np.floor((pts[:, 1] + r) / res).astype(np.int64)
        inside = (i >= 0) & (i < n) & (j >= 0) & (j < n)
        occ[i[inside], j[inside]] = True
        d = float(np.hypot(goal[0], goal[1]))
        edge = r - 0.3
        g = goal if d <= edge else goal * (edge / d)
        found = feasibility(GridMap(occ, res, (-r, -r)), self.dims, (0.0, 0.0, 0.0), (float(g[0]), float(g[1])),
                            goal_radius=0.3, inflate=self.cfg.lattice_inflate, return_path=True)
        if not found.feasible or not found.path:
            return None
        segs = [(math.remainder(b[2], 2 * math.pi), math.hypot(b[0] - a[0], b[1] - a[1]))
                for a, b in zip(found.path, found.path[1:], strict=False)]
        segs = [sg for sg in segs if sg[1] > 0.5 * res]  # the drives (a turn's poses share a cell)
        return segs[: self.cfg.lattice_segments] or None

    def _plan_drive(self, observation: Observation, vel: np.ndarray) -> np.ndarray | None:
        """One step of the lattice plan's straight drive, at the creep's speed and slowing onto its end, through
        the filter; None once it is driven (or refused: then the rest of the plan is dropped)."""
        x0, y0, length = self._drive
        p = observation.pose
        left = length - math.hypot(p.x - x0, p.y - y0)
        if left < 0.01:
            self._drive = None
            return None
        desired = np.array([min(self.cfg.creep_v * self.limits[0], max(left / self.cfg.dt * 0.5, 0.02)), 0.0])
        desired = self.shield.filter(observation.points, desired, vel)
        if desired[0] > 0.0:
            return desired
        self._drive, self._plan = None, []
        return None

    def _reposition(self, observation: Observation, vel: np.ndarray) -> np.ndarray | None:
        """One step of the straight move to where the blocked turn fits; None (the move over) once there,
        blocked or out of time: the recovery's turn follows."""
        self._repo_left -= 1
        x0, y0, yaw0 = self._repo_from
        p = observation.pose
        done = (p.x - x0) * math.cos(yaw0) + (p.y - y0) * math.sin(yaw0)
        left = self._repo_goal - done
        if self._repo_left <= 0 or abs(left) < 0.01 or left * self._repo_goal < 0:
            self._repo_left = 0
            return None
        if left > 0:
            desired = np.array([min(self.cfg.creep_v * self.limits[0], max(abs(left) / self.cfg.dt * 0.5, 0.02)), 0.0])
            desired = self.shield.filter(observation.points, desired, vel)
        else:
            speed = min(self.cfg.backup_v, -self.embodiment.v_min)
            desired = np.array([-min(speed, max(abs(left) / self.cfg.dt * 0.5, 0.02)), 0.0])
            desired = self._reverse_filter(observation.points, desired, vel)
        if desired[0] * left > 0.0:
            return desired
        self._repo_left = 0
        return None

    def _backup(self, observation: Observation, vel: np.ndarray) -> np.ndarray | None:
        """One back-up step's desired (v, 0) through the shield; None (and the back-up ends) when the rear
        is blocked."""
        self._backup_left -= 1
        desired = self._reverse_filter(observation.points, np.array([-min(self.cfg.backup_v, -self.embodiment.v_min), 0.0]), vel)
        if desired[0] < 0.0:
            return desired
        self._backup_left = 0
        return None

    def _reverse_filter(self, points: np.ndarray | None, desired: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """A straight reverse command through the shield: the points behind the drive centre (what it
        approaches) keep the full margin, even if the robot is inside it at the front; and no point may come
        closer than it is now, but for the filter's shrinking slack. (Letting a pillar beside the rear corner stay inside the margin ratchets
        closer, a millimetre per step, and the scan is a few cm off the true outline there: 1.2x0.8 hit a
        wall doing it.)"""
        if self.shield is None or points is None or len(points) == 0:
            return desired
        rear = points[np.asarray(points)[:, 0] < 0.0]
        desired = self.shield.filter(rear, desired, vel, strict=True)
        return self.shield.filter(points, desired, vel)

    def free_runs(self, points: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """How far (m) the body's front could drive straight along each robot-frame heading before the
        scan enters its corridor (its width plus 2 cm); inf where nothing does."""
        pts = np.asarray(points, dtype=np.float64)
        pts = pts[np.isfinite(pts).all(axis=1)]
        c, s = np.cos(headings)[:, None], np.sin(headings)[:, None]
        x = c * pts[None, :, 0] + s * pts[None, :, 1]
        y = -s * pts[None, :, 0] + c * pts[None, :, 1]
        half = (self.disc if self.disc is not None else self.dims[2]) + 0.02
        front = self.disc if self.disc is not None else self.dims[0]
        return np.where((np.abs(y) < half) & (x > 0.0), x, np.inf).min(axis=1, initial=np.inf) - front

    def open_heading(self, points: np.ndarray | None, bearing: float) -> float | None:
        """Robot-frame heading (rad) of the best open way out (``open_way``); None if there is none."""
        return self.open_way(points, bearing)[0]

    def open_way(self, points: np.ndarray | None, bearing: float) -> tuple[float | None, float]:
        """The best open way out and how far (rad) it is from the nearer end of its run of open headings.

        Headings every ``escape_step_deg`` are scored by their free run along the body's corridor, capped
        at 1.5 m, minus ``escape_bias`` per rad away from ``bearing``; open ones have ``escape_free`` m. The
        best is moved up to ``escape_inset_deg`` toward the middle of its run of open headings, so that a
        turn that ends a little short of it still looks down the open way. (None, 0) if none is open;
        (bearing, pi) with no scan."""
        if points is None or len(points) == 0:
            return bearing, math.pi
        step = math.radians(self.cfg.escape_step_deg)
        n = max(4, int(round(2 * math.pi / step)))
        step = 2 * math.pi / n
        psi = -math.pi + step * np.arange(n)
        free = np.minimum(self.free_runs(points, psi), 1.5)
        is_open = free >= self.cfg.escape_free
        if not is_open.any():
            return None, 0.0
        off = np.abs(np.remainder(psi - bearing + np.pi, 2 * np.pi) - np.pi)
        k = int(np.argmax(np.where(is_open, free - self.cfg.escape_bias * off, -np.inf)))
        if is_open.all():
            return float(psi[k]), math.pi
        lo = hi = 0  # open steps either side of k, round the circle
        while is_open[(k - lo - 1) % n]:
            lo += 1
        while is_open[(k + hi + 1) % n]:
            hi += 1
        shift = float(np.clip(0.5 * (hi - lo) * step, -math.radians(self.cfg.escape_inset_deg), math.radians(self.cfg.escape_inset_deg)))
        room = min(lo * step + shift, hi * step - shift)  # from the heading to the run's nearer end
        return math.remainder(float(psi[k]) + shift, 2 * math.pi), max(room, 0.5 * step)

    def command(self, points: np.ndarray | None, goal: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Robot-frame points and goal, current (v, w) -> the policy's desired (v, w) (before the shield and
        the acceleration limits)."""
        phi, d = sector_points(points)
        state = state_vector(goal, vel, self.limits, self.dims)
        action = self.policy.act(phi, d, self.dims, state)
        return action_to_velocity(action, self.limits)


class DWAPlanner(_Base):
    """The classical baseline (see :mod:`navcore.cerebellum.dwa`); with ``crowd`` it gets the DRL planner's
    moving-obstacle guard too (the benchmark's ``dwa-crowd``)."""

    def __init__(self, embodiment: Embodiment, dwa: DWAConfig = DWAConfig(), cfg: PlannerConfig = PlannerConfig(),
                 crowd: CrowdConfig | None = None):
        super().__init__(embodiment, cfg, crowd)
        self.dwa = DWA(self.dims, self.limits, dwa, cfg.dt, disc=self.disc)

    def plan(self, observation: Observation, target_xy, bev_map=None) -> VelocityCommand:
        goal, vel, dist = self._inputs(observation, target_xy)
        if dist < self.cfg.goal_tolerance:
            return self._stop(vel)
        return self._finish(self.command(observation.points, goal, vel), vel)

    def command(self, points: np.ndarray | None, goal: np.ndarray, vel: np.ndarray) -> np.ndarray:
        phi, d = sector_points(points, self.dwa.cfg.max_points) if points is not None and len(points) else (np.zeros(0), np.zeros(0))
        pts = np.stack([d * np.cos(phi), d * np.sin(phi)], axis=1)
        return self.dwa.plan(pts, goal, vel)


class StraightPlanner(_Base):
    """Turn toward the target and drive at it, blind to obstacles: the floor of the comparison."""

    def plan(self, observation: Observation, target_xy, bev_map=None) -> VelocityCommand:
        goal, vel, dist = self._inputs(observation, target_xy)
        if dist < self.cfg.goal_tolerance:
            return self._stop(vel)
        return self._finish(self.command(observation.points, goal, vel), vel)

    def command(self, points, goal: np.ndarray, vel: np.ndarray) -> np.ndarray:
        ang = math.atan2(goal[1], goal[0])
        w = float(np.clip(2.0 * ang, -self.limits[1], self.limits[1]))
        v = self.limits[0] * max(0.0, math.cos(ang)) ** 4  # slow down while turning
        return np.array([v, w])


def make_planner(name: str, embodiment: Embodiment, weights_path: str | Path | None = None,
                 dwa: DWAConfig | None = None, shield: bool = True, crowd: bool | None = None):
    """drl | dwa | straight -> a planner for this body (``shield``: the DRL planner's safety filter; ``crowd``:
    the moving-obstacle guard, by default on for drl with its filter and off for the classical dwa)."""
    if name == "drl":
        return DRLPlanner(embodiment, weights_path, shield=shield, crowd=CrowdConfig() if crowd in (None, True) else None)
    if name == "dwa":
        return DWAPlanner(embodiment, dwa or DWAConfig(), crowd=CrowdConfig() if crowd else None)
    if name == "straight":
        return StraightPlanner(embodiment)
    raise ValueError(f"unknown planner {name!r}: use drl, dwa or straight")
