"""The store: Alembic schema equals the models, WAL mode, blobs by SHA-256, crash recovery."""

from __future__ import annotations

import sqlite3

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext

from missions.models import Base
from missions.store import MissionQuery, Store
from navcore.events import Event, sha256_hex


def new_mission(store: Store, **kw):
    args = dict(goal={"kind": "category", "category": "chair"}, scene={"seed": 0}, robot="habitat", planner="fmm",
                vlm="sim:default", max_steps=10)
    args.update(kw)
    return store.create_mission(**args)


def test_migrations_build_exactly_the_models_schema(tmp_path):
    store = Store(tmp_path)
    with store.engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
        version = conn.exec_driver_sql("select version_num from alembic_version").scalar()
    assert diff == [], f"models and migrations disagree: {diff}"
    assert version == "0002"
    Store(tmp_path).close()  # running the migrations again is a no-op
    con = sqlite3.connect(tmp_path / "fsunav.db")
    assert con.execute("pragma journal_mode").fetchone()[0] == "wal"
    con.close()


def test_events_and_blobs_round_trip(tmp_path):
    store = Store(tmp_path)
    m = new_mission(store)
    jpg = b"\xff\xd8fake-jpeg"
    ref = sha256_hex(jpg)
    store.append_events(m.id, [Event(type="step", seq=1, t=0.5, data={"step": 0, "frame_ref": ref})], {ref: jpg})
    store.append_events(m.id, [Event(type="cooldown", seq=2, t=0.6, data={"kind": "short"})])
    assert store.blob_path(ref).read_bytes() == jpg and store.blob_path(ref).name == ref
    art = store.artifact(ref, mission_id=m.id)
    assert art is not None and art.kind == "frame" and art.media_type == "image/jpeg"
    assert [e.seq for e in store.events(m.id)] == [1, 2]
    assert [e.type for e in store.events(m.id, types=["cooldown"])] == ["cooldown"]
    assert store.get_mission(m.id).last_seq == 2
    # a second store over the same directory (a restart) reads the same
    again = Store(tmp_path)
    assert again.events(m.id, after_seq=1)[0].data == {"kind": "short"}


def test_recover_after_crash_only_touches_live_missions(tmp_path):
    store = Store(tmp_path)
    ids = {}
    for status in ("queued", "running", "paused", "canceling", "succeeded"):
        m = new_mission(store)
        store.set_status(m.id, status)
        ids[status] = m.id
    marked = store.recover_after_crash()
    assert sorted(marked) == sorted(ids[s] for s in ("running", "paused", "canceling"))
    assert store.get_mission(ids["queued"]).status == "queued"  # re-queued by the runner at start
    assert store.get_mission(ids["succeeded"]).status == "succeeded"
    assert store.get_mission(ids["running"]).status == "interrupted"


def test_compare_and_set_status(tmp_path):
    store = Store(tmp_path)
    m = new_mission(store)
    assert store.set_status(m.id, "running", only_from=["queued"])
    assert not store.set_status(m.id, "running", only_from=["queued"]), "a second start loses the race"


def test_keyset_pages_do_not_skip_when_missions_arrive(tmp_path):
    store = Store(tmp_path)
    ids = [new_mission(store).id for _ in range(5)]
    page1, more = store.list_missions(MissionQuery(limit=2))
    assert [m.id for m in page1] == ids[:2:-1][:2] and more is not None
    new_mission(store)  # arrives between two page requests
    page2, more = store.list_missions(MissionQuery(limit=2, before_pk=more))
    page3, more = store.list_missions(MissionQuery(limit=2, before_pk=more))
    assert [m.id for m in page1 + page2 + page3] == ids[::-1] and more is None


def test_upgrade_from_the_first_revision_keeps_missions(tmp_path):
    from alembic import command
    from alembic.config import Config
    from sqlalchemy import create_engine

    from missions.store import migrations_config

    engine = create_engine(f"sqlite:///{tmp_path / 'fsunav.db'}")
    cfg = migrations_config(engine)
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "0001")
        conn.exec_driver_sql(
            "insert into missions (id, status, message, goal_kind, goal, scene, robot, planner, vlm, max_steps, labels,"
            " source, created_at, last_seq) values ('m-old', 'succeeded', '', 'category', '{\"kind\": \"category\","
            " \"category\": \"bed\"}', '{\"seed\": 3}', 'habitat', 'fmm', 'sim:default', 10, '[]', 'sim', 1.0, 0)")
        conn.exec_driver_sql("insert into artifacts (sha256, media_type, kind, size, created_at) values ('ab', 'image/png', 'goal_image', 3, 1.0)")
    engine.dispose()
    assert isinstance(cfg, Config)
    store = Store(tmp_path)  # upgrades to head on open
    old = store.get_mission("m-old")
    assert old is not None and old.goal["category"] == "bed" and old.scene == {"seed": 3}
    assert store.artifact("ab").meta is None
    rec = store.put_blob(b"\x89PNG\r\n\x1a\nnew", kind="goal_image", meta={"render": "x"})
    assert store.artifact(rec.sha256).meta == {"render": "x"}


def test_events_from_two_publishing_threads_are_committed_in_sequence_order(tmp_path):
    import threading

    from missions.runner import OrderedStoreWriter
    from navcore.events import EventBus, StepData

    store = Store(tmp_path)
    m = new_mission(store)
    bus = EventBus()
    writer = OrderedStoreWriter(store, m.id)
    bus.subscribe(writer)
    gate = threading.Barrier(2)

    def publish(k: int) -> None:
        gate.wait()
        for i in range(150):
            bus.publish(StepData(step=i, x=float(k), y=0.0, yaw=0.0, command="move_forward"))

    threads = [threading.Thread(target=publish, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    con = sqlite3.connect(tmp_path / "fsunav.db")
    commit_order = [r[0] for r in con.execute("select seq from events order by pk")]
    assert commit_order == list(range(1, 301)), "a reader polling after_seq never skips an event"


def test_label_filter_pages_stay_full(tmp_path):
    store = Store(tmp_path)
    tagged = []
    for i in range(9):
        m = new_mission(store, labels=["night-shift"] if i % 3 == 0 else ["day"])
        if i % 3 == 0:
            tagged.append(m.id)
    page, more = store.list_missions(MissionQuery(limit=2, label="night-shift"))
    assert [m.id for m in page] == tagged[::-1][:2] and more is not None
    rest, more = store.list_missions(MissionQuery(limit=2, label="night-shift", before_pk=more))
    assert [m.id for m in rest] == tagged[:1] and more is None
