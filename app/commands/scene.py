"""fsunav scene generate|render|import and fsunav episodes generate."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from app.commands._common import fail, info, parse_seed_range

app = typer.Typer(no_args_is_help=True)
episodes_app = typer.Typer(no_args_is_help=True)

FORMATS = ("procthor", "rosmap", "mesh")


def _save_png(path: Path, array: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(array).save(path)


def _writable_dir(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        fail(f"cannot create output folder {out}: {exc.strerror or exc}")


def _write_target(out: Path) -> None:
    if out.exists() and out.is_dir():
        fail(f"{out} is a folder; give a file name to write")
    if not out.parent.exists():
        fail(f"{out.parent}: folder does not exist")


@app.command("generate")
def generate(
    seed: Annotated[int, typer.Option("--seed", help="House seed (>= 0); the same seed gives the same house.")],
    out: Annotated[Path, typer.Option("--out", help="Scene JSON to write.")],
) -> None:
    """Generate a furnished multi-room house and save it as scene JSON."""
    from navcore.sim.generate import generate_house

    if seed < 0:
        fail(f"bad seed {seed}: seeds are integers >= 0")
    _write_target(out)
    scene = generate_house(seed)
    try:
        scene.save(out)
    except OSError as exc:
        fail(f"cannot write {out}: {exc.strerror or exc}")
    types = ", ".join(r.room_type for r in scene.rooms)
    info(f"wrote {out}: {len(scene.rooms)} rooms ({types}), {len(scene.objects)} objects, {len(scene.categories())} categories")


def _load_scene_arg(seed: int | None, scene_file: Path | None):
    from navcore.sim.generate import generate_house
    from navcore.sim.scene import Scene, SceneError

    if (seed is None) == (scene_file is None):
        fail("give exactly one of --seed S or --scene FILE")
    if seed is not None:
        if seed < 0:
            fail(f"bad seed {seed}: seeds are integers >= 0")
        return generate_house(seed)
    try:
        return Scene.load(scene_file)
    except SceneError as exc:
        fail(str(exc))


def _best_view(world, rng: np.random.Generator):
    """A navigable pose that sees many different objects (a quick search at 80x60)."""
    from navcore.types import CameraIntrinsics, CameraSpec, Pose2D

    cam = world.embodiment.camera()
    small = CameraSpec(CameraIntrinsics.from_hfov(80, 60, math.degrees(cam.intrinsics.hfov)), cam.height, cam.pitch)
    best, best_n = None, -1
    for _ in range(24):
        x, y = world.sample_navigable(rng)
        for k in range(8):
            pose = Pose2D(x, y, -math.pi + k * math.pi / 4)
            if world.collides(pose):
                continue
            ids = world.renderer.render(pose, small).instance_ids
            n = len(np.unique(ids[ids > 0]))
            if n > best_n:
                best, best_n = pose, n
    return best


@app.command("render")
def render(
    out: Annotated[Path, typer.Option("--out", help="Folder for rgb.png, depth.png, instance.png, topdown.png.")],
    seed: Annotated[int | None, typer.Option("--seed", help="Render a generated house.")] = None,
    scene_file: Annotated[Path | None, typer.Option("--scene", help="Render a scene JSON file.")] = None,
    x: Annotated[float | None, typer.Option(help="Camera x (m); default: a view that sees many objects.")] = None,
    y: Annotated[float | None, typer.Option(help="Camera y (m).")] = None,
    yaw: Annotated[float, typer.Option(help="Heading (deg, counter-clockwise from +x).")] = 0.0,
    robot: Annotated[str, typer.Option(help="Body whose camera is used: habitat, go2, g1, wheeled or LxW.")] = "habitat",
) -> None:
    """Render one view (RGB, 16-bit depth in mm, 16-bit instance ids) and a top-down map."""
    from navcore.embodiment import EmbodimentError, parse_body
    from navcore.sim.topdown import topdown_image
    from navcore.sim.world import World
    from navcore.types import Pose2D

    scene = _load_scene_arg(seed, scene_file)
    try:
        body = parse_body(robot)
    except EmbodimentError as exc:
        fail(str(exc))
    _writable_dir(out)
    world = World(scene, body, Pose2D(0.0, 0.0, 0.0))
    if (x is None) != (y is None):
        fail("give both --x and --y, or neither")
    if x is not None:
        pose = Pose2D(x, y, math.radians(yaw))
    else:
        if not world.nav.navigable.any():
            fail(f"scene {scene.scene_id} has no navigable floor for the {body.name} body")
        pose = _best_view(world, np.random.default_rng(0))
    res = world.render(pose)
    _save_png(out / "rgb.png", res.rgb)
    depth_mm = np.clip(np.round(res.depth * 1000.0), 0, 65535).astype(np.uint16)
    _save_png(out / "depth.png", depth_mm)
    _save_png(out / "instance.png", np.clip(res.instance_ids, 0, 65535).astype(np.uint16))
    top = topdown_image(scene, body_radius=body.inscribed_radius)
    _save_png(out / "topdown.png", top)
    visible = sorted(int(i) for i in np.unique(res.instance_ids) if i > 0)
    view = {
        "scene_id": scene.scene_id, "pose": {"x": pose.x, "y": pose.y, "yaw": pose.yaw}, "robot": body.name,
        "camera": {"width": res.rgb.shape[1], "height": res.rgb.shape[0], "hfov_deg": body.camera_hfov_deg, "height_m": body.camera_height},
        "visible": [{"instance_id": i, "category": scene.object(i).category, "color": scene.object(i).color,
                     "material": scene.object(i).material} for i in visible],
    }
    (out / "view.json").write_text(json.dumps(view, indent=1))
    info(f"wrote {out}/rgb.png, depth.png, instance.png, topdown.png, view.json; pose ({pose.x:.2f}, {pose.y:.2f}, "
         f"{math.degrees(pose.yaw):.0f} deg) sees {len(visible)} objects")


@app.command("import")
def import_scene(
    source: Annotated[Path, typer.Argument(help="House JSON, map YAML or mesh file.")],
    fmt: Annotated[str, typer.Option("--format", help="procthor | rosmap | mesh")],
    out: Annotated[Path, typer.Option("--out", help="Scene JSON to write.")],
    sidecar: Annotated[Path | None, typer.Option(help="Mesh only: JSON of labelled boxes (default: <mesh>.json if present).")] = None,
) -> None:
    """Convert a ProcTHOR house, a ROS map_server map or a triangle mesh to scene JSON."""
    from navcore.sim.scene import SceneError

    if fmt not in FORMATS:
        fail(f"unknown format {fmt!r}: use one of {', '.join(FORMATS)}")
    if not source.exists():
        fail(f"{source}: no such file")
    _write_target(out)
    try:
        if fmt == "procthor":
            from navcore.sim.formats.procthor import load_procthor

            scene = load_procthor(source)
        elif fmt == "rosmap":
            from navcore.sim.formats.rosmap import load_rosmap

            scene = load_rosmap(source)
        else:
            from navcore.sim.formats.mesh import load_mesh

            scene = load_mesh(source, sidecar)
    except SceneError as exc:
        fail(str(exc))
    try:
        scene.save(out)
    except OSError as exc:
        fail(f"cannot write {out}: {exc.strerror or exc}")
    info(f"wrote {out}: {fmt} scene {scene.scene_id!r}, {len(scene.rooms)} rooms, {len(scene.objects)} objects")


@episodes_app.command("generate")
def episodes_generate(
    task: Annotated[str, typer.Option("--task", help="objectnav | iin | textnav | ovon")],
    out: Annotated[Path, typer.Option("--out", help="Episode file to write (.json.gz).")],
    seeds: Annotated[str | None, typer.Option("--seeds", help="House seeds A:B (B exclusive).")] = None,
    scene_file: Annotated[Path | None, typer.Option("--scene", help="Or: a saved scene (e.g. an imported ProcTHOR house).")] = None,
    per_scene: Annotated[int, typer.Option("--per-scene", help="Episodes per house.")] = 5,
    rng_seed: Annotated[int, typer.Option("--rng-seed", help="Seed of the episode sampler.")] = 0,
    robot: Annotated[str, typer.Option(help="Body the starts must fit (navigable, collision free): habitat, go2, g1, wheeled or LxW.")] = "habitat",
) -> None:
    """Generate episodes in Habitat's ObjectNav json.gz layout."""
    from navcore.embodiment import EmbodimentError, parse_body
    from navcore.sim.episodes import (
        TASKS,
        EpisodeError,
        generate_episodes,
        generate_episodes_in_file,
        save_episodes,
    )
    from navcore.sim.scene import SceneError

    if task not in TASKS:
        fail(f"unknown task {task!r}: use one of {', '.join(TASKS)}")
    if (seeds is None) == (scene_file is None):
        fail("give exactly one of --seeds A:B or --scene FILE")
    rng = parse_seed_range(seeds) if seeds is not None else None
    try:
        body = parse_body(robot)
    except EmbodimentError as exc:
        fail(str(exc))
    if per_scene < 1:
        fail(f"bad --per-scene {per_scene}: need at least 1")
    _write_target(out)
    t0 = time.perf_counter()
    try:
        if rng is not None:
            eps = generate_episodes(task, rng, per_scene, rng_seed=rng_seed, embodiment=body)
        else:
            eps = generate_episodes_in_file(task, scene_file, per_scene, rng_seed=rng_seed, embodiment=body)
        save_episodes(out, eps)
    except (EpisodeError, SceneError) as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"cannot write {out}: {exc.strerror or exc}")
    dt = time.perf_counter() - t0
    n_scenes = len(rng) if rng is not None else 1
    short = n_scenes * per_scene - len(eps)
    note = f" ({short} fewer than asked: not enough valid candidates)" if short else ""
    info(f"wrote {out}: {len(eps)} {task} episodes from {n_scenes} scene(s) in {dt:.1f} s{note}")


@episodes_app.command("show")
def episodes_show(path: Annotated[Path, typer.Argument(help="Episode file (.json.gz).")]) -> None:
    """Print a one-line summary per episode."""
    from navcore.sim.episodes import EpisodeError, load_episodes

    try:
        eps = load_episodes(path)
    except EpisodeError as exc:
        fail(str(exc))
    for e in eps:
        goal = e.goal_text or e.object_category
        print(f"{e.episode_id}\t{e.task}\t{goal}\tgeodesic {e.geodesic_distance:.2f} m\ttargets {e.target_instance_ids}")
