"""Episodes <-> Habitat's ObjectNav ``json.gz`` layout.

Habitat's world is y-up with the agent looking along -z at zero rotation.
Ours is z-up with yaw counter-clockwise from +x. The mapping (a rotation,
so lengths and handedness are kept):

    habitat (hx, hy, hz) = (x, z, -y)        ours (x, y, z) = (hx, -hz, hy)

A yaw ``psi`` (heading (cos psi, sin psi) in our floor plane) is a habitat
rotation by ``theta = psi - pi/2`` about +y, stored as the quaternion
``[x, y, z, w] = [0, sin(theta/2), 0, cos(theta/2)]``.

Layout written: ``episodes[]`` (``episode_id``, ``scene_id``,
``start_position``, ``start_rotation``, ``info.geodesic_distance``,
``object_category``, ``goals: []``, plus an ``fsunav`` block with the fields
Habitat has no place for: task, seed, target ids, text, goal image pose,
distractors, step limit), ``goals_by_category`` keyed ``<scene_id>_<category>``
with every target's ``object_id``, ``position`` and ``view_points``, and
``category_to_task_category_id``.
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path
from typing import Any

from navcore.sim.episodes import TASKS, Episode, EpisodeError


def to_habitat(x: float, y: float, z: float = 0.0) -> list[float]:
    return [float(x), float(z), float(-y) + 0.0]


def from_habitat(p) -> tuple[float, float, float]:
    hx, hy, hz = (float(v) for v in p)
    return hx, -hz + 0.0, hy


def yaw_to_quaternion(yaw: float) -> list[float]:
    theta = yaw - math.pi / 2
    return [0.0, math.sin(theta / 2), 0.0, math.cos(theta / 2)]


def quaternion_to_yaw(q) -> float:
    qx, qy, qz, qw = (float(v) for v in q)
    if abs(qx) > 1e-6 or abs(qz) > 1e-6:
        # a rotation not purely about the vertical axis: project its forward vector
        fx = -2 * (qx * qz + qw * qy)
        fz = -(1 - 2 * (qx * qx + qy * qy))
        return math.atan2(-fz, fx)
    theta = 2 * math.atan2(qy, qw)
    return (theta + math.pi / 2 + math.pi) % (2 * math.pi) - math.pi


def episodes_to_dict(episodes: list[Episode], objects: dict[tuple[str, int], dict] | None = None) -> dict[str, Any]:
    """Habitat layout. ``objects``: optional (scene_id, instance id) -> {position: (x,y,z)} for goal positions."""
    cats = sorted({e.object_category for e in episodes if e.object_category})
    goals: dict[str, list[dict]] = {}
    seen: set[tuple[str, int]] = set()
    eps = []
    for e in episodes:
        eps.append({
            "episode_id": e.episode_id,
            "scene_id": e.scene_id,
            "start_position": to_habitat(*e.start_position),
            "start_rotation": yaw_to_quaternion(e.start_yaw),
            "info": {"geodesic_distance": e.geodesic_distance},
            "goals": [],
            "object_category": e.object_category,
            "fsunav": {
                "task": e.task, "seed": e.seed, "target_instance_ids": list(e.target_instance_ids),
                "goal_text": e.goal_text, "goal_image_pose": list(e.goal_image_pose) if e.goal_image_pose else None,
                "distractor_ids": list(e.distractor_ids), "max_steps": e.max_steps, "extra": e.extra,
                # exact copy of our 2-D success points (habitat view points are per object, below)
                "success_points": [list(p) for p in e.success_points],
            },
        })
        key = f"{e.scene_id}_{e.object_category}"
        for iid in e.target_instance_ids:
            if (e.scene_id, iid) in seen:
                continue
            seen.add((e.scene_id, iid))
            pos = (objects or {}).get((e.scene_id, iid), {}).get("position") or (e.extra.get("target_positions") or {}).get(str(iid))
            goals.setdefault(key, []).append({
                "object_id": iid, "object_category": e.object_category,
                "position": to_habitat(*pos) if pos else None,
                "view_points": [],  # filled by save_episodes when per-object points are known
            })
    return {"episodes": eps, "goals_by_category": goals, "category_to_task_category_id": {c: i for i, c in enumerate(cats)}}


def save_episodes(path: str | Path, episodes: list[Episode]) -> None:
    """Write ``path`` (gzip if it ends in .gz) in Habitat's ObjectNav layout."""
    data = episodes_to_dict(episodes)
    # view points per goal object: the episode's success points nearest to that object's own region
    by_key: dict[str, dict[int, list]] = {}
    for e in episodes:
        if len(e.target_instance_ids) == 1:
            by_key.setdefault(f"{e.scene_id}_{e.object_category}", {})[e.target_instance_ids[0]] = e.success_points
    for key, goals in data["goals_by_category"].items():
        for g in goals:
            pts = by_key.get(key, {}).get(g["object_id"], [])
            g["view_points"] = [{"agent_state": {"position": to_habitat(x, y), "rotation": [0.0, 0.0, 0.0, 1.0]}} for x, y in pts[::4]]
    text = json.dumps(data, separators=(",", ":"))
    p = Path(path)
    if p.suffix == ".gz":
        with gzip.open(p, "wt", encoding="utf-8") as fh:
            fh.write(text)
    else:
        p.write_text(text)


def load_episodes(path: str | Path) -> list[Episode]:
    """Read a Habitat ObjectNav episode file (ours or Habitat's own); EpisodeError names the problem."""
    p = Path(path)
    try:
        if p.suffix == ".gz":
            with gzip.open(p, "rt", encoding="utf-8") as fh:
                data = json.load(fh)
        else:
            data = json.loads(p.read_text())
    except FileNotFoundError:
        raise EpisodeError(f"{p}: no such file") from None
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise EpisodeError(f"{p}: not a readable (gzip) episode file ({exc})") from None
    except json.JSONDecodeError as exc:
        raise EpisodeError(f"{p}: not valid JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list):
        raise EpisodeError(f"{p}: not an episode file (expected an object with an \"episodes\" list)")
    goals = data.get("goals_by_category") or {}
    out = []
    for k, d in enumerate(data["episodes"]):
        try:
            x, y, _ = from_habitat(d["start_position"])
            yaw = quaternion_to_yaw(d["start_rotation"])
            f = d.get("fsunav") or {}
            task = f.get("task", "objectnav")
            if task not in TASKS:
                raise EpisodeError(f"{p}: episode {k}: unknown task {task!r}")
            cat = d.get("object_category")
            targets = f.get("target_instance_ids")
            gl = goals.get(f"{d['scene_id']}_{cat}", []) if isinstance(goals, dict) else []
            if targets is None:
                targets = [g.get("object_id") for g in gl]
            points = f.get("success_points")
            if points is None:  # a Habitat file: view points of the category's goals
                points = []
                for g in gl:
                    for vp in g.get("view_points", []):
                        vx, vy, _ = from_habitat(vp["agent_state"]["position"])
                        points.append((vx, vy))
            gip = f.get("goal_image_pose")
            out.append(Episode(
                episode_id=str(d["episode_id"]), scene_id=str(d["scene_id"]), seed=f.get("seed"), task=task,
                start_position=(round(x, 6), round(y, 6)), start_yaw=yaw, object_category=cat,
                target_instance_ids=[int(i) for i in targets if i is not None],
                success_points=[(float(a), float(b)) for a, b in points],
                geodesic_distance=float((d.get("info") or {}).get("geodesic_distance", math.inf)),
                goal_text=f.get("goal_text"), goal_image_pose=tuple(gip) if gip else None,
                distractor_ids=[int(i) for i in f.get("distractor_ids", [])], max_steps=int(f.get("max_steps", 500)),
                extra=dict(f.get("extra", {})),
            ))
        except EpisodeError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise EpisodeError(f"{p}: episode {k} is malformed ({type(exc).__name__}: {exc})") from None
    return out
