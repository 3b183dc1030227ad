#!/usr/bin/env python3
"""The tables of docs/generalization.md from a `hopper study generalization` document.

The benchmark itself is the CLI's (`hopper study generalization`, issue 13's protocol). Its one
method that needs a Python package, the linear policy trained by CMA-ES, is trained first by
`scripts/train_linear_cmaes.py`, which writes a `hopper.linear/3` file; the study reads it with
`--policy` and plays it like every other method (so does any other policy file):

    python scripts/train_linear_cmaes.py --generations 40 --batch 20 --out linear.json
    hopper study generalization --policy linear.json --out gen.json
    python scripts/study_generalization.py gen.json      # the markdown tables

Your own method joins the same way: write its policy as a file hopper replays, or add your
method's scores to the document's `methods` list (one `test` score per test terrain, `starts`
per perturbed start) and its statistics with the same bins.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hopper import _args as args
from hopper import _hopper


def pct(v) -> str:
    return "–" if v is None else f"{v:.0%}"


# The tags this script reads: the current one, /4 (the leg cycles under their older names,
# renamed on reading) and /3 (shares of the bound over 0–3 cm and the starts only, no course).
SCHEMAS = (_hopper.GENERALIZATION_SCHEMA, "hopper.generalization/4", "hopper.generalization/3")

# The keys /5 renamed, by their /4 names.
_RENAMED = {"steps": "cycles", "median_steps": "median_cycles", "mean_steps": "mean_cycles", "max_steps": "max_cycles"}


def current_keys(v):
    """A /4 document (or part of one) with its keys as /5 names them."""
    if isinstance(v, dict):
        return {_RENAMED.get(k, k): current_keys(x) for k, x in v.items()}
    if isinstance(v, list):
        return [current_keys(x) for x in v]
    return v


def _bin_share(m: dict, cm: str) -> str:
    s = m.get("share_of_controller")
    if not s:
        return "–"
    b = next((b for b in s["bins"] if b["cm"] == cm), None)
    return "–" if b is None else f"{pct(b['cycles'])} / {pct(b['distance'])}"


def table(doc: dict) -> str:
    """The markdown tables of a `hopper.generalization/5` document (or /4, /3): per method and
    height bin, the perturbed starts and the Fig. 7 course, each as a share of the
    model-predictive controller (mean steps / mean distance)."""
    if doc["schema"] == "hopper.generalization/3":
        return table_v3(doc)
    if doc["schema"] == "hopper.generalization/4":
        doc = current_keys(doc)
    lines = ["| method | training episodes | largest obstacle (cm) | terrains | median / mean leg steps "
             "| all crossed | mean distance (m) | of the controller: steps / distance |",
             "|---|---|---|---|---|---|---|---|"]
    for m in doc["methods"]:
        for i, c in enumerate(m["bins"]):
            label = f"**{c['cm']} pooled**" if c["cm"] == "0–3" else c["cm"]
            median = f"**{c['median_cycles']:g}**" if c["cm"] == "0–3" else f"{c['median_cycles']:g}"
            head = f"{m['name']} | {m['training_episodes']:,}" if i == 0 else " | "
            lines.append(f"| {head} | {label} | {c['n']} | {median} / {c['mean_cycles']:.1f} | "
                         f"{pct(c['all_crossed'])} | {c['mean_distance']:.2f} | {_bin_share(m, c['cm'])} |")
    lines += ["", "| method | perturbed starts | median / mean leg steps | mean distance (m) "
              "| of the controller: steps / distance |", "|---|---|---|---|---|"]
    for m in doc["methods"]:
        c = m["start_stats"]
        if c:
            s = (m.get("share_of_controller") or {}).get("starts")
            share = f"{pct(s['cycles'])} / {pct(s['distance'])}" if s else "–"
            lines.append(f"| {m['name']} | {c['n']} | **{c['median_cycles']:g}** / {c['mean_cycles']:.1f} | "
                         f"{c['mean_distance']:.2f} | {share} |")
    heights = doc["course_heights_m"]
    lines += ["", "| method | " + " | ".join(f"Fig. 7, {100 * h:g} cm: steps (m)" for h in heights)
              + " | of the controller: steps / distance |", "|---|" + "---|" * (len(heights) + 1)]
    for m in doc["methods"]:
        cells = [f"{'**' if c['cleared'] else ''}{c['cycles']} ({c['distance']:.2f}){'** ✓' if c['cleared'] else ''}"
                 for c in m["course"]]
        s = (m.get("share_of_controller") or {}).get("course")
        share = f"{pct(s['cycles'])} / {pct(s['distance'])}" if s else "–"
        lines.append(f"| {m['name']} | " + " | ".join(cells) + f" | {share} |")
    return "\n".join(lines)


def table_v3(doc: dict) -> str:
    """The tables of a `hopper.generalization/3` document, as they were written."""
    lines = ["| method | training episodes | largest obstacle (cm) | terrains | median / mean leg steps "
             "| all crossed | mean distance (m) |", "|---|---|---|---|---|---|---|"]
    for m in doc["methods"]:
        for i, c in enumerate(m["bins"]):
            label = f"**{c['cm']} pooled**" if c["cm"] == "0–3" else c["cm"]
            median = f"**{c['median_steps']:g}**" if c["cm"] == "0–3" else f"{c['median_steps']:g}"
            head = f"{m['name']} | {m['training_episodes']:,}" if i == 0 else " | "
            lines.append(f"| {head} | {label} | {c['n']} | {median} / {c['mean_steps']:.1f} | "
                         f"{pct(c['all_crossed'])} | {c['mean_distance']:.2f} |")
    lines += ["", "| method | share of the bound: mean steps ≤3 cm | mean distance ≤3 cm | mean steps, starts "
              "| mean distance, starts |", "|---|---|---|---|---|"]
    for m in doc["methods"]:
        s = m["share_of_bound"]
        if s:
            lines.append(f"| {m['name']} | {pct(s['test_steps'])} | {pct(s['test_distance'])} | "
                         f"{pct(s['starts_steps'])} | {pct(s['starts_distance'])} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("study", type=Path, help="a hopper.generalization/4 (or /3) file")
    a = ap.parse_args()
    try:
        doc = json.loads(a.study.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{a.study}: not JSON: {e}") from None
    if doc.get("schema") not in SCHEMAS:
        sys.exit(f"{a.study}: schema = {doc.get('schema')!r}: expected one of {SCHEMAS!r}")
    print(table(doc))
    return 0


if __name__ == "__main__":
    sys.exit(args.run(main))
