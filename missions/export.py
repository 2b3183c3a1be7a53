"""Export a mission and its events as JSON Lines (one mission header, then one event per line)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import asdict

from missions.store import Store

PAGE = 2000  # events read per query while streaming


def export_lines(store: Store, mission_id: str) -> Iterator[str]:
    rec = store.get_mission(mission_id)
    if rec is None:
        return
    header = {"kind": "mission", "format": "fsunav-mission-export", "version": 1, **asdict(rec)}
    header.pop("pk", None)
    yield json.dumps(header) + "\n"
    after = 0
    while True:
        evs = store.events(mission_id, after_seq=after, limit=PAGE)
        for ev in evs:
            yield json.dumps({"kind": "event", "seq": ev.seq, "t": ev.t, "type": ev.type, "data": ev.data}) + "\n"
        if len(evs) < PAGE:
            return
        after = evs[-1].seq
