"""Goal pictures taken inside a simulated house, for image goals the simulated VLM can recognise.

An operator of the embedded simulator has no camera in the virtual house, so
the console offers to take the reference picture for them: an InstanceImageNav
view of one object (the simulator's own episode generator picks an instance
that has a same-category distractor and a clear viewpoint). The picture's
pose is kept with it, so a mission in the same house re-renders (and
registers) exactly that view in its own world; the simulated VLM then knows
which instance the picture shows, as it does in ``fsunav eval --task iin``.
"""

from __future__ import annotations

import io
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from PIL import Image


class GoalShotError(ValueError):
    pass


@dataclass
class GoalShot:
    seed: int
    pose: tuple[float, float, float]  # x, y, yaw of the goal camera (m, rad)
    instance_id: int
    category: str

    def meta(self) -> dict[str, Any]:
        return {"render": "sim-goal-shot", **asdict(self)}


def take_goal_shot(seed: int, category: str | None = None, pick: int = 0) -> tuple[bytes, GoalShot, tuple[int, int]]:
    """PNG of a view of one instance in house ``seed`` (of ``category`` when given)."""
    from navcore.embodiment import PRESETS
    from navcore.sim.episodes import episodes_for_scene, goal_camera
    from navcore.sim.generate import generate_house
    from navcore.sim.world import World
    from navcore.types import Pose2D

    scene = generate_house(seed)
    body = PRESETS["habitat"]
    episodes = episodes_for_scene(scene, "iin", 8, np.random.default_rng(seed * 7919 + pick), body)
    if category:
        episodes = [e for e in episodes if (e.object_category or "").lower() == category.strip().lower()]
    if not episodes:
        what = f"a {category}" if category else "any object"
        raise GoalShotError(f"could not take a goal picture of {what} in house {seed}; try another seed or category")
    ep = episodes[pick % len(episodes)]
    assert ep.goal_image_pose is not None
    x, y, yaw = ep.goal_image_pose
    world = World(scene, body, Pose2D(x, y, yaw))
    rgb = world.render(Pose2D(x, y, yaw), goal_camera(), register=False).rgb
    buf = io.BytesIO()
    Image.fromarray(rgb).save(buf, format="PNG")  # lossless: the mission's re-render matches it pixel for pixel
    shot = GoalShot(seed, (float(x), float(y), float(yaw)), int(ep.target_instance_ids[0]), ep.object_category or "")
    return buf.getvalue(), shot, (rgb.shape[1], rgb.shape[0])


def shot_from_meta(meta: dict[str, Any] | None) -> GoalShot | None:
    if not meta or meta.get("render") != "sim-goal-shot":
        return None
    return GoalShot(int(meta["seed"]), tuple(meta["pose"]), int(meta["instance_id"]), str(meta["category"]))  # type: ignore[arg-type]
