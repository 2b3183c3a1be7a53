"""Scenes a mission may name: procedural seeds, and scene JSON files registered by the operator.

A registered scene is a file ``DIR/scenes/<scene_id>.json`` (our scene JSON)
put there by the operator. Missions name it by id only: an API payload never
carries a file path.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from navcore.sim.scene import Scene

SCENE_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
# Seeds shown in the console's scene menu; any seed in [0, MAX_SEED] works.
SUGGESTED_SEEDS = (0, 1, 2, 3, 4, 5, 6, 7)
MAX_SEED = 2**31 - 1


@dataclass
class SceneInfo:
    scene_id: str
    kind: str  # "procedural" | "registered"
    seed: int | None = None
    description: str = ""


def registered_scene_ids(data_dir: Path) -> list[str]:
    d = Path(data_dir) / "scenes"
    if not d.is_dir():
        return []
    return sorted(p.stem for p in d.glob("*.json") if SCENE_ID_RE.match(p.stem))


def list_scenes(data_dir: Path) -> list[SceneInfo]:
    out = [SceneInfo(f"seed-{s}", "procedural", s, f"procedural house, seed {s}") for s in SUGGESTED_SEEDS]
    out += [SceneInfo(sid, "registered", None, f"registered scene file {sid}.json") for sid in registered_scene_ids(data_dir)]
    return out


def resolve_scene_id(scene_id: str, data_dir: Path) -> dict:
    """A scene id -> the mission's scene spec; KeyError when unknown."""
    m = re.fullmatch(r"seed-(\d{1,10})", scene_id)
    if m and int(m.group(1)) <= MAX_SEED:
        return {"seed": int(m.group(1))}
    if SCENE_ID_RE.match(scene_id) and scene_id in registered_scene_ids(data_dir):
        return {"scene_id": scene_id}
    raise KeyError(scene_id)


def load_registered_scene(scene_id: str, data_dir: Path) -> Scene:
    if not SCENE_ID_RE.match(scene_id):
        raise KeyError(scene_id)
    return Scene.load(Path(data_dir) / "scenes" / f"{scene_id}.json")
