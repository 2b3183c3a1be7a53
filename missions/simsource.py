"""Builds a real mission on the embedded simulator (``navcore.simrun.SimMission``)."""

from __future__ import annotations

from typing import Any

from missions.store import MissionRecord, Store


class SourceUnavailable(RuntimeError):
    pass


def build_sim_mission(rec: MissionRecord, store: Store, config: Any) -> Any:
    try:
        from navcore.simrun import SimMission
    except ImportError as exc:
        raise SourceUnavailable(f"the embedded simulator mission (navcore.simrun) is not available: {exc}") from None
    from missions.goalshots import shot_from_meta
    from missions.runner import decode_goal_image
    from navcore.types import Goal

    g = rec.goal
    image = None
    shot = None
    if g["kind"] == "image":
        data = store.read_blob(g["image_id"])
        if data is None:
            raise SourceUnavailable(f"goal image {g['image_id']} is missing from the data directory")
        image = decode_goal_image(data)
        art = store.artifact(g["image_id"], kind="goal_image")
        shot = shot_from_meta(art.meta if art else None)
        if shot is not None and shot.seed != rec.scene.get("seed"):
            shot = None  # a picture from another house: the mission will say no instance matches
    goal = Goal(kind=g["kind"], category=g.get("category"), text=g.get("text"), image=image).validate()
    scene_seed = rec.scene.get("seed")
    scene = None
    if rec.scene.get("scene_id"):
        from missions.scenes import load_registered_scene

        scene = load_registered_scene(rec.scene["scene_id"], store.data_dir)
    vlm_options: dict[str, Any] = {}
    if config.vlm != "sim":  # ollama / openai: unset options take the backend's defaults
        vlm_options = {"url": config.vlm_url, "model": config.vlm_model, "api_key": getattr(config, "vlm_api_key", None)}
        vlm_options = {k: v for k, v in vlm_options.items() if v}
    mission = SimMission(
        goal=goal, scene_seed=scene_seed, scene=scene, robot=rec.robot, planner=rec.planner, vlm=config.vlm,
        vlm_preset=rec.vlm.split(":", 1)[1] if rec.vlm.startswith("sim:") else config.vlm_preset,
        max_steps=rec.max_steps, seed=0, vlm_options=vlm_options,
        target_instance_ids=[shot.instance_id] if shot is not None else None,
    )
    if shot is not None:
        # the same view, rendered and registered in this mission's world, so the
        # simulated VLM knows which instance the reference picture shows
        from navcore.sim.episodes import goal_camera
        from navcore.types import Pose2D

        mission.world.render(Pose2D(*shot.pose), goal_camera(), register=True)
    if getattr(mission, "scene", None) is None and scene is None and scene_seed is not None:
        try:
            from navcore.sim.generate import generate_house

            mission.scene = generate_house(int(scene_seed))
        except Exception:
            pass
    return mission
