"""How exact is the training world's lidar? Its ranges against a brute-force ray march, and its cost.

For random collision-free poses on the given maps (the bench's map specs), every beam of
``BatchWorld.scan`` (noise off) is compared with the range at which the ray first enters an
occupied cell, found by marching it in 1 mm steps. Prints JSON per map set: beams compared,
how many read short (a point in free space in front of the true hit: more than 2 mm short and
more than 1 mm off every occupied cell), how many read long (through an obstacle), how many end on
a cell corner the ray passes within a fraction of a millimetre (``corner_touches``: the cell walk and
the march disagree there, both right), the largest error of the others, and the median time of one
scan call for a batch of ``--batch`` robots (ms).

    .venv/bin/python benchmarks/scan_exactness.py --maps house:0:10,procedural:100:200
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from navcore.cerebellum.bench import parse_maps  # noqa: E402
from navcore.cerebellum.maps import distance_field  # noqa: E402
from navcore.cerebellum.world import BatchWorld, ScanSpec  # noqa: E402
from navcore.embodiment import parse_body  # noqa: E402


def first_entry(occ: np.ndarray, res: float, origin, x: float, y: float, ang: np.ndarray, max_range: float,
                step: float = 0.001) -> np.ndarray:
    """Per beam: the range at which the ray first enters an occupied cell (or leaves the grid); inf if none."""
    t = np.arange(0.0, max_range, step)
    px = x + t[None, :] * np.cos(ang)[:, None]
    py = y + t[None, :] * np.sin(ang)[:, None]
    j = np.floor((px - origin[0]) / res).astype(np.int64)
    i = np.floor((py - origin[1]) / res).astype(np.int64)
    inside = (i >= 0) & (i < occ.shape[0]) & (j >= 0) & (j < occ.shape[1])
    hit = ~inside | occ[np.clip(i, 0, occ.shape[0] - 1), np.clip(j, 0, occ.shape[1] - 1)]
    first = np.where(hit.any(axis=1), hit.argmax(axis=1), -1)
    return np.where(first >= 0, t[np.maximum(first, 0)], np.inf)


def gap_to_occupied(occ: np.ndarray, res: float, origin, px: float, py: float) -> float:
    """Distance (m) from a point to the nearest occupied cell square among the 5 x 5 cells around it."""
    j0, i0 = int(math.floor((px - origin[0]) / res)), int(math.floor((py - origin[1]) / res))
    best = math.inf
    for i in range(i0 - 2, i0 + 3):
        for j in range(j0 - 2, j0 + 3):
            if 0 <= i < occ.shape[0] and 0 <= j < occ.shape[1] and not occ[i, j]:
                continue
            x0, y0 = origin[0] + j * res, origin[1] + i * res
            dx = max(x0 - px, 0.0, px - (x0 + res))
            dy = max(y0 - py, 0.0, py - (y0 + res))
            best = min(best, math.hypot(dx, dy))
    return best


def check(maps: str, poses: int, max_maps: int, batch: int, seed: int) -> dict:
    grids = parse_maps(maps, parse_body("go2"))[:max_maps]
    rng = np.random.default_rng(seed)
    spec = ScanSpec(noise=0.0)
    beams = short = long_ = corner = 0
    worst = 0.0
    times = []
    for g in grids:
        edt = distance_field(g.occ, g.res)
        free = np.argwhere(edt > 0.3)
        w = BatchWorld(batch, g.occ.shape, g.res, max_people=1, scan=spec)
        w.edt[:] = edt
        w.origin[:] = g.origin
        picks = free[rng.choice(len(free), batch * max(1, poses // batch))]
        for start in range(0, len(picks), batch):
            cells = picks[start:start + batch]
            w.pose[:, 0] = g.origin[0] + (cells[:, 1] + 0.5) * g.res
            w.pose[:, 1] = g.origin[1] + (cells[:, 0] + 0.5) * g.res
            w.pose[:, 2] = rng.uniform(-math.pi, math.pi, len(cells))
            t0 = time.perf_counter()
            ranges = w.scan()
            times.append((time.perf_counter() - t0) * 1000.0)
            for k in range(len(cells)):
                x, y, yaw = w.pose[k]
                truth = first_entry(g.occ, g.res, g.origin, x, y, yaw + w.beam_angles, spec.range)
                got = ranges[k]
                seen = np.isfinite(truth) | np.isfinite(got)
                got_c = np.where(np.isfinite(got), got, spec.range)
                tru_c = np.where(np.isfinite(truth), truth, spec.range)
                err = got_c - tru_c
                beams += int(seen.sum())
                long_ += int((seen & (err > 0.002)).sum())
                for b in np.flatnonzero(seen & (np.abs(err) > 0.002)):
                    # a reading short of the march that ends on an occupied cell's edge is a ray through a
                    # cell corner within a fraction of a millimetre (the cell walk steps into one of the two
                    # cells it touches, the march between them): it touches; only a point off every cell is
                    # a phantom
                    a = yaw + w.beam_angles[b]
                    hx, hy = x + got_c[b] * math.cos(a), y + got_c[b] * math.sin(a)
                    if err[b] < 0 and gap_to_occupied(g.occ, g.res, g.origin, hx, hy) < 0.001:
                        corner += 1
                        continue
                    short += int(err[b] < 0)
                    worst = max(worst, abs(float(err[b])))
    return {"maps": maps, "maps_used": len(grids), "poses": len(times) * batch, "beams": beams,
            "short_beams": short, "long_beams": long_, "corner_touches": corner, "max_error_m": round(worst, 4),
            "scan_ms_median": round(float(np.median(times)), 3), "batch": batch}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maps", default="house:0:10,procedural:100:200",
                    help="comma-separated map sets (house:A:B, procedural:A:B, rosmap:PATH.yaml)")
    ap.add_argument("--poses", type=int, default=48, help="poses per map")
    ap.add_argument("--max-maps", type=int, default=10, help="maps per set")
    ap.add_argument("--batch", type=int, default=16, help="robots per scan call (the bench steps 16 at once)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    out = [check(m, args.poses, args.max_maps, args.batch, args.seed) for m in args.maps.split(",") if m]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
