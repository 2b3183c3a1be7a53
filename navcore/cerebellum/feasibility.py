"""Can this rectangular body get from its start pose to the goal at all? A lattice reachability check.

The benchmark places start/goal pairs with a path for the drive centre that is
wide enough for the body's width (``NavEnv._place``), but nothing there checks
that a rectangle which only drives forward can turn along it: around the
corner of a narrow corridor, or out of a start heading that faces a wall.
:func:`feasibility` answers that on the true map, for the kinematics of the
planners (forward speed ``v`` in [0, v_max], turn rate in [-w_max, w_max],
turning in place at v = 0; optionally also backward).

The lattice
-----------
States are (heading bin, cell): ``n_headings`` headings ``2 pi h / n`` (5 deg
for 72) times the grid's cells, the drive centre at the cell centre. A state
is free when the body rectangle at that heading, grown by ``inflate``, touches
no occupied cell (cells are squares, as the simulator's contact test sees
them; the border of the grid is occupied). That is an exact configuration-space
mask per heading: the occupancy dilated (OpenCV) by a kernel holding every
cell offset whose square overlaps the grown rectangle.

Moves:

* turn in place by one heading bin (both bins free);
* drive forward along the heading (and backward with ``reverse=True``), cell
  by cell along the digital straight line of that heading: for a heading
  nearer the x axis, the cells ``(i0 + round(j tan h), j)``, one per column
  (one per row for a heading nearer the y axis). These lines partition the
  grid and follow the heading exactly (no drift from rounding each step), so a
  straight drive of any length is a run of free cells along one line.

The flood fill is vectorised: driving closes each touched line in one
cumulative pass (a cell is reached if a reached cell lies behind it on its line
with no blocked cell between), turning closes each touched cell's arc of free
headings in one pass around the circle; the two alternate on the states that
changed until nothing changes (or, by default, until a cell within
``goal_radius`` of the goal is reached).

Approximations (why ``inflate``)
--------------------------------
Only lattice states are checked, not the motion between them:

* a turn of one bin (5 deg) sweeps a little outside the union of its two end
  rectangles, near the corners: at most ``rotation_sweep(body, 2 pi / n)``
  metres (computed numerically; 1.9 cm for a 1.2 x 0.8 m body, 0.8 cm for a
  Go2);
* the real robot drives a straight line, the lattice a staircase of cell
  centres within half a cell of it, and it turns at a cell centre, not exactly
  where the robot is: about half a cell (2.5 cm at 0.05 m).

So by default ``inflate = res / 2 + rotation_sweep``, plus ``margin`` (extra
clearance you want, e.g. the planners' safety distance). With that a "feasible"
answer is a motion that keeps (to lattice accuracy) the body clear of every
occupied cell; an "infeasible" one means no such motion exists on the lattice
with ``inflate`` of clearance: a body that only gets through with less than
~3-4 cm to spare may be called infeasible. The start is seeded as its nearest
state even when that state is not free (the true start pose is collision free
by construction, but its snapped and grown rectangle may touch), so a start
next to a wall is judged by where it can move from there.

Without any inflation (``inflate=0``) the lattice can claim a motion whose
sweep between states clips a cell corner; on the benchmark episodes, lattice
paths found with the default inflation, replayed continuously
(:func:`path_clearance`, 1 cm / 1 deg steps, 720 perimeter samples), never
touched an occupied cell. ``return_path`` gives such a path: the poses where the
motion switches between turning in place and driving straight.

Speed: 72 dilations (~20-50 ms) plus the fill (tens of ms to ~0.5 s for the
whole reachable set) on a 256 x 256 grid; pass ``free`` to reuse the masks.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from navcore.cerebellum.maps import GridMap

Body = tuple[float, float, float]  # l_front, l_rear, half_width (m)


@dataclass
class FeasibilityResult:
    feasible: bool
    reason: str  # "goal reached", "unreachable", "start outside the map", "no free state at the goal"
    reached_states: int  # (heading, cell) states reached (a lower bound when it stopped at the goal)
    reached_cells: int  # cells reached at some heading (same caveat)
    iterations: int  # turn / drive alternations of the flood fill
    start_free: bool  # the start's own lattice state is free (else it was seeded anyway, see module doc)
    goal_states: int  # free states whose cell centre is within goal_radius of the goal
    inflate: float  # m the rectangle was grown by (discretisation + margin)
    seconds: float
    path: list[tuple[float, float, float]] | None = None  # with return_path: lattice poses start -> goal
    reached: np.ndarray | None = None  # with return_reached: (n_headings, H, W) bool

    def __bool__(self) -> bool:
        return self.feasible


# --------------------------------------------------------------------------- geometry


def rotation_sweep(body: Body, dtheta: float, samples: int = 400, steps: int = 9) -> float:
    """Largest distance (m) the rectangle reaches outside the union of its end poses while turning by ``dtheta``."""
    lf, lr, wh = body
    length, width = lf + lr, 2 * wh
    s = np.linspace(0.0, 1.0, samples, endpoint=False) * 2 * (length + width)
    bx = np.where(s < width, lf, np.where(s < width + length, lf - (s - width),
                                          np.where(s < 2 * width + length, -lr, -lr + (s - 2 * width - length))))
    by = np.where(s < width, -wh + s, np.where(s < width + length, wh,
                                               np.where(s < 2 * width + length, wh - (s - width - length), -wh)))
    worst = 0.0
    for phi in np.linspace(0.0, dtheta, steps)[1:-1]:
        c, sn = math.cos(phi), math.sin(phi)
        px, py = c * bx - sn * by, sn * bx + c * by  # perimeter at the intermediate heading
        d = np.full(px.shape, np.inf)
        for a in (0.0, dtheta):  # distance to each end rectangle (0 inside)
            ca, sa = math.cos(a), math.sin(a)
            qx, qy = ca * px + sa * py, -sa * px + ca * py
            dx = np.maximum(np.maximum(-lr - qx, qx - lf), 0.0)
            dy = np.maximum(np.abs(qy) - wh, 0.0)
            d = np.minimum(d, np.hypot(dx, dy))
        worst = max(worst, float(d.max()))
    return worst


def default_inflate(body: Body, res: float, n_headings: int) -> float:
    return 0.5 * res + rotation_sweep(body, 2 * math.pi / n_headings)


def footprint_kernel(body: Body, theta: float, res: float, inflate: float) -> np.ndarray:
    """uint8 (2r+1, 2r+1) kernel: 1 at cell offsets (di, dj) whose square overlaps the rectangle at heading
    ``theta`` (drive centre at the kernel centre) grown by ``inflate`` (rounded corners)."""
    lf, lr, wh = body
    reach = math.hypot(max(lf, lr), wh) + inflate + res
    r = int(math.ceil(reach / res)) + 1
    di, dj = np.mgrid[-r:r + 1, -r:r + 1]
    qx, qy = dj * res, di * res  # square centres (world frame, relative to the drive centre)
    h = res / 2
    c, s = math.cos(theta), math.sin(theta)
    a, b = (lf + lr) / 2, wh  # rectangle half extents along / across the heading
    cx, cy = c * (lf - lr) / 2, s * (lf - lr) / 2  # rectangle centre
    ux, uy = qx - cx, qy - cy
    # separating axis gaps (> 0: disjoint on that axis)
    gaps = np.stack([
        np.abs(ux) - (h + a * abs(c) + b * abs(s)),
        np.abs(uy) - (h + a * abs(s) + b * abs(c)),
        np.abs(c * ux + s * uy) - (a + h * (abs(c) + abs(s))),
        np.abs(-s * ux + c * uy) - (b + h * (abs(c) + abs(s))),
    ])
    overlap = gaps.max(axis=0) < 0.0
    # distance when disjoint: the nearest vertex of one to the other
    d = np.full(qx.shape, np.inf)
    for ex in (-h, h):  # square corners to the rectangle (body frame)
        for ey in (-h, h):
            px, py = qx + ex, qy + ey
            bx, by = c * px + s * py, -s * px + c * py
            dx = np.maximum(np.maximum(-lr - bx, bx - lf), 0.0)
            dy = np.maximum(np.abs(by) - wh, 0.0)
            d = np.minimum(d, np.hypot(dx, dy))
    for kx in (-lr, lf):  # rectangle corners to the squares
        for ky in (-wh, wh):
            wx, wy = c * kx - s * ky, s * kx + c * ky
            dx = np.maximum(np.abs(wx - qx) - h, 0.0)
            dy = np.maximum(np.abs(wy - qy) - h, 0.0)
            d = np.minimum(d, np.hypot(dx, dy))
    return (overlap | (d < inflate)).astype(np.uint8)


def cspace_free(grid: GridMap, body: Body, n_headings: int = 72, inflate: float | None = None) -> np.ndarray:
    """(n_headings, H, W) bool: the body (grown by ``inflate``) at heading bin h with its drive centre at the
    cell centre touches no occupied cell; the grid's border cells and everything outside are occupied."""
    import cv2

    if inflate is None:
        inflate = default_inflate(body, grid.res, n_headings)
    occ = np.asarray(grid.occ, dtype=bool).copy()
    occ[0, :] = occ[-1, :] = True  # the distance field implies a border of obstacle
    occ[:, 0] = occ[:, -1] = True
    src = occ.astype(np.uint8)
    out = np.empty((n_headings,) + occ.shape, dtype=bool)
    for h in range(n_headings):
        k = footprint_kernel(body, 2 * math.pi * h / n_headings, grid.res, inflate)
        blocked = cv2.dilate(src, k, borderType=cv2.BORDER_CONSTANT, borderValue=1)
        np.equal(blocked, 0, out=out[h])
    return out


# --------------------------------------------------------------------------- lattice lines


@dataclass(frozen=True)
class _Lines:
    """One heading's digital lines: ``cells`` (lines, steps) int32 flat cell indices, H * W where a line
    leaves the grid (a blocked sentinel), walked forward along axis 1; a cell's line is
    ``across - shift[along] + shift_max`` (across, along = i, j for an x-major heading, j, i otherwise)."""

    cells: np.ndarray
    x_major: bool
    shift: np.ndarray
    shift_max: int

    def line_of(self, g: np.ndarray, wid: int) -> np.ndarray:
        i, j = g // wid, g % wid
        if self.x_major:
            return i - self.shift[j] + self.shift_max
        return j - self.shift[i] + self.shift_max


@lru_cache(maxsize=8)
def _lines(shape: tuple[int, int], n_headings: int) -> tuple[_Lines, ...]:
    """Per heading, its digital lines (see :class:`_Lines`); every line holds at least one cell."""
    hgt, wid = shape
    out = []
    for h in range(n_headings):
        th = 2 * math.pi * h / n_headings
        c, s = math.cos(th), math.sin(th)
        x_major = abs(c) >= abs(s)
        if x_major:  # one cell per column
            along_n, across_n, fwd, slope = wid, hgt, c > 0, s / c
        else:  # one cell per row
            along_n, across_n, fwd, slope = hgt, wid, s > 0, c / s
        steps = np.arange(along_n) if fwd else np.arange(along_n - 1, -1, -1)
        shift = np.round(np.arange(along_n) * slope).astype(np.int64)
        smax = int(shift.max())
        n_lines = across_n + smax - int(shift.min())
        across = np.arange(n_lines)[:, None] + shift[steps][None, :] - smax
        along = np.broadcast_to(steps[None, :], across.shape)
        ok = (across >= 0) & (across < across_n)
        i, j = (across, along) if x_major else (along, across)
        cells = np.where(ok, i * wid + j, hgt * wid).astype(np.int32)
        cells.setflags(write=False)
        shift.setflags(write=False)
        out.append(_Lines(cells, x_major, shift, smax))
    return tuple(out)


def _close_forward(src: np.ndarray, free: np.ndarray, axis: int) -> np.ndarray:
    """Along ``axis``: every free cell with a source behind it and no blocked cell in between (sources pass)."""
    n = src.shape[axis]
    shape = [1] * src.ndim
    shape[axis] = n
    dt = np.int16 if n < 32767 else np.int32
    idx = np.arange(n, dtype=dt).reshape(shape)
    last_src = np.maximum.accumulate(np.where(src, idx, dt(-1)), axis=axis)
    last_blk = np.maximum.accumulate(np.where(free, dt(-1), idx), axis=axis)
    return src | (free & (last_src >= 0) & (last_src >= last_blk))


def _close(src: np.ndarray, free: np.ndarray, axis: int, both: bool) -> np.ndarray:
    out = _close_forward(src, free, axis)
    if both:
        rev = [slice(None)] * src.ndim
        rev[axis] = slice(None, None, -1)
        rev = tuple(rev)
        out |= _close_forward(src[rev], free[rev], axis)[rev]
    return out


def _close_turns(reached: np.ndarray, free: np.ndarray) -> np.ndarray:
    """(n, K): each column's headings joined to a reached one through free headings, around the circle."""
    n = reached.shape[0]
    r2 = np.concatenate([reached, reached])
    f2 = np.concatenate([free, free])
    out = _close(r2, f2, 0, True)
    return out[:n] | out[n:]


# --------------------------------------------------------------------------- the check


def feasibility(grid: GridMap, body: Body, start: tuple[float, float, float], goal_xy: tuple[float, float],
                goal_radius: float = 0.3, margin: float = 0.0, reverse: bool = False, n_headings: int = 72,
                inflate: float | None = None, stop_at_goal: bool = True, return_path: bool = False,
                return_reached: bool = False, free: np.ndarray | None = None) -> FeasibilityResult:
    """Whether the body can bring its drive centre within ``goal_radius`` of ``goal_xy`` from ``start``
    (x, y, yaw) driving forward only (or also backward with ``reverse``) and turning in place, without its
    footprint touching an occupied cell. See the module docstring for the lattice and its approximations.

    ``body`` = (l_front, l_rear, half_width). ``inflate`` (default: ``default_inflate``) grows the rectangle
    for the discretisation; ``margin`` is added on top. ``stop_at_goal=False`` floods the whole reachable
    set (its size is in the result). ``return_path`` puts one lattice motion to the goal in ``result.path``,
    ``return_reached`` the (n_headings, H, W) mask of reached states in ``result.reached``.
    ``free`` may pass a precomputed :func:`cspace_free` for this body, ``n_headings`` and total inflation
    (to check many episodes on one map).
    """
    t0 = time.perf_counter()
    body = tuple(float(b) for b in body)
    grow = (default_inflate(body, grid.res, n_headings) if inflate is None else float(inflate)) + margin
    hgt, wid = grid.shape
    ncell = hgt * wid
    if free is None:
        free = cspace_free(grid, body, n_headings, grow)
    if free.shape != (n_headings, hgt, wid):
        raise ValueError(f"free mask is {free.shape}, expected {(n_headings, hgt, wid)}")
    lines = _lines((hgt, wid), n_headings)
    # when each state was reached: 0 the start, 2 it - 1 by turning and 2 it by driving in iteration it
    stamp = np.full((n_headings, ncell + 1), -1, dtype=np.int32) if return_path else None

    def result(ok: bool, reason: str, reached=None, it: int = 0, start_free: bool = False, goal_states: int = 0):
        rs = int(reached[:, :ncell].sum()) if reached is not None else 0
        rc = int(reached[:, :ncell].any(axis=0).sum()) if reached is not None else 0
        path = None
        if ok and stamp is not None:
            path = _backtrack(stamp, goal, grid, lines, n_headings, reverse)
        mask = reached[:, :ncell].reshape(n_headings, hgt, wid) if (return_reached and reached is not None) else None
        return FeasibilityResult(ok, reason, rs, rc, it, start_free, goal_states, grow, time.perf_counter() - t0,
                                 path, mask)

    si, sj = grid.world_to_cell(start[0], start[1])
    si, sj = int(si), int(sj)
    if not (0 <= si < hgt and 0 <= sj < wid):
        return result(False, "start outside the map")
    h0 = int(round(float(start[2]) / (2 * math.pi / n_headings))) % n_headings
    g0 = si * wid + sj

    # goal cells: centres within goal_radius of the goal
    cx, cy = grid.cell_to_world(np.arange(hgt)[:, None], np.arange(wid)[None, :])
    goal = ((cx - goal_xy[0]) ** 2 + (cy - goal_xy[1]) ** 2 < goal_radius ** 2).ravel()  # as NavEnv: < radius
    goal_states = int(free.reshape(n_headings, ncell)[:, goal].sum())

    freef = np.zeros((n_headings, ncell + 1), dtype=bool)  # + a blocked sentinel cell
    freef[:, :ncell] = free.reshape(n_headings, ncell)
    reached = np.zeros_like(freef)
    start_free = bool(freef[h0, g0])
    reached[h0, g0] = True
    if stamp is not None:
        stamp[h0, g0] = 0
    if goal[g0]:
        return result(True, "goal reached", reached, 0, start_free, goal_states)
    if goal_states == 0:
        return result(False, "no free state at the goal", reached, 0, start_free, 0)

    cells = np.array([g0])  # cells with new states: close their turns
    found, it = False, 0
    while len(cells):
        it += 1
        # turn in place at the cells that changed
        a = reached[:, cells]
        b = _close_turns(a, freef[:, cells])
        hh, kk = np.nonzero(b & ~a)
        gg = cells[kk]
        reached[hh, gg] = True
        if stamp is not None:
            stamp[hh, gg] = 2 * it - 1
        if it == 1:  # the start drives on along its own heading too
            hh, gg = np.append(hh, h0), np.append(gg, g0)
        # drive along the lines through the new states, per heading
        order = np.argsort(hh, kind="stable")
        hh, gg = hh[order], gg[order]
        bounds = np.flatnonzero(np.diff(hh)) + 1
        new_cells = []
        for hs, gs in zip(np.split(hh, bounds), np.split(gg, bounds), strict=True):
            if len(hs) == 0:
                continue
            h = int(hs[0])
            rows = np.unique(lines[h].line_of(gs, wid))
            idx = lines[h].cells[rows]
            src = reached[h][idx]
            out = _close(src, freef[h][idx], 1, reverse)
            new = out & ~src
            if new.any():
                g_new = idx[new]
                reached[h, g_new] = True
                if stamp is not None:
                    stamp[h, g_new] = 2 * it
                new_cells.append(g_new)
        if not new_cells:
            break
        cells = np.unique(np.concatenate(new_cells))
        if stop_at_goal and goal[cells].any():
            found = True
            break
    if not found:
        found = bool(reached[:, :ncell][:, goal].any())
    return result(found, "goal reached" if found else "unreachable", reached, it, start_free, goal_states)


def _backtrack(stamp: np.ndarray, goal: np.ndarray, grid: GridMap, lines: tuple[_Lines, ...], n: int,
               reverse: bool) -> list[tuple[float, float, float]]:
    """Poses (x, y, yaw) from the start to the goal where the lattice motion switches between turning and
    driving, walking back from the earliest-reached goal state through states reached earlier."""
    hgt, wid = grid.shape
    ncell = hgt * wid
    st = stamp[:, :ncell]
    g_st = np.where(st[:, goal] >= 0, st[:, goal], np.iinfo(np.int32).max)
    hk, gk = np.unravel_index(int(np.argmin(g_st)), g_st.shape)
    h, g = int(hk), int(np.flatnonzero(goal)[gk])
    states = [(h, g)]
    while stamp[h, g] > 0:
        t = int(stamp[h, g])
        prev = None
        if t % 2:  # reached by turning: walk round the headings of this cell
            for d in (1, -1):
                k, s = h, -1
                for _ in range(n):
                    k = (k + d) % n
                    s = int(stamp[k, g])
                    if s != t:
                        break
                if 0 <= s < t:
                    prev = (k, g)
                    break
        else:  # reached by driving: walk back along the line (or forward, when reversing)
            ln = lines[h]
            row = ln.cells[int(ln.line_of(np.array([g]), wid)[0])]
            pos = int(np.flatnonzero(row == g)[0])
            for d in ((-1, 1) if reverse else (-1,)):
                k, s = pos, -1
                while 0 <= k + d < len(row):
                    k += d
                    s = int(stamp[h, row[k]])
                    if s != t:
                        break
                if 0 <= s < t:
                    prev = (h, int(row[k]))
                    break
        if prev is None:  # cannot happen for a consistent flood fill
            raise RuntimeError("feasibility path backtracking lost its way")
        h, g = prev
        states.append(prev)
    out = []
    for h, g in reversed(states):
        x, y = grid.cell_to_world(g // wid, g % wid)
        out.append((float(x), float(y), 2 * math.pi * h / n))
    return out


def path_clearance(grid: GridMap, body: Body, path: list[tuple[float, float, float]], start=None,
                   step: float = 0.01, turn_step: float = math.radians(1.0), perimeter: int | None = None) -> float:
    """Smallest footprint clearance (m; <= 0 = contact) that the simulator's contact test (72 perimeter
    samples on the distance field, as :meth:`navcore.cerebellum.world.BatchWorld.footprint_clearance`)
    sees along a continuous execution of a lattice ``path``: from ``start`` (x, y, yaw; default the path's
    first pose), a turn between two poses at one cell turns in place where the robot is, a drive turns to
    face the next pose (a small correction: lattice lines are staircases) and drives straight to it.
    ``perimeter`` samples the rectangle's perimeter more densely than the simulator does (its 72 points are
    up to 7 cm apart, so a cell corner can slip between them)."""
    from navcore.cerebellum.world import BatchWorld, footprint_samples, sample_edt

    x, y, yaw = start if start is not None else path[0]
    poses = [(x, y, yaw)]

    def turn_to(target: float) -> None:
        nonlocal yaw
        d = (target - yaw + math.pi) % (2 * math.pi) - math.pi
        k = max(1, int(math.ceil(abs(d) / turn_step)))
        poses.extend((x, y, yaw + d * f) for f in np.linspace(0.0, 1.0, k + 1)[1:])
        yaw = yaw + d

    for (ax, ay, _), (px, py, pyaw) in zip(path[:-1], path[1:], strict=True):
        if math.hypot(px - ax, py - ay) < 1e-9:  # a turn in place
            turn_to(pyaw)
            continue
        dist = math.hypot(px - x, py - y)
        if dist > 1e-9:
            turn_to(math.atan2(py - y, px - x))
            k = max(1, int(math.ceil(dist / step)))
            poses.extend((x + (px - x) * f, y + (py - y) * f, yaw) for f in np.linspace(0.0, 1.0, k + 1)[1:])
            x, y = px, py
    pose = np.array(poses)
    fractions = BatchWorld._PERIM if perimeter is None else np.linspace(0.0, 1.0, perimeter, endpoint=False)
    bx, by = footprint_samples(np.array([body], dtype=np.float64), fractions)  # (1, K + 1)
    c, sn = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
    wx = pose[:, :1] + c * bx - sn * by
    wy = pose[:, 1:2] + sn * bx + c * by
    edt = grid.ensure_edt()[None]
    clear = sample_edt(edt, np.array([grid.origin], dtype=np.float64), grid.res, wx[None], wy[None])
    return float(clear.min())


def feasible(grid: GridMap, body: Body, start: tuple[float, float, float], goal_xy: tuple[float, float],
             goal_radius: float = 0.3, margin: float = 0.0, reverse: bool = False, n_headings: int = 72,
             **kw) -> bool:
    """:func:`feasibility` as a bool."""
    return feasibility(grid, body, start, goal_xy, goal_radius, margin, reverse, n_headings, **kw).feasible


__all__ = ["FeasibilityResult", "feasibility", "feasible", "cspace_free", "footprint_kernel", "rotation_sweep",
           "default_inflate", "path_clearance"]
