"""The lattice feasibility check for forward-driving rectangles, on maps with known answers."""

import math
import sys
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from navcore.cerebellum.feasibility import (
    _lines,
    cspace_free,
    default_inflate,
    feasibility,
    feasible,
    footprint_kernel,
    path_clearance,
    rotation_sweep,
)
from navcore.cerebellum.maps import GridMap

RES = 0.05
SHORT = (0.25, 0.25, 0.2)  # l_front, l_rear, half width: 0.5 x 0.4 m, turns in a circle of radius 0.32 m
LONG = (0.8, 0.8, 0.2)  # 1.6 x 0.4 m
BIG = (0.6, 0.6, 0.4)  # the 1.2x0.8 bench body


def grid_of(size: tuple[float, float], free: list, blocked: list = ()) -> GridMap:
    """Solid rock of ``size`` metres with the rectangles ``free`` (x0, y0, x1, y1) carved out, then ``blocked``."""
    h, w = int(round(size[1] / RES)), int(round(size[0] / RES))
    occ = np.ones((h, w), bool)
    cx, cy = (np.arange(w) + 0.5) * RES, (np.arange(h) + 0.5) * RES
    for rects, value in ((free, False), (blocked, True)):
        for x0, y0, x1, y1 in rects:
            occ[np.ix_((cy > y0) & (cy < y1), (cx > x0) & (cx < x1))] = value
    return GridMap(occ, RES, (0.0, 0.0))


def test_kernel_of_an_axis_aligned_body_is_the_overlapping_cells():
    k = footprint_kernel((0.1, 0.1, 0.05), 0.0, RES, 0.0)
    r = k.shape[0] // 2
    di, dj = np.nonzero(k)
    assert set(zip(di - r, dj - r, strict=True)) == {(i, j) for i in (-1, 0, 1) for j in range(-2, 3)}
    # an off-centre drive centre: the body reaches further forward
    k = footprint_kernel((0.2, 0.0, 0.05), 0.0, RES, 0.0)
    dj = np.nonzero(k)[1] - k.shape[1] // 2
    assert dj.min() == 0 and dj.max() == 4
    # at 90 deg the same body points up the rows (+y)
    k = footprint_kernel((0.2, 0.0, 0.05), math.pi / 2, RES, 0.0)
    di = np.nonzero(k)[0] - k.shape[0] // 2
    assert di.min() == 0 and di.max() == 4


def test_rotation_sweep_is_small_and_grows_with_the_body():
    small, big = rotation_sweep(SHORT, math.radians(5)), rotation_sweep(BIG, math.radians(5))
    assert 0.0 < small < big < 0.03
    assert default_inflate(BIG, RES, 72) == pytest.approx(0.5 * RES + big)


def test_lines_partition_the_grid_and_follow_their_heading():
    hgt, wid, n = 23, 31, 24
    for h, ln in enumerate(_lines((hgt, wid), n)):
        cells = ln.cells[ln.cells < hgt * wid]
        assert np.array_equal(np.sort(cells), np.arange(hgt * wid)), h  # every cell once
        g = np.arange(hgt * wid)
        assert (ln.cells[ln.line_of(g, wid)] == g[:, None]).any(axis=1).all()
        th = 2 * math.pi * h / n
        for row in ln.cells:
            row = row[row < hgt * wid]
            if len(row) < 8:
                continue
            d = np.stack([row % wid, row // wid], 1).astype(float)
            step = np.diff(d, axis=0)
            assert (np.abs(step) <= 1).all()  # 8-neighbour steps
            assert (step @ [math.cos(th), math.sin(th)] > 0).all()  # forward
            total = d[-1] - d[0]
            assert abs(math.atan2(total[1], total[0]) - math.atan2(math.sin(th), math.cos(th))) < math.atan(1.0 / len(row)) + 1e-9


def test_open_room_is_feasible_and_the_path_is_collision_free():
    g = grid_of((8.0, 8.0), [(0.1, 0.1, 7.9, 7.9)])
    for yaw in (0.0, math.pi, -2.0):
        r = feasibility(g, BIG, (2.0, 2.0, yaw), (6.0, 6.5), return_path=True)
        assert r.feasible and r.reason == "goal reached" and r.start_free
        assert math.hypot(r.path[-1][0] - 6.0, r.path[-1][1] - 6.5) < 0.3
        assert path_clearance(g, BIG, r.path, start=(2.0, 2.0, yaw)) > 0.0
    assert feasible(g, BIG, (2.0, 2.0, 0.0), (6.0, 6.5), reverse=True)
    full = feasibility(g, SHORT, (2.0, 2.0, 0.0), (6.0, 6.5), stop_at_goal=False, return_reached=True)
    assert full.feasible and full.reached.shape == (72,) + g.shape
    # nearly everywhere the short body can stand at some heading it can reach
    standable = cspace_free(g, SHORT).any(axis=0)
    assert full.reached.any(axis=0).sum() == standable.sum()


def test_a_door_narrower_than_the_body_is_infeasible():
    room = [(0.1, 0.1, 7.9, 5.9)]
    wall = (3.95, 0.0, 4.05, 6.0)
    for door, ok in ((0.7, False), (1.3, True)):  # the body is 0.8 m wide
        g = grid_of((8.0, 6.0), room, [(wall[0], wall[1], wall[2], 3.0 - door / 2), (wall[0], 3.0 + door / 2, wall[2], wall[3])])
        for rev in (False, True):
            r = feasibility(g, BIG, (1.5, 3.0, 0.0), (6.5, 3.0), reverse=rev)
            assert r.feasible == ok, (door, rev, r)
            if not ok:
                assert r.reason == "unreachable" and r.reached_cells > 1000  # it can move, just not through


def l_corridor(corner: float | None = None) -> GridMap:
    """0.8 m corridors: east along y in [1.0, 1.8] to x = 4.0, then north along x in [3.2, 4.0] to y = 5.5;
    ``corner`` carves a square of that side around the junction."""
    free = [(0.5, 1.0, 4.0, 1.8), (3.2, 1.0, 4.0, 5.5)]
    if corner:
        free.append((3.6 - corner / 2, 1.4 - corner / 2, 3.6 + corner / 2, 1.4 + corner / 2))
    return grid_of((6.0, 6.0), free)


def test_a_corridor_corner_that_a_short_body_turns_and_a_long_one_cannot():
    start, goal = (1.5, 1.4, 0.0), (3.6, 4.6)
    g = l_corridor()
    r = feasibility(g, SHORT, start, goal, return_path=True)
    assert r.feasible and path_clearance(g, SHORT, r.path, start=start) > 0.0
    assert feasible(g, LONG, start, (2.6, 1.4))  # the long body fits the corridor itself
    # at 45 deg a 1.6 x 0.4 rectangle fits nowhere in the corner: no motion at all turns it, reversing or not
    assert not feasible(g, LONG, start, goal)
    assert not feasible(g, LONG, start, goal, reverse=True)
    wide = l_corridor(corner=2.0)  # room to turn in place (radius 0.82 m) at the junction
    r = feasibility(wide, LONG, start, goal, return_path=True)
    assert r.feasible and path_clearance(wide, LONG, r.path, start=start) > 0.0


def test_a_dead_end_too_narrow_to_turn_needs_reversing():
    body = (0.5, 0.5, 0.25)  # turning needs a circle of radius 0.56 m; the corridor is 0.8 m wide
    g = grid_of((6.0, 3.0), [(0.5, 1.0, 5.0, 1.8)])
    goal = (1.3, 1.4)
    facing_dead_end = (3.5, 1.4, 0.0)
    r = feasibility(g, body, facing_dead_end, goal, stop_at_goal=False)
    assert not r.feasible and r.reason == "unreachable"
    assert r.reached_cells > 10  # it drives on to the dead end, and turns a little, but never round
    assert feasible(g, body, facing_dead_end, goal, reverse=True)
    assert feasible(g, body, (3.5, 1.4, math.pi), goal)  # facing the goal: straight there
    assert feasible(g, body, (3.5, 1.4, math.radians(178)), goal)  # a heading between bins snaps to one


def test_the_goal_must_be_within_the_radius_and_free():
    g = grid_of((6.0, 3.0), [(0.5, 1.0, 5.0, 1.8)])
    r = feasibility(g, SHORT, (1.0, 1.4, 0.0), (4.0, 2.6), goal_radius=0.3)  # the goal is in the rock
    assert not r.feasible and r.reason == "no free state at the goal"
    assert feasible(g, SHORT, (1.0, 1.4, 0.0), (4.0, 2.6), goal_radius=1.3)
    assert feasibility(g, SHORT, (9.0, 1.4, 0.0), (4.0, 1.4)).reason == "start outside the map"
    # margin: more clearance than a corridor leaves makes it infeasible
    assert not feasible(g, SHORT, (1.0, 1.4, 0.0), (4.0, 1.4), margin=0.2)


def _naive_reach(free: np.ndarray, h0: int, g0: int, reverse: bool) -> np.ndarray:
    """Breadth-first search over (heading, cell) with the same moves, one state at a time."""
    n, hgt, wid = free.shape
    ff = free.reshape(n, -1)
    succ = [dict() for _ in range(n)]
    pred = [dict() for _ in range(n)]
    for h, ln in enumerate(_lines((hgt, wid), n)):
        for row in ln.cells:
            row = row[row < hgt * wid]
            for a, b in zip(row[:-1], row[1:], strict=True):
                succ[h][int(a)] = int(b)
                pred[h][int(b)] = int(a)
    seen = np.zeros_like(ff)
    seen[h0, g0] = True
    q = deque([(h0, g0)])
    while q:
        h, g = q.popleft()
        nxt = [((h + 1) % n, g), ((h - 1) % n, g)]
        if g in succ[h]:
            nxt.append((h, succ[h][g]))
        if reverse and g in pred[h]:
            nxt.append((h, pred[h][g]))
        for s in nxt:
            if ff[s] and not seen[s]:
                seen[s] = True
                q.append(s)
    return seen.reshape(free.shape)


@pytest.mark.parametrize("reverse", [False, True])
def test_flood_fill_matches_a_naive_search(reverse):
    rng = np.random.default_rng(3)
    occ = np.zeros((40, 48), bool)
    for _ in range(8):
        i, j = rng.integers(0, 40), rng.integers(0, 48)
        occ[i:i + rng.integers(1, 5), j:j + rng.integers(1, 7)] = True
    g = GridMap(occ, RES)
    body, n = (0.15, 0.1, 0.08), 24
    free = cspace_free(g, body, n)
    hs, iis, jjs = np.nonzero(free)
    picks = [int(k) for k in rng.choice(len(hs), 3, replace=False)]
    starts = [(hs[k], iis[k], jjs[k]) for k in picks]
    # and a blocked state whose next heading is free (the start is seeded even when its state is not free)
    edge = np.argwhere(~free & np.roll(free, -1, axis=0))
    starts.append(tuple(edge[len(edge) // 2]))
    sizes = []
    for h0, i0, j0 in starts:
        x, y = g.cell_to_world(i0, j0)
        r = feasibility(g, body, (float(x), float(y), 2 * math.pi * h0 / n), (1.8, 1.7), n_headings=n,
                        reverse=reverse, stop_at_goal=False, return_reached=True, free=free)
        ref = _naive_reach(free, int(h0), int(i0) * 48 + int(j0), reverse)
        assert np.array_equal(r.reached, ref), ((h0, i0, j0), r.reached.sum(), ref.sum())
        sizes.append(int(ref.sum()))
    assert min(sizes) > 20 and max(sizes) > 1000, sizes  # non-trivial reachable sets


def test_a_bench_sized_grid_with_a_zigzag_is_flooded_whole():
    # two walls make the body zigzag through a 256 x 256 grid; its timing is in the module docstring
    g = grid_of((12.8, 12.8), [(0.2, 0.2, 12.6, 12.6)], [(4.0, 0.0, 4.1, 9.0), (8.0, 3.8, 8.1, 12.8)])
    r = feasibility(g, BIG, (1.5, 1.5, 0.0), (11.0, 1.5), stop_at_goal=False)
    assert r.feasible and r.iterations > 2


def test_bench_rows_name_their_episode_and_the_script_recreates_it():
    from navcore.cerebellum.bench import run_bench

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from cerebellum_feasibility import bench_episodes

    out = run_bench("straight", "go2", "procedural:0:3", 4)
    eps = bench_episodes("go2", "procedural:0:3", 4)
    for row, ep in zip(out["episode_results"], eps, strict=True):
        assert row["map"] == ep["map"] and row["map"].startswith("procedural:")
        assert np.allclose(row["start"], ep["start"], atol=1e-3) and len(row["start"]) == 3
        assert np.allclose(row["goal"], ep["goal"], atol=1e-3) and len(row["goal"]) == 2
        assert {"success", "collision", "timeout", "time_s", "geodesic"} <= set(row)
