"""Tolerant parsing of VLM answers into typed results.

Real answers are messy (see ``shared/fixtures/vlm/``): JSON inside Markdown
fences, tab indentation, prose before or after, a bare object instead of a
list, ``bbox_2d`` / ``bbox`` / ``box`` keys, legacy Qwen2-VL box tokens, and
three coordinate conventions:

- ``rel1000``: Qwen3-VL (and Qwen2-VL tokens): 0-1000 relative to width and
  height, whatever the image size: ``x_px = x * W / 1000``.
- ``pixels``: Qwen2.5-VL: absolute pixels *of the resized frame the model saw*
  (``model_size``), mapped back to the caller's frame.
- ``unit``: 0-1 floats; used whenever every box value of an answer is a float
  in [0, 1], whatever the configured convention.

Every parser raises :class:`ParseError` (with a reason a person can read) when
the answer cannot be read; callers turn that into a failed ``VLMCall`` with a
safe result. A well-formed empty answer (``[]``) is not an error. Verdicts,
goal profiles and relations are read in ``navcore/vlm/answers.py``.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from navcore.types import Detection

COORDS = ("rel1000", "pixels", "unit")
_BOX_KEYS = ("bbox_2d", "bbox", "box", "box_2d", "bounding_box")
_POINT_KEYS = ("point_2d", "point", "waypoint_2d", "xy")
_LABEL_KEYS = ("label", "name", "category", "object", "class")
_LIST_KEYS = ("detections", "objects", "boxes", "results", "items")

_FENCE = re.compile(r"```[a-zA-Z]*\s*(.*?)(?:```|$)", re.DOTALL)
_BOX_TOKENS = re.compile(
    r"(?:<\|object_ref_start\|>(?P<label>.*?)<\|object_ref_end\|>)?\s*"
    r"<\|box_start\|>\s*\(\s*(?P<x1>-?\d+(?:\.\d+)?)\s*,\s*(?P<y1>-?\d+(?:\.\d+)?)\s*\)\s*,\s*"
    r"\(\s*(?P<x2>-?\d+(?:\.\d+)?)\s*,\s*(?P<y2>-?\d+(?:\.\d+)?)\s*\)\s*<\|box_end\|>",
    re.DOTALL,
)
_FLAT_OBJECT = re.compile(r"\{[^{}]*\}")



class ParseError(ValueError):
    """A model answer that cannot be read; the message says why."""


def coords_for_model(model: str) -> str:
    """The box convention a model family answers in (see the module docstring)."""
    m = model.lower().replace("_", "").replace(" ", "")
    if "qwen2.5-vl" in m or "qwen2.5vl" in m or "qwen25vl" in m:
        return "pixels"
    # Qwen3-VL (and Qwen2-VL's box tokens) use 0-1000; for other families a
    # unit-float answer is recognised automatically whatever this says.
    return "rel1000"


def snippet(text: str, n: int = 80) -> str:
    t = " ".join(text.split())
    return t if len(t) <= n else t[: n - 3] + "..."


# ------------------------------------------------------------------ JSON extraction


def extract_json(text: str) -> Any:
    """The first JSON value in a model answer (fenced, bare, or inside prose)."""
    if text is None or not text.strip():
        raise ParseError("empty answer")
    candidates = [text.strip()]
    candidates += [m.group(1).strip() for m in _FENCE.finditer(text)]
    for cand in candidates:
        try:
            return json.loads(cand)
        except (json.JSONDecodeError, ValueError):
            pass
    decoder = json.JSONDecoder()
    for i, ch in enumerate(text):
        if ch in "[{":
            try:
                value, _ = decoder.raw_decode(text, i)
                return value
            except json.JSONDecodeError:
                continue
    raise ParseError(f"no JSON in answer: {snippet(text)!r}")


def _salvage_objects(text: str) -> list[dict[str, Any]]:
    """Complete flat objects from a truncated or malformed list (answers cut at max tokens)."""
    out = []
    for m in _FLAT_OBJECT.finditer(text):
        s = m.group(0)
        for attempt in (s, s.replace("'", '"')):
            try:
                v = json.loads(attempt)
            except json.JSONDecodeError:
                continue
            if isinstance(v, dict):
                out.append(v)
            break
    return out


# ------------------------------------------------------------------ coordinates


def as_number(v: Any) -> float:
    t = type(v)
    if t is int or t is float:  # the common case, kept cheap: 4-5 of these per box
        f = float(v)
    elif t is str:
        try:
            f = float(v)
        except ValueError:
            raise ParseError(f"not a number: {v!r}") from None
    else:
        raise ParseError(f"not a number: {v!r}")
    if not math.isfinite(f):
        raise ParseError(f"not a finite number: {v!r}")
    return f


def _is_unit(raw_values: list[Any]) -> bool:
    for v in raw_values:
        if type(v) is not float or v < 0.0 or v > 1.0:
            return False
    return bool(raw_values)


def _scale(coords: str, width: int, height: int, model_size: tuple[int, int] | None) -> tuple[float, float]:
    """Multipliers that take the model's x and y to pixels of the caller's frame."""
    if coords == "rel1000":
        return width / 1000.0, height / 1000.0
    if coords == "unit":
        return float(width), float(height)
    if coords == "pixels":
        mw, mh = model_size or (width, height)
        return width / float(mw), height / float(mh)
    raise ParseError(f"unknown coordinate convention {coords!r} (use one of {', '.join(COORDS)})")


def _check_coords(coords: str) -> None:
    if coords not in COORDS:
        raise ValueError(f"unknown coordinate convention {coords!r} (use one of {', '.join(COORDS)})")


# ------------------------------------------------------------------ detections


def _box_entries(value: Any) -> list[dict[str, Any]]:
    if isinstance(value, dict):
        for key in _LIST_KEYS:
            if isinstance(value.get(key), list):
                return [e for e in value[key] if isinstance(e, dict)]
        if any(k in value for k in _BOX_KEYS):
            return [value]  # a bare object instead of a list
        raise ParseError(f"JSON object without boxes (keys: {', '.join(list(value)[:6])})")
    if isinstance(value, list):
        return [e for e in value if isinstance(e, dict)]
    raise ParseError(f"expected a list of boxes, got {type(value).__name__}")


def _entry_box(entry: dict[str, Any]) -> list[Any] | None:
    for key in _BOX_KEYS:
        b = entry.get(key)
        if isinstance(b, dict):  # {"x1":..,"y1":..,"x2":..,"y2":..}
            b = [b.get("x1"), b.get("y1"), b.get("x2"), b.get("y2")]
        if isinstance(b, (list, tuple)) and len(b) == 4:
            return list(b)
    return None


def _entry_label(entry: dict[str, Any]) -> str:
    for key in _LABEL_KEYS:
        v = entry.get(key)
        if isinstance(v, str) and v.strip():
            return v.strip()
    return "object"


def _to_detections(raw: list[tuple[str, list[Any], float]], coords: str, width: int, height: int,
                   model_size: tuple[int, int] | None) -> list[Detection]:
    if _is_unit([v for _, box, _ in raw for v in box]):
        coords = "unit"
    sx, sy = _scale(coords, width, height, model_size)
    fw, fh = float(width), float(height)
    out = []
    for label, box, score in raw:
        try:
            a, b, c, d = as_number(box[0]), as_number(box[1]), as_number(box[2]), as_number(box[3])
        except ParseError:
            continue  # one bad box does not spoil the others
        x1, x2 = (a * sx, c * sx) if a <= c else (c * sx, a * sx)
        y1, y2 = (b * sy, d * sy) if b <= d else (d * sy, b * sy)
        x1 = 0.0 if x1 < 0.0 else (fw if x1 > fw else x1)
        x2 = 0.0 if x2 < 0.0 else (fw if x2 > fw else x2)
        y1 = 0.0 if y1 < 0.0 else (fh if y1 > fh else y1)
        y2 = 0.0 if y2 < 0.0 else (fh if y2 > fh else y2)
        if x2 - x1 <= 0.0 or y2 - y1 <= 0.0:
            continue  # entirely outside the image, or degenerate
        out.append(Detection((x1, y1, x2, y2), label, score))
    return out


def parse_detections(
    text: str,
    width: int,
    height: int,
    coords: str = "rel1000",
    model_size: tuple[int, int] | None = None,
) -> list[Detection]:
    """Boxes in a model answer -> detections with pixel boxes ``(x1, y1, x2, y2)`` (floats).

    ``width``/``height``: the frame the boxes are wanted in. ``model_size``:
    ``(w, h)`` of the frame the model saw, for ``coords="pixels"`` (default: the
    same frame). Boxes are clipped to the image, dropped when empty, and
    x1 > x2 (or y1 > y2) are swapped. Raises :class:`ParseError` when the
    answer holds no readable box list (prose, refusal, wrong-shaped JSON).
    """
    _check_coords(coords)
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    raw: list[tuple[str, list[Any], float]] = []
    tokens = list(_BOX_TOKENS.finditer(text)) if text and "<|box_start|>" in text else []
    if tokens:
        for m in tokens:
            box = [int(float(m.group(k))) for k in ("x1", "y1", "x2", "y2")]
            raw.append(((m.group("label") or "object").strip(), box, 1.0))
        # Qwen2-VL box tokens are always 0-1000, whatever the model setting.
        return _to_detections(raw, "rel1000", width, height, None)
    try:
        entries = _box_entries(extract_json(text))
    except ParseError:
        entries = [e for e in _salvage_objects(text or "") if _entry_box(e) is not None]
        if not entries:
            raise
    for e in entries:
        box = _entry_box(e)
        if box is None:
            continue
        score = e.get("score", e.get("confidence"))
        if score is None:
            score = 1.0
        else:
            try:
                score = min(max(as_number(score), 0.0), 1.0)
            except ParseError:
                score = 1.0
        raw.append((_entry_label(e), box, score))
    if entries and not raw:
        raise ParseError("answer lists objects but none has a box")
    return _to_detections(raw, coords, width, height, model_size)


# ------------------------------------------------------------------ points


def parse_point(
    text: str,
    width: int,
    height: int,
    coords: str = "rel1000",
    model_size: tuple[int, int] | None = None,
) -> tuple[float, float] | None:
    """A waypoint answer -> pixel ``(u, v)``, or None when the model says there is none.

    A point outside the image is treated as no waypoint (not clipped: a clipped
    point would lie on the border, rarely on floor). Raises :class:`ParseError`
    when unreadable.
    """
    _check_coords(coords)
    value = extract_json(text)
    if isinstance(value, list):
        value = value[0] if value and isinstance(value[0], dict) else {"point_2d": value}
    if not isinstance(value, dict):
        raise ParseError(f"expected a JSON object with point_2d, got {type(value).__name__}")
    flag = value.get("waypoint", value.get("found"))
    if flag is False:
        return None
    key = next((k for k in _POINT_KEYS if k in value), None)
    if key is None:
        if flag is None and ("none" in value or "reason" in value):
            return None  # {"reason": "no floor visible"}: the model declined
        raise ParseError(f"no point_2d in answer: {snippet(text)!r}")
    pt = value[key]
    if pt is None:
        return None
    if not isinstance(pt, (list, tuple)) or len(pt) != 2:
        raise ParseError(f"point_2d must be [x, y], got {pt!r}")
    x, y = as_number(pt[0]), as_number(pt[1])
    if _is_unit(list(pt)):
        coords = "unit"
    sx, sy = _scale(coords, width, height, model_size)
    u, v = x * sx, y * sy
    if not (0.0 <= u < width and 0.0 <= v < height):
        return None
    return (u, v)
