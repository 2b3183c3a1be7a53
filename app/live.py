"""The live 3-D scene (viser), drawn from mission events only.

Two viser servers: ``live`` follows the running mission; ``replay`` shows a
recorded mission at any sequence number for the review page, so reviewing
never disturbs what the operator is watching. Both fold events into a
:class:`missions.replay.Snapshot` and draw it with the same code.

Handles are kept and updated in place (the BEV map plane, the frontier
cloud, the robot, the trajectory, the frustum): a new map changes the
texture of the existing plane instead of adding a node per update.
World frame as everywhere: metres, z up, yaw counter-clockwise from +x.
"""

from __future__ import annotations

import contextlib
import io
import math
import sys
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
from PIL import Image

from missions.replay import Snapshot, mission_scene
from missions.store import MissionRecord
from navcore.embodiment import Embodiment, EmbodimentError, parse_body
from navcore.events import Event

BlobLoader = Callable[[str], bytes | None]


@dataclass
class LiveConfig:
    node_radius: float = 0.12  # m; visible from across a house, small next to furniture
    waypoint_keep: int = 30  # most recent VLM waypoints drawn; older ones go (clutter)
    map_z: float = 0.005  # map plane just above the floor so the furniture's feet show
    wall_opacity: float = 0.35  # see the robot through the walls from above
    frame_max_side: int = 320  # px of the camera image sent to the browser for the frustum


STATE_COLORS = {
    "candidate": (235, 200, 40),
    "scene_verified": (245, 140, 30),
    "verified": (40, 180, 70),
    "rejected": (210, 50, 50),
    "blacklisted": (90, 90, 90),
}
COVERAGE_COLOR = (40, 200, 170)  # coverage frontiers (navcore.cerebrum.frontiers, coverage=True)
TARGET_COLORS = {"goal": (40, 180, 70), "waypoint": (160, 60, 220), "frontier": (40, 120, 230), "none": (120, 120, 120)}
MAP_LUT = np.array([[128, 128, 128], [255, 255, 255], [20, 20, 20]], np.uint8)  # unknown, free, occupied


def yaw_wxyz(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


# Camera frame (OpenCV: x right, y down, z forward) -> robot frame (x forward, z up).
_CAM_WXYZ = (0.5, -0.5, 0.5, -0.5)


def _decode(data: bytes) -> np.ndarray:
    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im.convert("RGB") if im.mode not in ("L", "P") else im)


def map_rgb(raster: np.ndarray) -> np.ndarray:
    """A BEV raster (class values 0/1/2, or already grey levels) -> RGB.

    The PNG's row 0 is the map's top (largest y), as the navigator writes it
    and as viser draws an image (top towards +y), so no flip is needed."""
    if raster.ndim == 2:
        rgb = MAP_LUT[np.clip(raster, 0, 2)] if raster.max(initial=0) <= 2 else np.repeat(raster[..., None], 3, axis=2)
    else:
        rgb = raster[..., :3]
    return np.ascontiguousarray(rgb)


def utility_colors(utils: np.ndarray) -> np.ndarray:
    u = (utils - utils.min()) / (np.ptp(utils) + 1e-9) if len(utils) else utils
    lo, hi = np.array([40, 90, 220]), np.array([250, 160, 30])
    return (lo[None] * (1 - u[:, None]) + hi[None] * u[:, None]).astype(np.uint8)


class LiveScene:
    def __init__(self, host: str, port: int, label: str, config: LiveConfig | None = None) -> None:
        self.cfg = config or LiveConfig()
        with contextlib.redirect_stdout(io.StringIO()):  # viser prints a banner even when not verbose
            self.server = viser.ViserServer(host=host, port=port, label=label, verbose=False)
        self.port = self.server.get_port()  # viser moves to the next free port silently
        self.label = label
        self._lock = threading.RLock()
        self.snapshot = Snapshot()
        self.mission_id: str | None = None
        self.body: Embodiment = parse_body("habitat")
        sc = self.server.scene
        sc.set_up_direction("+z")
        self.server.initial_camera.position = (4.0, -6.0, 9.0)
        self.server.initial_camera.look_at = (4.0, 2.5, 0.0)
        self._house = sc.add_frame("/house", show_axes=False)
        self._house_nodes: list[Any] = []
        self._map: Any = None
        self._map_shape: tuple[int, int, float] | None = None
        self._frontiers = sc.add_point_cloud("/frontiers", np.zeros((1, 3), np.float32), (0, 0, 0), point_size=0.18,
                                             point_shape="circle", visible=False)
        self._chosen = sc.add_icosphere("/frontiers_chosen", radius=0.16, color=(230, 30, 30), visible=False)
        self._robot = sc.add_frame("/robot", show_axes=False, visible=False)
        self._footprint = sc.add_box("/robot/footprint", color=(250, 120, 20), dimensions=(0.36, 0.36, 0.25))
        self._heading = sc.add_box("/robot/heading", color=(30, 30, 30), dimensions=(0.3, 0.04, 0.04),
                                   position=(0.3, 0.0, 0.27))
        self._frustum = sc.add_camera_frustum("/robot/camera", fov=math.radians(62), aspect=4 / 3, scale=0.35,
                                              color=(250, 120, 20), position=(0.0, 0.0, 0.88), wxyz=_CAM_WXYZ)
        self._trajectory = sc.add_line_segments("/trajectory", np.zeros((1, 2, 3), np.float32), (250, 120, 20),
                                                thickness=3, thickness_units="screen", visible=False)
        self._target = sc.add_cylinder("/target", radius=0.2, height=0.05, color=(40, 120, 230), visible=False)
        self._target_label = sc.add_label("/target_label", "target", visible=False, anchor="bottom-center")
        self._edges = sc.add_line_segments("/graph_edges", np.zeros((1, 2, 3), np.float32), (90, 90, 90),
                                           thickness=2, thickness_units="screen", visible=False)
        self._nodes: dict[str, tuple[Any, Any]] = {}
        self._edge_labels: list[Any] = []
        self._waypoints: list[tuple[Any, Any]] = []
        gui = self.server.gui
        # small panel, no share button: the scene is embedded in the console and must stay local
        gui.configure_theme(control_layout="floating", control_width="small", show_logo=False, show_share_button=False)
        self._status = gui.add_markdown(f"**{label}**: no mission yet")
        show_house = gui.add_checkbox("Show house", True)
        show_map = gui.add_checkbox("Show BEV map", True)
        show_graph = gui.add_checkbox("Show scene graph", True)

        @show_house.on_update
        def _(_e: Any) -> None:
            self._house.visible = show_house.value

        @show_map.on_update
        def _(_e: Any) -> None:
            if self._map is not None:
                self._map.visible = show_map.value

        @show_graph.on_update
        def _(_e: Any) -> None:
            self._graph_visible = show_graph.value
            self._edges.visible = show_graph.value and len(self._nodes) > 0
            for sphere, label in self._nodes.values():
                sphere.visible = label.visible = show_graph.value
            for lab in self._edge_labels:
                lab.visible = show_graph.value

        self._graph_visible = True

    # ----------------------------------------------------------- observer API
    def mission_started(self, record: MissionRecord, scene: Any | None) -> None:
        with self._lock:
            self.begin(record, scene)

    def on_event(self, mission_id: str, event: Event, blobs: Mapping[str, bytes]) -> None:
        with self._lock:
            if mission_id != self.mission_id:
                return
            self.snapshot.fold(event)
            self._draw_event(event, lambda sha: blobs.get(sha))

    def mission_ended(self, record: MissionRecord) -> None:
        with self._lock:
            if record.id == self.mission_id:
                self._set_status(record, record.status)

    # ----------------------------------------------------------- drawing
    def begin(self, record: MissionRecord, scene: Any | None) -> None:
        self.mission_id = record.id
        self.snapshot = Snapshot()
        try:
            self.body = parse_body(record.robot)
        except EmbodimentError:
            self.body = parse_body("habitat")
        b = self.body
        self._footprint.dimensions = (b.length, b.width, 0.25)
        self._footprint.position = ((b.l_front - b.l_rear) / 2, 0.0, 0.125)
        self._heading.position = (b.l_front + 0.1, 0.0, 0.27)
        self._frustum.position = (0.0, 0.0, b.camera_height)
        self._frustum.fov = 2 * math.atan(math.tan(math.radians(b.camera_hfov_deg) / 2) * b.image_height / b.image_width)
        self._frustum.aspect = b.image_width / b.image_height
        self._clear_dynamic()
        self.draw_house(scene)
        self._set_status(record, "running")

    def _set_status(self, record: MissionRecord, status: str) -> None:
        goal = record.goal.get("category") or record.goal.get("text") or "reference image"
        self._status.content = f"**{self.label}** · mission `{record.id}` · goal: {goal} · **{status}**"

    def _clear_dynamic(self) -> None:
        for h in (self._frontiers, self._chosen, self._robot, self._trajectory, self._target, self._target_label,
                  self._edges):
            h.visible = False
        if self._map is not None:
            self._map.visible = False
        for sphere, label in self._nodes.values():
            sphere.remove()
            label.remove()
        self._nodes.clear()
        for lab in self._edge_labels:
            lab.remove()
        self._edge_labels.clear()
        for m, lab in self._waypoints:
            m.remove()
            lab.remove()
        self._waypoints.clear()

    def draw_house(self, scene: Any | None) -> None:
        """Walls and furniture boxes of a simulated scene, under one toggleable node."""
        for h in self._house_nodes:
            h.remove()
        self._house_nodes.clear()
        if scene is None:
            return
        sc = self.server.scene
        for i, w in enumerate(scene.walls):
            (ax, ay), (bx, by) = w.a, w.b
            length = math.hypot(bx - ax, by - ay)
            if length < 1e-6:
                continue
            self._house_nodes.append(sc.add_box(
                f"/house/wall_{i}", color=tuple(w.color), dimensions=(length, w.thickness, w.height),
                position=((ax + bx) / 2, (ay + by) / 2, w.height / 2), wxyz=yaw_wxyz(math.atan2(by - ay, bx - ax)),
                opacity=self.cfg.wall_opacity, cast_shadow=False, receive_shadow=False))
        for obj in scene.objects:
            for j, p in enumerate(obj.parts):
                self._house_nodes.append(sc.add_box(
                    f"/house/obj_{obj.instance_id}_{j}", color=tuple(p.color), dimensions=tuple(p.size),
                    position=tuple(p.center), wxyz=yaw_wxyz(p.yaw), cast_shadow=False, receive_shadow=False))
        xmin, ymin, xmax, ymax = scene.bounds
        cx, cy, span = (xmin + xmax) / 2, (ymin + ymax) / 2, max(xmax - xmin, ymax - ymin)
        for client in self.server.get_clients().values():
            client.camera.position = (cx, cy - 0.55 * span, 0.85 * span)
            client.camera.look_at = (cx, cy, 0.0)
        self.server.initial_camera.position = (cx, cy - 0.55 * span, 0.85 * span)
        self.server.initial_camera.look_at = (cx, cy, 0.0)

    def _draw_event(self, ev: Event, blob: BlobLoader) -> None:
        d, s = ev.data, self.snapshot
        if ev.type == "step":
            self._draw_robot(s, blob(d["frame_ref"]) if d.get("frame_ref") else None)
        elif ev.type == "map.update":
            self._draw_map(d, blob(d["map_ref"]))
        elif ev.type == "frontiers":
            self._draw_frontiers(d)
        elif ev.type == "waypoint":
            self._draw_waypoint(d)
        elif ev.type == "scene_graph":
            self._draw_graph(d)
        elif ev.type == "target":
            self._draw_target(d)
        elif ev.type == "detections" and d.get("frame_ref"):
            data = blob(d["frame_ref"])
            if data is not None:
                self._set_frame(data)

    def draw_snapshot(self, snap: Snapshot, blob: BlobLoader) -> None:
        self.snapshot = snap
        if snap.map:
            self._draw_map(snap.map, blob(snap.map["map_ref"]))
        if snap.frontiers:
            self._draw_frontiers(snap.frontiers)
        for w in snap.waypoints[-self.cfg.waypoint_keep:]:
            self._draw_waypoint(w)
        if snap.scene_graph:
            self._draw_graph(snap.scene_graph)
        if snap.target:
            self._draw_target(snap.target)
        self._draw_robot(snap, blob(snap.frame_ref) if snap.frame_ref else None)

    def _draw_map(self, d: Mapping[str, Any], png: bytes | None) -> None:
        if png is None:
            return
        try:
            rgb = map_rgb(_decode(png))
        except Exception as exc:  # a bad raster must not stop the other layers
            print(f"live scene: map image unreadable: {exc!r}", file=sys.stderr)
            return
        res = float(d["resolution"])
        h, w = rgb.shape[:2]
        size = (w * res, h * res)
        pos = (float(d["origin_x"]) + size[0] / 2, float(d["origin_y"]) + size[1] / 2, self.cfg.map_z)
        if self._map is None:
            self._map = self.server.scene.add_image("/bev_map", rgb, size[0], size[1], format="png", position=pos,
                                                    cast_shadow=False, receive_shadow=False)
        else:  # update the one plane in place
            self._map.image = rgb
            self._map.render_width, self._map.render_height = size
            self._map.position = pos
            self._map.visible = True

    def _draw_frontiers(self, d: Mapping[str, Any]) -> None:
        fr = d.get("frontiers") or []
        if not fr:
            self._frontiers.visible = self._chosen.visible = False
            return
        pts = np.array([[f["x"], f["y"], 0.08] for f in fr], np.float32)
        self._frontiers.points = pts
        colors = utility_colors(np.array([f["utility"] for f in fr], np.float32))
        cov = np.array([bool(f.get("coverage")) for f in fr])
        colors[cov] = COVERAGE_COLOR  # mapped floor the detector never looked at, not unknown space
        self._frontiers.colors = colors
        self._frontiers.visible = True
        chosen = d.get("chosen")
        if chosen is not None and 0 <= chosen < len(fr):
            self._chosen.position = (fr[chosen]["x"], fr[chosen]["y"], 0.2)
            self._chosen.visible = True
        else:
            self._chosen.visible = False

    def _draw_waypoint(self, d: Mapping[str, Any]) -> None:
        if d.get("x") is None or d.get("y") is None:
            return
        sc = self.server.scene
        i = len(self.snapshot.waypoints)
        color = (160, 60, 220) if d.get("accepted") else (150, 150, 150)
        marker = sc.add_icosphere(f"/waypoints/w{i}_{len(self._waypoints)}", radius=0.1, color=color,
                                  position=(d["x"], d["y"], 0.35))
        text = f"VLM waypoint {'accepted' if d.get('accepted') else 'rejected'}"
        label = sc.add_label(f"/waypoints/w{i}_{len(self._waypoints)}_label", text, position=(d["x"], d["y"], 0.5),
                             anchor="bottom-center")
        for _m, old in self._waypoints:
            old.visible = False  # only the newest waypoint keeps its label: old ones clutter the view
        self._waypoints.append((marker, label))
        while len(self._waypoints) > self.cfg.waypoint_keep:
            m, lab = self._waypoints.pop(0)
            m.remove()
            lab.remove()

    def _draw_graph(self, d: Mapping[str, Any]) -> None:
        sc = self.server.scene
        nodes = {n["id"]: n for n in d.get("nodes", [])}
        for nid in list(self._nodes):
            if nid not in nodes:
                sphere, label = self._nodes.pop(nid)
                sphere.remove()
                label.remove()
        for nid, n in nodes.items():
            pos = (n["x"], n["y"], max(float(n.get("z") or 0.0), 0.3) + 0.3)
            color = STATE_COLORS.get(n.get("state", "candidate"), (200, 200, 200))
            text = f"{n['label']} · {n.get('state', 'candidate')}"
            if nid in self._nodes:
                sphere, label = self._nodes[nid]
                sphere.position, sphere.color = pos, color
                label.position, label.text = (pos[0], pos[1], pos[2] + 0.15), text
            else:
                safe = "".join(ch if ch.isalnum() else "_" for ch in nid)
                sphere = sc.add_icosphere(f"/graph/{safe}", radius=self.cfg.node_radius, color=color, position=pos,
                                          visible=self._graph_visible)
                label = sc.add_label(f"/graph/{safe}_label", text, position=(pos[0], pos[1], pos[2] + 0.15),
                                     anchor="bottom-center", visible=self._graph_visible, font_screen_scale=0.75)
                self._nodes[nid] = (sphere, label)
        for lab in self._edge_labels:
            lab.remove()
        self._edge_labels.clear()
        segs = []
        for k, e in enumerate(d.get("edges", [])):
            a, b = self._nodes.get(e["subject"]), self._nodes.get(e["object"])
            if a is None or b is None:
                continue
            pa, pb = np.array(a[0].position), np.array(b[0].position)
            segs.append([pa, pb])
            mid = (pa + pb) / 2
            self._edge_labels.append(sc.add_label(f"/graph_edges_labels/e{k}", e["relation"], position=tuple(mid),
                                                  anchor="center-center", visible=self._graph_visible))
        if segs:
            self._edges.points = np.array(segs, np.float32)
            self._edges.colors = np.full((len(segs), 2, 3), 90, np.uint8)
        self._edges.visible = bool(segs) and self._graph_visible

    def _draw_target(self, d: Mapping[str, Any]) -> None:
        if d.get("x") is None or d.get("y") is None or d.get("source") == "none":
            self._target.visible = self._target_label.visible = False
            return
        color = TARGET_COLORS.get(d.get("source", "none"), (120, 120, 120))
        self._target.position = (d["x"], d["y"], 0.03)
        self._target.color = color
        self._target_label.position = (d["x"], d["y"], 0.25)
        self._target_label.text = f"target ({d.get('source')})"
        self._target.visible = self._target_label.visible = True

    def _draw_robot(self, s: Snapshot, frame: bytes | None) -> None:
        if s.pose is None:
            return
        x, y, yaw = s.pose
        self._robot.position = (x, y, 0.0)
        self._robot.wxyz = yaw_wxyz(yaw)
        self._robot.visible = True
        if len(s.trajectory) >= 2:
            pts = np.array([(px, py, 0.04) for px, py in s.trajectory], np.float32)
            self._trajectory.points = np.stack([pts[:-1], pts[1:]], axis=1)
            self._trajectory.colors = np.full((len(pts) - 1, 2, 3), (250, 120, 20), np.uint8)
            self._trajectory.visible = True
        if frame is not None:
            self._set_frame(frame)

    def _set_frame(self, data: bytes) -> None:
        try:
            img = Image.open(io.BytesIO(data)).convert("RGB")
        except Exception:
            return
        img.thumbnail((self.cfg.frame_max_side, self.cfg.frame_max_side))
        self._frustum.image = np.asarray(img)

    def stop(self) -> None:
        self.server.stop()


class LiveScenes:
    """The live scene (an observer of the runner) and the replay scene for review."""

    def __init__(self, host: str, live_port: int, replay_port: int, data_dir: Any) -> None:
        self.live = LiveScene(host, live_port, "FSUNav live")
        self.replay = LiveScene(host, replay_port or self.live.port + 1, "FSUNav replay")
        self.data_dir = data_dir

    @property
    def live_port(self) -> int:
        return self.live.port

    @property
    def replay_port(self) -> int:
        return self.replay.port

    def show_replay(self, record: MissionRecord, snap: Snapshot, blob: BlobLoader) -> None:
        with self.replay._lock:
            if self.replay.mission_id != record.id:
                self.replay.begin(record, mission_scene(record, self.data_dir))
            else:
                self.replay._clear_dynamic()
            self.replay.draw_snapshot(snap, blob)
            self.replay._set_status(record, f"replay at event {snap.seq} of {record.last_seq} (t = {snap.t:.1f} s)")

    def stop(self) -> None:
        self.live.stop()
        self.replay.stop()
