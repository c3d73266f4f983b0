"""Simulator benchmark: a 5-minute LiDAR log end to end (median of runs), and the ray caster against
fixed-step ray marching on the same rays in the same process (the baseline)."""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import numpy as np

from . import floorplan, simulate
from .raycast import RayCaster, march_reference


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=300.0)
    args = ap.parse_args(argv)

    times = []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            cfg = simulate.SimConfig(world="procedural:office:1", sensor="lidar", seed=1,
                                     duration_s=args.duration, furniture=True)
            t0 = time.perf_counter()
            simulate.run(cfg, tmp, progress=False)
            times.append(time.perf_counter() - t0)
    print(f"bench-sim: {args.duration:.0f} s LiDAR log (office, furniture): median {statistics.median(times):.2f} s "
          f"over {args.repeats} runs ({args.duration / statistics.median(times):.0f}x real time)")

    world = floorplan.generate("office", 1, furniture=True).full
    rc = RayCaster(world)
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(world.grid == 0)
    pick = rng.integers(0, rows.size, 200)
    xy = world.cell_to_world(np.stack([cols[pick] + 0.5, rows[pick] + 0.5], axis=1))
    ang = rng.uniform(-np.pi, np.pi, 200)
    fast, slow = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        got = rc.cast(xy[:, 0], xy[:, 1], ang, 12.0).range_m
        fast.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        ref = np.array([march_reference(world, x, y, a, 12.0) for (x, y), a in zip(xy, ang)])
        slow.append(time.perf_counter() - t0)
    agree = np.mean(np.isclose(got, ref, atol=world.resolution / 20 + 1e-9) | (np.isinf(got) & np.isinf(ref)))
    big = np.repeat(xy, 2000, axis=0), np.repeat(ang, 2000)
    t0 = time.perf_counter()
    rc.cast(big[0][:, 0], big[0][:, 1], big[1], 12.0)
    rate = len(big[1]) / (time.perf_counter() - t0)
    print(f"bench-sim: ray caster {rate / 1e6:.2f} M rays/s (400k rays); on 200 rays median "
          f"{statistics.median(fast) * 1e3:.2f} ms vs fixed-step marching {statistics.median(slow) * 1e3:.0f} ms: "
          f"{statistics.median(slow) / statistics.median(fast):.0f}x faster, {agree * 100:.1f}% equal ranges")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
