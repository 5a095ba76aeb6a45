#!/usr/bin/env bash
# form2fit inspect in a real browser (docs/INSPECT.md): Debian's Chromium driven by playwright-core
# (src/form2fit/inspect/test/browser, installed by scripts/setup.sh with npm ci from its lock file;
# nothing downloads a browser). Makes a heightmap, a small dataset and a small evaluation, serves
# them on loopback, and checks every view against the CLI on the same files; a second server on
# broken files must show messages and keep serving. Screenshots go to OUT (default:
# build/test_output/inspect). Usage: scripts/inspect_browser_test.sh path/to/form2fit [OUT]
set -u
bin=$(readlink -f "${1:?usage: inspect_browser_test.sh path/to/form2fit [OUT]}")
src=$(cd "$(dirname "$0")/.." && pwd)
out=${2:-$(dirname "$bin")/test_output/inspect}
browser_dir=$src/src/form2fit/inspect/test/browser
chromium=${FORM2FIT_CHROMIUM:-/usr/bin/chromium}
[ -x "$chromium" ] || { echo "FAIL: no Chromium at $chromium (scripts/setup.sh installs Debian's chromium)"; exit 1; }
[ -d "$browser_dir/node_modules/playwright-core" ] || { echo "FAIL: playwright-core is not installed (scripts/setup.sh runs npm ci in $browser_dir)"; exit 1; }
tmp=$(mktemp -d)
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done; rm -rf "$tmp"' EXIT
mkdir -p "$out"

# Fixtures: a rendered scene, one collected sequence, a two-trial evaluation (observations kept).
"$bin" scene render --kit fruits --seed 3 --out "$tmp/scene" > /dev/null || { echo "FAIL: scene render"; exit 1; }
"$bin" collect --kit tape-runner --sequences 2 --seed 1 --out "$tmp/data" > /dev/null 2>&1 || { echo "FAIL: collect"; exit 1; }
"$bin" eval success --model fruits --kit fruits --trials 2 --seed 3 --out "$tmp/eval" > /dev/null 2>&1 || { echo "FAIL: eval success"; exit 1; }
# Broken copies: a corrupt report, a dataset step without its before image, a heightmap that is not a PNG.
mkdir -p "$tmp/broken/eval" "$tmp/broken/scene"
echo '{"per_trial": [ {"steps": ' > "$tmp/broken/eval/success.json"
cp -r "$tmp/data" "$tmp/broken/data"
rm "$tmp/broken/data/seq_000000/step_00/before_gray.png"
cp "$tmp/scene"/heightmap_* "$tmp/broken/scene/"
echo "not a png" > "$tmp/broken/scene/heightmap_gray.png"

# serve NAME ARGS...: starts form2fit inspect on a free port; sets port_NAME.
serve() {
  local name=$1
  shift
  "$bin" inspect --port 0 "$@" > "$tmp/$name.log" 2>&1 &
  pids+=($!)
  local port=""
  for _ in $(seq 1 300); do
    port=$(sed -n 's|.*serving http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$tmp/$name.log")
    [ -n "$port" ] && break
    sleep 0.1
  done
  [ -n "$port" ] || { echo "FAIL: $name server did not start: $(cat "$tmp/$name.log")"; exit 1; }
  eval "port_$name=$port"
}
serve good --model fruits --heightmap "$tmp/scene" --data "$tmp/data" --eval "$tmp/eval" --kit fruits --seed 5
serve broken --model fruits --heightmap "$tmp/broken/scene" --data "$tmp/broken/data" --eval "$tmp/broken/eval"

FORM2FIT_CHROMIUM=$chromium node "$browser_dir/inspect_browser_test.mjs" "http://127.0.0.1:$port_good/" "http://127.0.0.1:$port_broken/" \
  "$bin" "$tmp" "$out"
rc=$?
for p in "${pids[@]}"; do kill "$p" 2> /dev/null; done
wait 2> /dev/null
grep -q "form2fit inspect: stopped" "$tmp/good.log" || { echo "FAIL: the server did not stop cleanly on SIGTERM: $(tail -3 "$tmp/good.log")"; rc=1; }
[ $rc -eq 0 ] && echo "inspect browser test: passed (screenshots in $out)"
exit $rc
