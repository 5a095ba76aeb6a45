#!/usr/bin/env bash
# CLI tests: run the built tool the way a user does and check exit codes, files and messages.
# Usage: scripts/cli_test.sh path/to/form2fit
set -u
bin=${1:?usage: cli_test.sh path/to/form2fit}
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

check() {  # check "what" command...: the command must succeed
  local what=$1; shift
  if ! "$@" >"$tmp/out" 2>"$tmp/err"; then
    echo "FAIL: $what: exit $? from: $*"; sed 's/^/  | /' "$tmp/err" | tail -5; failures=$((failures + 1))
  fi
}
fails_with() {  # fails_with "what" "expected stderr text" command...: must fail with one stderr line containing the text
  local what=$1 text=$2; shift 2
  if "$@" >"$tmp/out" 2>"$tmp/err"; then
    echo "FAIL: $what: succeeded but should have failed: $*"; failures=$((failures + 1)); return
  fi
  if ! grep -qF -- "$text" "$tmp/err" || [ "$(wc -l <"$tmp/err")" -ne 1 ]; then
    echo "FAIL: $what: expected one stderr line containing '$text', got:"; sed 's/^/  | /' "$tmp/err" | head -5
    failures=$((failures + 1))
  fi
}
contains() {  # contains "what" file text
  grep -qF -- "$3" "$2" || { echo "FAIL: $1: '$3' not in output"; head -20 "$2" | sed 's/^/  | /'; failures=$((failures + 1)); }
}

# Help for every command.
for cmd in "" "kits" "kits list" "kits show" "kits make" "scene" "scene render" "scene run" "heightmap" "demo"; do
  check "--help of '$cmd'" $bin $cmd --help
done

# Kit library.
check "kits list" $bin kits list
contains "kits list" "$tmp/out" "zoo-animals"
check "kits list --json" $bin kits list --json
contains "kits list --json" "$tmp/out" '"name": "deodorants"'
check "kits show" $bin kits show deodorants
contains "kits show" "$tmp/out" "layer 1"

# Bad kit files: one line naming file and field, non-zero exit.
printf '{"name": "bad", "plate": {"size_mm": [100, 70], "thickness_mm": -3}, "objects": {}, "slots": []}' >"$tmp/bad.json"
fails_with "bad kit thickness" "$tmp/bad.json: plate.thickness_mm: must be > 0, got -3" $bin kits show "$tmp/bad.json"
printf '{"name": "bad", "plate": {"size_mm": [100, 70], "thickness_mm": 20}, ' >"$tmp/trunc.json"
fails_with "truncated kit file" "$tmp/trunc.json: not valid JSON" $bin kits show "$tmp/trunc.json"
fails_with "missing kit file" "$tmp/none.json: kit file not found" $bin scene run --kit "$tmp/none.json"
fails_with "unknown kit name" "unknown kit 'no-such-kit'" $bin scene run --kit no-such-kit
fails_with "unknown policy" "--policy: unknown policy 'smart'" $bin scene run --kit tape-runner --policy smart

# kits make on meshes: an OBJ with groups and quads, a binary STL with a through hole.
check "kits make" $bin kits make --objects "$root/kits/meshes/bracket.obj" "$root/kits/meshes/hexnut.stl" --out "$tmp/made.json"
contains "kits make" "$tmp/out" "2 objects"
check "oracle on the made kit" $bin scene run --kit "$tmp/made.json" --trials 2 --json
contains "oracle on the made kit" "$tmp/out" '"success_rate": 1.0'
fails_with "kits make with a missing mesh" "$tmp/nope.obj" $bin kits make --objects "$tmp/nope.obj" --out "$tmp/x.json"
fails_with "kits make with huge parts" "does not fit" $bin kits make --objects "$root/kits/meshes/bracket.obj" --units m --out "$tmp/x.json"
check "kits make into a new folder" $bin kits make --objects "$root/kits/meshes/hexnut.stl" --out "$tmp/new/folder/made.json"
check "the kit made in a new folder loads" $bin kits show "$tmp/new/folder/made.json"

# scene render writes sensor files, heightmaps and ground truth; heightmap reads them back.
check "scene render" $bin scene render --kit fruits --seated --seed 3 --out "$tmp/render"
for f in truth_labels.png preview.png intensity.png depth.png camera.json heightmap_gray.png heightmap_depth.png heightmap_depth.json kit_gray.png kit_depth.png kit_depth.json object_gray.png object_depth.png object_depth.json scene.json scene.xml; do
  [ -s "$tmp/render/$f" ] || { echo "FAIL: scene render did not write $f"; failures=$((failures + 1)); }
done
contains "scene.json" "$tmp/render/scene.json" '"assembled": true'
contains "camera.json carries the sensor profile (structured-light by default)" "$tmp/render/camera.json" '"name": "structured-light"'
check "scene render, ideal sensor" $bin scene render --kit tape-runner --seed 3 --sensor ideal --out "$tmp/render_ideal"
contains "camera.json of the ideal sensor" "$tmp/render_ideal/camera.json" '"name": "ideal"'
printf '{"base": "structured-light", "depth_noise_mm": 0.8}' >"$tmp/my_sensor.json"
check "scene render, a sensor file" $bin scene render --kit tape-runner --seed 3 --sensor "$tmp/my_sensor.json" --out "$tmp/render_mine"
contains "camera.json of a sensor file" "$tmp/render_mine/camera.json" '"depth_noise_mm": 0.8'
fails_with "unknown sensor" "--sensor: unknown sensor 'kinect'" $bin scene render --kit tape-runner --sensor kinect --out "$tmp/r3"
printf '{"depth_noise_mm": -1}' >"$tmp/bad_sensor.json"
fails_with "bad sensor file" "$tmp/bad_sensor.json: depth_noise_mm: must be in [0, 50] mm, got -1" $bin scene render --kit tape-runner --sensor "$tmp/bad_sensor.json" --out "$tmp/r4"
contains "camera.json's depth unit (0.1 mm)" "$tmp/render/camera.json" '"depth_unit_m": 0.0001'
contains "the heightmap's depth unit (0.1 mm)" "$tmp/render/heightmap_depth.json" '"depth_unit_m": 0.0001'
check "heightmap from captured files" $bin heightmap --frame "$tmp/render" --out "$tmp/hm"
for f in kit_depth.png kit_depth.json; do
  [ -s "$tmp/hm/$f" ] || { echo "FAIL: heightmap did not write $f"; failures=$((failures + 1)); }
done
fails_with "heightmap of a missing frame" "$tmp/nothing" $bin heightmap --frame "$tmp/nothing" --out "$tmp/hm2"
fails_with "kit pose in the object half" "outside the kit half" $bin scene render --kit tape-runner --kit-pose 200,0,0 --out "$tmp/r2"
fails_with "malformed kit pose" "--kit-pose 'abc'" $bin scene render --kit tape-runner --kit-pose abc --out "$tmp/r2"

# scene run: JSON for scripts, deterministic for a seed.
check "scene run --json" $bin scene run --kit tape-runner,black-floss --policy oracle --trials 2 --seed 4 --json
for key in '"success_rate"' '"trials": 2' '"per_object"' '"k1:black-floss/floss#0"' '"ci95"' '"sensor": "structured-light"' '"policy": "oracle"'; do contains "scene run --json" "$tmp/out" "$key"; done
cp "$tmp/out" "$tmp/run1.json"
check "scene run again" $bin scene run --kit tape-runner,black-floss --policy oracle --trials 2 --seed 4 --json
grep -v '"seconds"' "$tmp/run1.json" >"$tmp/a"; grep -v '"seconds"' "$tmp/out" >"$tmp/b"
cmp -s "$tmp/a" "$tmp/b" || { echo "FAIL: scene run is not repeatable for a seed"; failures=$((failures + 1)); }
fails_with "zero trials" "--trials: must be >= 1" $bin scene run --kit tape-runner --trials 0

# Collection and the dataset check.
check "collect" $bin collect --kit tape-runner --sequences 2 --seed 3 --out "$tmp/ds" --json
for key in '"sequences": 2' '"steps": 2' '"resets_by_rewind"'; do contains "collect --json" "$tmp/out" "$key"; done
check "data check" $bin data check "$tmp/ds" --json
contains "data check" "$tmp/out" '"valid": true'
fails_with "collect into an existing dataset" "already holds a dataset" $bin collect --kit tape-runner --sequences 2 --out "$tmp/ds"
check "collect --resume adds sequences" $bin collect --kit tape-runner --sequences 3 --seed 3 --out "$tmp/ds" --resume --json
contains "collect --resume" "$tmp/out" '"sequences": 1'
fails_with "data check of a missing folder" "$tmp/none: no such dataset folder" $bin data check "$tmp/none"
rm "$tmp/ds/seq_000000/step_00/after_depth.png"
fails_with "data check of a damaged dataset" "problem(s) found" $bin data check "$tmp/ds"
# Sharded over two "machines", merged, it is the one-machine dataset.
check "collect --shard 0/2" $bin collect --kit tape-runner --sequences 3 --seed 3 --shard 0/2 --out "$tmp/sh0" --json
contains "collect --shard" "$tmp/out" '"sequences": 2'
check "collect --shard 1/2" $bin collect --kit tape-runner --sequences 3 --seed 3 --shard 1/2 --out "$tmp/sh1"
fails_with "data merge with a shard missing" "shard 1/2 is missing" $bin data merge "$tmp/sh0" --out "$tmp/merged"
fails_with "collect --shard 2/2" "--shard '2/2': expected I/N" $bin collect --kit tape-runner --sequences 3 --shard 2/2 --out "$tmp/sh2"
check "data merge" $bin data merge "$tmp/sh0" "$tmp/sh1" --out "$tmp/merged" --json
contains "data merge" "$tmp/out" '"sequences": 3'
check "data check of the merged shards" $bin data check "$tmp/merged" --json
contains "data check of the merged shards" "$tmp/out" '"valid": true'
$bin collect --kit tape-runner --sequences 3 --seed 3 --out "$tmp/unsharded" > /dev/null 2>&1
diff -r "$tmp/merged" "$tmp/unsharded" > /dev/null || { echo "FAIL: the merged shards differ from the one-machine dataset"; failures=$((failures + 1)); }
for cmd in collect "data check" "data merge"; do check "--help of '$cmd'" $bin $cmd --help; done

# Training (a few steps of a tiny run; the learning itself is measured in docs/RESULTS.md).
check "collect for training" $bin collect --kit black-floss --sequences 10 --seed 5 --out "$tmp/floss"
check "train" $bin train --data "$tmp/floss" --out "$tmp/model" --steps 2 --threads 2 --json
for key in '"format": "form2fit-model"' '"suction"' '"rotation_within_one"' '"commit"'; do contains "train --json" "$tmp/out" "$key"; done
for f in model.json suction.pt place.pt matching.pt train_log.csv; do
  [ -s "$tmp/model/$f" ] || { echo "FAIL: train did not write $f"; failures=$((failures + 1)); }
done
contains "train recasts shadows by default" "$tmp/model/model.json" '"recast_shadows": true'
check "train --no-recast-shadows" $bin train --data "$tmp/floss" --out "$tmp/model_flat" --nets place --steps 1 --threads 2 --no-recast-shadows
contains "train --no-recast-shadows in model.json" "$tmp/model_flat/model.json" '"recast_shadows": false'
check "model diff of a model with itself" $bin model diff "$tmp/model" "$tmp/model"
contains "model diff" "$tmp/out" "relative L2 0  max |difference| 0"
fails_with "model diff against a missing model" "$tmp/none/model.json: no such file" $bin model diff "$tmp/model" "$tmp/none"
check "train the matching loss's options" $bin train --data "$tmp/floss" --out "$tmp/model_loss" --nets matching --steps 1 --threads 2 \
  --placement-temperature 0.125 --placement-anchors 3 --placement-radius 12 --lr-schedule cosine --mined-winners 2 --json
for key in '"placement_temperature": 0.125' '"placement_anchors": 3' '"placement_radius": 12' '"lr_schedule": "cosine"' '"mined_winners": 2'; do contains "train's loss options in model.json" "$tmp/model_loss/model.json" "$key"; done
fails_with "train with an unknown schedule" "--lr-schedule" $bin train --data "$tmp/floss" --out "$tmp/m6" --lr-schedule linear
fails_with "train with too many mined winners" "--mined-winners: must be 0 to 64" $bin train --data "$tmp/floss" --out "$tmp/m7" --mined-winners 100
fails_with "train with a zero temperature" "--placement-temperature" $bin train --data "$tmp/floss" --out "$tmp/m5" --placement-temperature 0
check "model check" $bin model check "$tmp/model" --data "$tmp/floss" --json
contains "model check" "$tmp/out" '"matching"'
fails_with "train into an existing model" "use --resume or another --out" $bin train --data "$tmp/floss" --out "$tmp/model" --steps 2
fails_with "train on a missing dataset" "$tmp/none/manifest.json" $bin train --data "$tmp/none" --out "$tmp/m2" --steps 2
fails_with "train with an unknown profile" "--profile: unknown profile" $bin train --data "$tmp/floss" --out "$tmp/m3" --profile big
fails_with "train with an unknown network" "--nets: unknown network" $bin train --data "$tmp/floss" --out "$tmp/m4" --nets grasp
printf '{"format": "form2fit-model"}' >"$tmp/model/model.json"
fails_with "model check of a broken model" "model.json: version: missing" $bin model check "$tmp/model" --data "$tmp/floss"
for cmd in train "model check" "model diff"; do check "--help of '$cmd'" $bin $cmd --help; done

# learn: a kit to a model in one command (tiny: 2 sequences, 2 steps per network, 1 trial per planner).
check "learn" $bin learn --kit tape-runner --out "$tmp/learned" --sequences 2 --steps 2 --eval-trials 1 --workers 1
for key in "## learn: \`tape-runner\`" "| paper |" "| full |" "matching 2 steps"; do contains "learn" "$tmp/out" "$key"; done
for f in learn.json model.json matching.pt evaluation.json data/manifest.json; do
  [ -s "$tmp/learned/$f" ] || { echo "FAIL: learn did not write $f"; failures=$((failures + 1)); }
done
check "learn again: every stage already done" $bin learn --kit tape-runner --out "$tmp/learned" --sequences 2 --steps 2 --eval-trials 1 --workers 1
fails_with "learn with other options into the same folder" "$tmp/learned/learn.json: options.sequences" $bin learn --kit tape-runner --out "$tmp/learned" --sequences 3 --steps 2 --eval-trials 1
fails_with "learn on a test seed" "--seed: 1000 is a test seed" $bin learn --kit tape-runner --out "$tmp/l2" --seed 1000
fails_with "learn on an unknown kit" "unknown kit 'no-such-kit'" $bin learn --kit no-such-kit --out "$tmp/l3"
check "--help of 'learn'" $bin learn --help

# The demo (the README's main command), on one kit to keep the test short.
check "demo" $bin demo --kit tape-runner --trials 1 --sequences 3 --steps 2 --out "$tmp/demo"
for key in "Form2Fit, full planner" "Form2Fit, paper's planner" "oracle (ground truth), same trials and judge" "sensor structured-light"; do contains "demo" "$tmp/out" "$key"; done
for f in scene/preview.png assembly/step_00_plan.png assembly/step_00_maps.png model/model.json data/manifest.json; do
  [ -s "$tmp/demo/$f" ] || { echo "FAIL: demo did not write $f"; failures=$((failures + 1)); }
done

# Planning on logged files (as on a real cell) and the success protocol.
check "scene render, loose objects" $bin scene render --kit tape-runner --seed 4 --out "$tmp/loose"
check "plan on a captured heightmap" $bin plan --model "$tmp/demo/model" --heightmap "$tmp/loose" --out "$tmp/plan" --json
for key in '"theta_deg"' '"p_W_mm"' '"rotation_index"'; do contains "plan --json" "$tmp/out" "$key"; done
[ -s "$tmp/plan/plan.png" ] || { echo "FAIL: plan did not write plan.png"; failures=$((failures + 1)); }
fails_with "plan with nothing to pick (all objects seated)" "the planner found no candidate" \
  $bin plan --model "$tmp/demo/model" --heightmap "$tmp/render"
fails_with "plan with a missing model" "$tmp/nomodel/model.json: no such file" $bin plan --model "$tmp/nomodel" --heightmap "$tmp/render"
# The GPU path: on a CPU-only libtorch (Debian's), --device cuda is refused in one line.
if ! $bin plan --model "$tmp/demo/model" --heightmap "$tmp/loose" --device cuda > /dev/null 2>&1; then
  fails_with "plan --device cuda without CUDA" "--device: cuda: this libtorch has no CUDA support" \
    $bin plan --model "$tmp/demo/model" --heightmap "$tmp/loose" --device cuda
fi
fails_with "plan --device tpu" '--device: unknown device "tpu"' $bin plan --model "$tmp/demo/model" --heightmap "$tmp/loose" --device tpu
check "eval success" $bin eval success --model "$tmp/demo/model" --kit tape-runner --trials 1 --json
for key in '"success_rate"' '"per_object"' '"trials": 1' '"commit"' '"paper_success_rate": 0.9' '"ci95"' '"seed": 1000' '"held_out": true' \
  '"sensor": "structured-light"' '"planner": "full"' "\"model\": \"$tmp/demo/model\""; do contains "eval success --json" "$tmp/out" "$key"; done
check "eval success, the paper's planner, ideal sensor" $bin eval success --model "$tmp/demo/model" --kit tape-runner --trials 1 --planner paper --sensor ideal --json
for key in '"planner": "paper"' '"sensor": "ideal"' '"pose_fit": false'; do contains "eval success --planner paper" "$tmp/out" "$key"; done
check "eval success, one override" $bin eval success --model "$tmp/demo/model" --kit tape-runner --trials 1 --no-shape-fit --json
contains "eval success --no-shape-fit" "$tmp/out" '"planner": "custom"'
fails_with "unknown planner" "--planner: unknown planner 'best' (known: paper, full)" $bin eval success --model "$tmp/demo/model" --kit tape-runner --planner best
check "plan, the paper's planner" $bin plan --model "$tmp/demo/model" --heightmap "$tmp/loose" --planner paper --json
contains "plan --planner paper" "$tmp/out" '"planner": "paper"'
cp "$tmp/out" "$tmp/paper_plan.json"
fails_with "plan --pick on the kit half" "--pick: (10, 5) is not a cell of the object half" \
  $bin plan --model "$tmp/demo/model" --heightmap "$tmp/loose" --pick 10,5
# The paper plan's own pick alone: the same plan.
pick=$(/usr/bin/python3 -c "import json,sys; p=json.load(open(sys.argv[1]))['p_rc']; print(f'{int(p[0])},{int(p[1])}')" "$tmp/paper_plan.json")
check "plan --pick" $bin plan --model "$tmp/demo/model" --heightmap "$tmp/loose" --planner paper --pick "$pick" --json
contains "plan --pick" "$tmp/out" '"pick_candidates": 1'
# (Equal up to the float rounding of the search's matrix products, whose shapes differ.)
/usr/bin/python3 -c "import json,sys; a,b=(json.load(open(f)) for f in sys.argv[1:]); sys.exit(max(abs(x-y) for x,y in zip(a['q_rc'],b['q_rc'])) > 0.05 or abs(a['theta_deg']-b['theta_deg']) > 0.05)" \
  "$tmp/paper_plan.json" "$tmp/out" || { echo "FAIL: plan --pick at the plan's own pick moved the place or the turn"; failures=$((failures + 1)); }
for cmd in plan "eval success" inspect; do check "--help of '$cmd'" $bin $cmd --help; done
# inspect: its sources are checked before it serves.
fails_with "inspect on a missing dataset" "--data: $tmp/none: not a folder" $bin inspect --data "$tmp/none" --port 0
fails_with "inspect with a missing model" "$tmp/nomodel/model.json: no such file" $bin inspect --model "$tmp/nomodel" --port 0
fails_with "inspect with an unknown kit" "unknown kit 'no-such-kit'" $bin inspect --kit no-such-kit --port 0
fails_with "inspect on a port that is not one" "--port: 70000 is not a port" $bin inspect --port 70000

# Pose accuracy (Table I) and the descriptor pictures, small.
check "eval add-auc" $bin eval add-auc --model "$tmp/demo/model" --kit tape-runner --sequences 2 --out "$tmp/add" --json
for key in '"form2fit"' '"orb_pe"' '"auc"' '"flips"' '"mean"' '"commit"' '"paper"' '"sensor": "structured-light"' '"form2fit_shape_fit"'; do contains "eval add-auc --json" "$tmp/out" "$key"; done
for f in add_auc.json add_curves.png tape-runner/steps.json tape-runner/data/manifest.json; do
  [ -s "$tmp/add/$f" ] || { echo "FAIL: eval add-auc did not write $f"; failures=$((failures + 1)); }
done
fails_with "add-auc with one model for two kits of two models" "--model: give one model or one per kit" \
  $bin eval add-auc --model "$tmp/demo/model,$tmp/demo/model,$tmp/demo/model" --kit tape-runner,black-floss --out "$tmp/add2"
fails_with "add-auc with no sequences" "--sequences: must be >= 1" $bin eval add-auc --model "$tmp/demo/model" --kit tape-runner --sequences 0 --out "$tmp/add3"
check "eval tsne" $bin eval tsne --model "$tmp/demo/model" --kit tape-runner --turns 2 --max-points 200 --out "$tmp/tsne" --json
contains "eval tsne --json" "$tmp/out" '"kl_divergence"'
for f in tsne.png tsne_points.csv tsne.json; do
  [ -s "$tmp/tsne/$f" ] || { echo "FAIL: eval tsne did not write $f"; failures=$((failures + 1)); }
done
fails_with "tsne with a missing model" "$tmp/nomodel/model.json: no such file" $bin eval tsne --model "$tmp/nomodel" --kit tape-runner --out "$tmp/tsne2"
fails_with "tsne with no turns" "--turns: must be >= 1" $bin eval tsne --model "$tmp/demo/model" --kit tape-runner --turns 0 --out "$tmp/tsne3"
for cmd in "eval add-auc" "eval tsne"; do check "--help of '$cmd'" $bin $cmd --help; done

# paper_tables.sh refuses an output folder another run holds (it would write the same files).
mkdir -p "$tmp/tables"
flock "$tmp/tables/.lock" sleep 60 &
holder=$!
for _ in $(seq 300); do flock -n "$tmp/tables/.lock" true || break; sleep 0.1; done  # until the holder has it
# (an unknown sensor, so that a run let through by mistake fails in seconds instead of running the tables)
fails_with "paper_tables.sh into a folder in use" "$tmp/tables is in use by another run" \
  "$root/scripts/paper_tables.sh" --out "$tmp/tables" --sensors no-such-sensor --trials 1
kill $holder 2>/dev/null; wait $holder 2>/dev/null

if [ $failures -gt 0 ]; then echo "cli_test: $failures failure(s)"; exit 1; fi
echo "cli_test: all checks passed"
