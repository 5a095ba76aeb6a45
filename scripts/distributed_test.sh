#!/usr/bin/env bash
# Data-parallel training (docs/NETWORKS.md, "Data-parallel training") as a user runs it, on
# loopback only: train --nprocs 2 against one process with the same global batch and seed, the
# same run under torchrun, a kill of one rank and --resume of the whole job, a rank that hangs,
# and the refusals. Usage: scripts/distributed_test.sh path/to/form2fit
set -u
bin=${1:?usage: distributed_test.sh path/to/form2fit}
bin=$(readlink -f "$bin")
tmp=$(mktemp -d)
pids=()
trap 'for p in "${pids[@]}"; do kill -9 "$p" 2> /dev/null; done; rm -rf "$tmp"' EXIT
# One thread per rank, BLAS included (torchrun sets this too; OpenBLAS otherwise takes every core).
export OMP_NUM_THREADS=1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
py=/usr/bin/python3

# field FILE EXPR: a value of a JSON file (python expression on j).
field() { "$py" -c "import json,sys; j=json.load(open(sys.argv[1])); print($2)" "$1"; }
# diff_of A B NET KEY: model diff's KEY for NET.
diff_of() { "$bin" model diff "$1" "$2" --json > "$tmp/diff.json" && field "$tmp/diff.json" "j['nets']['$3']['$4']"; }
# first_loss MODEL NET: the training loss of NET's first step (train_log.csv, --valid-every 1).
first_loss() { awk -F, -v n="$2" '$1 == n && $2 == 1 { print $3 }' "$1/train_log.csv"; }
# close A B TOL: |A - B| <= TOL |A|.
close() { "$py" -c "import sys; a, b, t = map(float, sys.argv[1:]); sys.exit(0 if abs(a - b) <= t * abs(a) else 1)" "$1" "$2" "$3"; }
less() { "$py" -c "import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)" "$1" "$2"; }

"$bin" collect --kit black-floss --sequences 10 --seed 5 --out "$tmp/floss" > /dev/null 2>&1 || { echo "FAIL: collect"; exit 1; }
"$bin" train --data "$tmp/floss" --out "$tmp/base" --steps 1 --threads 1 > /dev/null 2>&1 || { echo "FAIL: base model"; exit 1; }
common=(--data "$tmp/floss" --init "$tmp/base" --threads 1 --checkpoint-every 2)

# 1. One step: the same samples, labels and losses on 2 ranks of 2 as on 1 rank of 4.
"$bin" train "${common[@]}" --steps 1 --valid-every 1 --batch 4 --out "$tmp/one1" > /dev/null 2> "$tmp/err" || fail "1-rank run: $(tail -1 "$tmp/err")"
# (A stale MASTER_PORT in the shell must not reach the ranks.)
MASTER_PORT=1 "$bin" train "${common[@]}" --steps 1 --valid-every 1 --batch 2 --nprocs 2 --out "$tmp/two1" > /dev/null 2> "$tmp/err" ||
  fail "train --nprocs 2: $(tail -1 "$tmp/err")"
"$bin" train "${common[@]}" --steps 1 --valid-every 1 --batch 4 --seed 2 --out "$tmp/other1" > /dev/null 2>&1 || fail "control run"
# Float reduction order (batch-norm statistics over 4 samples against 2 + 2) moves the loss by
# about 1e-6 relative on one machine and 1e-5 on another; another draw of samples moves it by
# several hundredths.
for net in suction place; do
  close "$(first_loss "$tmp/one1" $net)" "$(first_loss "$tmp/two1" $net)" 1e-4 ||
    fail "$net: first-step loss $(first_loss "$tmp/two1" $net) on 2 ranks, $(first_loss "$tmp/one1" $net) on 1"
  ! close "$(first_loss "$tmp/one1" $net)" "$(first_loss "$tmp/other1" $net)" 1e-3 ||
    fail "$net: the control (other samples) has first-step loss $(first_loss "$tmp/other1" $net), within 1e-3 of $(first_loss "$tmp/one1" $net): the check cannot see a wrong batch"
done
# The matching network's canvases are large and padded: the one process's float batch-norm
# statistics carry about 3e-6 relative error, which its 19 normalisations grow to about 1e-3 in
# the loss (the synchronised statistics are exact to 1e-7; docs/NETWORKS.md).
close "$(first_loss "$tmp/one1" matching)" "$(first_loss "$tmp/two1" matching)" 1e-2 ||
  fail "matching: first-step loss $(first_loss "$tmp/two1" matching) on 2 ranks, $(first_loss "$tmp/one1" matching) on 1"
# After one Adam step (about lr times the gradient's sign), the weights differ only where a
# gradient is below float noise; another draw of samples moves a large share of them.
for net in suction place matching; do
  same=$(diff_of "$tmp/one1" "$tmp/two1" $net share_differing)
  other=$(diff_of "$tmp/one1" "$tmp/other1" $net share_differing)
  less "$same" 0.05 || fail "$net: $same of the weights differ between 1 and 2 ranks after one step"
  less 0.15 "$other" || fail "$net: the control (other samples) moves only $other of the weights: the check cannot see a wrong batch"
done
[ "$(field "$tmp/two1/model.json" "j['training']['world_size'], j['training']['global_batch']")" = "2 4" ] ||
  fail "model.json: training.world_size / global_batch not (2, 4)"

# Per-rank batch statistics on request: no synchronisation, recorded.
"$bin" train "${common[@]}" --steps 1 --valid-every 1000 --batch 2 --nprocs 2 --batch-norm local --out "$tmp/local1" > /dev/null 2>&1 ||
  fail "train --nprocs 2 --batch-norm local"
[ "$(field "$tmp/local1/model.json" "j['training']['batch_norm']")" = "local" ] || fail "model.json: training.batch_norm is not local"
[ "$(field "$tmp/two1/model.json" "j['training']['batch_norm']")" = "sync" ] || fail "model.json: training.batch_norm is not sync"

# 2. Three steps: 2 ranks differ from 1 rank as 2 threads differ from 1 (reduction order), well
# below what another sample draw makes.
three=(--steps 3 --valid-every 1000)
"$bin" train "${common[@]}" "${three[@]}" --batch 4 --out "$tmp/one3" > /dev/null 2>&1 || fail "1-rank, 3 steps"
"$bin" train "${common[@]}" "${three[@]}" --batch 2 --nprocs 2 --out "$tmp/two3" > /dev/null 2>&1 || fail "2 ranks, 3 steps"
"$bin" train "${common[@]}" "${three[@]}" --batch 4 --seed 2 --out "$tmp/other3" > /dev/null 2>&1 || fail "control, 3 steps"
for net in suction place matching; do
  same=$(diff_of "$tmp/one3" "$tmp/two3" $net relative_l2)
  other=$(diff_of "$tmp/one3" "$tmp/other3" $net relative_l2)
  less "$same" "$("$py" -c "print($other / 3)")" || fail "$net: 2 ranks differ from 1 by $same after 3 steps, another sample draw by $other"
done

# 3. torchrun (Debian's python3-torch) runs the very same computation as --nprocs. Debian 12's
# torchrun 1.13 spells the flag --no_python, and on Python 3.11 cannot parse its own default
# --redirects / --tee of 0 (its Std flag enum iterates without NONE there): give 1 for both.
if command -v torchrun > /dev/null; then
  (cd "$tmp" && torchrun --standalone --nproc_per_node=2 --redirects 1 --tee 1 --log_dir "$tmp/torchrun_logs" --no_python "$bin" train "${common[@]}" "${three[@]}" --batch 2 \
     --out "$tmp/torchrun3" > /dev/null 2> "$tmp/err") || fail "torchrun: $(tail -3 "$tmp/err")"
  for net in suction place matching; do
    d=$(diff_of "$tmp/two3" "$tmp/torchrun3" $net relative_l2)
    [ "$d" = "0.0" ] || fail "$net: torchrun's weights differ from --nprocs's by $d"
  done
else
  echo "note: no torchrun on this machine; its case skipped"
fi

# 4. One rank dies after step 3 of the first network (a checkpoint at step 2): the job stops with
# its name, and --resume of the whole job ends with the weights of a run never killed.
four=(--steps 4 --valid-every 1000 --batch 2 --nprocs 2)
if FORM2FIT_TEST_RANK_FAULT=1:3:exit "$bin" train "${common[@]}" "${four[@]}" --out "$tmp/killed" > /dev/null 2> "$tmp/err"; then
  fail "a job whose rank 1 died exited 0"
fi
grep -q "rank 1 of 2 exited with status 3; the other ranks were stopped" "$tmp/err" || fail "killed rank: message was: $(tail -2 "$tmp/err")"
[ -f "$tmp/killed/checkpoint/state.json" ] || fail "killed job: no checkpoint left to resume"
grep -q "train.world_size: the checkpoint was written by a run of 2 rank(s), this one has 1" <("$bin" train "${common[@]}" --steps 4 \
  --valid-every 1000 --batch 2 --resume --out "$tmp/killed" 2>&1) || fail "resuming a 2-rank checkpoint with 1 rank was not refused"
"$bin" train "${common[@]}" "${four[@]}" --resume --out "$tmp/killed" > /dev/null 2> "$tmp/err" || fail "resume: $(tail -1 "$tmp/err")"
"$bin" train "${common[@]}" "${four[@]}" --out "$tmp/whole" > /dev/null 2>&1 || fail "uninterrupted 2-rank run"
for net in suction place matching; do
  d=$(diff_of "$tmp/whole" "$tmp/killed" $net relative_l2)
  [ "$d" = "0.0" ] || fail "$net: the resumed job differs from the uninterrupted one by $d"
done

# 5. A rank that hangs, without any launcher: the others stop by themselves once --rank-timeout
# passes, naming themselves; nothing waits for ever.
port=$("$py" -c "import socket; s=socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
for r in 0 1; do
  RANK=$r WORLD_SIZE=2 LOCAL_RANK=$r MASTER_ADDR=127.0.0.1 MASTER_PORT=$port FORM2FIT_TEST_RANK_FAULT=1:2:hang \
    "$bin" train "${common[@]}" --steps 4 --valid-every 1000 --batch 2 --rank-timeout 5 --out "$tmp/hung" > /dev/null 2> "$tmp/err$r" &
  pids+=($!)
done
wait "${pids[0]}"
rc=$?
[ "$rc" -ne 0 ] || fail "rank 0 beside a hung rank exited 0"
grep -q "^form2fit: error: rank 0 of 2: .*failed (another rank died or did not answer within 5 s)" "$tmp/err0" ||
  fail "hung rank: rank 0 said: $(tail -1 "$tmp/err0")"
kill -9 "${pids[1]}" 2> /dev/null
wait "${pids[1]}" 2> /dev/null

# 6. Refusals, one line each.
out=$(RANK=0 WORLD_SIZE=two MASTER_PORT=1 "$bin" train --data "$tmp/floss" --out "$tmp/bad" 2>&1)
[ $? -ne 0 ] && grep -q 'WORLD_SIZE: must be an integer >= 1, got "two"' <<< "$out" || fail "bad WORLD_SIZE: $out"
out=$(RANK=0 WORLD_SIZE=2 MASTER_PORT=1 "$bin" train --data "$tmp/floss" --out "$tmp/bad" --nprocs 2 2>&1)
[ $? -ne 0 ] && grep -q "give one or the other" <<< "$out" || fail "--nprocs under a launcher: $out"

[ "$failures" -eq 0 ] && echo "distributed: all checks passed"
exit "$failures"
