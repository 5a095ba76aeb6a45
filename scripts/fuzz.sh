#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang 14, ASan + UBSan) into build-sanitize/, makes their
# seeds from testdata/, the kit library and files the tool itself writes, and runs each target.
#
#   scripts/fuzz.sh [--seconds S] [--targets kit,mesh,...] [--runs N] [--seed K]
#       every target for S seconds (default 60), or N inputs each (--runs), libFuzzer's random
#       seed K (default: a new one each run; CI fixes it, so that its mutations repeat); the corpus grows in
#       build-sanitize/fuzz/corpus/TARGET (kept between runs), findings land in
#       build-sanitize/fuzz/findings/ and the run fails. Prints a table: target, inputs run,
#       seconds, inputs per second, corpus size, result.
#   scripts/fuzz.sh --replay TARGET --build DIR
#       runs TARGET's regression inputs (fuzz/regressions/TARGET/*) once each (ctest fuzz_regressions_*).
#
# Needs build/form2fit (scripts/setup.sh) for the seeds it writes (scene render, collect).
# Limits: an input running over 1 s (plan: 3 s) is a hang, over 2 GiB resident an out-of-memory
# finding.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

seconds=60
runs=""
targets="kit,mesh,frame,plan,dataset,model"
replay=""
fuzz_seed=""
bdir="$root/build-sanitize"
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --targets) targets="$2"; shift 2 ;;
    --seed) fuzz_seed="$2"; shift 2 ;;
    --replay) replay="$2"; shift 2 ;;
    --build) bdir="$2"; shift 2 ;;
    -h|--help) sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "$0"; exit 0 ;;
    *) echo "fuzz.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done
work="$bdir/fuzz/work"
limits=(-rss_limit_mb=2048)
# Seconds an input may run before it counts as a hang: 1, and 3 for plan, whose full planner's
# shape fit costs 0.3 s on a real plan uninstrumented and 4x that under the coverage callbacks.
timeout_of() { [ "$1" = plan ] && echo 3 || echo 1; }
export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=1${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
export LSAN_OPTIONS="suppressions=$root/scripts/lsan_suppressions.txt:print_suppressions=0${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
export FORM2FIT_FUZZ_MODEL="$work/tiny_model"
export OMP_NUM_THREADS=1

tiny_model() {  # the plan target's model, trained 2 steps on the tiny dataset
  if [ ! -f "$work/tiny_model/model.json" ]; then
    [ -f "$work/tiny_dataset/manifest.json" ] || "$root/build/form2fit" collect --kit tape-runner --sequences 2 --seed 1 \
      --pixel-size-mm 8 --out "$work/tiny_dataset" > /dev/null
    rm -rf "$work/tiny_model"
    "$bdir/fuzz/form2fit_fuzz_pack" tiny-model "$work/tiny_dataset" "$work/tiny_model"
  fi
}

if [ -n "$replay" ]; then
  inputs=("$root/fuzz/regressions/$replay"/*)
  [ -e "${inputs[0]}" ] || { echo "fuzz.sh: no regression inputs in fuzz/regressions/$replay" >&2; exit 1; }
  [ "$replay" = plan ] && tiny_model
  exec "$bdir/fuzz/${replay}_fuzz" "${limits[@]}" -timeout="$(timeout_of "$replay")" "${inputs[@]}"
fi

[ -x "$root/build/form2fit" ] || { echo "fuzz.sh: build/form2fit is missing: run scripts/setup.sh first" >&2; exit 1; }
scripts/setup.sh --no-build --with-clang
echo "fuzz: building the fuzz targets into $bdir (log: $bdir/fuzz_build.log)"
mkdir -p "$bdir"
cmake -S . -B "$bdir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 -DFORM2FIT_FUZZ=ON \
  > "$bdir/fuzz_build.log" 2>&1 || { tail -30 "$bdir/fuzz_build.log"; exit 1; }
IFS=, read -r -a names <<< "$targets"
build_targets=(form2fit_fuzz_pack)
for t in "${names[@]}"; do build_targets+=("${t}_fuzz"); done
cmake --build "$bdir" -j"$(nproc)" --target "${build_targets[@]}" >> "$bdir/fuzz_build.log" 2>&1 ||
  { grep -E 'error' -A3 "$bdir/fuzz_build.log" | head -40; exit 1; }

# Seeds: folders packed into one input each (fuzz/fuzz_files.h), remade when missing.
seeds="$bdir/fuzz/seeds"
pack() { "$bdir/fuzz/form2fit_fuzz_pack" pack "$1" "$2"; }
mkdir -p "$work"
if [ ! -d "$seeds" ]; then
  echo "fuzz: making seeds in $seeds"
  rm -rf "$seeds.tmp" && mkdir -p "$seeds.tmp"/{kit,mesh,frame,plan,dataset,model}
  # kit: every library kit and the test kit, as KIT/kit.json with the shapes and meshes they name
  for k in kits/*.json testdata/kits/*.json; do
    d="$work/kit_$(basename "$k" .json)" && rm -rf "$d" && mkdir -p "$d"
    cp "$k" "$d/kit.json" && cp -r kits/shapes kits/meshes "$d/"
    pack "$d" "$seeds.tmp/kit/$(basename "$k" .json)"
  done
  # mesh: the library's meshes and small third-party OBJ/STL files (assimp-testmodels), with the
  # extension byte the target reads first (0 .obj, 1 .stl); assimp-testmodels installs them in
  # /usr/share/assimp/models
  for m in kits/meshes/* $(find /usr/share/assimp/models -iname '*.obj' -size -16k 2>/dev/null | sort | head -12) \
      $(find /usr/share/assimp/models -iname '*.stl' -size -16k 2>/dev/null | sort | head -12); do
    case "${m,,}" in *.obj) b='\x00' ;; *.stl) b='\x01' ;; *) continue ;; esac
    { printf "$b"; cat "$m"; } > "$seeds.tmp/mesh/$(basename "$m")"
  done
  # frame: a structured-light frame of two kits' scenes, scaled to 96 columns
  for k in tape-runner fruits; do
    "$root/build/form2fit" scene render --kit "$k" --seed 3 --sensor structured-light --out "$work/render_$k" > /dev/null
    rm -rf "$work/frame_$k" && "$bdir/fuzz/form2fit_fuzz_pack" small-frame "$work/render_$k" "$work/frame_$k" 96
    pack "$work/frame_$k" "$seeds.tmp/frame/$k"
  done
  # plan: heightmaps on the tiny model's 8 mm grid, of a loose scene and a seated one
  tiny_model
  for scene in loose seated; do
    flag=(); [ "$scene" = seated ] && flag=(--seated)
    "$root/build/form2fit" scene render --kit tape-runner --seed 4 "${flag[@]}" --pixel-size-mm 8 --out "$work/render8_$scene" > /dev/null
    d="$work/plan_$scene" && rm -rf "$d" && mkdir -p "$d" && cp "$work/render8_$scene"/heightmap_{gray.png,depth.png,depth.json} "$d/"
    pack "$d" "$seeds.tmp/plan/$scene"
  done
  # dataset: the tiny dataset (2 sequences on 8 mm cells)
  pack "$work/tiny_dataset" "$seeds.tmp/dataset/tiny"
  # model: the tiny model (model.json and weights) and its model.json alone
  d="$work/model_seed" && rm -rf "$d" && mkdir -p "$d" && cp "$work/tiny_model"/{model.json,*.pt} "$d/"
  pack "$d" "$seeds.tmp/model/tiny"
  rm "$d"/*.pt && pack "$d" "$seeds.tmp/model/json_only"
  mv "$seeds.tmp" "$seeds"
fi
tiny_model

mkdir -p "$bdir/fuzz/findings"
status=0
table="| target | inputs run | seconds | inputs/s | corpus | result |\n|---|---|---|---|---|---|\n"
for t in "${names[@]}"; do
  corpus="$bdir/fuzz/corpus/$t" && mkdir -p "$corpus"
  budget=(-max_total_time="$seconds")
  [ -n "$runs" ] && budget=(-runs="$runs")
  [ -n "$fuzz_seed" ] && budget+=(-seed="$fuzz_seed")
  log="$bdir/fuzz/$t.log"
  echo "fuzz: $t ($([ -n "$runs" ] && echo "$runs inputs" || echo "$seconds s"))"
  start=$(date +%s.%N)
  result=ok
  "$bdir/fuzz/${t}_fuzz" "${limits[@]}" -timeout="$(timeout_of "$t")" "${budget[@]}" -print_final_stats=1 \
    -artifact_prefix="$bdir/fuzz/findings/$t-" "$corpus" "$seeds/$t" > "$log" 2>&1 || { result="FINDING (see $log)"; status=1; }
  end=$(date +%s.%N)
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  secs=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.0f", b - a }')
  rate=$(awk -v n="${execs:-0}" -v s="$secs" 'BEGIN { printf "%.0f", (s > 0 ? n / s : 0) }')
  table+="| $t | ${execs:-0} | $secs | $rate | $(ls "$corpus" | wc -l) | $result |\n"
  [ "$result" = ok ] || grep -E '^==[0-9]+==ERROR|runtime error|deadly signal|timeout|out-of-memory|uncaught' "$log" | head -5
done
printf "\n$table"
exit $status
