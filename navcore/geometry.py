"""Camera geometry: pixels + depth -> camera, robot and world frames.

Camera frame (OpenCV): x right, y down, z forward along the optical axis.
The camera sits ``camera.height`` m above the floor, ``forward_offset`` m ahead
of the drive centre, pitched by ``camera.pitch`` (negative looks down), and
looks along the robot's heading.
"""

from __future__ import annotations

import math

import numpy as np

from navcore.types import Box, CameraSpec, Pose2D


def pixel_rays(intr, us: np.ndarray, vs: np.ndarray) -> np.ndarray:
    """Unnormalised camera-frame rays (z = 1) for pixel coordinates, shape (N, 3)."""
    x = (np.asarray(us, dtype=np.float64) - intr.cx) / intr.fx
    y = (np.asarray(vs, dtype=np.float64) - intr.cy) / intr.fy
    return np.stack([x, y, np.ones_like(x)], axis=-1)


def camera_to_body(points_cam: np.ndarray, camera: CameraSpec) -> np.ndarray:
    """Camera-frame points (N, 3) -> robot body frame (x forward, y left, z up from floor)."""
    p = np.asarray(points_cam, dtype=np.float64)
    # camera (x right, y down, z fwd) -> level body axes (x fwd, y left, z up)
    fwd, left, up = p[..., 2], -p[..., 0], -p[..., 1]
    c, s = math.cos(camera.pitch), math.sin(camera.pitch)
    # pitch rotates about the left axis; positive pitch looks up
    x = c * fwd - s * up
    z = s * fwd + c * up
    return np.stack([x + camera.forward_offset, left, z + camera.height], axis=-1)


def body_to_world(points_body: np.ndarray, pose: Pose2D) -> np.ndarray:
    """Body-frame points (N, 3) -> world frame (N, 3)."""
    p = np.asarray(points_body, dtype=np.float64)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    x = pose.x + c * p[..., 0] - s * p[..., 1]
    y = pose.y + s * p[..., 0] + c * p[..., 1]
    return np.stack([x, y, p[..., 2]], axis=-1)


def depth_to_camera_points(depth: np.ndarray, intr, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Back-project a depth image to camera-frame points.

    Returns (points (N, 3), valid pixel index (N, 2) as (v, u)). Zero depth is skipped.
    """
    d = depth[::stride, ::stride]
    vs, us = np.nonzero(d > 0)
    z = d[vs, us].astype(np.float64)
    us_full, vs_full = us * stride, vs * stride
    rays = pixel_rays(intr, us_full, vs_full)
    return rays * z[:, None], np.stack([vs_full, us_full], axis=-1)


def pixel_to_world(u: float, v: float, depth_m: float, camera: CameraSpec, pose: Pose2D) -> np.ndarray:
    """One pixel at a depth (metres along the optical axis) -> world point (3,)."""
    ray = pixel_rays(camera.intrinsics, np.array([u]), np.array([v]))[0] * depth_m
    return body_to_world(camera_to_body(ray[None], camera), pose)[0]


def robust_box_depth(depth: np.ndarray, box: Box, mask: np.ndarray | None = None, central: float = 0.5) -> float | None:
    """Median valid depth of a box's central part (or of its mask). None if no return."""
    h, w = depth.shape
    x1, y1, x2, y2 = box
    if mask is not None and mask.any():
        vals = depth[mask & (depth > 0)]
    else:
        cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
        hw, hh = (x2 - x1) * central / 2, (y2 - y1) * central / 2
        u1, u2 = int(max(0, math.floor(cx - hw))), int(min(w, math.ceil(cx + hw)))
        v1, v2 = int(max(0, math.floor(cy - hh))), int(min(h, math.ceil(cy + hh)))
        patch = depth[v1:max(v2, v1 + 1), u1:max(u2, u1 + 1)]
        vals = patch[patch > 0]
    if vals.size == 0:
        return None
    return float(np.median(vals))


def crop_box(image: np.ndarray, box: Box, pad: float = 0.1, min_side: int = 8) -> np.ndarray:
    """A crop around a pixel box, padded by a fraction of its size.

    Returns a numpy *view* of ``image`` (basic slicing), so tools that know the
    source frame (the simulated VLM) can find where the crop came from.
    """
    h, w = image.shape[:2]
    x1, y1, x2, y2 = box
    px, py = (x2 - x1) * pad, (y2 - y1) * pad
    u1 = int(max(0, math.floor(x1 - px)))
    v1 = int(max(0, math.floor(y1 - py)))
    u2 = int(min(w, math.ceil(x2 + px)))
    v2 = int(min(h, math.ceil(y2 + py)))
    if u2 - u1 < min_side:
        u1, u2 = max(0, min(u1, w - min_side)), min(w, max(u2, u1 + min_side))
    if v2 - v1 < min_side:
        v1, v2 = max(0, min(v1, h - min_side)), min(h, max(v2, v1 + min_side))
    return image[v1:v2, u1:u2]


def view_offset(view: np.ndarray, base: np.ndarray) -> tuple[int, int] | None:
    """(row, col) where a sliced view starts inside ``base``, or None if it is not a view of it."""
    if view.dtype != base.dtype or not np.shares_memory(view, base):
        return None
    off = view.__array_interface__["data"][0] - base.__array_interface__["data"][0]
    if off < 0:
        return None
    row, rem = divmod(off, base.strides[0])
    col = rem // base.strides[1]
    if row + view.shape[0] > base.shape[0] or col + view.shape[1] > base.shape[1]:
        return None
    return int(row), int(col)
