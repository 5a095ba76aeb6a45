#!/usr/bin/env python3
"""Numerical soak of the simulated cell (issue 17): many pick-and-place primitives across every
library kit under the structured-light sensor, with random and absurd actions, checking that the
physics stays sane and memory stays flat.

    PYTHONPATH=build/python /usr/bin/python3 bench/soak.py [--primitives 10000] [--seed 1]

Each primitive is, in turn: the oracle's action (an object into its slot); an object picked where
the oracle would and dropped anywhere over the table at any turn (onto other objects, kits, the
table's edge); the random policy's action; or an absurd one (any point over the table, a pick
height anywhere in the allowed range, a turn of up to a million radians). After each: no NaN in any object pose, no object
inside the table's top or outside the world, no MuJoCo warning; objects knocked off the table's edge rest on the
floor (sim/world.h kFloorDepth) and are counted apart (off_table, readings per primitive). Every 20 primitives a new episode (kit
pose, objects) on the next kit. Prints the counts and the resident size of the first and the last
thousand primitives.
"""
import argparse
import ctypes
import math
import random

import numpy as np

import form2fit


def resident_mib():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--primitives", type=int, default=10000)
parser.add_argument("--seed", type=int, default=1)
parser.add_argument("--episode-length", type=int, default=20)
parser.add_argument("--kits", default="", help="comma-separated library kits (default: every one)")
parser.add_argument("--trim", action="store_true",
                    help="return freed heap memory to the system (glibc malloc_trim) before each resident-size reading, "
                         "to tell memory the allocator keeps for reuse from memory still in use")
args = parser.parse_args()

rng = random.Random(args.seed)
kits = args.kits.split(",") if args.kits else form2fit.list_kits()
cells = {k: form2fit.Cell(k, seed=args.seed, sensor="structured-light") for k in kits}
x_min, y_min, x_max, y_max = form2fit.Workspace().bounds
counts = dict(primitives=0, oracle=0, dropped=0, random=0, absurd=0, sealed=0, nan=0, below_table=0, off_table=0, outside=0, warnings=0,
              episodes=0)
TABLE_HALF = (0.6, 0.45)  # sim/world.cc: the table's box; off it, objects fall to the floor (kFloorDepth)
libc = ctypes.CDLL("libc.so.6") if args.trim else None
rss = []
per_kit = {k: dict(warnings=0, below_table=0, off_table=0) for k in kits}
cell = None
for i in range(args.primitives):
    if i % args.episode_length == 0:
        kit = kits[(i // args.episode_length) % len(kits)]
        cell = cells[kit]
        cell.reset(counts["episodes"])
        counts["episodes"] += 1
        warnings_before = 0
    kind = ("oracle", "dropped", "random", "absurd")[i % 4]
    action = cell.oracle_action() if kind in ("oracle", "dropped") else None
    if kind in ("oracle", "dropped") and action is None:
        kind = "random"  # the kits are full
    if kind == "dropped":
        action = {**action, "place": (rng.uniform(x_min, x_max), rng.uniform(y_min, y_max), 0.0), "theta": rng.uniform(-math.pi, math.pi)}
    elif kind == "random":
        action = cell.random_action()
    elif kind == "absurd":
        action = {"pick": (rng.uniform(x_min, x_max), rng.uniform(y_min, y_max), rng.uniform(-0.01, 0.3)),
                  "place": (rng.uniform(x_min, x_max), rng.uniform(y_min, y_max), rng.uniform(-1, 1)),
                  "theta": rng.uniform(-1e6, 1e6)}
    counts[kind] += 1
    out = cell.step(action)
    counts["primitives"] += 1
    counts["sealed"] += out["sealed"]
    for X in cell.object_poses:
        p = X[:3, 3]
        if not np.isfinite(X).all():
            counts["nan"] += 1
        elif p[2] < -0.005 and (abs(p[0]) > TABLE_HALF[0] or abs(p[1]) > TABLE_HALF[1]):
            counts["off_table"] += 1  # fell off the table's edge onto the floor: allowed, but counted
            per_kit[kit]["off_table"] += 1
        elif p[2] < -0.005:
            counts["below_table"] += 1  # inside the table's top: a penetration
            per_kit[kit]["below_table"] += 1
        elif abs(p[0]) > 2 or abs(p[1]) > 2 or p[2] > 2:
            counts["outside"] += 1
    w = cell.mujoco_warnings
    counts["warnings"] += w - warnings_before
    per_kit[kit]["warnings"] += w - warnings_before
    warnings_before = w
    if libc:
        libc.malloc_trim(0)
    rss.append(resident_mib())
first, last = np.mean(rss[:1000]), np.mean(rss[-1000:])
print(counts)
print({k: v for k, v in per_kit.items() if any(v.values())})
print(f"resident size: first 1000 primitives {first:.1f} MiB, last 1000 {last:.1f} MiB ({(last / first - 1) * 100:+.1f}%); "
      "by thousand: " + " ".join(f"{np.mean(rss[k:k + 1000]):.0f}" for k in range(0, len(rss), 1000)))
