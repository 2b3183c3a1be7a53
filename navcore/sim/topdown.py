"""A top-down picture of a scene: rooms, navigable floor, walls, labelled objects.

North (+y) is up in the image. For people (CLI, docs, the console), not for
the navigation stack.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from navcore.sim.catalog import category_label
from navcore.sim.navgrid import NavGrid, build_occupancy, fill_poly
from navcore.sim.scene import Scene

ROOM_TINTS = {
    "bedroom": (200, 190, 235), "bathroom": (180, 220, 235), "kitchen": (240, 220, 170),
    "living_room": (205, 235, 190), "dining_room": (240, 200, 190), "office": (220, 220, 220), "hallway": (235, 235, 205),
}


def topdown_image(scene: Scene, px_per_m: float = 40.0, body_radius: float = 0.18, path: list[tuple[float, float]] | None = None) -> np.ndarray:
    """RGB uint8 image; ``body_radius`` picks which navigable floor is shaded (default: Habitat agent)."""
    occ = build_occupancy(scene)
    nav = NavGrid(occ, body_radius)
    h, w = occ.shape
    img = np.full((h, w, 3), 70, np.uint8)
    img[~occ.blocked] = (235, 232, 225)
    xmin, ymin = occ.origin
    res = occ.resolution
    free = ~occ.blocked
    for r in scene.rooms:
        tint = ROOM_TINTS.get(r.room_type, (225, 225, 225))
        mask = np.zeros((h, w), bool)
        fill_poly(mask, [((x - xmin) / res - 0.5, (y - ymin) / res - 0.5) for x, y in r.polygon], True)
        img[mask & free] = tint
    nav_main = nav.labels == nav.main_label
    img[nav_main] = (img[nav_main].astype(np.int32) * 0.8 + np.array([60, 200, 90]) * 0.2).astype(np.uint8)
    img = img[::-1]  # row 0 at the top = largest y
    scale = px_per_m * res
    out = Image.fromarray(img).resize((max(1, int(w * scale)), max(1, int(h * scale))), Image.NEAREST)
    draw = ImageDraw.Draw(out)

    def to_px(x: float, y: float) -> tuple[float, float]:
        return (x - xmin) * px_per_m, (ymin + h * res - y) * px_per_m

    for wall in scene.walls:
        draw.line([to_px(*wall.a), to_px(*wall.b)], fill=(20, 20, 20), width=max(2, int(wall.thickness * px_per_m)))
    for o in scene.objects:
        corners = [to_px(x, y) for x, y in o.footprint_corners()]
        draw.polygon(corners, outline=(150, 40, 30))
    for o in scene.objects:
        if o.support is None:
            x, y = to_px(o.position[0], o.position[1])
            draw.text((x - 3 * len(o.category), y - 5), category_label(o.category), fill=(25, 25, 90))
    for r in scene.rooms:
        x = sum(p[0] for p in r.polygon) / len(r.polygon)
        y = sum(p[1] for p in r.polygon) / len(r.polygon)
        px, py = to_px(x, y)
        draw.text((px - 3 * len(r.room_type), py + 8), category_label(r.room_type).upper(), fill=(90, 20, 20))
    if path:
        draw.line([to_px(x, y) for x, y in path], fill=(220, 30, 30), width=2)
    return np.asarray(out)
