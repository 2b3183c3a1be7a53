"""Procedural houses: determinism, contents, attributes, connectivity, scene JSON."""

import collections

import numpy as np
import pytest

from navcore.sim.catalog import COLORS, OBJECTNAV_CATEGORIES
from navcore.sim.generate import generate_house
from navcore.sim.navgrid import NavGrid, build_occupancy
from navcore.sim.scene import MATERIALS, ROOM_TYPES, SIZE_CLASSES, Scene, SceneError

SEEDS = range(0, 16)


@pytest.fixture(scope="module")
def houses():
    return [generate_house(s) for s in SEEDS]


def test_same_seed_same_house_and_different_seeds_differ():
    a, b = generate_house(7), generate_house(7)
    assert a.to_dict() == b.to_dict()
    c = generate_house(8)
    assert c.to_dict() != a.to_dict()


def test_rooms_doors_and_types(houses):
    for h in houses:
        assert 3 <= len(h.rooms) <= 8
        assert {r.room_type for r in h.rooms} <= set(ROOM_TYPES)
        assert "bathroom" in {r.room_type for r in h.rooms} and "living_room" in {r.room_type for r in h.rooms}
        assert len(h.doors) >= len(h.rooms) - 1  # a spanning tree at least
        for d in h.doors:
            assert 0.8 <= d.width <= 1.05
            assert all(h.room(r) is not None for r in d.rooms)


def test_categories_cover_objectnav_and_open_vocabulary(houses):
    cats = collections.Counter(o.category for h in houses for o in h.objects)
    assert set(OBJECTNAV_CATEGORIES) <= set(cats)
    assert len(set(cats) - set(OBJECTNAV_CATEGORIES)) >= 30
    # priors: toilets only in bathrooms, beds only in bedrooms
    for h in houses:
        for o in h.objects:
            if o.category == "toilet":
                assert h.room(o.room_id).room_type == "bathroom"
            if o.category == "bed":
                assert h.room(o.room_id).room_type == "bedroom"


def test_every_object_carries_its_attributes_and_relations(houses):
    for h in houses:
        ids = {o.instance_id for o in h.objects}
        assert len(ids) == len(h.objects) and min(ids) >= 1
        for o in h.objects:
            assert o.color in COLORS and o.material in MATERIALS and o.size_class in SIZE_CLASSES
            assert h.room(o.room_id) is not None
            assert h.room(o.room_id).contains(o.position[0], o.position[1])
            assert len(o.parts) >= 1
            assert all(n in ids and n != o.instance_id for n in o.near)
            if o.support is not None:
                host = h.object(o.support)
                bottom = o.position[2] - o.size[2] / 2
                # it rests on the top face of one of its host's parts (a table top, a mattress)
                assert any(abs(p.center[2] + p.size[2] / 2 - bottom) < 1e-3 for p in host.parts), (o.category, host.category)
    chairs = [o for h in houses for o in h.objects if o.category == "chair"]
    assert min(len(o.parts) for o in chairs) >= 6  # seat, back, four legs


def test_same_category_distractors_with_other_attributes_are_common(houses):
    with_distractor = 0
    for h in houses:
        by_cat = collections.defaultdict(set)
        for o in h.objects:
            by_cat[o.category].add((o.color, o.material))
        if any(len(v) >= 2 for v in by_cat.values()):
            with_distractor += 1
    assert with_distractor >= 0.9 * len(houses)


def test_navigable_floor_is_connected(houses):
    for h in houses:
        nav = NavGrid(build_occupancy(h), 0.18)
        sizes = np.bincount(nav.labels.ravel())[1:]
        assert sizes.max() >= 0.95 * sizes.sum(), h.scene_id
        for r in h.rooms:  # every room reachable: some of its navigable cells are in the main component
            xs = [p[0] for p in r.polygon]
            ys = [p[1] for p in r.polygon]
            pts = [(x, y) for x in np.linspace(min(xs) + 0.3, max(xs) - 0.3, 12) for y in np.linspace(min(ys) + 0.3, max(ys) - 0.3, 12)]
            cells = [nav.occupancy.world_to_cell(x, y) for x, y in pts]
            assert any(nav.labels[rr, cc] == nav.main_label for rr, cc in cells), (h.scene_id, r.room_id)


def test_scene_json_round_trip_is_exact(tmp_path, houses):
    h = houses[3]
    path = tmp_path / "s.json"
    h.save(path)
    back = Scene.load(path)
    assert back.to_dict() == h.to_dict()
    back.save(tmp_path / "t.json")
    assert (tmp_path / "t.json").read_text() == path.read_text()


def test_malformed_scene_files_name_the_problem(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"format": "fsunav-scene", "version": 1, "scene_id": "x", "rooms": [{"room_id": "a"}]}')
    with pytest.raises(SceneError, match="bad.json: malformed scene"):
        Scene.load(p)
    p.write_text('{"format": "something-else"}')
    with pytest.raises(SceneError, match="not an FSUNav scene"):
        Scene.load(p)
    with pytest.raises(ValueError, match="seed"):
        generate_house(-1)


def test_every_catalog_builder_stays_inside_its_declared_box():
    """The object table's size is the box its parts fill: detection boxes and success regions rely on it."""
    import math

    from navcore.sim.catalog import CATALOG

    for name, spec in CATALOG.items():
        d, w, h = spec.size
        parts = spec.builder(d, w, h, (200, 0, 0), spec.materials[0])
        assert parts, name
        for p in parts:
            c, s = abs(math.cos(p.yaw)), abs(math.sin(p.yaw))
            hx, hy = (c * p.size[0] + s * p.size[1]) / 2, (s * p.size[0] + c * p.size[1]) / 2
            assert abs(p.center[0]) + hx <= d / 2 + 1e-3, name
            assert abs(p.center[1]) + hy <= w / 2 + 1e-3, name
            assert p.center[2] - p.size[2] / 2 >= -1e-9 and p.center[2] + p.size[2] / 2 <= h + 1e-3, name


def test_doorways_stay_clear_and_furniture_stays_inside_rooms(houses):
    for h in houses:
        nav = NavGrid(build_occupancy(h), 0.18)
        for d in h.doors:
            r, c = nav.occupancy.world_to_cell(*d.center)
            assert nav.labels[r, c] == nav.main_label, (h.scene_id, d.center)
        for o in h.objects:
            room = h.room(o.room_id)
            xs = [p[0] for p in room.polygon]
            ys = [p[1] for p in room.polygon]
            for x, y in o.footprint_corners():  # inside its room, clear of the wall centre lines
                assert min(xs) + 0.049 <= x <= max(xs) - 0.049 and min(ys) + 0.049 <= y <= max(ys) - 0.049, (h.scene_id, o.category)
