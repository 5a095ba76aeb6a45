#!/usr/bin/env bash
# Collection and training on a file system that fills up (a small tmpfs in a mount namespace of
# the test's own): each stops with one clear line naming the file and "No space left on device",
# exits 1 (no crash), leaves no half-written file, and once there is space again `--resume`
# finishes it to exactly the files of a run that never ran out: the dataset byte for byte
# (diff -r), the weights byte for byte.
# Usage: scripts/full_disk_test.sh path/to/form2fit
set -u
bin=$(realpath "${1:?usage: full_disk_test.sh path/to/form2fit}")
fail() { echo "FAIL: $*"; exit 1; }

# A private mount namespace, so that the small file system goes away with the test: as root
# `unshare -m`, otherwise a user namespace (`unshare -rm`).
if [ -z "${FORM2FIT_FULL_DISK_NS:-}" ]; then
  for ns in "-m" "-rm"; do
    if unshare $ns true 2> /dev/null; then exec env FORM2FIT_FULL_DISK_NS=1 unshare $ns "$0" "$@"; fi
  done
  fail "cannot make a mount namespace (unshare -m and unshare -rm refused): this test needs one for its small file system"
fi
tmp=$(mktemp -d)
trap 'umount "$tmp/disk" 2> /dev/null; rm -rf "$tmp"' EXIT
mkdir "$tmp/disk"
small_disk() { umount "$tmp/disk" 2> /dev/null; mount -t tmpfs -o "size=$1" tmpfs "$tmp/disk" || fail "mount a $1 tmpfs"; }
more_space() { mount -o remount,size=64m "$tmp/disk" || fail "remount the tmpfs larger"; }
no_temporaries() {
  local left
  left=$(find "$1" -name '*.tmp' | head -3)
  [ -z "$left" ] || fail "$2 left half-written files: $left"
}
one_clear_line() {  # exit status 1, one error line (after any progress lines) naming the cause and the way on
  [ "$1" -eq 1 ] || fail "$3 exited $1 (want 1): $(tail -3 "$2")"
  grep -v '^progress: ' "$2" > "$2.error"
  [ "$(grep -c . "$2.error")" -eq 1 ] || fail "$3 printed $(grep -c . "$2.error") lines on stderr besides progress (want 1): $(head -3 "$2.error")"
  grep -q "No space left on device" "$2.error" || fail "$3: the message does not name the cause: $(cat "$2.error")"
  grep -q -- "--resume" "$2.error" || fail "$3: the message does not say how to go on: $(cat "$2.error")"
  mv "$2.error" "$2"
}

# Collection: 10 tape-runner sequences need about 4 MB (a step is ~380 kB); 1 MB fills after two.
collect=(collect --kit tape-runner --sequences 10 --seed 2 --workers 2)
"$bin" "${collect[@]}" --out "$tmp/whole_data" > /dev/null 2>&1 || fail "the uninterrupted collection"
small_disk 1m
"$bin" "${collect[@]}" --out "$tmp/disk/data" > /dev/null 2> "$tmp/collect.err"
one_clear_line $? "$tmp/collect.err" "collection on a full disk"
no_temporaries "$tmp/disk/data" "collection"
steps_before=$(find "$tmp/disk/data" -name step.json | wc -l)
"$bin" data check "$tmp/disk/data" > "$tmp/check.out" 2>&1 || fail "data check of the stopped collection: $(tail -2 "$tmp/check.out")"
more_space
"$bin" "${collect[@]}" --out "$tmp/disk/data" --resume > /dev/null 2> "$tmp/resume.err" || fail "collect --resume: $(tail -1 "$tmp/resume.err")"
diff -r "$tmp/whole_data" "$tmp/disk/data" > /dev/null || fail "the resumed dataset differs from the uninterrupted one"

# Training: a checkpoint of both map networks is about 6 MB (weights and Adam's moments); 10 MB
# holds the first, not the second beside it.
train=(train --data "$tmp/whole_data" --nets suction,place --steps 8 --checkpoint-every 2 --valid-every 4 --threads 1 --seed 4)
"$bin" "${train[@]}" --out "$tmp/whole_model" > /dev/null 2>&1 || fail "the uninterrupted training"
small_disk 10m
"$bin" "${train[@]}" --out "$tmp/disk/model" > /dev/null 2> "$tmp/train.err"
one_clear_line $? "$tmp/train.err" "training on a full disk"
no_temporaries "$tmp/disk/model" "training"
[ -f "$tmp/disk/model/checkpoint/state.json" ] || fail "training on a full disk kept no checkpoint"
[ ! -f "$tmp/disk/model/model.json" ] || fail "training on a full disk wrote model.json"
more_space
"$bin" "${train[@]}" --out "$tmp/disk/model" --resume > /dev/null 2> "$tmp/resume.err" || fail "train --resume: $(tail -1 "$tmp/resume.err")"
for net in suction place; do
  cmp -s "$tmp/whole_model/$net.pt" "$tmp/disk/model/$net.pt" || fail "$net.pt differs from the uninterrupted run's"
done
echo "full disk test: ok (collection stopped with $steps_before complete steps: $(cat "$tmp/collect.err");" \
  "training: $(cat "$tmp/train.err"); both resumed to the uninterrupted run's files)"
