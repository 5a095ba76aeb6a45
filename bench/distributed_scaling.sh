#!/usr/bin/env bash
# Data-parallel training on this machine (docs/BENCHMARKS.md, "Data-parallel training"): one
# process with 2 threads against 2 ranks with 1 thread each (train --nprocs 2; batch statistics
# synchronised, and each rank's own with --batch-norm local), the same global batch of 4, at the cpu and paper profiles; images per second of each network's optimiser steps
# (validation and checkpoints excluded) and rank 0's share of that time in collectives.
# Usage: bench/distributed_scaling.sh path/to/form2fit
# The paper profile forwards 4 kit rotations per pair here (the cpu profile's), not its 20, so
# that a matching step takes seconds, not minutes; its map networks are as in the paper.
set -euo pipefail
bin=$(readlink -f "${1:?usage: distributed_scaling.sh path/to/form2fit}")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" collect --kit black-floss --sequences 10 --seed 5 --out "$tmp/data" > /dev/null 2>&1
report() {  # report LABEL MODEL
  /usr/bin/python3 - "$1" "$2/model.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[2]))
t = j["training"]
cells = []
for net in ("suction", "place", "matching"):
    n = t["per_net"][net]
    share = n.get("collective_share")
    cells.append("%s %.2f img/s%s" % (net, n["images_per_s"], "" if share is None else " (collectives %.0f%%)" % (100 * share)))
print("| %s | %s |" % (sys.argv[1], " | ".join(cells)))
PY
}
for profile in cpu paper; do
  if [ "$profile" = cpu ]; then steps=(--steps 30); else steps=(--steps 3 --rotations-per-pair 4); fi
  common=(--data "$tmp/data" --profile "$profile" "${steps[@]}" --valid-every 100000 --checkpoint-every 100000)
  OMP_NUM_THREADS=2 "$bin" train "${common[@]}" --threads 2 --batch 4 --out "$tmp/one_$profile" > /dev/null 2>&1
  report "$profile, 1 rank x 2 threads" "$tmp/one_$profile"
  OMP_NUM_THREADS=1 "$bin" train "${common[@]}" --threads 1 --batch 2 --nprocs 2 --out "$tmp/two_$profile" > /dev/null 2>&1
  report "$profile, 2 ranks x 1 thread" "$tmp/two_$profile"
  OMP_NUM_THREADS=1 "$bin" train "${common[@]}" --threads 1 --batch 2 --nprocs 2 --batch-norm local --out "$tmp/local_$profile" > /dev/null 2>&1
  report "$profile, 2 ranks x 1 thread, --batch-norm local" "$tmp/local_$profile"
done
