#!/usr/bin/env bash
# The installed tree works on its own: `cmake --install` into a temporary prefix, moved elsewhere
# (relocatable), run from outside the source tree; examples/plan_heightmap configures and builds
# against it with find_package(form2fit) and plans the same step as `form2fit plan`, and so does
# the installed Python package.
# Usage: scripts/install_test.sh BUILD_DIR
set -euo pipefail
build=$(cd "${1:?usage: install_test.sh BUILD_DIR}" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap '[ -n "${KEEP_TMP:-}" ] || rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
unset FORM2FIT_DATA FORM2FIT_KITS
# One thread for the tool, the example and the package alike: libtorch's sums depend on the
# thread count, and the tape's pairs along its length tie to 2e-5 in descriptor distance (the same
# action, picked and placed a few millimetres further along), so each program's own default
# (every core, or libtorch's choice) can flip which one wins.
export OMP_NUM_THREADS=1

cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log" || { tail -5 "$tmp/install.log"; fail "cmake --install"; }
mv "$tmp/prefix" "$tmp/moved"
p=$tmp/moved
cd "$tmp"
for f in bin/form2fit include/form2fit/planning/planner.h lib/python3/dist-packages/form2fit/__init__.py lib/python3/dist-packages/form2fit/_core.pyi lib/cmake/form2fit/form2fitConfig.cmake \
         share/form2fit/kits/fruits.json share/form2fit/kits/meshes/bracket.obj share/form2fit/models/tape-runner/model.json; do
  [ -e "$p/$f" ] || fail "installed tree has no $f"
done
[ ! -e "$p/include/form2fit/apps" ] && [ ! -e "$p/include/form2fit/planning/test" ] || fail "CLI or test headers installed"

"$p/bin/form2fit" --version | grep -q "^form2fit [0-9.]* (commit " || fail "--version: $("$p/bin/form2fit" --version)"
"$p/bin/form2fit" kits list > kits.txt || fail "installed kits list"
grep -q "zoo-animals" kits.txt || fail "installed kits list: no zoo-animals"
"$p/bin/form2fit" kits show novel-bracket > /dev/null || fail "installed kits show novel-bracket (meshes beside the kits)"
"$p/bin/form2fit" scene render --kit tape-runner --seed 3 --out scene > /dev/null || fail "installed scene render"
"$p/bin/form2fit" plan --model tape-runner --heightmap scene --json > tool.json || fail "installed plan --model tape-runner"

cmake -S "$root/examples/plan_heightmap" -B example -DCMAKE_PREFIX_PATH="$p" -DCMAKE_BUILD_TYPE=Release > example.log 2>&1 \
  || { tail -20 example.log; fail "configure examples/plan_heightmap against the installed tree"; }
cmake --build example -j2 >> example.log 2>&1 || { grep -E "error" -A3 example.log | head -20; fail "build examples/plan_heightmap"; }
example/plan_heightmap "$p/share/form2fit/models/tape-runner" scene > example.txt || fail "plan_heightmap with a model folder"
FORM2FIT_DATA="$p/share/form2fit" example/plan_heightmap tape-runner scene > example_by_name.txt || fail "plan_heightmap tape-runner"
cmp -s example.txt example_by_name.txt || fail "the model by name and by folder plan differently"
# The same step as the tool's: pick and place in millimetres to 0.1 mm, turn to 0.1 degree.
/usr/bin/python3 - tool.json example.txt <<'PY' || fail "plan_heightmap and form2fit plan disagree"
import json, re, sys
t = json.load(open(sys.argv[1]))
got = [float(x) for x in re.findall(r"-?[0-9]+\.[0-9]", open(sys.argv[2]).read())]
want = [t["p_W_mm"][0], t["p_W_mm"][1], t["q_W_mm"][0], t["q_W_mm"][1], t["theta_deg"]]
ok = len(got) == 5 and all(abs(a - b) <= 0.051 for a, b in zip(got, want))
print("tool", [round(w, 1) for w in want], "example", got)
sys.exit(0 if ok else 1)
PY
# The Python package of the moved tree finds the moved tree's kits and models, and plans the same
# step as the installed tool.
PYTHONPATH="$p/lib/python3/dist-packages" /usr/bin/python3 - tool.json scene "$p" <<'PY' || fail "the installed Python package"
import json, sys
import form2fit
assert form2fit.__file__.startswith(sys.argv[3]), form2fit.__file__
assert "zoo-animals" in form2fit.list_kits()
plan = form2fit.Model.load("tape-runner").plan(form2fit.Heightmap.read(sys.argv[2]))
want = json.load(open(sys.argv[1]))
assert max(abs(a - b) for a, b in zip(plan["p_W_mm"] + plan["q_W_mm"], want["p_W_mm"] + want["q_W_mm"])) < 1e-6, (plan["p_W_mm"], want["p_W_mm"])
PY
echo "install test: ok ($(cat example.txt))"
