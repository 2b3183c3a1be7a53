"""RGB, depth and instance ids by ray casting (open3d ``RaycastingScene``).

Rays through a pinhole camera mounted on the robot (``navcore.geometry``
conventions: camera x right, y down, z forward). Rays are *unnormalised* with
camera-frame z = 1, so open3d's ``t_hit`` is already depth along the optical
axis (a normalised ray would give range instead). By default only ~30 % of
the pixels are cast; the rest take exact depths from the planes of the
triangles around them (``Renderer._trace``).

Shading: Lambert from a fixed sky light plus a head light, and per-material
surface patterns (wood grain, fabric weave, brushed metal, stone speckle,
ceramic gloss and tiles, leather mottle, glass tint) in world coordinates, so
crops of a red fabric chair and a red wooden chair differ.
"""

from __future__ import annotations

import math
import threading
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
    # Cast every second row/column, fill planar cells exactly, re-cast the rest:
    # 29 % of the rays at 640x480, about half the render time (benchmarks/bench_sim.py);
    # False = one ray per pixel.
    adaptive: bool = True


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


# Surface patterns are periodic tiles TEXTURE_TILE metres square, TEXTURE_SIZE texels a
# side (2.3 mm texels: finer than a pixel's footprint beyond ~1 m at 640x480, 79 deg).
# Frequencies are whole multiples of the tile so tiles join without seams.
TEXTURE_TILE = 0.6  # m; planks (0.15 m) and floor tiles (0.3 m) divide it
TEXTURE_SIZE = 256


def _make_textures() -> tuple[np.ndarray, np.ndarray]:
    n = TEXTURE_SIZE
    g = (np.arange(n) + 0.5) / n  # tile coordinates in [0, 1)
    V, U = np.meshgrid(g, g, indexing="ij")  # texture[v, u]
    two_pi = 2 * np.pi
    tex = np.ones((len(MATERIAL_IDS), n, n), np.float32)

    def cells(a, k):  # integer cell index of k cells per tile
        return np.floor(a * k)

    grain = np.sin(two_pi * 4 * U + 2.5 * np.sin(two_pi * 1 * V + two_pi * 1 * U))
    tex[MATERIAL_IDS["wood"]] = 0.88 + 0.1 * grain + 0.04 * _hash_noise(cells(V, 4), cells(U, 1))
    planks = np.sin(two_pi * 4 * V + 2.5 * np.sin(two_pi * 1 * U + two_pi * 1 * V))  # grain along the planks
    floor = 0.88 + 0.1 * planks + 0.05 * _hash_noise(cells(U, 4), cells(V, 1))
    tex[MATERIAL_IDS["floor_wood"]] = np.where(np.mod(U * 4, 1.0) < 0.04, floor * 0.7, floor)  # 0.15 m planks
    weave = np.sign(np.sin(two_pi * 25 * U)) * np.sign(np.sin(two_pi * 25 * V))  # 2.4 cm threads
    tex[MATERIAL_IDS["fabric"]] = 0.9 + 0.07 * weave + 0.05 * (_hash_noise(cells(U, 72), cells(V, 72)) - 0.5)
    # brushed: 2.5 cm streaks, faint (finer ones alias into waves at a few metres)
    tex[MATERIAL_IDS["metal"]] = 0.95 + 0.03 * np.sin(two_pi * 24 * U + two_pi * V) + 0.02 * _hash_noise(cells(V, 96), cells(U, 3))
    grout = (np.mod(U * 2, 1.0) < 0.04) | (np.mod(V * 2, 1.0) < 0.04)  # 0.3 m tiles
    tex[MATERIAL_IDS["floor_tile"]] = np.where(grout, 0.65, 0.95 + 0.05 * _hash_noise(cells(U, 2), cells(V, 2)))
    tex[MATERIAL_IDS["leather"]] = 0.86 + 0.08 * np.sin(two_pi * 2 * U) * np.sin(two_pi * 2 * V) + 0.05 * _hash_noise(cells(U, 36), cells(V, 36))
    tex[MATERIAL_IDS["stone"]] = 0.8 + 0.25 * _hash_noise(cells(U, 54), cells(V, 54))
    tex[MATERIAL_IDS["plaster"]] = 0.97 + 0.025 * _hash_noise(cells(U, 40), cells(V, 40))  # fine, faint: no visible blocks up close
    # gloss: strength x cos^power of the head-light angle (Blinn-Phong, view = light direction)
    gloss = {"wood": (0.06, 8), "floor_wood": (0.06, 8), "metal": (0.55, 24), "plastic": (0.22, 12), "ceramic": (0.45, 40),
             "floor_tile": (0.25, 30), "leather": (0.15, 10), "glass": (0.8, 60), "stone": (0.1, 8)}
    q = np.arange(256) / 255.0
    spec = np.zeros((len(MATERIAL_IDS), 256), np.float32)
    for name, (k, power) in gloss.items():
        spec[MATERIAL_IDS[name]] = 255.0 * k * q ** power
    return tex, spec


_TEXTURES, _SPECULAR = _make_textures()
# per-material colour tints (metal greys out, glass goes blue-grey), applied per triangle
_TINTS = {"metal": (0.75, (0.75, 0.76, 0.8)), "glass": (0.8, (0.62, 0.74, 0.8))}


class Renderer:
    """Ray-casts one scene. Built once per scene (geometry upload); ``render`` per frame."""

    def __init__(self, scene: Scene, config: RenderConfig | None = None, soup: TriangleSoup | None = None) -> None:
        self.scene = scene
        self.config = config or RenderConfig()
        self.soup = soup if soup is not None else scene_soup(scene, ceiling=self.config.ceiling)
        self._rs = o3d.t.geometry.RaycastingScene(nthreads=1)
        self._rs.add_triangles(o3d.core.Tensor(self.soup.vertices), o3d.core.Tensor(self.soup.triangles))
        self._ray_cache: dict[CameraIntrinsics, dict[str, np.ndarray]] = {}
        self.last_recast_fraction = 1.0  # rays cast / pixels in the last adaptive render
        # worlds on one scene share this renderer (and its ray caches): one frame at a time
        self._lock = threading.Lock()
        sun = np.asarray(self.config.sun_dir, np.float32)
        self._sun = sun / np.linalg.norm(sun)
        self._static = self._triangle_terms()

    def _triangle_terms(self) -> dict[str, np.ndarray]:
        """Per-triangle constants: sky light (faces are planar) and which world axes span the face."""
        v, tri = self.soup.vertices, self.soup.triangles.astype(np.int64)
        n = np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        cfg = self.config
        light = (cfg.ambient + cfg.sun * np.abs(n @ self._sun)).astype(np.float32)
        a = np.abs(n)
        axis = np.where(a[:, 2] >= np.maximum(a[:, 0], a[:, 1]), 0, np.where(a[:, 0] >= a[:, 1], 1, 2)).astype(np.int8)
        n32 = n.astype(np.float32)
        color = self.soup.color.astype(np.float32).copy()
        for name, (keep, tint) in _TINTS.items():
            sel = self.soup.material == MATERIAL_IDS[name]
            color[sel] = color[sel] * keep + (1 - keep) * np.asarray(tint, np.float32)
        plane_c = np.einsum("ij,ij->i", n, v[tri[:, 0]]).astype(np.float32)  # plane n.x = c
        return {"light": light, "axis": axis, "n": n32, "plane_c": plane_c, "color255": [np.ascontiguousarray(color[:, c] * 255.0, np.float32) for c in range(3)],
                "mat32": self.soup.material.astype(np.int32)}

    def _camera_rays(self, intr: CameraIntrinsics) -> dict[str, np.ndarray]:
        """Per-camera cache: camera-frame ray components (z = 1), 1/|ray|, the adaptive sample grid."""
        cached = self._ray_cache.get(intr)
        if cached is None:
            us, vs = np.meshgrid(np.arange(intr.width, dtype=np.float32) + 0.5, np.arange(intr.height, dtype=np.float32) + 0.5)
            rx = ((us - intr.cx) / intr.fx).ravel().astype(np.float32)
            ry = ((vs - intr.cy) / intr.fy).ravel().astype(np.float32)
            inv = (1.0 / np.sqrt(rx * rx + ry * ry + 1.0)).astype(np.float32)
            h, w = intr.height, intr.width
            rows = np.r_[np.arange(0, h - 1, 2), h - 1]
            cols = np.r_[np.arange(0, w - 1, 2), w - 1]
            coarse = (rows[:, None] * w + cols[None, :]).ravel()
            cached = {"rx": rx, "ry": ry, "inv_norm": inv, "coarse": coarse, "coarse_shape": (len(rows), len(cols))}
            self._ray_cache[intr] = cached
        return cached

    @staticmethod
    def rays_for(cam: dict, idx: np.ndarray | None, rot: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """Contiguous (M, 6) world rays (origin, R @ (rx, ry, 1)) for the pixels ``idx`` (None = all)."""
        rx = cam["rx"] if idx is None else cam["rx"][idx]
        ry = cam["ry"] if idx is None else cam["ry"][idx]
        out = np.empty((rx.size, 6), np.float32)
        out[:, 0:3] = origin.astype(np.float32)
        r = rot.astype(np.float32)
        for i in range(3):
            out[:, 3 + i] = r[i, 0] * rx + r[i, 1] * ry + r[i, 2]
        return out

    def cast(self, rays: np.ndarray) -> dict[str, np.ndarray]:
        """Raw ray cast of an (N, 6) float32 array (origin, direction): t_hit (inf on miss), ids, normals."""
        ans = self._rs.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays, np.float32)), nthreads=1)
        return {
            "t_hit": ans["t_hit"].numpy(),
            "primitive_ids": ans["primitive_ids"].numpy(),
            "normals": ans["primitive_normals"].numpy(),
        }

    def _trace(self, h: int, w: int, rot: np.ndarray, origin: np.ndarray, cam: dict) -> tuple[np.ndarray, np.ndarray]:
        """(t_hit, primitive id; -1 = miss) for every ray of an h x w image.

        Adaptive (``RenderConfig.adaptive``): rays on every second row and column
        first. A 2x2-sample cell whose four corners hit the same triangle lies
        inside that triangle's (convex) projection, so its pixels take their depth
        from the triangle's plane exactly; all other pixels are cast. What can be
        lost: something thinner than 2 px that slips between the samples in front
        of a single triangle.
        """
        if not self.config.adaptive or h < 4 or w < 4 or h % 2 or w % 2:
            ans = self.cast(self.rays_for(cam, None, rot, origin))
            t = ans["t_hit"]
            prim = ans["primitive_ids"].astype(np.int32)
            prim[~np.isfinite(t)] = -1
            self.last_recast_fraction = 1.0
            return t, prim
        # samples at rows 0, 2, ..., h-2 and h-1 (same for columns): cell k covers rows 2k, 2k+1
        coarse = cam["coarse"]
        ans = self.cast(self.rays_for(cam, coarse, rot, origin))
        tc = ans["t_hit"]
        pc = ans["primitive_ids"].astype(np.int32)
        pc[~np.isfinite(tc)] = -1
        grid = pc.reshape(cam["coarse_shape"])
        a = grid[:-1, :-1]
        cell = np.where((a == grid[1:, :-1]) & (a == grid[:-1, 1:]) & (a == grid[1:, 1:]), a, np.int32(-2))
        prim = np.repeat(np.repeat(cell, 2, axis=0), 2, axis=1).ravel()
        prim[coarse] = pc
        # plane depth of every pixel from its cell's triangle, in camera terms:
        # n.d = (R^T n).(rx, ry, 1), so per-triangle coefficients do it without gathers of rays
        st = self._static
        m = st["n"] @ rot.astype(np.float32)  # (T, 3) = R^T n per triangle
        off = st["plane_c"] - st["n"] @ origin.astype(np.float32)
        pk = np.maximum(prim, 0)
        denom = m[:, 0][pk] * cam["rx"] + m[:, 1][pk] * cam["ry"] + m[:, 2][pk]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = off[pk] / denom
        bad = (prim >= 0) & ~((np.abs(denom) > 1e-6) & (t > 0))
        prim[bad] = -2
        t[prim == -1] = np.inf
        t[coarse] = tc
        rest = np.nonzero(prim == -2)[0]
        if len(rest):
            ans = self.cast(self.rays_for(cam, rest, rot, origin))
            tr = ans["t_hit"]
            pr = ans["primitive_ids"].astype(np.int32)
            pr[~np.isfinite(tr)] = -1
            t[rest] = tr
            prim[rest] = pr
        self.last_recast_fraction = (len(coarse) + len(rest)) / float(h * w)
        return t.astype(np.float32, copy=False), prim

    def render(self, pose: Pose2D, camera: CameraSpec) -> RenderResult:
        """RGB, depth and instance ids seen from ``camera`` on a robot at ``pose``. Thread-safe."""
        with self._lock:
            return self._render(pose, camera)

    def _render(self, pose: Pose2D, camera: CameraSpec) -> RenderResult:
        intr = camera.intrinsics
        h, w = intr.height, intr.width
        rot, origin = camera_rotation(pose, camera)
        cam = self._camera_rays(intr)
        t, prim = self._trace(h, w, rot, origin, cam)
        hit = prim >= 0
        if self.config.max_depth > 0:
            hit &= t <= self.config.max_depth
        all_hit = bool(hit.all())
        idx = None if all_hit else np.nonzero(hit)[0]
        ph = (prim if all_hit else prim[idx]).astype(np.int32)
        th = t if all_hit else t[idx]
        depth = np.where(hit, t, np.float32(0.0)).astype(np.float32, copy=False)
        inst = self.soup.instance[ph]
        # head-light cosine |n.d|/|d| from per-triangle camera-frame normals (no per-pixel normal gathers)
        m = self._static["n"] @ rot.astype(np.float32)
        rxh, ryh = (cam["rx"], cam["ry"]) if all_hit else (cam["rx"][idx], cam["ry"][idx])
        inv = cam["inv_norm"] if all_hit else cam["inv_norm"][idx]
        head = np.abs(m[:, 0][ph] * rxh + m[:, 1][ph] * ryh + m[:, 2][ph]) * inv
        np.minimum(head, np.float32(1.0), out=head)
        r32 = rot.astype(np.float32)
        # hit points p = o + t * R (rx, ry, 1), from contiguous 1-D arrays
        d = [r32[i, 0] * rxh + r32[i, 1] * ryh + r32[i, 2] for i in range(3)]
        rgb8 = self._shade(ph, head, d, th, origin.astype(np.float32))
        if not all_hit:
            full = np.zeros((h * w, 3), np.uint8)
            full[idx] = rgb8
            rgb8 = full
            full_inst = np.zeros(h * w, np.int32)
            full_inst[idx] = inst
            inst = full_inst
        return RenderResult(rgb8.reshape(h, w, 3), depth.reshape(h, w), inst.reshape(h, w).astype(np.int32, copy=False))

    # ---------------------------------------------------------------- shading
    def _shade(self, prim: np.ndarray, head: np.ndarray, d: list[np.ndarray], t: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """RGB uint8 (N, 3) of hit pixels: (sky + head light) x material pattern x colour + gloss."""
        st = self._static
        f32 = np.float32
        light = st["light"][prim] + f32(self.config.headlight) * head
        axis = st["axis"][prim]
        px = origin[0] + d[0] * t
        py = origin[1] + d[1] * t
        u = np.where(axis == 1, py, px)
        v = np.where(axis == 0, py, origin[2] + d[2] * t)
        scale = f32(TEXTURE_SIZE / TEXTURE_TILE)
        iu = (u * scale).astype(np.int32) % TEXTURE_SIZE
        iv = (v * scale).astype(np.int32) % TEXTURE_SIZE
        mat = st["mat32"][prim]
        pattern = _TEXTURES.ravel()[(mat * TEXTURE_SIZE + iv) * TEXTURE_SIZE + iu]
        spec = _SPECULAR.ravel()[mat * 256 + (head * f32(255.0)).astype(np.int32)]
        shade = light * pattern
        out = np.empty((len(prim), 3), np.uint8)
        for c in range(3):  # per channel: 1-D gathers are far cheaper than (N, 3) ones
            ch = st["color255"][c][prim] * shade
            ch += spec
            np.clip(ch, 0, 255, out=ch)
            out[:, c] = ch
        return out
