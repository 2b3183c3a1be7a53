"""One navigation mission in the embedded simulator, judged against its ground truth.

The console and the benchmark both call this. It builds a :class:`World` in a
generated (or given) house, a :class:`SimRobot`, a VLM (the simulated one by
default), a local planner and the :class:`Navigator`, runs the mission, and
measures it with :mod:`navcore.metrics` -- the only place besides the
simulated VLM where the world's truth is read.

Which instances count as the target:
- an episode names its target instance ids;
- a free user goal in a generated house has none, so: a **category** goal's
  targets are all instances of that category (label match as the cerebrum
  matches labels); a **text** goal's target is the instance whose category is
  named in the text and whose attributes (colour, material, size, room type,
  the categories of what it stands on or next to) the text names most; an
  **image** goal's target is the instance covering most of the image's centre
  (found through the truth handle, when the image is one the world rendered).
Success is then the episode rule: ``stop`` within 1 m of a target's surface.
A goal whose target does not exist in the house still runs (open vocabulary);
it cannot succeed and its result says so.
"""

from __future__ import annotations

import math
import re
from typing import Any

import numpy as np

from navcore.cerebrum.config import CerebrumConfig
from navcore.cerebrum.semantic import label_matches, normalize_label
from navcore.embodiment import parse_body
from navcore.events import EventBus, MissionResultData, MissionStatusData
from navcore.metrics import (
    SPL,
    FailureCause,
    NodeSummary,
    Success,
    TargetShape,
)
from navcore.navigator import MissionControl, Navigator, NavigatorOptions, NavOutcome
from navcore.planners import make_planner
from navcore.types import Goal, Pose2D, TargetProfile
from navcore.vlm.base import VLM


def _shape(o) -> TargetShape:
    return TargetShape(o.instance_id, o.category, [tuple(map(float, c)) for c in o.footprint_corners()])


def _words(text: str) -> set[str]:
    return {normalize_label(w) for w in re.findall(r"[a-zA-Z]+", text.lower())}


def text_goal_targets(scene, text: str) -> list[int]:
    """The instance a free-text goal most likely means (see the module docstring)."""
    t = " " + " ".join(normalize_label(w) for w in re.findall(r"[a-zA-Z_]+", text.lower())) + " "
    words = _words(text)
    by_id = {o.instance_id: o for o in scene.objects}
    best, best_score = [], -1
    for o in scene.objects:
        cat = normalize_label(o.category)
        if f" {cat} " not in t and cat.split()[-1] not in words:
            continue
        room = scene.room(o.room_id)
        attrs = [o.color, o.material, o.size_class, room.room_type.replace("_", " ") if room else ""]
        rel = [by_id[i].category for i in ([o.support] if o.support else []) + list(o.near) if i in by_id]
        score = sum(1 for a in attrs if a and normalize_label(a) in t) + sum(1 for r in rel if normalize_label(r) in t)
        if score > best_score:
            best, best_score = [o.instance_id], score
        elif score == best_score:
            best.append(o.instance_id)
    return best


def image_goal_targets(world, image: np.ndarray) -> list[int]:
    truth = world.truth.lookup(image)
    if truth is None:
        return []
    ids = truth.instance_ids
    h, w = ids.shape
    centre = ids[h // 4: 3 * h // 4, w // 4: 3 * w // 4]
    vals, counts = np.unique(centre[centre > 0], return_counts=True)
    return [int(vals[np.argmax(counts)])] if vals.size else []


class SimMission:
    """A mission in the simulator: ``run(bus, control, realtime) -> MissionResultData``."""

    def __init__(
        self,
        goal: Goal,
        scene_seed: int | None = None,
        scene=None,
        robot: str = "habitat",
        planner: str = "fmm",
        vlm: str | VLM = "sim",
        vlm_preset: str = "default",
        max_steps: int = 500,
        seed: int = 0,
        target_instance_ids: list[int] | None = None,
        start: Pose2D | None = None,
        geodesic_distance: float | None = None,
        config: CerebrumConfig | None = None,
        ablation: str = "none",
        publish_maps: bool = True,
        publish_images: bool = True,
        vlm_options: dict[str, Any] | None = None,
    ) -> None:
        from navcore.sim.generate import generate_house
        from navcore.sim.world import SimRobot, World

        goal.validate()  # a GoalError before anything is built
        self.goal = goal
        self.scene = scene if scene is not None else generate_house(0 if scene_seed is None else int(scene_seed))
        self.body = parse_body(robot)
        rng = np.random.default_rng(seed)
        if start is None:
            probe = World(self.scene, self.body, Pose2D(0.0, 0.0, 0.0), seed=seed)
            x, y = probe.sample_navigable(rng)
            start = Pose2D(x, y, float(rng.uniform(-math.pi, math.pi)))
        self.world = World(self.scene, self.body, start, seed=seed)
        self.start_moved_m = 0.0
        if self.world.collides(start) or not can_turn_in_place(self.world, start):
            # episodes are made for the habitat body: a longer or wider one may not fit at the start, or
            # fit only at that heading, boxed in (it could neither turn nor drive off): the nearest pose
            # where it can turn in place, else the nearest where it fits
            free = clear_start(self.world, start, turnable=True) or clear_start(self.world, start)
            if free is not None:
                self.start_moved_m = math.hypot(free.x - start.x, free.y - start.y)
                self.world = World(self.scene, self.body, free, seed=seed)
        self.robot = SimRobot(self.world)
        self.max_steps = max_steps
        self.config = config or CerebrumConfig.for_ablation(ablation)
        self.planner_name = planner
        self.publish_maps, self.publish_images = publish_maps, publish_images
        if isinstance(vlm, str):
            self.vlm = self._make_vlm(vlm, vlm_preset, seed, vlm_options or {})
        else:
            self.vlm = vlm
        if target_instance_ids is not None:
            self.target_ids = list(target_instance_ids)
        elif goal.kind == "category":
            self.target_ids = [o.instance_id for o in self.scene.objects if label_matches(o.category, goal.category or "")]
        elif goal.kind == "text":
            self.target_ids = text_goal_targets(self.scene, goal.text or "")
        else:
            self.target_ids = image_goal_targets(self.world, goal.image)  # type: ignore[arg-type]
        self.targets = [_shape(self.scene.object(i)) for i in self.target_ids]
        self.others = [_shape(o) for o in self.scene.objects if o.instance_id not in set(self.target_ids)]
        self.start = start
        self._geodesic = geodesic_distance

    def _make_vlm(self, name: str, preset: str, seed: int, options: dict[str, Any]) -> VLM:
        if name == "sim":
            from navcore.sim.vlm import SimulatedVLM

            return SimulatedVLM(self.world.truth, preset=preset, seed=seed)
        from navcore.vlm.factory import make_vlm

        return make_vlm(name, **options)

    # ------------------------------------------------------------ truth-side measures
    def success_region_distance(self) -> float:
        """l: geodesic distance from the start to the navigable points within 1 m of a target."""
        if self._geodesic is not None:
            return self._geodesic
        if not self.targets:
            return math.inf
        nav = self.world.nav
        occ = self.world.occupancy
        rows, cols = np.nonzero(nav.navigable)
        xs, ys = occ.cell_center(rows, cols)
        near = np.zeros(rows.shape, bool)
        for t in self.targets:
            (cx, cy) = np.mean(t.corners, axis=0)
            r = 0.5 * max(math.dist(t.corners[0], t.corners[2]), 0.0) + 1.0
            cand = np.flatnonzero((np.abs(xs - cx) <= r) & (np.abs(ys - cy) <= r) & ~near)
            for k in cand:
                if t.distance(float(xs[k]), float(ys[k])) <= 1.0:
                    near[k] = True
        if not near.any():
            return math.inf
        field = nav.field(list(zip(rows[near].tolist(), cols[near].tolist(), strict=True)))
        sr, sc = occ.world_to_cell(self.start.x, self.start.y)
        snapped = nav.snap(self.start.x, self.start.y)
        if snapped is not None:
            sr, sc = snapped
        self._geodesic = float(field[sr, sc])
        return self._geodesic

    def judge(self, outcome: NavOutcome) -> MissionResultData:
        pose = self.world.pose
        success = Success(self.targets)
        success.update(pose.x, pose.y, outcome.called_stop)
        l_geo = self.success_region_distance()
        spl = SPL(l_geo)
        spl.update(success.value, self.world.path_length)
        core = outcome.profile.core if outcome.profile else ""
        nodes = [NodeSummary(n.position[0], n.position[1], n.label, n.state, label_matches(n.label, core))
                 for n in outcome.nodes]
        c = outcome.committed_node
        committed = NodeSummary(c.position[0], c.position[1], c.label, c.state, True) if c is not None else None
        cause = FailureCause()
        cause.update(bool(success.value), outcome.called_stop, outcome.end_reason, self.targets, self.others,
                     committed, nodes)
        return MissionResultData(
            success=bool(success.value), spl=spl.value, path_length=self.world.path_length,
            geodesic_distance=l_geo if math.isfinite(l_geo) else None,
            distance_to_goal=success.distance_to_goal if math.isfinite(success.distance_to_goal) else None,
            collisions=self.world.collisions, steps=outcome.steps, vlm_calls=outcome.vlm_calls,
            vlm_latency_s=outcome.vlm_latency_s, elapsed_s=outcome.elapsed_s, failure_cause=cause.value,
        )

    # ------------------------------------------------------------ run
    def navigator(self, realtime: bool = False) -> Navigator:
        planner = make_planner(self.planner_name, self.body, self.config.planner)
        opts = NavigatorOptions(max_steps=self.max_steps, realtime=realtime,
                                publish_maps=self.publish_maps, publish_images=self.publish_images)
        return Navigator(self.robot, self.vlm, planner, self.config, opts)

    def run(self, bus: EventBus, control: MissionControl | None = None, realtime: bool = False,
            profile: TargetProfile | None = None) -> MissionResultData:
        nav = self.navigator(realtime)
        self.last_navigator = nav
        if not self.targets:
            bus.publish(MissionStatusData(status="running", message=(
                f"no instance in this house matches the goal ({self.goal.describe()}); the mission cannot succeed")))
        outcome, result = nav.run(self.goal, bus, control, judge=self.judge, profile=profile)
        self.outcome = outcome
        return result


def can_turn_in_place(world, pose: Pose2D) -> bool:
    """Whether the body is collision-free at ``pose``'s position for every heading (15 deg steps)."""
    return all(not world.collides(Pose2D(pose.x, pose.y, pose.yaw + k * math.pi / 12)) for k in range(24))


def clear_start(world, start: Pose2D, max_shift: float = 0.6, step: float = 0.05,
                turnable: bool = False) -> Pose2D | None:
    """The collision-free pose nearest to ``start`` (positions within ``max_shift`` m, any heading,
    the start's own heading tried first; ``turnable``: only positions where the body can turn in place,
    at the start's heading); None if there is none."""
    yaws = [start.yaw + k * math.pi / 12 * sgn for k in range(13) for sgn in ((1,) if k in (0, 12) else (1, -1))]
    n = int(round(max_shift / step))
    offsets = sorted(((i * step, j * step) for i in range(-n, n + 1) for j in range(-n, n + 1)
                      if math.hypot(i, j) * step <= max_shift), key=lambda o: math.hypot(*o))
    for dx, dy in offsets:
        if turnable:
            p = Pose2D(start.x + dx, start.y + dy, start.yaw)
            if can_turn_in_place(world, p):
                return p
            continue
        for yaw in yaws:
            p = Pose2D(start.x + dx, start.y + dy, yaw)
            if not world.collides(p):
                return p
    return None
