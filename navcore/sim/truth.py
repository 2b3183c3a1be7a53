"""The explicit ground-truth handle of a simulated episode.

Only the simulated VLM (``navcore/sim/vlm.py``) and the metrics may hold one.
The cerebrum, planners and console never import this module.

The world registers every frame it renders (and every goal image) with its
per-pixel instance ids. The simulated VLM then recognises an image it is
shown: either a registered frame itself or a crop sliced out of one (the
semantic layer crops by slicing, see ``navcore.geometry.crop_box``); a copied
or resized image falls back to a content-hash lookup of whole frames.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from navcore.geometry import view_offset
from navcore.sim.scene import Scene, SceneObject
from navcore.types import CameraSpec, Pose2D


@dataclass
class FrameTruth:
    """Truth for an image the VLM is shown: instance ids of exactly its pixels."""

    instance_ids: np.ndarray  # int32 (h, w), 0 = background / structure
    pose: Pose2D | None
    camera: CameraSpec | None
    depth: np.ndarray | None  # float32 (h, w) for this region, if known
    offset: tuple[int, int] = (0, 0)  # (row, col) of this region in the full frame
    full_shape: tuple[int, int] | None = None
    frame_id: int = -1


def _content_key(img: np.ndarray) -> str:
    sub = np.ascontiguousarray(img[::5, ::5])
    return hashlib.blake2b(sub.tobytes() + str(img.shape).encode(), digest_size=16).hexdigest()


class GroundTruth:
    """Holds the scene's object table and the recent frames' instance ids."""

    def __init__(
        self,
        scene: Scene,
        geodesic: Callable[[tuple[float, float], tuple[float, float]], float] | None = None,
        max_frames: int = 64,
    ) -> None:
        self.scene = scene
        self._objects = {o.instance_id: o for o in scene.objects}
        self._frames: OrderedDict[int, tuple[np.ndarray, FrameTruth]] = OrderedDict()
        # frames that must outlive the recent-frame buffer (an episode's goal image)
        self._pinned: dict[int, tuple[np.ndarray, FrameTruth]] = {}
        self._by_hash: dict[str, int] = {}
        self._max = max_frames
        self._next_key = 0
        self._geodesic = geodesic
        self.robot_pose: Pose2D | None = None  # kept current by the world
        self.visited_rooms: set[str] = set()
        # In real-time mode the VLM runs in a worker thread while the world keeps
        # registering frames: lookups must not iterate the buffer as it changes.
        self._lock = threading.Lock()

    # ---------------------------------------------------------------- objects
    def object(self, instance_id: int) -> SceneObject | None:
        return self._objects.get(int(instance_id))

    @property
    def objects(self) -> list[SceneObject]:
        return list(self._objects.values())

    def room_type(self, room_id: str | None) -> str | None:
        r = self.scene.room(room_id)
        return r.room_type if r else None

    def room_type_at(self, x: float, y: float) -> str | None:
        r = self.scene.room_at(x, y)
        return r.room_type if r else None

    def geodesic_distance(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        if self._geodesic is None:
            return float(np.hypot(a[0] - b[0], a[1] - b[1]))
        return self._geodesic(a, b)

    # ---------------------------------------------------------------- frames
    def register_frame(
        self,
        rgb: np.ndarray,
        instance_ids: np.ndarray,
        pose: Pose2D | None = None,
        camera: CameraSpec | None = None,
        depth: np.ndarray | None = None,
        frame_id: int = -1,
        pinned: bool = False,
    ) -> None:
        """Remember a frame's truth. ``pinned`` frames (goal images) are never evicted."""
        truth = FrameTruth(instance_ids.astype(np.int32, copy=False), pose, camera, depth, (0, 0), rgb.shape[:2], frame_id)
        content = _content_key(rgb)
        with self._lock:
            key = self._next_key
            self._next_key += 1
            (self._pinned if pinned else self._frames)[key] = (rgb, truth)
            self._by_hash[content] = key
            evicted = []
            while len(self._frames) > self._max:
                evicted.append(self._frames.popitem(last=False)[1][0])
        for old_rgb in evicted:  # hashing outside the lock; a stale hash entry is only a miss
            old = _content_key(old_rgb)
            with self._lock:
                k = self._by_hash.get(old, -1)
                if k not in self._frames and k not in self._pinned:
                    self._by_hash.pop(old, None)

    def lookup(self, image: np.ndarray) -> FrameTruth | None:
        """Truth for a registered frame or a sliced crop of one; None if unknown."""
        with self._lock:
            frames = list(self._pinned.values()) + list(self._frames.values())
        for rgb, truth in reversed(frames):
            if image is rgb:
                return truth
            off = view_offset(image, rgb)
            if off is not None:
                r, c = off
                h, w = image.shape[:2]
                return FrameTruth(
                    truth.instance_ids[r:r + h, c:c + w], truth.pose, truth.camera,
                    None if truth.depth is None else truth.depth[r:r + h, c:c + w],
                    (r, c), truth.full_shape, truth.frame_id,
                )
        content = _content_key(image)
        with self._lock:
            key = self._by_hash.get(content)
            hit = (self._frames.get(key) or self._pinned.get(key)) if key is not None else None
        return hit[1] if hit is not None else None
