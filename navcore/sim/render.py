"""RGB, depth and instance ids by ray casting (open3d ``RaycastingScene``).

One ray per pixel through a pinhole camera mounted on the robot
(``navcore.geometry`` conventions: camera x right, y down, z forward). Rays
are *unnormalised* with camera-frame z = 1, so open3d's ``t_hit`` is already
depth along the optical axis (a normalised ray would give range instead).

Shading: Lambert from a fixed sky light plus a head light, and per-material
surface patterns (wood grain, fabric weave, brushed metal, stone speckle,
ceramic gloss and tiles, leather mottle, glass tint) in world coordinates, so
crops of a red fabric chair and a red wooden chair differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import open3d as o3d

from navcore.sim.meshing import MATERIAL_IDS, TriangleSoup, scene_soup
from navcore.sim.scene import Scene
from navcore.types import CameraIntrinsics, CameraSpec, Pose2D


@dataclass(frozen=True)
class RenderConfig:
    """Lighting numbers: picked by eye for readable, not photoreal, images."""

    ambient: float = 0.38
    sun: float = 0.45
    headlight: float = 0.3
    sun_dir: tuple[float, float, float] = (0.35, 0.55, 0.76)  # towards the light, world frame
    ceiling: bool = True
    max_depth: float = 0.0  # m; 0 keeps every return (real RGB-D cameras clip at ~10 m)


@dataclass
class RenderResult:
    rgb: np.ndarray  # uint8 (H, W, 3)
    depth: np.ndarray  # float32 (H, W), metres along the optical axis, 0 = no return
    instance_ids: np.ndarray  # int32 (H, W), 0 = walls / floor / nothing


def camera_rotation(pose: Pose2D, camera: CameraSpec) -> tuple[np.ndarray, np.ndarray]:
    """(R, origin): world-from-camera rotation (3x3) and optical centre (3,)."""
    cp, sp = math.cos(camera.pitch), math.sin(camera.pitch)
    # camera axes expressed in the level body frame (x fwd, y left, z up)
    x_cam = np.array([0.0, -1.0, 0.0])  # right
    y_cam = np.array([sp, 0.0, -cp])  # down, tilted by pitch
    z_cam = np.array([cp, 0.0, sp])  # forward, tilted by pitch
    body = np.column_stack([x_cam, y_cam, z_cam])
    cy, sy = math.cos(pose.yaw), math.sin(pose.yaw)
    yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    origin = np.array([pose.x + cy * camera.forward_offset, pose.y + sy * camera.forward_offset, camera.height])
    return yaw @ body, origin


def _hash_noise(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cheap deterministic per-cell noise in [0, 1)."""
    h = np.sin(a * 12.9898 + b * 78.233) * 43758.5453
    return h - np.floor(h)


class Renderer:
    """Ray-casts one scene. Built once per scene (geometry upload); ``render`` per frame."""

    def __init__(self, scene: Scene, config: RenderConfig | None = None, soup: TriangleSoup | None = None) -> None:
        self.scene = scene
        self.config = config or RenderConfig()
        self.soup = soup if soup is not None else scene_soup(scene, ceiling=self.config.ceiling)
        self._rs = o3d.t.geometry.RaycastingScene(nthreads=1)
        self._rs.add_triangles(o3d.core.Tensor(self.soup.vertices), o3d.core.Tensor(self.soup.triangles))
        self._ray_cache: dict[CameraIntrinsics, np.ndarray] = {}
        sun = np.asarray(self.config.sun_dir, np.float32)
        self._sun = sun / np.linalg.norm(sun)
        self._static = self._triangle_terms()
        self._materials = [m for m, i in MATERIAL_IDS.items() if (self.soup.material == i).any()]

    def _triangle_terms(self) -> dict[str, np.ndarray]:
        """Per-triangle constants: sky light (faces are planar) and which world axes span the face."""
        v, tri = self.soup.vertices, self.soup.triangles.astype(np.int64)
        n = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        cfg = self.config
        light = (cfg.ambient + cfg.sun * np.abs(n @ self._sun)).astype(np.float32)
        a = np.abs(n)
        axis = np.where(a[:, 2] >= np.maximum(a[:, 0], a[:, 1]), 0, np.where(a[:, 0] >= a[:, 1], 1, 2)).astype(np.int8)
        return {"light": light, "axis": axis}

    def _camera_rays(self, intr: CameraIntrinsics) -> dict[str, np.ndarray]:
        """Per-camera cache: camera-frame ray components, 1/|ray|, and a reusable ray buffer."""
        cached = self._ray_cache.get(intr)
        if cached is None:
            us, vs = np.meshgrid(np.arange(intr.width, dtype=np.float32) + 0.5, np.arange(intr.height, dtype=np.float32) + 0.5)
            rx = ((us - intr.cx) / intr.fx).ravel().astype(np.float32)
            ry = ((vs - intr.cy) / intr.fy).ravel().astype(np.float32)
            inv = (1.0 / np.sqrt(rx * rx + ry * ry + 1.0)).astype(np.float32)
            cached = {"rx": rx, "ry": ry, "inv_norm": inv, "buf": np.empty((rx.size, 6), np.float32)}
            self._ray_cache[intr] = cached
        return cached

    def cast(self, rays: np.ndarray) -> dict[str, np.ndarray]:
        """Raw ray cast of an (N, 6) float32 array (origin, direction): t_hit (inf on miss), ids, normals."""
        ans = self._rs.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays, np.float32)), nthreads=1)
        return {
            "t_hit": ans["t_hit"].numpy(),
            "primitive_ids": ans["primitive_ids"].numpy(),
            "normals": ans["primitive_normals"].numpy(),
        }

    def render(self, pose: Pose2D, camera: CameraSpec) -> RenderResult:
        intr = camera.intrinsics
        h, w = intr.height, intr.width
        rot, origin = camera_rotation(pose, camera)
        cam = self._camera_rays(intr)
        rx, ry, buf = cam["rx"], cam["ry"], cam["buf"]
        # world direction = R @ (rx, ry, 1), written straight into the ray buffer
        # (element-wise: a BLAS matmul on (N,3) fights for threads on a busy machine)
        for i in range(3):
            np.multiply(rx, np.float32(rot[i, 0]), out=buf[:, 3 + i])
            buf[:, 3 + i] += ry * np.float32(rot[i, 1])
            buf[:, 3 + i] += np.float32(rot[i, 2])
            buf[:, i] = np.float32(origin[i])
        ans = self.cast(buf)
        t = ans["t_hit"]
        hit = np.isfinite(t)
        if self.config.max_depth > 0:
            hit &= t <= self.config.max_depth
        all_hit = bool(hit.all())
        idx = None if all_hit else np.nonzero(hit)[0]
        prim = ans["primitive_ids"] if all_hit else ans["primitive_ids"][idx]
        prim = prim.astype(np.int32)
        depth = np.where(hit, t, np.float32(0.0)).astype(np.float32, copy=False)
        inst = self.soup.instance[prim]
        rgb = self._shade(prim, ans["normals"] if all_hit else ans["normals"][idx],
                          buf[:, 3:] if all_hit else buf[idx, 3:], cam["inv_norm"] if all_hit else cam["inv_norm"][idx],
                          t if all_hit else t[idx], origin.astype(np.float32))
        rgb8 = np.clip(rgb * np.float32(255.0), 0, 255).astype(np.uint8)
        if not all_hit:
            full = np.zeros((h * w, 3), np.uint8)
            full[idx] = rgb8
            rgb8 = full
            full_inst = np.zeros(h * w, np.int32)
            full_inst[idx] = inst
            inst = full_inst
        return RenderResult(rgb8.reshape(h, w, 3), depth.reshape(h, w), inst.reshape(h, w).astype(np.int32, copy=False))

    # ---------------------------------------------------------------- shading
    def _shade(self, prim: np.ndarray, n: np.ndarray, d: np.ndarray, inv_norm: np.ndarray, t: np.ndarray, origin: np.ndarray) -> np.ndarray:
        st = self._static
        f32 = np.float32
        head = np.abs(n[:, 0] * d[:, 0] + n[:, 1] * d[:, 1] + n[:, 2] * d[:, 2]) * inv_norm
        light = st["light"][prim] + f32(self.config.headlight) * head
        axis = st["axis"][prim]
        px = origin[0] + d[:, 0] * t
        py = origin[1] + d[:, 1] * t
        pz = origin[2] + d[:, 2] * t
        top = axis == 0
        u = np.where(axis == 1, py, px)
        v = np.where(top, py, pz)
        mat = self.soup.material[prim]
        pattern = np.ones(len(prim), f32)
        out = self.soup.color[prim]
        spec = np.zeros(len(prim), f32)
        M = MATERIAL_IDS
        groups = {name: np.nonzero(mat == M[name])[0] for name in self._materials}

        def gloss(k: np.ndarray, strength: float, power: float) -> None:
            # Blinn-Phong with the head light: view and light directions coincide
            spec[k] = f32(strength) * head[k] ** f32(power)

        for name in ("wood", "floor_wood"):
            k = groups.get(name)
            if k is not None and len(k):
                uk, vk = u[k], v[k]
                if name == "floor_wood":  # planks 15 cm wide, grain along them
                    uk, vk = vk, uk
                g = np.sin(uk * f32(38.0) + f32(2.5) * np.sin(vk * f32(4.0) + uk * f32(1.3)))
                pat = f32(0.88) + f32(0.1) * g + f32(0.04) * _hash_noise(np.floor(vk * 7), np.floor(uk * 2))
                if name == "floor_wood":
                    pat = np.where(np.mod(vk, f32(0.15)) < f32(0.006), pat * f32(0.7), pat)
                pattern[k] = pat
                gloss(k, 0.06, 8.0)
        k = groups.get("fabric")
        if k is not None and len(k):
            uk, vk = u[k], v[k]
            weave = np.sign(np.sin(uk * f32(260.0))) * np.sign(np.sin(vk * f32(260.0)))
            pattern[k] = f32(0.9) + f32(0.07) * weave + f32(0.05) * (_hash_noise(np.floor(uk * 120), np.floor(vk * 120)) - f32(0.5))
        k = groups.get("metal")
        if k is not None and len(k):
            pattern[k] = f32(0.93) + f32(0.05) * np.sin(u[k] * f32(900.0) + v[k] * f32(3.0))
            out[k] = out[k] * f32(0.75) + f32(0.25) * np.array([0.75, 0.76, 0.8], f32)
            gloss(k, 0.55, 24.0)
        k = groups.get("plastic")
        if k is not None and len(k):
            gloss(k, 0.22, 12.0)
        k = groups.get("ceramic")
        if k is not None and len(k):
            gloss(k, 0.45, 40.0)
        k = groups.get("floor_tile")
        if k is not None and len(k):
            uk, vk = u[k], v[k]
            grout = (np.mod(uk, f32(0.3)) < f32(0.012)) | (np.mod(vk, f32(0.3)) < f32(0.012))
            pattern[k] = np.where(grout, f32(0.65), f32(0.95) + f32(0.05) * _hash_noise(np.floor(uk / f32(0.3)), np.floor(vk / f32(0.3))))
            gloss(k, 0.25, 30.0)
        k = groups.get("leather")
        if k is not None and len(k):
            uk, vk = u[k], v[k]
            pattern[k] = f32(0.86) + f32(0.08) * np.sin(uk * f32(21.0)) * np.sin(vk * f32(17.0)) + f32(0.05) * _hash_noise(np.floor(uk * 60), np.floor(vk * 60))
            gloss(k, 0.15, 10.0)
        k = groups.get("glass")
        if k is not None and len(k):
            out[k] = out[k] * f32(0.8) + f32(0.2) * np.array([0.62, 0.74, 0.8], f32)
            gloss(k, 0.8, 60.0)
        k = groups.get("stone")
        if k is not None and len(k):
            pattern[k] = f32(0.8) + f32(0.25) * _hash_noise(np.floor(u[k] * 90), np.floor(v[k] * 90))
            gloss(k, 0.1, 8.0)
        k = groups.get("plaster")
        if k is not None and len(k):
            pattern[k] = f32(0.96) + f32(0.04) * _hash_noise(np.floor(u[k] * 20), np.floor(v[k] * 20))
        out *= (light * pattern)[:, None]
        out += spec[:, None]
        return out
