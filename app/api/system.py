"""/api/v1: scenes, vocabulary, robot state and stop, health, replay into the 3-D scene."""

from __future__ import annotations

from fastapi import APIRouter, Request

from app.api.deps import Auth, RunnerDep, SettingsDep, StoreDep
from app.api.errors import ApiProblem
from app.api.missions import MissionId
from app.api.schemas import (
    Health,
    ReplayIn,
    ReplayOut,
    RobotState,
    SceneOut,
    ScenesOut,
    StopOut,
    VocabularyOut,
)
from missions.replay import replay_snapshot
from missions.runner import navigator_available
from missions.scenes import list_scenes

router = APIRouter(tags=["system"])

# The six HM3D ObjectNav categories come first; the rest are the simulator's
# open-vocabulary furniture when it is installed. Goals are not limited to these.
HM3D = ["chair", "bed", "plant", "toilet", "tv_monitor", "sofa"]


def known_categories() -> list[str]:
    cats: list[str] = []
    try:
        from navcore.sim.catalog import CATALOG

        cats.extend(CATALOG)
    except Exception:  # the simulator is optional for the console
        pass
    seen: list[str] = []
    for c in HM3D + sorted(set(cats)):
        if isinstance(c, str) and c not in seen:
            seen.append(c)
    return seen


@router.get("/scenes", response_model=ScenesOut, summary="Scenes a mission can name")
def scenes(settings: SettingsDep) -> ScenesOut:
    return ScenesOut(items=[SceneOut(scene_id=s.scene_id, kind=s.kind, seed=s.seed, description=s.description)  # type: ignore[arg-type]
                            for s in list_scenes(settings.data_dir)])


@router.get("/vocabulary", response_model=VocabularyOut, summary="Known object categories (goals stay open-vocabulary)")
def vocabulary(request: Request) -> VocabularyOut:
    cached = getattr(request.app.state, "vocabulary", None)
    if cached is None:
        cached = request.app.state.vocabulary = known_categories()
    return VocabularyOut(categories=cached)


@router.get("/robot/state", response_model=RobotState, summary="The robot's pose and what it is doing")
def robot_state(runner: RunnerDep, settings: SettingsDep) -> RobotState:
    return RobotState(body=settings.robot, **runner.robot_state())


@router.post("/robot/stop", status_code=202, response_model=StopOut, dependencies=[Auth],
             summary="Emergency stop: halt the robot now and end the running mission")
def robot_stop(runner: RunnerDep) -> StopOut:
    mid = runner.stop_robot()
    if mid is None:
        return StopOut(stopped=False, mission_id=None, message="no mission is running; the robot is already idle")
    return StopOut(stopped=True, mission_id=mid, message="stop sent; the mission ends as canceled")


@router.get("/health", response_model=Health, summary="Is the console up, and on what")
def health(request: Request, store: StoreDep, runner: RunnerDep, settings: SettingsDep) -> Health:
    live = getattr(request.app.state, "live", None)
    counts = store.status_counts()
    return Health(
        status="ok", source=request.app.state.source, navigator_available=navigator_available(),
        robot=settings.robot, planner=settings.planner,
        vlm=settings.vlm if settings.vlm != "sim" else f"sim:{settings.vlm_preset}", max_steps=settings.max_steps,
        viser_port=live.live_port if live else None, replay_viser_port=live.replay_port if live else None,
        auth_required=bool(settings.api_token), queue_length=counts.get("queued", 0),
        running=runner.current_mission_id, missions=counts,
    )


@router.post("/missions/{mission_id}/replay", response_model=ReplayOut, dependencies=[Auth],
             tags=["missions"], summary="Draw the mission as it was at event seq into the replay 3-D scene")
def replay(mission_id: MissionId, body: ReplayIn, request: Request, store: StoreDep) -> ReplayOut:
    rec = store.get_mission(mission_id)
    if rec is None:
        raise ApiProblem(404, f"no mission with id {mission_id!r}")
    live = getattr(request.app.state, "live", None)
    if live is None:
        raise ApiProblem(503, "the 3-D scene is off on this server (started without viser)")
    snap = replay_snapshot(store, rec, body.seq)
    live.show_replay(rec, snap, store.read_blob)
    return ReplayOut(mission_id=mission_id, seq=snap.seq, last_seq=rec.last_seq, t=snap.t)
