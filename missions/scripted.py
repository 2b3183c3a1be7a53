"""A scripted mission: a plausible sequence of every event type, with real blobs.

It stands in for the navigator where a test needs exact timing (or the
navigator is not installed): the robot drives a fixed path through a small
two-room house, sees a distractor chair (stage 1 yes, stage 2 no, short
cooldown), one VLM call fails (so the console's "VLM failed" state is
exercised), then finds the goal chair (stage 1 and 2 yes) and stops at it.
Frames are real JPEGs and the BEV map a real PNG, so the store, the frames
route and the live scene see what they will see from real missions.
"""

from __future__ import annotations

import io
import math
import time
from dataclasses import dataclass

import numpy as np
from PIL import Image

from missions.control import Control, is_canceled, is_stopped, wait_while_paused
from navcore.events import (
    CooldownData,
    DetectionItem,
    DetectionsData,
    EventBus,
    FrontierItem,
    FrontiersData,
    GraphEdge,
    GraphNode,
    MapUpdateData,
    MissionResultData,
    SceneGraphData,
    StepData,
    TargetData,
    VerificationData,
    VLMCallData,
    WaypointData,
    sha256_hex,
)
from navcore.sim.scene import Part, Room, Scene, SceneObject, Wall


@dataclass
class ScriptedConfig:
    steps: int = 40  # long enough to show every event type, short enough for tests
    step_s: float = 0.05  # wall seconds per step in real-time mode
    frame_every: int = 4  # a stored camera frame every N steps (plus at VLM calls)
    frame_size: tuple[int, int] = (160, 120)  # small: tests write many of them
    map_cells: int = 80  # BEV raster side, 0.1 m cells over the 8 m house


def scripted_house() -> Scene:
    """Two rooms, 8 x 5 m, a doorway, two chairs (red distractor, blue goal), a sofa, a bed."""
    def box(cx, cy, sx, sy, sz, color, z0=0.0):
        return Part((cx, cy, z0 + sz / 2), (sx, sy, sz), 0.0, color)

    walls = [
        Wall((0, 0), (8, 0)), Wall((8, 0), (8, 5)), Wall((8, 5), (0, 5)), Wall((0, 5), (0, 0)),
        Wall((4, 0), (4, 2.0)), Wall((4, 3.0), (4, 5)),
    ]
    objects = [
        SceneObject(1, "chair", "red", "wood", "medium", "r0", (2.5, 4.0, 0.45), (0.5, 0.5, 0.9),
                    parts=[box(2.5, 4.0, 0.5, 0.5, 0.45, (200, 40, 40)), box(2.5, 4.22, 0.5, 0.06, 0.9, (180, 30, 30))]),
        SceneObject(2, "chair", "blue", "fabric", "medium", "r1", (6.5, 3.8, 0.45), (0.5, 0.5, 0.9),
                    parts=[box(6.5, 3.8, 0.5, 0.5, 0.45, (40, 60, 200)), box(6.5, 4.02, 0.5, 0.06, 0.9, (30, 40, 180))]),
        SceneObject(3, "sofa", "green", "fabric", "large", "r0", (1.2, 1.0, 0.4), (1.8, 0.8, 0.8),
                    parts=[box(1.2, 1.0, 1.8, 0.8, 0.45, (60, 140, 70)), box(1.2, 0.65, 1.8, 0.15, 0.8, (50, 120, 60))]),
        SceneObject(4, "bed", "white", "fabric", "large", "r1", (6.8, 1.2, 0.3), (1.6, 2.0, 0.6),
                    parts=[box(6.8, 1.2, 1.6, 2.0, 0.5, (235, 235, 235))]),
    ]
    rooms = [Room("r0", "living_room", [(0, 0), (4, 0), (4, 5), (0, 5)]),
             Room("r1", "bedroom", [(4, 0), (8, 0), (8, 5), (4, 5)])]
    return Scene("scripted-house", rooms=rooms, walls=walls, objects=objects, bounds=(0, 0, 8, 5), source="json")


# The drive: waypoints of the robot's path (m); it ends 0.7 m in front of the goal chair.
_PATH = [(1.0, 2.5), (3.0, 2.5), (4.0, 2.5), (5.0, 2.5), (6.0, 3.0), (6.2, 3.1)]


def _point_on_path(s: float) -> tuple[float, float, float]:
    """Pose at fraction s in [0, 1] of the path: x, y, yaw."""
    seg = [math.dist(a, b) for a, b in zip(_PATH, _PATH[1:], strict=False)]
    total = sum(seg)
    d = s * total
    for (a, b), L in zip(zip(_PATH, _PATH[1:], strict=False), seg, strict=False):
        if d <= L or b == _PATH[-1]:
            f = min(1.0, d / L) if L else 0.0
            return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), math.atan2(b[1] - a[1], b[0] - a[0])
        d -= L
    return _PATH[-1][0], _PATH[-1][1], 0.0


def _jpeg(img: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="JPEG", quality=80)
    return buf.getvalue()


def _png(img: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


def _frame(w: int, h: int, step: int, boxes: list[tuple[tuple[int, int, int], tuple[float, float, float, float]]]) -> np.ndarray:
    """A camera-like picture: wall/floor gradient, a moving stripe, coloured objects."""
    img = np.zeros((h, w, 3), np.uint8)
    rows = np.linspace(0, 1, h)[:, None]
    img[..., 0] = (200 - 60 * rows).astype(np.uint8)
    img[..., 1] = (190 - 50 * rows).astype(np.uint8)
    img[..., 2] = (170 - 40 * rows).astype(np.uint8)
    img[h // 2:, :, :] = (150, 120, 90)  # floor
    x = (step * 7) % w
    img[: h // 2, x: x + 6] = (120, 120, 130)  # a door frame sliding by: frames differ per step
    for color, (x1, y1, x2, y2) in boxes:
        img[int(y1): int(y2), int(x1): int(x2)] = color
    return img


class ScriptedMission:
    """Same ``run`` signature as ``navcore.simrun.SimMission``."""

    def __init__(self, goal_label: str = "chair", config: ScriptedConfig | None = None, max_steps: int | None = None) -> None:
        self.config = config or ScriptedConfig()
        self.goal_label = goal_label or "chair"
        self.steps = min(self.config.steps, max_steps) if max_steps else self.config.steps
        self.scene = scripted_house()

    # -------------------------------------------------------------- helpers
    def _map(self, explored: float) -> tuple[bytes, float]:
        """BEV raster: grey unknown, white free, black occupied; the explored part grows."""
        n = self.config.map_cells
        grid = np.full((n, n), 128, np.uint8)
        upto = max(1, int(n * explored))
        grid[5:55, :upto] = 255  # house is 8 x 5 m at 0.1 m cells
        grid[5, :upto] = 0
        grid[54, :upto] = 0
        grid[5:25, 40:41][:, : max(0, upto - 40)] = 0
        grid[35:55, 40:41][:, : max(0, upto - 40)] = 0
        # grid row r is y = origin_y + r * res; the PNG's row 0 is the top (largest y), as the navigator writes it
        return _png(np.ascontiguousarray(grid[::-1])), upto * 50 * 0.01

    def _vlm_call(self, bus: EventBus, prompt_id: str, latency: float, raw: str, error: str | None = None) -> None:
        bus.publish(VLMCallData(backend="scripted", model="scripted-vlm", prompt_id=prompt_id, prompt_version="1",
                                latency_s=latency, simulated_latency=True, raw_text=raw, error=error))

    # -------------------------------------------------------------- run
    def run(self, bus: EventBus, control: Control | None = None, realtime: bool = False) -> MissionResultData:
        cfg = self.config
        control = control or Control()
        w, h = cfg.frame_size
        n = self.steps
        path_length, prev = 0.0, None
        vlm_calls, vlm_latency = 0, 0.0
        t0 = time.monotonic()
        distractor_step, fail_step, goal_step = max(2, n // 3), max(3, n // 2), max(4, (3 * n) // 4)
        nodes: list[GraphNode] = []
        result: MissionResultData | None = None

        self._vlm_call(bus, "parse_goal", 0.4, f'{{"core": "{self.goal_label}", "attributes": {{"color": "blue"}}}}')
        vlm_calls += 1
        vlm_latency += 0.4
        bus.publish(TargetData(source="frontier", x=4.0, y=2.5, reason="nearest frontier with the highest utility"))

        for step in range(n):
            wait_while_paused(control)
            if is_canceled(control) and not is_stopped(control):
                result = MissionResultData(success=False, steps=step, path_length=path_length, vlm_calls=vlm_calls,
                                           vlm_latency_s=vlm_latency, elapsed_s=time.monotonic() - t0, failure_cause="canceled")
                break
            if is_stopped(control):
                bus.publish(StepData(step=step, x=prev[0] if prev else _PATH[0][0], y=prev[1] if prev else _PATH[0][1],
                                     yaw=0.0, command="stop", path_length=path_length))
                result = MissionResultData(success=False, steps=step, path_length=path_length, vlm_calls=vlm_calls,
                                           vlm_latency_s=vlm_latency, elapsed_s=time.monotonic() - t0,
                                           failure_cause="stopped_by_operator")
                break
            x, y, yaw = _point_on_path(step / max(1, n - 1))
            if prev is not None:
                path_length += math.dist(prev, (x, y))
            prev = (x, y)
            boxes = []
            if distractor_step <= step < fail_step:
                boxes.append(((200, 40, 40), (20.0, 50.0, 60.0, 100.0)))
            if step >= goal_step:
                boxes.append(((40, 60, 200), (80.0, 45.0, 130.0, 105.0)))
            store_frame = step % cfg.frame_every == 0 or step in (distractor_step, fail_step, goal_step)
            blobs: dict[str, bytes] = {}
            frame_ref = None
            if store_frame:
                jpg = _jpeg(_frame(w, h, step, boxes))
                frame_ref = sha256_hex(jpg)
                blobs[frame_ref] = jpg
            last = step == n - 1
            bus.publish(StepData(step=step, x=x, y=y, yaw=yaw, command="stop" if last else "move_forward",
                                 path_length=path_length, frame_ref=frame_ref), blobs)

            if step % 5 == 0:
                png, explored = self._map(min(1.0, 0.35 + step / n))
                ref = sha256_hex(png)
                bus.publish(MapUpdateData(map_ref=ref, origin_x=0.0, origin_y=-0.5, resolution=0.1,
                                          width=cfg.map_cells, height=cfg.map_cells, explored_m2=explored), {ref: png})
                fx = min(7.5, x + 2.0)
                bus.publish(FrontiersData(frontiers=[
                    FrontierItem(x=fx, y=2.5, utility=0.9, size=30, distance=2.0),
                    FrontierItem(x=fx - 1.0, y=4.5, utility=0.4, size=12, distance=2.8),
                    FrontierItem(x=fx - 1.5, y=0.5, utility=0.2, size=8, distance=3.1),
                ], chosen=0))
            if step == 2:
                self._vlm_call(bus, "propose_waypoint", 1.1, '{"point": [612, 540]}')
                vlm_calls += 1
                vlm_latency += 1.1
                bus.publish(WaypointData(x=5.0, y=2.6, u=98.0, v=64.8, accepted=True, reason="doorway toward unexplored space",
                                         frame_ref=frame_ref))
                bus.publish(TargetData(source="waypoint", x=5.0, y=2.6, reason="fresh VLM waypoint wins over frontiers"))
            if step == distractor_step:
                crop = _jpeg(np.full((50, 40, 3), (200, 40, 40), np.uint8))
                crop_ref = sha256_hex(crop)
                bus.publish(DetectionsData(frame_ref=frame_ref, width=w, height=h, detections=[
                    DetectionItem(box=(20.0, 50.0, 60.0, 100.0), label="chair", score=0.81, node_id="n1")]))
                nodes.append(GraphNode(id="n1", label="chair", x=2.5, y=4.0, z=0.45, state="candidate", room="r0"))
                nodes.append(GraphNode(id="n2", label="sofa", x=1.2, y=1.0, z=0.4, state="candidate", room="r0"))
                bus.publish(SceneGraphData(nodes=nodes, edges=[GraphEdge(subject="n1", relation="next to", object="n2")]))
                for stage, verdict, raw, lat in ((1, "yes", '{"answer": "yes"}', 0.9),
                                                 (2, "no", '{"answer": "no", "reason": "the chair is red, not blue"}', 1.3)):
                    self._vlm_call(bus, f"verify_{'scene' if stage == 1 else 'instance'}", lat, raw)
                    vlm_calls += 1
                    vlm_latency += lat
                    bus.publish(VerificationData(stage=stage, node_id="n1", label="chair", verdict=verdict,
                                                 reason="" if verdict == "yes" else "the chair is red, not blue",
                                                 answer_text=raw, latency_s=lat, frame_ref=frame_ref,
                                                 crop_ref=crop_ref if stage == 2 else None),
                                {crop_ref: crop} if stage == 2 else None)
                nodes[0] = nodes[0].model_copy(update={"state": "rejected"})
                bus.publish(SceneGraphData(nodes=nodes, edges=[GraphEdge(subject="n1", relation="next to", object="n2")]))
                bus.publish(CooldownData(kind="short", steps=3, until_step=step + 3, reason="instance mismatch"))
            if step == fail_step:
                self._vlm_call(bus, "verify_scene", 5.0, "", error="timeout after 5.0 s (scripted fault)")
                vlm_calls += 1
                bus.publish(VerificationData(stage=1, label=self.goal_label, verdict="unknown",
                                             reason="VLM call failed: timeout", latency_s=5.0, frame_ref=frame_ref))
            if step == goal_step:
                crop = _jpeg(np.full((60, 50, 3), (40, 60, 200), np.uint8))
                crop_ref = sha256_hex(crop)
                bus.publish(DetectionsData(frame_ref=frame_ref, width=w, height=h, detections=[
                    DetectionItem(box=(80.0, 45.0, 130.0, 105.0), label="chair", score=0.88, node_id="n3")]))
                nodes.append(GraphNode(id="n3", label="chair", x=6.5, y=3.8, z=0.45, state="candidate", room="r1"))
                nodes.append(GraphNode(id="n4", label="bed", x=6.8, y=1.2, z=0.3, state="candidate", room="r1"))
                edges = [GraphEdge(subject="n1", relation="next to", object="n2"),
                         GraphEdge(subject="n3", relation="next to", object="n4")]
                for stage, lat in ((1, 0.8), (2, 1.2)):
                    raw = '{"answer": "yes", "reason": "a blue fabric chair"}'
                    self._vlm_call(bus, f"verify_{'scene' if stage == 1 else 'instance'}", lat, raw)
                    vlm_calls += 1
                    vlm_latency += lat
                    bus.publish(VerificationData(stage=stage, node_id="n3", label="chair", verdict="yes",
                                                 reason="a blue fabric chair", answer_text=raw, latency_s=lat,
                                                 frame_ref=frame_ref, crop_ref=crop_ref if stage == 2 else None),
                                {crop_ref: crop} if stage == 2 else None)
                nodes[2] = nodes[2].model_copy(update={"state": "verified"})
                bus.publish(SceneGraphData(nodes=nodes, edges=edges))
                bus.publish(CooldownData(kind="none", steps=0, until_step=step, reason="match: no cooldown"))
                bus.publish(TargetData(source="goal", x=6.5, y=3.8, node_id="n3", reason="stage-2 verified goal"))
            if realtime and cfg.step_s > 0:
                time.sleep(cfg.step_s)
        if result is None:
            result = MissionResultData(success=True, spl=0.82, path_length=path_length, geodesic_distance=path_length * 0.82,
                                       distance_to_goal=0.7, collisions=0, steps=n, vlm_calls=vlm_calls,
                                       vlm_latency_s=vlm_latency, elapsed_s=time.monotonic() - t0)
        bus.publish(result)
        return result
