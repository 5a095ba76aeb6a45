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

"$bin" collect --kit tape-runner --sequences 10 --seed 2 --out "$tmp/data" > /dev/null 2>&1 || fail "collect"
train=(train --data "$tmp/data" --nets suction,place --steps 16 --checkpoint-every 2 --valid-every 8 --threads 1 --seed 4)
start=$(date +%s%N)
"$bin" "${train[@]}" --out "$tmp/whole" > /dev/null 2>&1 || fail "the uninterrupted run"
run_ms=$(( ($(date +%s%N) - start) / 1000000 ))

# Kill after a random delay within half a whole run's time (RANDOM seeded, so the delays are the same
# every time), resume, repeat; note where each killed run's checkpoint stood.
RANDOM=17
kills=0 runs=0 stood=""
while [ ! -f "$tmp/killed/model.json" ]; do
  runs=$((runs + 1))
  [ "$runs" -le 60 ] || fail "no run finished in 60 tries"
  resume=(); [ -d "$tmp/killed" ] && resume=(--resume)
  "$bin" "${train[@]}" --out "$tmp/killed" "${resume[@]}" > /dev/null 2> "$tmp/err" &
  pid=$!
  if [ "$kills" -lt "$kills_wanted" ]; then
    delay_ms=$(( 200 + (RANDOM * 32768 + RANDOM) % (run_ms / 2) ))
    sleep "$((delay_ms / 1000)).$(printf '%03d' $((delay_ms % 1000)))"
    if kill -9 "$pid" 2> /dev/null; then kills=$((kills + 1)); fi
  fi
  { wait "$pid"; } 2> /dev/null
  rc=$?
  state=$tmp/killed/checkpoint/state.json
  [ -f "$state" ] && stood="$stood $(/usr/bin/python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print(f\"{s.get('current')}@{s.get('step')}\")" "$state" 2>/dev/null)"
  # A killed run exits 137; anything else that failed read something it should not have.
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 137 ]; then fail "run $runs (after $kills kills) exited $rc: $(tail -1 "$tmp/err")"; fi
done
for net in suction place; do
  cmp -s "$tmp/whole/$net.pt" "$tmp/killed/$net.pt" || fail "$net.pt differs from the uninterrupted run's after $kills kills"
done
train_summary="$kills kills in $runs runs, checkpoints after each:$stood; the weights equal the uninterrupted run's, $run_ms ms"

# Collection, two workers: killed at seeded random delays within half a whole run, resumed.
collect=(collect --kit fruits --sequences 8 --seed 3 --workers 2)
start=$(date +%s%N)
"$bin" "${collect[@]}" --out "$tmp/data_whole" > /dev/null 2>&1 || fail "the uninterrupted collection"
collect_ms=$(( ($(date +%s%N) - start) / 1000000 ))
RANDOM=23
kills=0 runs=0 finished=0 steps_seen=""
while [ "$finished" = 0 ]; do
  runs=$((runs + 1))
  [ "$runs" -le 60 ] || fail "no collection finished in 60 tries"
  resume=(); [ -d "$tmp/data_killed" ] && resume=(--resume)
  "$bin" "${collect[@]}" --out "$tmp/data_killed" "${resume[@]}" > /dev/null 2> "$tmp/err" &
  pid=$!
  if [ "$kills" -lt "$kills_wanted" ]; then
    delay_ms=$(( 100 + (RANDOM * 32768 + RANDOM) % (collect_ms / 2) ))
    sleep "$((delay_ms / 1000)).$(printf '%03d' $((delay_ms % 1000)))"
    if kill -9 "$pid" 2> /dev/null; then kills=$((kills + 1)); fi
  fi
  { wait "$pid"; } 2> /dev/null
  rc=$?
  [ "$rc" -eq 0 ] && finished=1
  steps_seen="$steps_seen $(find "$tmp/data_killed" -name step.json 2> /dev/null | wc -l)"
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 137 ]; then fail "collection run $runs (after $kills kills) exited $rc: $(tail -1 "$tmp/err")"; fi
done
diff -r "$tmp/data_whole" "$tmp/data_killed" > /dev/null || fail "the dataset differs from the uninterrupted collection's after $kills kills"
echo "kill test: ok; training: $train_summary; collection: $kills kills in $runs runs, complete steps after each:$steps_seen, the dataset equals the uninterrupted run's ($collect_ms ms)"
