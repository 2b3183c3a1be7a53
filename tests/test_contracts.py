"""The shared contracts: frames, geometry, bodies, events."""

import math

import numpy as np
import pytest

from navcore.embodiment import PRESETS, EmbodimentError, parse_body
from navcore.events import EVENT_TYPES, EventBus, StepData, TargetData
from navcore.geometry import crop_box, pixel_to_world, robust_box_depth, view_offset
from navcore.types import CameraIntrinsics, CameraSpec, Goal, GoalError, Pose2D


def test_pose_frames_roundtrip():
    p = Pose2D(1.0, 2.0, math.pi / 2)
    rx, ry = p.to_robot_frame(1.0, 3.0)  # one metre "north" = straight ahead
    assert rx == pytest.approx(1.0) and ry == pytest.approx(0.0, abs=1e-12)
    wx, wy = p.to_world_frame(rx, ry)
    assert (wx, wy) == pytest.approx((1.0, 3.0))


def test_pixel_to_world_centre_and_floor():
    intr = CameraIntrinsics.from_hfov(640, 480, 79.0)
    cam = CameraSpec(intr, height=0.88)
    pose = Pose2D(0.0, 0.0, 0.0)
    # the image centre at 2 m depth lies 2 m straight ahead at camera height
    assert pixel_to_world(320, 240, 2.0, cam, pose) == pytest.approx([2.0, 0.0, 0.88])
    # a pixel below the centre on the floor: z = 0 where depth * (v - cy) / fy = 0.88
    v = 240 + 0.88 * intr.fy / 2.0
    assert pixel_to_world(320, v, 2.0, cam, pose)[2] == pytest.approx(0.0, abs=1e-9)
    # right of centre is -y (robot frame y points left)
    assert pixel_to_world(600, 240, 2.0, cam, pose)[1] < 0


def test_pitch_down_moves_centre_ray_toward_floor():
    intr = CameraIntrinsics.from_hfov(640, 480, 79.0)
    cam = CameraSpec(intr, height=1.0, pitch=-math.radians(30))
    p = pixel_to_world(320, 240, 2.0, cam, Pose2D(0, 0, 0))
    assert p[2] == pytest.approx(1.0 - 2.0 * math.sin(math.radians(30)))


def test_crop_is_a_view_and_offset_is_found():
    img = np.zeros((480, 640, 3), np.uint8)
    crop = crop_box(img, (100, 50, 200, 150), pad=0.0)
    assert crop.shape[:2] == (100, 100)
    assert view_offset(crop, img) == (50, 100)
    assert view_offset(crop.copy(), img) is None


def test_robust_depth_ignores_box_corners():
    depth = np.full((100, 100), 5.0, np.float32)
    depth[30:70, 30:70] = 2.0
    assert robust_box_depth(depth, (20, 20, 80, 80)) == pytest.approx(2.0)


def test_presets_and_body_specs():
    assert {"habitat", "go2", "g1", "wheeled"} <= set(PRESETS)
    b = parse_body("0.9x0.6")
    assert b.l_front == pytest.approx(0.45) and b.width == pytest.approx(0.6)
    for bad in ("-1x0.5", "0x0.4", "banana"):
        with pytest.raises(EmbodimentError):
            parse_body(bad)
    with pytest.raises(EmbodimentError, match="v_max"):
        parse_body("0.5x0.5", v_max=0.0)


def test_goal_validation():
    with pytest.raises(GoalError):
        Goal("text", text="  ").validate()
    with pytest.raises(GoalError, match="at least"):
        Goal("image", image=np.zeros((8, 8, 3), np.uint8)).validate()
    Goal("category", category="umbrella").validate()


def test_event_bus_numbers_and_survives_bad_subscriber():
    bus = EventBus()
    seen = []

    def bad(ev, blobs):
        raise RuntimeError("boom")

    bus.subscribe(bad)
    bus.subscribe(lambda ev, blobs: seen.append(ev))
    bus.publish(StepData(step=0, x=0, y=0, yaw=0, command="turn_left"))
    bus.publish(TargetData(source="none", reason="nothing yet"))
    assert [e.seq for e in seen] == [1, 2]
    assert seen[1].payload().source == "none"
    assert "step" in EVENT_TYPES and bus.errors
