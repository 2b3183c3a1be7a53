"""Every number of the cerebrum that matters, in one place.

Defaults and where they come from:
- the paper's Habitat protocol (1 m success distance, 0.25 m / 30 deg actions);
- habitat-lab and VLFM conventions (5 cm BEV cells, ~5 m usable depth);
- our ablation on the embedded simulator (cooldown T_long / T_short, see
  ``docs/cerebrum.md``); numbers marked "engineering choice" were set once
  by reasoning about the geometry and not tuned.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

ABLATIONS = ("none", "frontier_only", "no_waypoints", "single_stage", "no_cooldown")


@dataclass(frozen=True)
class MapConfig:
    cell_size: float = 0.05  # m; habitat-lab / VLFM obstacle maps use 5 cm
    initial_extent: float = 24.0  # m a side around the start; the grid grows when needed
    grow_margin: float = 4.0  # m added on the side a point falls outside of
    max_depth: float = 5.0  # m; beyond this depth from a 640x480 sensor is too sparse to trust
    pixel_stride: int = 4  # use every 4th pixel in u and v: 19 200 of 307 200 points
    floor_band: float = 0.06  # m; |z| below this is floor (simulator depth is exact; real depth needs more)
    obstacle_min_z: float = 0.08  # m; thresholds, rugs and the floor's noise stay below
    obstacle_max_z: float = 1.6  # m; above the tallest preset body (g1 head camera 1.2 m) plus margin
    free_ray_margin: float = 0.1  # m kept unknown in front of the first obstacle along a column
    occupied_to_free_hits: int = 6  # free sightings that clear an occupied cell (noise, not furniture)


@dataclass(frozen=True)
class FrontierConfig:
    min_segment_cells: int = 8  # frontier segments under 0.4 m at 5 cm are noise; a door seen edge-on is ~0.4 m
    info_radius: float = 2.0  # m; unknown area within this of a frontier is what a view there reveals
    eps: float = 0.5  # m; keeps J finite for a frontier at the robot and damps very near ones
    visited_radius: float = 0.5  # m; M_vis = 0 for frontiers within this of a visited pose (1 m masked doors the robot passed facing away)
    reached_radius: float = 0.6  # m; a frontier goal this close counts as reached
    recompute_every: int = 5  # steps; frontiers are also recomputed when the goal is reached/lost
    fmm_cell: float = 0.05  # m; FMM on the map's own cells, cropped to the known area (bench_cerebrum.py)
    unreachable_after: int = 5  # consecutive planning failures before a target is dropped
    exhausted_after: int = 12  # steps with no frontier (a full turn in place) before giving up
    # Coverage frontiers (docs/cerebrum.md): once no geometric frontier is left, looked-at free cells
    # bordering mapped floor the detector never looked at. Depth maps every step, detection runs only in
    # VLM rounds; without these, the cooldown ends episodes as exhausted next to unseen targets.
    coverage: bool = True
    look_range: float = 3.0  # m from the camera a detector frame counts as looked at: a 0.5 m object spans
    #                          ~65 px (1.4 % of a 640x480 image) at 3 m, near the simulated detector's 2 % full-recall size
    coverage_min_m2: float = 1.0  # unlooked area within info_radius below which a coverage frontier is noise


@dataclass(frozen=True)
class WaypointConfig:
    enabled: bool = True
    reached_radius: float = 0.5  # m
    max_age_steps: int = 40  # a waypoint older than this is dropped (it was only a hint)
    min_distance: float = 0.75  # m; closer waypoints are no progress
    patch: int = 5  # px half-size of the depth patch under the waypoint pixel


@dataclass(frozen=True)
class RuleConfig:
    two_stage: bool = True  # False = the single_stage ablation (commit on detection)
    t_long: int = 3  # steps after "target absent"; ablation in docs/cerebrum.md
    t_short: int = 1  # steps after "instance mismatch"; ablation in docs/cerebrum.md
    # A frame whose cells within look range the detector has almost all looked at already (new share below
    # redundant_view) shows nothing new: after the cooldown, a round on such frames waits until the view shows
    # something new or revisit_steps have passed since the last round (docs/design-notes.md). 0 = off.
    redundant_view: float = 0.05
    revisit_steps: int = 8
    success_distance: float = 1.0  # m; the paper's and Habitat's d
    stop_distance: float = 0.8  # m to the node's estimated surface point; 0.2 m under d for depth and merge error
    reverify_distance: float = 2.5  # m; a first verification from farther is repeated from closer
    reverify_min_area: float = 0.004  # fraction of the image; smaller boxes are repeated from closer
    reverify_attempts: int = 4  # rounds near the node without seeing it before trusting the first yes
    max_candidates: int = 3  # stage-2 crops per round; the largest boxes first
    merge_radius: float = 0.6  # m; sightings of one label closer than this are one node
    min_box_area_px: float = 60.0  # px^2; smaller boxes are too small to verify
    closest_patience: int = 6  # steps 'at_goal' (as close as the map allows) before stopping farther than stop_distance
    approach_stuck_steps: int = 25  # steps without progress toward a goal before it is blacklisted
    still_steps: int = 30  # steps exploring within still_radius of one spot before its target is given up
    still_radius: float = 0.3  # m; just over one 0.25 m step (engineering choice)
    relations_every: int = 10  # steps between relations calls for text goals with context
    initial_spin: bool = True  # look around (12 x 30 deg) before moving, as Habitat agents do
    spin_steps: int = 12


@dataclass(frozen=True)
class PlannerConfig:
    # Obstacles are inflated by the mean of the body's inscribed and circumscribed
    # radii plus a margin: a square Habitat body (0.18 m half-side) clips door
    # frames with its corners at the inscribed radius, while the full
    # circumscribed radius closes 0.85 m doors for long bodies such as the Go2.
    inflation_margin: float = 0.03  # m; engineering choice
    turn_tolerance_deg: float = 15.0  # half of Habitat's 30 deg turn: turning more would overshoot
    unknown_traversable: bool = True  # plan through unknown space (optimistic, as SemExp / VLFM do)
    clearance_weight: float = 0.5  # m of path traded per m of clearance when picking the next cell
    forward_step: float = 0.25  # m; Habitat's move_forward
    window_margin: float = 2.5  # m around robot and goal the planner's FMM covers (the whole map if no path)
    # The velocity planners' sub-goals (FMMFollower.subgoal) walk down a second field on which a metre
    # within route_reach m of the inflated obstacles costs up to 1 + route_weight metres, so the carrot
    # keeps off walls and rounds corners wide (a costmap's inflation decay); 0: the plain geodesic. The
    # cerebellum bench uses the same rule (navcore.cerebellum.env.EpisodeConfig.route_weight).
    route_weight: float = 2.0
    route_reach: float = 0.3  # m


@dataclass(frozen=True)
class CerebrumConfig:
    map: MapConfig = field(default_factory=MapConfig)
    frontier: FrontierConfig = field(default_factory=FrontierConfig)
    waypoint: WaypointConfig = field(default_factory=WaypointConfig)
    rule: RuleConfig = field(default_factory=RuleConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    frontier_utility: bool = True  # False = nearest frontier (the frontier_only baseline)
    publish_map_every: int = 5  # steps between map.update events (the first step always publishes)

    @classmethod
    def for_ablation(cls, ablation: str = "none") -> CerebrumConfig:
        """The full method or one of the baselines of issue 4 (see docs/cerebrum.md)."""
        if ablation not in ABLATIONS:
            raise ValueError(f"unknown ablation {ablation!r}: use one of {', '.join(ABLATIONS)}")
        cfg = cls()
        if ablation == "frontier_only":
            # no VLM guidance for exploration: no waypoints and plain nearest-frontier choice
            return replace(cfg, waypoint=replace(cfg.waypoint, enabled=False), frontier_utility=False)
        if ablation == "no_waypoints":
            return replace(cfg, waypoint=replace(cfg.waypoint, enabled=False))
        if ablation == "single_stage":
            return replace(cfg, rule=replace(cfg.rule, two_stage=False))
        if ablation == "no_cooldown":
            return replace(cfg, rule=replace(cfg.rule, t_long=0, t_short=0, redundant_view=0.0))
        return cfg
