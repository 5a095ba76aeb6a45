#!/usr/bin/env bash
# Regenerates the paper's evaluation with the shipped models, both planners and two sensors, on
# held-out test seeds, into one Markdown file with every command, seed and commit:
#   Table I   ADD-AUC: Form2Fit's descriptors alone, Form2Fit finished by the full planner, ORB-PE
#   Table II  training kits (own-kit models)
#   Table III novel configurations (models/training-kits)
#   novel kits (models/training-kits, --novel)
#
# Usage: scripts/paper_tables.sh [--out DIR] [--jobs N] [--trials N] [--seed S] [--sequences N]
#                                [--sensors "ideal structured-light"] [--planners "paper full"]
# Every run's JSON lands in DIR/json/ (written atomically); a rerun skips runs already done, so a
# killed run resumes. The tables: DIR/paper_tables.md (also printed). One run at a time per DIR:
# another is refused while the first (or any job it started) is alive.
set -euo pipefail
cd "$(dirname "$0")/.."

out=out/paper_tables
jobs=2
trials=40
seed=1000
sequences=25
sensors="ideal structured-light"
planners="paper full"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    --trials) trials="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --sequences) sequences="$2"; shift 2 ;;
    --sensors) sensors="$2"; shift 2 ;;
    --planners) planners="$2"; shift 2 ;;
    -h|--help) sed -n 2,13p "$0"; exit 0 ;;
    *) echo "paper_tables.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
if [ "$seed" -lt 1000 ]; then
  echo "paper_tables.sh: --seed $seed: reported figures use held-out test seeds (>= 1000)" >&2
  exit 2
fi
# One run per output folder: a second one (or a killed run's leftover jobs, which keep the lock)
# would write the same JSON files.
mkdir -p "$out"
exec 9> "$out/.lock"
flock -n 9 || { echo "paper_tables.sh: $out is in use by another run (it holds $out/.lock)" >&2; exit 1; }
bin=build/form2fit
[ -x "$bin" ] || { echo "paper_tables.sh: $bin not found; run scripts/setup.sh first" >&2; exit 1; }
python=/usr/bin/python3
[ -x "$python" ] || python=python3

mkdir -p "$out/json" "$out/logs"
start=$(date +%s)
joblist="$out/jobs.txt"
: > "$joblist"

# One run: DIR/json/NAME.cmd holds its command (which prints JSON on stdout); its name is queued.
add() { printf '%s\n' "$2" > "$out/json/$1.cmd"; printf '%s\n' "$1" >> "$joblist"; }

training_kits="tape-runner black-floss fruits deodorants zoo-animals"
configurations="tape-runner,tape-runner,tape-runner tape-runner,tape-runner,black-floss,black-floss"
novel_kits="novel-hexagon novel-shapes novel-tools novel-letters novel-bracket"
auc_kits="tape-runner,black-floss,fruits,zoo-animals"
auc_models="models/tape-runner,models/black-floss,models/fruits,models/zoo-animals"

for sensor in $sensors; do
  # Table I: one collection of test sequences per sensor; --planner full reports the descriptors
  # alone (Form2Fit), the shape-fit finish and ORB-PE on the same steps.
  add "table1_${sensor}" "$bin eval add-auc --model $auc_models --kit $auc_kits --sequences $sequences --seed $seed --sensor $sensor --planner full --out $out/add_auc_$sensor --json"
  for planner in $planners; do
    for kit in $training_kits; do
      add "table2_${sensor}_${planner}_${kit}" "$bin eval success --model models/$kit --kit $kit --trials $trials --seed $seed --sensor $sensor --planner $planner --json"
    done
    for kits in $configurations; do
      add "table3_${sensor}_${planner}_${kits//,/+}" "$bin eval success --model models/training-kits --kit $kits --trials $trials --seed $seed --sensor $sensor --planner $planner --json"
    done
    for kit in $novel_kits; do
      add "novel_${sensor}_${planner}_${kit}" "$bin eval success --model models/training-kits --kit $kit --novel --trials $trials --seed $seed --sensor $sensor --planner $planner --json"
    done
  done
done

total=$(wc -l < "$joblist")
echo "paper_tables: $total runs, $jobs at a time, into $out/json (a rerun skips finished runs)"
run_one() {
  local name="$1" out="$2" cmd
  if [ -s "$out/json/$name.json" ]; then return 0; fi
  cmd=$(cat "$out/json/$name.cmd")
  local t0; t0=$(date +%s)
  if bash -c "$cmd" > "$out/json/$name.json.tmp" 2> "$out/logs/$name.log"; then
    mv "$out/json/$name.json.tmp" "$out/json/$name.json"
    echo "  done $name ($(( $(date +%s) - t0 )) s)"
  else
    echo "  FAILED $name: see $out/logs/$name.log" >&2
    tail -2 "$out/logs/$name.log" >&2
    return 1
  fi
}
export -f run_one
# With several runs at a time each gets one thread (libtorch's and OpenCV's), so they do not
# compete for the same cores.
threads=$(( $(nproc) / jobs )); [ "$threads" -ge 1 ] || threads=1
export OMP_NUM_THREADS=$threads
status=0
xargs -P "$jobs" -I{} bash -c 'run_one "$1" "$2"' _ {} "$out" < "$joblist" || status=1

elapsed=$(( $(date +%s) - start ))
"$python" - "$out" "$elapsed" "$trials" "$seed" "$sequences" "$sensors" "$planners" <<'EOF'
import json, os, sys
out, elapsed, trials, seed, sequences = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
sensors, planners = sys.argv[6].split(), sys.argv[7].split()
jdir = os.path.join(out, "json")

def load(name):
    path = os.path.join(jdir, name + ".json")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)

def cell(r):
    if r is None:
        return "not run"
    lo, hi = r["ci95"]
    return f"{r['success_rate']:.3f} [{lo:.2f}, {hi:.2f}]"

commits, lines = set(), []
def success_table(title, rows, prefix, model_of):
    lines.append(f"### {title}\n")
    head = "| kit | model | " + " | ".join(f"{s}, {p}" for s in sensors for p in planners) + " | paper |"
    lines.append(head)
    lines.append("|" + "---|" * (3 + len(sensors) * len(planners)))
    means = {(s, p): [] for s in sensors for p in planners}
    for row in rows:
        cells, paper = [], None
        for s in sensors:
            for p in planners:
                r = load(f"{prefix}_{s}_{p}_{row.replace(',', '+')}")
                cells.append(cell(r))
                if r is not None:
                    commits.add(r.get("commit", "?"))
                    means[(s, p)].append(r["success_rate"])
                    paper = r.get("paper_success_rate", paper)
        paper_cell = f"{paper:.2f}" if paper is not None else "-"
        lines.append(f"| `{row}` | {model_of(row)} | " + " | ".join(cells) + f" | {paper_cell} |")
    mean_cells = [f"**{sum(v) / len(v):.3f}**" if v else "-" for v in means.values()]
    lines.append("| **mean** | | " + " | ".join(mean_cells) + " | |\n")

lines.append("## The paper's tables, re-measured\n")
lines.append(f"Held-out test seed {seed}, {trials} trials per row (5 kit poses x 8), success = each object's first "
             "placement, [95% Wilson interval over placements]. Planners: `paper` = the networks and the pick x place x "
             "rotation search alone; `full` = with this project's pose fit, shape fit and flat picks. Generated by "
             f"`scripts/paper_tables.sh` in {elapsed // 60} min {elapsed % 60} s.\n")
success_table("Table II: training kits, own-kit models", ["tape-runner", "black-floss", "fruits", "deodorants", "zoo-animals"],
              "table2", lambda k: f"`models/{k}`")
success_table("Table III: novel configurations, one model", ["tape-runner,tape-runner,tape-runner",
              "tape-runner,tape-runner,black-floss,black-floss"], "table3", lambda k: "`models/training-kits`")
success_table("Novel kits (`--novel`), one model", ["novel-hexagon", "novel-shapes", "novel-tools", "novel-letters", "novel-bracket"],
              "novel", lambda k: "`models/training-kits`")

lines.append("### Table I: ADD-AUC (unnormalised, perfect 0.100), own-kit models\n")
lines.append("| kit | " + " | ".join(f"{s}: {m}" for s in sensors for m in ("descriptors alone", "full (shape fit)", "ORB-PE")) + " | paper Form2Fit / ORB-PE |")
lines.append("|" + "---|" * (2 + 3 * len(sensors)))
auc = {s: load(f"table1_{s}") for s in sensors}
kits = []
for s in sensors:
    if auc[s]:
        commits.add(auc[s].get("commit", "?"))
        kits = list(auc[s]["kits"].keys())
for k in kits:
    cells, paper = [], "-"
    for s in sensors:
        r = auc[s]
        if not r or k not in r["kits"]:
            cells += ["not run"] * 3
            continue
        kj = r["kits"][k]
        for m in ("form2fit", "form2fit_shape_fit", "orb_pe"):
            cells.append(f"{kj[m]['auc']:.4f}" if m in kj else "-")
        if "paper" in kj:
            paper = f"{kj['paper']['form2fit']:.3f} / {kj['paper']['orb_pe']:.3f}"
    lines.append(f"| {k} | " + " | ".join(cells) + f" | {paper} |")
mean_cells = []
for s in sensors:
    r = auc[s]
    for m in ("form2fit", "form2fit_shape_fit", "orb_pe"):
        mean_cells.append(f"**{r['mean'][m]:.4f}**" if r and m in r["mean"] else "-")
lines.append("| **mean** | " + " | ".join(mean_cells) + " | 0.094 / 0.089 |\n")
lines.append(f"Table I: {sequences} test sequences per kit collected by disassembly with seed {seed} under each sensor.\n")
lines.append("Commit(s) of the binary: " + ", ".join(f"`{c}`" for c in sorted(commits)) + "\n")
lines.append("Commands: one per run in `" + jdir + "/NAME.cmd`, e.g.\n")
for name in sorted(os.listdir(jdir)):
    if name.endswith(".cmd") and (name.startswith("table2_") and "tape-runner" in name or name.startswith("table1_")):
        with open(os.path.join(jdir, name)) as f:
            lines.append("    " + f.read().strip())
text = "\n".join(lines) + "\n"
tmp = os.path.join(out, "paper_tables.md.tmp")
with open(tmp, "w") as f:
    f.write(text)
os.replace(tmp, os.path.join(out, "paper_tables.md"))
print(text)
EOF
echo "paper_tables: $((elapsed / 60)) min $((elapsed % 60)) s; tables in $out/paper_tables.md"
exit $status
