#!/usr/bin/env python3
"""Why first placements fail: sorts the first placements of `eval success --out DIR` reports
(DIR/success.json) by cause, from the simulator's diagnostics in each step.

    /usr/bin/python3 scripts/failure_modes.py REPORT.json [REPORT.json ...] [--json]

The turn error is the action's turn minus the turn that would have seated the object
(`needed_turn_deg`: of the turns equal under the symmetry the judge counts, the nearest the
action's), wrapped to +-180 degrees. Categories, in this order:
  ok          the placement succeeded
  half_turn   turn error above 150 degrees
  other_turn  turn error 27 to 150 degrees
  one_bin     turn error 10 to 27 degrees (a 20-bin planner's neighbouring bin)
  place       turn right (under 10 degrees) but the object 5 mm or more from its nearest slot
              (a place off the hole, or another object's hole)
  seat        turn right and within 5 mm, but not seated (tilted, or on a rim)
  unknown     no action or no diagnostics (a planner failure)

Reports with `place_error_slot_mm` (the action's place minus where the pick point lands when
the object sits in its slot, in the slot's frame) also get, per category with the turn right
(ok, place, seat), the mean of that error and the median of its size along each slot axis: a
mean far from zero is a bias, a spread along one axis an ambiguity along it.
"""
import argparse
import json
import statistics
import sys

CATEGORIES = ("ok", "half_turn", "other_turn", "one_bin", "place", "seat", "unknown")


def wrap_deg(a):
    return (a + 180.0) % 360.0 - 180.0


def category(step):
    verdict = step.get("verdict") or {}
    if verdict.get("success"):
        return "ok"
    action, needed = step.get("action"), step.get("needed_turn_deg")
    if not action or needed is None or "xy_error_mm" not in verdict:
        return "unknown"
    error = abs(wrap_deg(action["theta_deg"] - needed))
    if error > 150:
        return "half_turn"
    if error > 27:
        return "other_turn"
    if error > 10:
        return "one_bin"
    return "place" if verdict["xy_error_mm"] >= 5 else "seat"


def failure_modes(report):
    """Counts per category over the report's first placements (objects never moved are not steps:
    they count as `unknown` too, so the counts add up to the report's placements)."""
    counts = dict.fromkeys(CATEGORIES, 0)
    for trial in report["per_trial"]:
        firsts = [s for s in trial["steps"] if s.get("first_placement")]
        for s in firsts:
            counts[category(s)] += 1
        counts["unknown"] += sum(1 for p in trial["placed"] if p < 0)
    return counts


def place_errors(report):
    """Per category with the turn right: the slot-frame place errors (mm) of its first placements."""
    errors = {c: [] for c in ("ok", "place", "seat")}
    for trial in report["per_trial"]:
        for s in trial["steps"]:
            c = category(s) if s.get("first_placement") else None
            if c in errors and "place_error_slot_mm" in s:
                errors[c].append(s["place_error_slot_mm"])
    return errors


def describe_errors(errors):
    parts = []
    for c, e in errors.items():
        if not e:
            continue
        mean = [statistics.fmean(v[i] for v in e) for i in (0, 1)]
        size = [statistics.median(abs(v[i]) for v in e) for i in (0, 1)]
        parts.append(f"{c} {len(e)}: mean ({mean[0]:+.1f}, {mean[1]:+.1f}), median |x| {size[0]:.1f}, |y| {size[1]:.1f}")
    return "; ".join(parts)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+")
    parser.add_argument("--json", action="store_true", help="print one JSON object per report")
    args = parser.parse_args()
    for path in args.reports:
        try:
            with open(path) as f:
                report = json.load(f)
            counts = failure_modes(report)
            errors = place_errors(report)
        except (OSError, ValueError, KeyError, TypeError) as e:
            sys.exit(f"failure_modes.py: {path}: not an `eval success` report with steps ({e})")
        if args.json:
            print(json.dumps({"report": path, "kit": report.get("kit"), "planner": report.get("planner"), **counts,
                              "place_errors_slot_mm": errors}))
        else:
            total = sum(counts.values())
            print(f"{path}: {report.get('kit')}, {report.get('planner')} planner, {total} placements: "
                  + ", ".join(f"{k} {v}" for k, v in counts.items() if v))
            if any(errors.values()):
                print(f"  place error in the slot frame (mm): {describe_errors(errors)}")


if __name__ == "__main__":
    main()
