"""Robot bodies: footprint rectangle, speed and acceleration limits, sensors.

The body is the paper's rectangle [L_front, L_rear, W] around the drive centre
(L_front: drive centre to front edge, L_rear: to the rear edge, W: full width).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field, replace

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
        if self.v_min > 0:
            problems.append("v_min must be <= 0")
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


def parse_body(spec: str, **limits) -> Embodiment:
    """A preset name or ``LxW`` in metres (drive centre in the middle, default limits).

    Raises :class:`EmbodimentError` with a clear message on a bad spec.
    """
    key = spec.strip().lower()
    if key in PRESETS:
        body = PRESETS[key]
        return replace(body, **limits) if limits else body
    m = _DIMS.match(key)
    if not m:
        raise EmbodimentError(
            f"unknown robot {spec!r}: use one of {', '.join(sorted(PRESETS))} or LxW in metres, e.g. 0.9x0.6"
        )
    length, width = float(m.group(1)), float(m.group(2))
    if length <= 0 or width <= 0:
        raise EmbodimentError(f"bad body {spec!r}: length and width must be positive")
    defaults = dict(v_max=0.8, w_max=1.2, a_v_max=1.0, a_w_max=2.0, v_min=-0.2)  # a slow back-up, like g1
    defaults.update(limits)
    return Embodiment(f"{length:g}x{width:g}", length / 2, length / 2, width, kind="generic", **defaults)
