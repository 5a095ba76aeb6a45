#!/usr/bin/env bash
# Training and collection survive kill -9 at random points, checkpoint and step writes included: a
# run killed again and again, each time resumed with --resume, ends with the files of an
# uninterrupted run, byte for byte (the weights; the whole dataset), and never reads a torn file
# (a resume that fails is a failure of this test).
# Usage: scripts/kill_test.sh path/to/form2fit [KILLS]
set -u
bin=${1:?usage: kill_test.sh path/to/form2fit [KILLS]}
kills_wanted=${2:-8}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

# kill_until_done NAME OUT WHOLE_MS MIN_DELAY_MS SEED NOTE CMD...: runs CMD --out OUT (with --resume
# once OUT exists) and kills it with SIGKILL after a random delay within half of WHOLE_MS (RANDOM
# seeded, so the delays are the same every time), again and again, up to $kills_wanted kills, until
# a run ends by itself with status 0; after each run NOTE (a function) adds to $notes where the run
# stood. A killed run exits 137; any other failure read something it should not have.
kill_until_done() {
  local name=$1 out=$2 whole_ms=$3 min_ms=$4 note=$6
  RANDOM=$5
  shift 6
  kills=0 runs=0 notes=""
  local rc=1 pid delay_ms resume
  while [ "$rc" -ne 0 ]; do
    runs=$((runs + 1))
    [ "$runs" -le 60 ] || fail "no $name run finished in 60 tries"
    resume=(); [ -d "$out" ] && resume=(--resume)
    "$bin" "$@" --out "$out" "${resume[@]}" > /dev/null 2> "$tmp/err" &
    pid=$!
    if [ "$kills" -lt "$kills_wanted" ]; then
      delay_ms=$(( min_ms + (RANDOM * 32768 + RANDOM) % (whole_ms / 2) ))
      sleep "$((delay_ms / 1000)).$(printf '%03d' $((delay_ms % 1000)))"
      if kill -9 "$pid" 2> /dev/null; then kills=$((kills + 1)); fi
    fi
    { wait "$pid"; } 2> /dev/null
    rc=$?
    notes="$notes $($note "$out")"
    if [ "$rc" -ne 0 ] && [ "$rc" -ne 137 ]; then fail "$name run $runs (after $kills kills) exited $rc: $(tail -1 "$tmp/err")"; fi
  done
}
checkpoint_stood() {  # where the checkpoint stood: NET@STEP (None@0 between networks), - when none
  local state=$1/checkpoint/state.json
  if [ -f "$state" ]; then
    /usr/bin/python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print(f\"{s.get('current')}@{s.get('step')}\")" "$state" 2> /dev/null
  else echo "-"; fi
}
complete_steps() { find "$1" -name step.json 2> /dev/null | wc -l; }
run_ms() {  # runs the tool once, uninterrupted; prints its wall time in ms
  local start
  start=$(date +%s%N)
  "$bin" "$@" > /dev/null 2>&1 || return 1
  echo $(( ($(date +%s%N) - start) / 1000000 ))
}

# Training: 2 networks, 16 steps each, a checkpoint every 2.
"$bin" collect --kit tape-runner --sequences 10 --seed 2 --out "$tmp/data" > /dev/null 2>&1 || fail "collect"
train=(train --data "$tmp/data" --nets suction,place --steps 16 --checkpoint-every 2 --valid-every 8 --threads 1 --seed 4)
train_ms=$(run_ms "${train[@]}" --out "$tmp/whole") || fail "the uninterrupted training"
kill_until_done training "$tmp/killed" "$train_ms" 200 17 checkpoint_stood "${train[@]}"
for net in suction place; do
  cmp -s "$tmp/whole/$net.pt" "$tmp/killed/$net.pt" || fail "$net.pt differs from the uninterrupted run's after $kills kills"
done
train_summary="$kills kills in $runs runs, checkpoints after each:$notes; the weights equal the uninterrupted run's, $train_ms ms"

# Collection, two workers.
collect=(collect --kit fruits --sequences 8 --seed 3 --workers 2)
collect_ms=$(run_ms "${collect[@]}" --out "$tmp/data_whole") || fail "the uninterrupted collection"
kill_until_done collection "$tmp/data_killed" "$collect_ms" 100 23 complete_steps "${collect[@]}"
diff -r "$tmp/data_whole" "$tmp/data_killed" > /dev/null || fail "the dataset differs from the uninterrupted collection's after $kills kills"
echo "kill test: ok; training: $train_summary; collection: $kills kills in $runs runs, complete steps after each:$notes, the dataset equals the uninterrupted run's ($collect_ms ms)"
