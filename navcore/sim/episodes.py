"""Navigation episodes: ObjectNav, InstanceImageNav (iin), TextNav and open-vocabulary nav (ovon).

Each episode has a start pose on the navigable floor of the Habitat body, a
goal, its target instances, a success region and the geodesic shortest-path
length from the start to that region. The success region follows Habitat's
ObjectNav: navigable "view points" within ``SUCCESS_RADIUS`` (1 m) of a
target's footprint, on a 0.1 m lattice; an agent succeeds when it stops
within ``SUCCESS_DISTANCE`` (0.1 m) of one.

Files use Habitat's ObjectNav ``json.gz`` layout (see ``habitat_io``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navcore.embodiment import PRESETS, Embodiment
from navcore.sim.catalog import CATALOG, OBJECTNAV_CATEGORIES, category_label
from navcore.sim.generate import generate_house
from navcore.sim.navgrid import NavGrid
from navcore.sim.scene import Scene, SceneObject
from navcore.sim.vlm_perception import dominant_id
from navcore.sim.world import World, scene_cache
from navcore.types import CameraIntrinsics, CameraSpec, Goal, Pose2D

TASKS = ("objectnav", "iin", "textnav", "ovon")
SUCCESS_RADIUS = 1.0  # m from a target's footprint (Habitat ObjectNav view points)
SUCCESS_DISTANCE = 0.1  # m to the nearest view point (Habitat ObjectNav success_distance)
VIEW_POINT_SPACING = 0.1  # m lattice of stored view points
MAX_STEPS = 500  # the paper's / Habitat ObjectNav step limit
MIN_GEODESIC = 1.0  # m; shorter episodes are trivial (Habitat's generator uses 1 m too)
MAX_GEODESIC = 30.0  # m
GOAL_IMAGE_DISTANCE = (1.0, 2.2)  # m from the target centre for iin goal images
GOAL_IMAGE_MIN_FRACTION = 0.03  # target must cover >= 3 % of the goal image
OVON_EXCLUDED = OBJECTNAV_CATEGORIES + ("counter",)  # "counter" reads as structure, not an object


class EpisodeError(ValueError):
    """A malformed episode file or an impossible generation request."""


@dataclass
class Episode:
    episode_id: str
    scene_id: str
    seed: int | None
    task: str
    start_position: tuple[float, float]
    start_yaw: float
    object_category: str | None
    target_instance_ids: list[int]
    success_points: list[tuple[float, float]]
    geodesic_distance: float
    goal_text: str | None = None
    goal_image_pose: tuple[float, float, float] | None = None  # x, y, yaw of the iin goal camera
    distractor_ids: list[int] = field(default_factory=list)
    max_steps: int = MAX_STEPS
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def start_pose(self) -> Pose2D:
        return Pose2D(self.start_position[0], self.start_position[1], self.start_yaw)

    def scene(self) -> Scene:
        """The episode's scene: regenerated from its seed, or loaded from the scene file it names."""
        if self.seed is not None and self.scene_id.startswith("procedural-"):
            return generate_house(self.seed)
        return Scene.load(self.scene_id)

    def goal(self, world: World) -> Goal:
        """The goal as an operator would give it; iin renders (and registers) the goal image."""
        if self.task in ("objectnav", "ovon"):
            return Goal("category", category=self.object_category)
        if self.task == "textnav":
            return Goal("text", text=self.goal_text)
        if self.task == "iin":
            if self.goal_image_pose is None:
                raise EpisodeError(f"episode {self.episode_id}: iin episode without a goal image pose")
            x, y, yaw = self.goal_image_pose
            res = world.render(Pose2D(x, y, yaw), goal_camera(), register=True, pin=True)  # outlives the frame buffer
            return Goal("image", image=res.rgb)
        raise EpisodeError(f"episode {self.episode_id}: unknown task {self.task!r}")

    def distance_to_success(self, x: float, y: float) -> float:
        """Euclidean distance (m) to the nearest view point."""
        if not self.success_points:
            return math.inf
        p = np.asarray(self.success_points, np.float64)
        return float(np.min(np.hypot(p[:, 0] - x, p[:, 1] - y)))

    def is_success_position(self, x: float, y: float) -> bool:
        return self.distance_to_success(x, y) <= SUCCESS_DISTANCE


def goal_camera(embodiment: Embodiment | None = None) -> CameraSpec:
    """The camera goal images are taken with: the Habitat agent's (640x480, 79 deg, 0.88 m)."""
    return (embodiment or PRESETS["habitat"]).camera()


# --------------------------------------------------------------------------- success regions


def view_points(nav: NavGrid, obj: SceneObject, radius: float = SUCCESS_RADIUS, spacing: float = VIEW_POINT_SPACING) -> list[tuple[float, float]]:
    """Navigable points of the main floor within ``radius`` of the object's footprint, on a lattice."""
    occ = nav.occupancy
    step = max(1, int(round(spacing / occ.resolution)))
    hx, hy = obj.size[0] / 2, obj.size[1] / 2
    reach = radius + math.hypot(hx, hy)
    r0, c0 = occ.world_to_cell(obj.position[0] - reach, obj.position[1] - reach)
    r1, c1 = occ.world_to_cell(obj.position[0] + reach, obj.position[1] + reach)
    h, w = nav.navigable.shape
    r0, c0 = max(0, int(r0) - (int(r0) % step)), max(0, int(c0) - (int(c0) % step))
    rows = np.arange(r0, min(h, int(r1) + 1), step)
    cols = np.arange(c0, min(w, int(c1) + 1), step)
    if not len(rows) or not len(cols):
        return []
    rr, cc = np.meshgrid(rows, cols, indexing="ij")
    ok = nav.labels[rr, cc] == nav.main_label
    rr, cc = rr[ok], cc[ok]
    x, y = occ.cell_center(rr, cc)
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    lx, ly = c * (x - obj.position[0]) + s * (y - obj.position[1]), -s * (x - obj.position[0]) + c * (y - obj.position[1])
    d = np.hypot(np.maximum(np.abs(lx) - hx, 0.0), np.maximum(np.abs(ly) - hy, 0.0))
    keep = d <= radius
    return [(round(float(a), 3), round(float(b), 3)) for a, b in zip(x[keep], y[keep], strict=True)]


# --------------------------------------------------------------------------- text descriptions


def _relation_phrase(scene: Scene, o: SceneObject) -> tuple[str, str] | None:
    """('on'|'next to', category) for the object's most telling relation."""
    if o.support is not None:
        return "on", scene.object(o.support).category
    if o.near:
        return "next to", scene.object(o.near[0]).category
    return None


def _matches(scene: Scene, o: SceneObject, category: str, color: str | None, material: str | None,
             relation: tuple[str, str] | None, room_type: str | None) -> bool:
    if o.category != category or (color and o.color != color) or (material and o.material != material):
        return False
    if room_type:
        r = scene.room(o.room_id)
        if r is None or r.room_type != room_type:
            return False
    if relation:
        rel, other = relation
        if rel == "on":
            if o.support is None or scene.object(o.support).category != other:
                return False
        elif other not in {scene.object(i).category for i in o.near}:
            return False
    return True


def describe_instance(scene: Scene, o: SceneObject) -> str | None:
    """A description from attributes, a relation and the room that fits only ``o``; None if none does."""
    room = scene.room(o.room_id)
    room_type = room.room_type if room else None
    rel = _relation_phrase(scene, o)
    # richest first: the paper's text goals name attributes, context and room
    for use_rel, use_mat in ((True, True), (True, False), (False, True)):
        relation = rel if use_rel else None
        if use_rel and rel is None:
            continue
        material = o.material if use_mat else None
        n = sum(_matches(scene, p, o.category, o.color, material, relation, room_type) for p in scene.objects)
        if n == 1:
            words = ["the", o.color] + ([o.material] if use_mat else []) + [category_label(o.category)]
            if relation:
                words += [relation[0], "the", category_label(relation[1])]
            if room_type:
                words += ["in the", category_label(room_type)]
            return " ".join(words)
    return None


# --------------------------------------------------------------------------- generation


def _sample_start(rng: np.random.Generator, world: World, dist_field: np.ndarray) -> tuple[tuple[float, float], float, float] | None:
    nav = world.nav
    for _ in range(60):
        x, y = nav.sample(rng)
        row, col = nav.occupancy.world_to_cell(x, y)
        d = float(dist_field[row, col])
        if not (MIN_GEODESIC <= d <= MAX_GEODESIC):
            continue
        yaw = float(rng.uniform(-math.pi, math.pi))
        if world.collides(Pose2D(x, y, yaw)):
            continue
        return (round(x, 3), round(y, 3)), round(yaw, 4), round(d, 3)
    return None


def _goal_image_pose(rng: np.random.Generator, world: World, target: SceneObject) -> tuple[float, float, float] | None:
    """A navigable pose 1-2.2 m from the target, facing it, from which it fills >= 3 % of a small render
    and covers more of the render's centre than anything else."""
    small = CameraSpec(CameraIntrinsics.from_hfov(160, 120, 79.0), height=goal_camera().height)
    cands = view_points(world.nav, target, radius=GOAL_IMAGE_DISTANCE[1], spacing=0.2)
    tx, ty = target.position[0], target.position[1]
    cands = [p for p in cands if GOAL_IMAGE_DISTANCE[0] <= math.hypot(p[0] - tx, p[1] - ty) <= GOAL_IMAGE_DISTANCE[1]]
    if not cands:
        return None
    order = rng.permutation(len(cands))[:12]
    for k in order:
        x, y = cands[int(k)]
        yaw = math.atan2(ty - y, tx - x) + float(rng.uniform(-0.12, 0.12))
        res = world.renderer.render(Pose2D(x, y, yaw), small)
        # the target must fill enough of the picture *and* be what the picture is of: a larger
        # neighbour dominating the centre would make the goal that neighbour
        if (res.instance_ids == target.instance_id).mean() < GOAL_IMAGE_MIN_FRACTION:
            continue
        pose = (round(x, 3), round(y, 3), round(yaw, 4))
        full = world.renderer.render(Pose2D(*pose), goal_camera())  # the picture itself decides
        if dominant_id(full.instance_ids) == target.instance_id:
            return pose
    return None


def generate_episodes(task: str, seeds: range, per_scene: int, rng_seed: int = 0,
                      embodiment: Embodiment | None = None) -> list[Episode]:
    """``per_scene`` valid episodes of ``task`` for every house seed (fewer if a house has no candidates)."""
    if task not in TASKS:
        raise EpisodeError(f"unknown task {task!r}: use one of {', '.join(TASKS)}")
    if per_scene < 1:
        raise EpisodeError(f"per_scene must be >= 1 (got {per_scene})")
    body = embodiment or PRESETS["habitat"]
    out: list[Episode] = []
    for seed in seeds:
        scene = generate_house(seed)
        out += episodes_for_scene(scene, task, per_scene, np.random.default_rng([rng_seed, seed, TASKS.index(task)]), body)
    return out


def generate_episodes_in_file(task: str, scene_path, per_scene: int, rng_seed: int = 0,
                              embodiment: Embodiment | None = None) -> list[Episode]:
    """Episodes in a saved scene (an imported house or mesh); ``scene_id`` is the path, so
    ``Episode.scene()`` reloads it. SceneError if the file is not a scene."""
    if task not in TASKS:
        raise EpisodeError(f"unknown task {task!r}: use one of {', '.join(TASKS)}")
    scene = Scene.load(scene_path)
    eps = episodes_for_scene(scene, task, per_scene, np.random.default_rng([rng_seed, TASKS.index(task)]), embodiment or PRESETS["habitat"])
    for e in eps:
        e.scene_id, e.seed = str(scene_path), None
    return eps


def episodes_for_scene(scene: Scene, task: str, per_scene: int, rng: np.random.Generator, body: Embodiment) -> list[Episode]:
    world = World(scene, body, Pose2D(0.0, 0.0, 0.0))
    scene_cache(scene)  # keep the scene's grids warm while we sample
    vps: dict[int, list[tuple[float, float]]] = {}

    def vp(o: SceneObject) -> list[tuple[float, float]]:
        if o.instance_id not in vps:
            vps[o.instance_id] = view_points(world.nav, o)
        return vps[o.instance_id]

    by_cat: dict[str, list[SceneObject]] = {}
    for o in scene.objects:
        by_cat.setdefault(o.category, []).append(o)
    episodes: list[Episode] = []
    attempts = 0
    while len(episodes) < per_scene and attempts < per_scene * 6:
        attempts += 1
        category, targets, text, image_pose, distractors = None, [], None, None, []
        if task in ("objectnav", "ovon"):
            pool = [c for c in by_cat if (c in OBJECTNAV_CATEGORIES) == (task == "objectnav") and c not in (() if task == "objectnav" else OVON_EXCLUDED)]
            pool = [c for c in sorted(pool) if any(vp(o) for o in by_cat[c])]
            if not pool:
                break
            category = pool[int(rng.integers(len(pool)))]
            targets = [o for o in by_cat[category] if vp(o)]
        elif task == "iin":
            pool = []
            for c in sorted(by_cat):
                insts = by_cat[c]
                for o in insts:
                    others = [p for p in insts if p is not o and (p.color, p.material) != (o.color, o.material)]
                    if others and vp(o) and CATALOG[c].placement != "flat":
                        pool.append((o, others))
            if not pool:
                break
            o, others = pool[int(rng.integers(len(pool)))]
            image_pose = _goal_image_pose(rng, world, o)
            if image_pose is None:
                continue
            category, targets, distractors = o.category, [o], [p.instance_id for p in others]
        else:  # textnav
            pool = [o for o in scene.objects if vp(o) and CATALOG[o.category].placement != "flat"]
            if not pool:
                break
            o = pool[int(rng.integers(len(pool)))]
            text = describe_instance(scene, o)
            if text is None:
                continue
            category, targets = o.category, [o]
            distractors = [p.instance_id for p in by_cat[o.category] if p is not o]
        points = sorted({p for o in targets for p in vp(o)})
        cells = [c for c in (world.nav.snap(x, y, max_dist=0.05) for x, y in points) if c is not None]
        dist_field = world.nav.field(cells)
        start = _sample_start(rng, world, dist_field)
        if start is None:
            continue
        (sx, sy), yaw, geo = start
        episodes.append(Episode(
            episode_id=f"{task}-{scene.scene_id}-{len(episodes)}", scene_id=scene.scene_id, seed=scene.seed, task=task,
            start_position=(sx, sy), start_yaw=yaw, object_category=category,
            target_instance_ids=[o.instance_id for o in targets], success_points=points, geodesic_distance=geo,
            goal_text=text, goal_image_pose=image_pose, distractor_ids=distractors,
            extra={"target_positions": {str(o.instance_id): list(o.position) for o in targets}},
        ))
    return episodes


# --------------------------------------------------------------------------- files (Habitat layout)


def save_episodes(path, episodes: list[Episode]) -> None:
    """Write episodes in Habitat's ObjectNav json.gz layout (see ``navcore.sim.habitat_io``)."""
    from navcore.sim.habitat_io import save_episodes as _save

    _save(path, episodes)


def load_episodes(path) -> list[Episode]:
    """Read episodes from Habitat's ObjectNav json(.gz) layout; EpisodeError names the problem."""
    from navcore.sim.habitat_io import load_episodes as _load

    return _load(path)
