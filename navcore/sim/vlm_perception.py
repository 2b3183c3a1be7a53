"""What the simulated VLM reads from ground truth, before any error is added:
visible objects per frame, their boxes and visibility, goal words, relations,
and floor pixels with the room they lie in.

Only ``navcore/sim/vlm.py`` uses this module (it holds truth).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from navcore.sim.scene import MATERIALS, ROOM_TYPES, SIZE_CLASSES, SceneObject
from navcore.sim.truth import FrameTruth, GroundTruth
from navcore.sim.vlm_presets import SYNONYMS
from navcore.types import ContextRelation, TargetProfile

# Colour words a goal may use; the scene's own colours are added per world.
BASE_COLORS = ("red", "blue", "green", "yellow", "white", "black", "gray", "brown", "orange", "purple",
               "pink", "beige")
COLOR_SYNONYMS = {"grey": "gray", "navy": "blue", "cream": "beige", "tan": "beige", "golden": "yellow"}
MATERIAL_WORDS = {"wooden": "wood", "timber": "wood", "metallic": "metal", "steel": "metal", "iron": "metal",
                  "aluminium": "metal", "cloth": "fabric", "upholstered": "fabric", "cotton": "fabric",
                  "marble": "stone", "granite": "stone", "porcelain": "ceramic", "glazed": "ceramic",
                  "leathern": "leather"}
SIZE_WORDS = {"small": "small", "little": "small", "tiny": "small", "medium": "medium", "large": "large",
              "big": "large", "huge": "large"}
ALL_WORDS = ("object", "objects", "everything", "all", "*", "anything")
OCCLUDER_MARGIN_M = 0.1  # something this much nearer than an object's mean depth hides it


def canon(word: str) -> str:
    """A category word in our canonical form: 'TV monitor' -> 'tv_monitor', 'couch' -> 'sofa'."""
    w = " ".join(str(word).lower().replace("_", " ").replace("-", " ").split())
    w = re.sub(r"^(the|a|an)\s+", "", w)
    if w in SYNONYMS:
        return SYNONYMS[w]
    if w.endswith("s") and not w.endswith("ss") and w[:-1] in SYNONYMS:
        return SYNONYMS[w[:-1]]
    return w.replace(" ", "_")


def same_category(a: str, b: str) -> bool:
    ca, cb = canon(a), canon(b)
    return ca == cb or ca.rstrip("s") == cb.rstrip("s")


def label_of(category: str) -> str:
    """How the model names a category in its answers: 'tv_monitor' -> 'tv monitor'."""
    return category.replace("_", " ")


# --------------------------------------------------------------------------- frames


@dataclass
class VisibleObject:
    """One instance seen in a frame (or crop). The box and depth are computed on first use:
    most calls only need pixel counts, and a mask per object costs ~0.3 ms at 640x480."""

    instance_id: int
    pixels: int
    _ft: FrameTruth
    _box: tuple[float, float, float, float] | None = None
    _depth: float | None = None
    _done: bool = False

    def _measure(self) -> None:
        mask = self._ft.instance_ids == self.instance_id
        rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
        # x2/y2 exclusive, so a 1-pixel object has a 1x1 box
        self._box = (float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1))
        if self._ft.depth is not None:
            d = self._ft.depth[mask]
            d = d[d > 0]
            self._depth = float(d.mean()) if d.size else None
        self._done = True

    @property
    def box(self) -> tuple[float, float, float, float]:
        """Tight pixel box of the visible mask."""
        if not self._done:
            self._measure()
        return self._box  # type: ignore[return-value]

    @property
    def mean_depth(self) -> float | None:
        if not self._done:
            self._measure()
        return self._depth


def visible_objects(ft: FrameTruth) -> dict[int, VisibleObject]:
    """Every instance seen in a frame (or crop), by id, with its visible pixel count."""
    flat = ft.instance_ids.ravel()
    if flat.size == 0:
        return {}
    counts = np.bincount(flat[flat > 0] if flat.min() < 0 else flat)
    present = np.flatnonzero(counts)
    return {int(i): VisibleObject(int(i), int(counts[i]), ft) for i in present if i > 0}


def projected_box(obj: SceneObject, pose, camera, offset: tuple[int, int] = (0, 0)
                  ) -> tuple[float, float, float, float] | None:
    """Pixel box of the object's whole 3-D bounding box (unclipped), or None if it reaches behind the camera."""
    c, s = math.cos(obj.yaw), math.sin(obj.yaw)
    hx, hy, hz = obj.size[0] / 2, obj.size[1] / 2, obj.size[2] / 2
    dx = np.array([-hx, hx, hx, -hx] * 2)
    dy = np.array([-hy, -hy, hy, hy] * 2)
    wx = obj.position[0] + c * dx - s * dy
    wy = obj.position[1] + s * dx + c * dy
    wz = obj.position[2] + np.array([-hz] * 4 + [hz] * 4)
    bx, by = pose.to_robot_frame(wx, wy)
    fwd0, up0 = bx - camera.forward_offset, wz - camera.height
    cp, sp = math.cos(camera.pitch), math.sin(camera.pitch)
    z = cp * fwd0 + sp * up0  # inverse of geometry.camera_to_body's pitch rotation
    up = -sp * fwd0 + cp * up0
    if z.min() < 0.05:
        return None
    intr = camera.intrinsics
    u = intr.fx * (-by) / z + intr.cx - offset[1]
    v = intr.fy * (-up) / z + intr.cy - offset[0]
    return float(u.min()), float(v.min()), float(u.max()), float(v.max())


def visible_fraction(vis: VisibleObject, obj: SceneObject, ft: FrameTruth) -> float:
    """How much of the object shows (1 = all of it): truncation and occlusion, from truth.

    Two cues, multiplied: the visible mask's box against the box of the whole
    object projected from its 3-D extent (an occluder or the image border cuts
    the box), and the share of that visible box covered by something nearer
    (an occluder in the middle). Unknown (no pose/camera/depth): 1.
    """
    if ft.camera is None or ft.pose is None or ft.depth is None or vis.mean_depth is None:
        return 1.0
    full = projected_box(obj, ft.pose, ft.camera, ft.offset)
    x1, y1, x2, y2 = vis.box
    box_area = (x2 - x1) * (y2 - y1)
    if full is None or box_area <= 0:
        return 1.0
    full_area = (full[2] - full[0]) * (full[3] - full[1])
    box_ratio = min(1.0, box_area / full_area) if full_area > 0 else 1.0
    r1, r2, c1, c2 = int(y1), int(y2), int(x1), int(x2)
    ids = ft.instance_ids[r1:r2, c1:c2]
    dep = ft.depth[r1:r2, c1:c2]
    nearer = (ids != vis.instance_id) & (ids > 0) & (dep > 0) & (dep < vis.mean_depth - OCCLUDER_MARGIN_M)
    return float(box_ratio * (1.0 - nearer.mean()))


def dominant_instance(ft: FrameTruth, box: tuple[float, float, float, float] | None = None,
                      central: float = 0.6) -> int | None:
    """The instance covering most of the central part of a box (default: the whole image)."""
    return dominant_id(ft.instance_ids, box, central)


def dominant_id(ids: np.ndarray, box: tuple[float, float, float, float] | None = None,
                central: float = 0.6) -> int | None:
    """:func:`dominant_instance` on a bare instance-id image."""
    h, w = ids.shape
    x1, y1, x2, y2 = box if box is not None else (0.0, 0.0, float(w), float(h))
    cx, cy, hw, hh = (x1 + x2) / 2, (y1 + y2) / 2, (x2 - x1) * central / 2, (y2 - y1) * central / 2
    u1, u2 = int(max(0, math.floor(cx - hw))), int(min(w, math.ceil(cx + hw)))
    v1, v2 = int(max(0, math.floor(cy - hh))), int(min(h, math.ceil(cy + hh)))
    patch = ids[v1:max(v2, v1 + 1), u1:max(u2, u1 + 1)].ravel()
    patch = patch[patch > 0]
    if patch.size == 0:
        return None
    return int(np.bincount(patch).argmax())


# --------------------------------------------------------------------------- goal text


@dataclass
class Vocabulary:
    categories: tuple[str, ...]
    colors: tuple[str, ...]
    materials: tuple[str, ...]

    @classmethod
    def of(cls, truth: GroundTruth) -> Vocabulary:
        objs = truth.objects
        cats = sorted({o.category for o in objs} | set(SYNONYMS.values()))
        colors = tuple(dict.fromkeys(BASE_COLORS + tuple(sorted({o.color for o in objs if o.color}))))
        materials = tuple(dict.fromkeys(MATERIALS + tuple(sorted({o.material for o in objs if o.material}))))
        return cls(tuple(cats), colors, materials)


_RELATION_SPLIT = re.compile(r"\s+(next to|close to|near|beside|on top of|on|under|underneath|below|in|inside)\s+")
_REL_CANON = {"next to": "next to", "close to": "next to", "near": "next to", "beside": "next to",
              "on top of": "on", "on": "on", "under": "under", "underneath": "under", "below": "under",
              "in": "in", "inside": "in"}
_LEAD = re.compile(r"^(please\s+)?(find|go to|navigate to|look for|search for|locate|get to)\s+", re.I)


def room_word(phrase: str) -> str | None:
    w = canon(phrase)
    return w if w in ROOM_TYPES else None


def parse_text_goal(text: str, vocab: Vocabulary) -> TargetProfile:
    """Our generated text goals ("the blue fabric sofa next to the plant in the living room")
    -> profile, read the way a competent model would; open-vocabulary heads kept as said."""
    t = _LEAD.sub("", " ".join(text.lower().replace(",", " ").replace(".", " ").split()))
    pieces = _RELATION_SPLIT.split(" " + t + " ")
    head = pieces[0].strip()
    rels = [(pieces[i], pieces[i + 1].strip()) for i in range(1, len(pieces) - 1, 2)]
    words = re.sub(r"^(the|a|an)\s+", "", head).split()
    attributes: dict[str, str] = {}
    rest = []
    for wd in words:
        c = COLOR_SYNONYMS.get(wd, wd)
        if c in vocab.colors and "color" not in attributes:
            attributes["color"] = c
        elif MATERIAL_WORDS.get(wd, wd) in vocab.materials and "material" not in attributes:
            attributes["material"] = MATERIAL_WORDS.get(wd, wd)
        elif wd in SIZE_WORDS and "size" not in attributes:
            attributes["size"] = SIZE_WORDS[wd]
        else:
            rest.append(wd)
    core = _category_of(rest, vocab) or (canon(" ".join(rest)) if rest else "object")
    context: list[ContextRelation] = []
    room = None
    for rel, phrase in rels:
        r = _REL_CANON[rel]
        if r == "in" and room_word(phrase):
            room = room_word(phrase)
        elif phrase:
            obj_words = re.sub(r"^(the|a|an)\s+", "", phrase).split()
            context.append(ContextRelation(r, _category_of(obj_words, vocab) or canon(phrase)))
    return TargetProfile(core=core, attributes=attributes, context=context, room=room, description=text)


def _category_of(words: list[str], vocab: Vocabulary) -> str | None:
    """The longest known category at the end of a phrase ('dark wooden dining table' -> dining_table)."""
    known = set(vocab.categories)
    for start in range(len(words)):
        c = canon(" ".join(words[start:]))
        if c in known:
            return c
    return None


def wrong_value(kind: str, true_value: str, vocab: Vocabulary, rng: np.random.Generator) -> str:
    pool = {"color": vocab.colors, "material": vocab.materials, "size": SIZE_CLASSES}.get(kind, ())
    choices = [v for v in pool if v != true_value]
    return str(rng.choice(choices)) if choices else true_value


def object_attributes(obj: SceneObject) -> dict[str, str]:
    return {"color": obj.color, "material": obj.material, "size": obj.size_class}


# --------------------------------------------------------------------------- relations


def _top(o: SceneObject) -> float:
    return o.position[2] + o.size[2] / 2


def _bottom(o: SceneObject) -> float:
    return o.position[2] - o.size[2] / 2


def _xy_overlap(a: SceneObject, b: SceneObject) -> bool:
    return (abs(a.position[0] - b.position[0]) < (max(a.size[:2]) + max(b.size[:2])) / 2
            and abs(a.position[1] - b.position[1]) < (max(a.size[:2]) + max(b.size[:2])) / 2)


def pair_relations(a: SceneObject, b: SceneObject) -> list[str]:
    """True relations "a <rel> b" from the object table and geometry."""
    rels = []
    if a.support == b.instance_id:
        rels.append("on")
    elif _bottom(b) >= _top(a) - 0.05 and _xy_overlap(a, b) and b.support != a.instance_id:
        rels.append("under")
    if b.instance_id in a.near or a.instance_id in b.near:
        rels.append("next to")
    inside = all(abs(a.position[i] - b.position[i]) + a.size[i] / 2 <= b.size[i] / 2 + 1e-6 for i in range(3))
    if inside and a.support != b.instance_id:
        rels.append("in")
    return rels


def relation_holds(truth: GroundTruth, obj: SceneObject, rel: ContextRelation) -> bool:
    """Does "obj <relation> <some object of rel.object's category / room>" hold in truth?"""
    if rel.relation == "in" and room_word(rel.object):
        return truth.room_type(obj.room_id) == room_word(rel.object)
    for other in truth.objects:
        if other.instance_id != obj.instance_id and same_category(other.category, rel.object):
            found = pair_relations(obj, other)
            if rel.relation in found or (rel.relation == "in" and "on" in found):
                return True
    return False
