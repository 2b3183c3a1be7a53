"""ROS ``map_server`` maps (YAML + PGM/PNG) -> occupancy-only scenes.

map_server semantics (http://wiki.ros.org/map_server): a pixel's occupancy
probability is ``(255 - value) / 255`` (``value / 255`` with ``negate: 1``);
above ``occupied_thresh`` it is occupied, below ``free_thresh`` free, between
the two unknown. We treat unknown as blocked (a robot must not plan through
it). Image row 0 is the *top* of the map (largest y); ``origin`` is the world
pose of the lower-left pixel. The renderer extrudes blocked cells into walls.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from PIL import Image, UnidentifiedImageError

from navcore.sim.scene import OccupancyLayer, Scene, SceneError

WALL_HEIGHT = 2.5  # m, the height occupied cells are extruded to


def load_rosmap(yaml_path: str | Path) -> Scene:
    p = Path(yaml_path)
    try:
        meta = yaml.safe_load(p.read_text())
    except FileNotFoundError:
        raise SceneError(f"{p}: no such file") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise SceneError(f"{p}: not valid YAML ({type(exc).__name__})") from None
    if not isinstance(meta, dict):
        raise SceneError(f"{p}: not a map_server YAML (expected keys image, resolution, origin)")
    missing = [k for k in ("image", "resolution", "origin") if k not in meta]
    if missing:
        raise SceneError(f"{p}: map YAML lacks {', '.join(missing)}")
    try:
        res = float(meta["resolution"])
        origin = [float(v) for v in meta["origin"]]
        negate = int(meta.get("negate", 0))
        occ_t = float(meta.get("occupied_thresh", 0.65))
        free_t = float(meta.get("free_thresh", 0.196))
    except (TypeError, ValueError):
        raise SceneError(f"{p}: resolution, origin, negate and thresholds must be numbers") from None
    if not (res > 0 and math.isfinite(res)):
        raise SceneError(f"{p}: resolution must be a positive number of metres per cell (got {meta['resolution']})")
    if len(origin) < 2:
        raise SceneError(f"{p}: origin must be [x, y, yaw]")
    if len(origin) > 2 and abs(origin[2]) > 1e-9:
        raise SceneError(f"{p}: rotated maps (origin yaw {origin[2]}) are not supported; rotate the image instead")
    if not (0.0 <= free_t <= occ_t <= 1.0):
        raise SceneError(f"{p}: need 0 <= free_thresh <= occupied_thresh <= 1")
    img_path = Path(meta["image"])
    if not img_path.is_absolute():
        img_path = p.parent / img_path
    try:
        with Image.open(img_path) as im:
            arr = np.asarray(im.convert("L"), dtype=np.float64)
    except FileNotFoundError:
        raise SceneError(f"{p}: map image {img_path} not found") from None
    except (UnidentifiedImageError, OSError) as exc:
        raise SceneError(f"{p}: map image {img_path} is not a readable PGM/PNG ({exc})") from None
    prob = arr / 255.0 if negate else (255.0 - arr) / 255.0
    free = prob < free_t
    blocked = ~free  # occupied and unknown
    blocked = blocked[::-1]  # image row 0 is the top; our row 0 is the smallest y
    rows = ["".join("1" if b else "0" for b in row) for row in blocked]
    h, w = blocked.shape
    ox, oy = origin[0], origin[1]
    return Scene(
        scene_id=p.stem,
        bounds=(ox, oy, ox + w * res, oy + h * res),
        source="rosmap",
        occupancy=OccupancyLayer(res, (ox, oy), rows),
        meta={"map_yaml": p.name, "image": img_path.name, "negate": negate, "occupied_thresh": occ_t,
              "free_thresh": free_t, "free_fraction": round(float(free.mean()), 4), "wall_height": WALL_HEIGHT},
    )
