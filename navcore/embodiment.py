"""Robot bodies: footprint rectangle, speed and acceleration limits, sensors.

The body is the paper's rectangle [L_front, L_rear, W] around the drive centre
(L_front: drive centre to front edge, L_rear: to the rear edge, W: full width).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from navcore.types import CameraIntrinsics, CameraSpec


class EmbodimentError(ValueError):
    """A body spec that cannot be driven (negative sizes, zero limits...)."""


@dataclass(frozen=True)
class Embodiment:
    name: str
    l_front: float  # m, drive centre to front edge
    l_rear: float  # m, drive centre to rear edge
    width: float  # m, full width W
    v_max: float  # m/s forward
    w_max: float  # rad/s
    a_v_max: float  # m/s^2
    a_w_max: float  # rad/s^2
    v_min: float = 0.0  # m/s, <= 0: the fastest back-up (0: none). The policy drives forward; only the
    # DRL planner's stall recovery reverses (a short straight back-up when a turn in place is blocked)
    camera_height: float = 0.88  # m
    camera_pitch: float = 0.0  # rad, negative looks down
    camera_hfov_deg: float = 79.0  # the paper's Habitat protocol
    image_width: int = 640
    image_height: int = 480
    lidar_height: float = 0.3  # m above the floor
    lidar_beams: int = 180
    lidar_fov_deg: float = 360.0
    lidar_range: float = 8.0  # m
    kind: str = "generic"  # humanoid | quadruped | wheeled | habitat | generic
    notes: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        problems = []
        for attr in ("l_front", "l_rear", "width"):
            if not (getattr(self, attr) > 0 and math.isfinite(getattr(self, attr))):
                problems.append(f"{attr} must be a positive length in metres (got {getattr(self, attr)})")
        for attr in ("v_max", "w_max", "a_v_max", "a_w_max"):
            if not (getattr(self, attr) > 0 and math.isfinite(getattr(self, attr))):
                problems.append(f"{attr} must be positive (got {getattr(self, attr)})")
        if not (self.v_min <= 0 and math.isfinite(self.v_min)):
            problems.append(f"v_min must be a speed <= 0 (got {self.v_min})")
        if not (0 < self.lidar_fov_deg <= 360):
            problems.append(f"lidar_fov_deg must be in (0, 360] (got {self.lidar_fov_deg})")
        if not (0 < self.camera_hfov_deg < 180):
            problems.append(f"camera_hfov_deg must be in (0, 180) (got {self.camera_hfov_deg})")
        for attr in ("lidar_beams", "image_width", "image_height"):
            if getattr(self, attr) < 1:
                problems.append(f"{attr} must be at least 1 (got {getattr(self, attr)})")
        for attr in ("lidar_range", "lidar_height", "camera_height"):
            if not (getattr(self, attr) > 0 and math.isfinite(getattr(self, attr))):
                problems.append(f"{attr} must be positive (got {getattr(self, attr)})")
        if self.l_front + self.l_rear > 5 or self.width > 5:
            problems.append("body larger than 5 m is not a robot we can drive indoors")
        if problems:
            raise EmbodimentError(f"bad body spec {self.name!r}: " + "; ".join(problems))

    @property
    def length(self) -> float:
        return self.l_front + self.l_rear

    @property
    def perimeter(self) -> float:
        return 2.0 * (self.length + self.width)

    @property
    def radius(self) -> float:
        """Circumscribed radius around the drive centre (for map inflation)."""
        return math.hypot(max(self.l_front, self.l_rear), self.width / 2.0)

    @property
    def inscribed_radius(self) -> float:
        return min(self.l_front, self.l_rear, self.width / 2.0)

    @property
    def disc_radius(self) -> float | None:
        """The footprint is a disc of this radius (the habitat body: habitat-lab's cylinder agent), else None."""
        return self.width / 2.0 if self.kind == "habitat" else None

    def camera(self) -> CameraSpec:
        intr = CameraIntrinsics.from_hfov(self.image_width, self.image_height, self.camera_hfov_deg)
        return CameraSpec(intr, height=self.camera_height, pitch=self.camera_pitch)

    def with_limits(self, **kw) -> Embodiment:
        return replace(self, **kw)

    def to_dict(self) -> dict:
        return asdict(self)


PRESETS: dict[str, Embodiment] = {
    # Habitat ObjectNav agent: cylinder of radius 0.18 m, camera at 0.88 m
    # (habitat-lab objectnav_hm3d config: agent radius 0.18, height 0.88;
    # RGB-D 640x480, 79 deg HFOV as in the FSUNav paper's protocol). The
    # cylinder is modelled by its bounding square. Speeds are nominal: the
    # discrete protocol moves 0.25 m / turns 30 deg per step.
    "habitat": Embodiment(
        "habitat", 0.18, 0.18, 0.36, v_max=0.5, w_max=1.0, a_v_max=1.0, a_w_max=2.0,
        camera_height=0.88, kind="habitat",
    ),
    # Unitree Go2: standing 0.70 x 0.31 x 0.40 m (Unitree Go2 datasheet); the
    # paper drove it at up to 0.6 m/s. Turn/accel limits are conservative
    # operating values, not the hardware maxima. Camera: RealSense D455 on
    # the head, ~0.40 m; Livox MID-360 on the back, ~0.45 m. It walks backwards;
    # we allow a slow 0.3 m/s back-up (recoveries only).
    "go2": Embodiment(
        "go2", 0.35, 0.35, 0.31, v_max=0.6, w_max=1.2, a_v_max=1.0, a_w_max=2.5, v_min=-0.3,
        camera_height=0.40, lidar_height=0.25, kind="quadruped",
    ),
    # Unitree G1 humanoid: 1.32 m tall, about 0.45 m wide and 0.20 m deep
    # standing (Unitree G1 datasheet; max walking speed 2 m/s). We drive it at
    # a walking pace with gentle accelerations; head camera at ~1.20 m. Backward
    # steps at up to 0.2 m/s (recoveries only).
    "g1": Embodiment(
        "g1", 0.10, 0.10, 0.45, v_max=0.8, w_max=1.0, a_v_max=0.6, a_w_max=1.5, v_min=-0.2,
        camera_height=1.20, lidar_height=0.5, kind="humanoid",
    ),
    # A wheeled base of the Clearpath Jackal's size: 0.508 x 0.430 m, max 2.0
    # m/s (Clearpath Jackal spec sheet); indoors we cap it at 1.0 m/s, and
    # reversing (recoveries only) at 0.3 m/s.
    "wheeled": Embodiment(
        "wheeled", 0.254, 0.254, 0.43, v_max=1.0, w_max=1.5, a_v_max=1.5, a_w_max=3.0, v_min=-0.3,
        camera_height=0.50, lidar_height=0.3, kind="wheeled",
    ),
}

_DIMS = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*[xX]\s*(\d+(?:\.\d+)?)\s*$")


def _numeric_fields() -> dict[str, type]:
    return {f.name: (int if f.type == "int" else float) for f in fields(Embodiment) if f.type in ("float", "int")}


def _overrides(text: str, spec: str) -> dict[str, float]:
    """``v_max=0.5,w_max=1.0`` -> {"v_max": 0.5, "w_max": 1.0}; a clear error for anything else."""
    known = _numeric_fields()
    out: dict[str, float] = {}
    for item in (x.strip() for x in text.split(",")):
        if not item:
            continue
        name, eq, value = (x.strip() for x in item.partition("="))
        if not eq:
            raise EmbodimentError(f"bad body {spec!r}: {item!r} is not name=value (e.g. v_max=0.5)")
        if name not in known:
            raise EmbodimentError(f"bad body {spec!r}: unknown field {name!r}; use {', '.join(sorted(known))}")
        try:
            out[name] = known[name](value)
        except ValueError:
            raise EmbodimentError(f"bad body {spec!r}: {name}={value!r} is not a number") from None
    return out


def _from_file(path: str, limits: dict) -> Embodiment:
    """A body from a JSON file: Embodiment's fields, or ``length`` for a drive centre in the middle."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise EmbodimentError(f"body file {path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise EmbodimentError(f"body file {path}: not readable JSON ({exc})") from None
    if not isinstance(data, dict):
        raise EmbodimentError(f"body file {path}: expected a JSON object of body fields")
    data = dict(data)
    if "length" in data:
        length = data.pop("length")
        if not isinstance(length, (int, float)) or isinstance(length, bool):
            raise EmbodimentError(f"body file {path}: length must be a number")
        data.setdefault("l_front", length / 2)
        data.setdefault("l_rear", length / 2)
    allowed = {f.name for f in fields(Embodiment)}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise EmbodimentError(f"body file {path}: unknown field(s) {', '.join(unknown)}")
    numeric = _numeric_fields()
    for k, v in data.items():
        if k in numeric and (not isinstance(v, (int, float)) or isinstance(v, bool)):
            raise EmbodimentError(f"body file {path}: {k} must be a number (got {v!r})")
    missing = [k for k in ("l_front", "l_rear", "width", "v_max", "w_max", "a_v_max", "a_w_max") if k not in data]
    if missing:
        raise EmbodimentError(f"body file {path}: missing {', '.join(missing)}")
    data.setdefault("name", p.stem)
    data.update(limits)
    return Embodiment(**data)


def parse_body(spec: str, **limits) -> Embodiment:
    """A preset name, ``LxW`` in metres (drive centre in the middle, default limits), either followed by
    ``:field=value,...`` overrides (``0.9x0.6:v_max=0.5,v_min=0``, ``go2:v_max=0.4``), or a JSON file
    of the body's fields (``robot.json``; ``length`` instead of ``l_front`` / ``l_rear`` puts the drive
    centre in the middle).

    Raises :class:`EmbodimentError` with a clear message on a bad spec.
    """
    text = spec.strip()
    if text.lower().endswith(".json"):
        return _from_file(text, limits)
    base, sep, opts = text.partition(":")
    over = _overrides(opts, spec) if sep else {}
    over.update(limits)
    key = base.strip().lower()
    if key in PRESETS:
        if not over:
            return PRESETS[key]
        return replace(PRESETS[key], name=text if sep else key, **over)
    m = _DIMS.match(key)
    if not m:
        raise EmbodimentError(
            f"unknown robot {spec!r}: use one of {', '.join(sorted(PRESETS))}, LxW in metres (e.g. 0.9x0.6), "
            "either with :field=value overrides (e.g. 0.9x0.6:v_max=0.5), or a body .json file"
        )
    length, width = float(m.group(1)), float(m.group(2))
    if length <= 0 or width <= 0:
        raise EmbodimentError(f"bad body {spec!r}: length and width must be positive")
    body = dict(l_front=length / 2, l_rear=length / 2, width=width, kind="generic",
                v_max=0.8, w_max=1.2, a_v_max=1.0, a_w_max=2.0, v_min=-0.2)  # a slow back-up, like g1
    body.update(over)
    return Embodiment(name=f"{length:g}x{width:g}" + (f":{opts.strip()}" if sep else ""), **body)
