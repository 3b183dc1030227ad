#!/usr/bin/env python3
"""Systematic search over the reconstruction's free choices (MODEL.md §7, "reconstruction"),
scored by `hopper scorecard` (docs/fidelity.md). Every value the paper states is kept, except in
the candidates marked `deviates`, which test the suspects of MODEL.md §8 and say so.

    python3 scripts/calibrate.py [--stage 1|2|all] [--random 100] [--out docs/calibration/search.json]

Writes every candidate's overrides and scorecard to the output JSON and prints a table. Stage 1
changes one choice at a time from the `paper` preset; stage 2 combines the knee-stop widths and
stiffnesses that matter most with the other choices; stage 3 varies the remaining free choices
(phase, spring side, mass split, centres of mass, body bar) around stage 2's winner.
"""

from __future__ import annotations

import argparse
import itertools
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "hopper"


def toml_of(overrides: dict[str, dict[str, object]]) -> str:
    out = []
    for section, fields in overrides.items():
        out.append(f"[{section}]")
        for k, v in fields.items():
            out.append(f"{k} = {json.dumps(v)}")
    return "\n".join(out) + "\n"


def stops(width: float, k_stop: float | None = None, c_stop: float | None = None) -> dict:
    knee: dict[str, object] = {"flex_stop_deg": 120.0 - width, "ext_stop_deg": 120.0 + width}
    if k_stop is not None:
        knee["k_stop"] = k_stop
    if c_stop is not None:
        knee["c_stop"] = c_stop
    return {"knee": knee}


def merge(*parts: dict) -> dict:
    out: dict[str, dict] = {}
    for p in parts:
        for s, f in p.items():
            out.setdefault(s, {}).update(f)
    return out


def stage1() -> list[tuple[str, dict, bool]]:
    c: list[tuple[str, dict, bool]] = [("paper", {}, False)]
    c += [("spring inside", {"knee": {"spring_side": "inside"}}, False)]
    c += [("bilateral spring", {"knee": {"tension_only": False}}, False)]
    c += [("knee bends backward", {"knee": {"bends": "backward"}}, False)]
    c += [("hip sign reversed", {"hip": {"forward_positive": False}}, False)]
    c += [("phase 0°", {"hip": {"phase_deg": 0.0}}, False)]
    c += [("phase 90°", {"hip": {"phase_deg": 90.0}}, False)]
    c += [("mass 0.50/0.15/0.15", {"mass": {"mb": 0.50, "m1": 0.15, "m2": 0.15}}, False)]
    c += [("mass 0.66/0.07/0.07", {"mass": {"mb": 0.66, "m1": 0.07, "m2": 0.07}}, False)]
    c += [(f"stops ±{w}°", stops(w), False) for w in (1, 3, 4, 6, 8, 10, 14)]
    c += [(f"k_stop {k}", stops(2, k_stop=k), False) for k in (50, 100, 400, 1000)]
    c += [(f"c_stop {d}", stops(2, c_stop=d), False) for d in (0.05, 1.0)]
    c += [("fail ±10°", {"knee": {"fail_min_deg": 110.0, "fail_max_deg": 130.0}}, False)]
    c += [("fail ±25°", {"knee": {"fail_min_deg": 95.0, "fail_max_deg": 145.0}}, False)]
    c += [(f"torque limit {t} N·m", {"hip": {"torque_limit": t}}, False) for t in (0.5, 1.0, 2.0)]
    # MODEL.md §8's suspect: a spring stiff enough to carry the robot (deviates from 600 N/m).
    c += [
        (f"K {k} N/m, stops ±15°", merge({"knee": {"k": float(k)}}, stops(15)), True)
        for k in (6000, 20000, 60000)
    ]
    return c


def stage2() -> list[tuple[str, dict, bool]]:
    c = []
    # Between a locked knee (fixed frequencies stable, random sequences too) and a loose one
    # (both fail): the stop width, stiffness and damping that stage 1 shows matter most.
    for w, k, d in itertools.product((4, 5, 6, 7), (50, 200, 400), (0.3, 1.0)):
        c.append((f"stops ±{w}°, k_stop {k}, c_stop {d}", stops(w, k_stop=k, c_stop=d), False))
    for w, m in itertools.product((5, 6), ((0.66, 0.07, 0.07), (0.62, 0.09, 0.09))):
        mass = {"mass": dict(zip(("mb", "m1", "m2"), m))}
        c.append((f"stops ±{w}°, mass {m[0]}/{m[1]}/{m[2]}", merge(stops(w), mass), False))
    for k, w, d in itertools.product((20000, 60000), (8, 10, 12), (0.3, 1.0)):
        c.append((f"K {k} N/m, stops ±{w}°, c_stop {d}", merge({"knee": {"k": float(k)}}, stops(w, c_stop=d)), True))
    return c


def stage3() -> list[tuple[str, dict, bool]]:
    """Around the stage-2 winner (stops ±7°, k_stop 50, c_stop 1.0): the remaining free choices."""
    base = stops(7, k_stop=50, c_stop=1.0)
    c = []
    for ph in (150.0, 165.0, 195.0, 210.0):
        c.append((f"winner, phase {ph:.0f}°", merge(base, {"hip": {"phase_deg": ph}}), False))
    c.append(("winner, spring inside", merge(base, {"knee": {"spring_side": "inside"}}), False))
    c.append(("winner, bilateral spring", merge(base, {"knee": {"tension_only": False}}), False))
    for m in ((0.62, 0.09, 0.09), (0.66, 0.07, 0.07), (0.54, 0.13, 0.13)):
        c.append((f"winner, mass {m[0]}/{m[1]}/{m[2]}", merge(base, {"mass": dict(zip(("mb", "m1", "m2"), m))}), False))
    for c1, c2 in ((0.04, 0.05), (0.08, 0.10), (0.06, 0.05), (0.06, 0.10)):
        c.append((f"winner, c1 {c1} m, c2 {c2} m", merge(base, {"mass": {"c1": c1, "c2": c2}}), False))
    for body in ((-0.055, 0.055), (-0.11, 0.02)):
        geometry = {"geometry": {"body_back": body[0], "body_front": body[1]}}
        c.append((f"winner, body {body[0]}..{body[1]} m", merge(base, geometry), False))
    for w, d in ((6, 1.5), (7, 1.5), (7, 2.0), (8, 2.0)):
        c.append((f"stops ±{w}°, k_stop 50, c_stop {d}", stops(w, k_stop=50, c_stop=d), False))
    return c


def score(name: str, overrides: dict, deviates: bool, random: int, tmp: Path) -> dict:
    robot = tmp / "robot.toml"
    robot.write_text(f"name = {json.dumps(name)}\n" + toml_of(overrides))
    out = tmp / "score.json"
    p = subprocess.run([str(BIN), "scorecard", "--robot", str(robot), "--random", str(random), "--out", str(out)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        return {"name": name, "overrides": overrides, "deviates": deviates, "error": p.stderr.strip()}
    card = json.loads(out.read_text())["scorecard"]
    return {"name": name, "overrides": overrides, "deviates": deviates, "met": card["met"],
            "claims": {c["id"]: {"met": c["met"], "value": c["value"], "ours": c["ours"]} for c in card["claims"]}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stage", choices=["1", "2", "3", "all"], default="all")
    ap.add_argument("--random", type=int, default=100)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "calibration" / "search.json")
    a = ap.parse_args()
    if not BIN.exists():
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "hopper-cli"], cwd=ROOT, check=True)
    cands = (stage1() if a.stage in ("1", "all") else []) + (stage2() if a.stage in ("2", "all") else [])
    cands += stage3() if a.stage in ("3", "all") else []
    rows = []
    ids = [
        "self_stable", "hold_apex", "gait_clusters", "sequences_beat_fixed", "step_limit", "knee_spring",
        "learning_needed",
    ]
    print("| candidate | met | " + " | ".join(ids) + " |")
    print("|---|---|" + "---|" * len(ids))
    with tempfile.TemporaryDirectory() as d:
        for name, ov, dev in cands:
            r = score(name, ov, dev, a.random, Path(d))
            rows.append(r)
            if "error" in r:
                print(f"| {name} | error: {r['error']} |", flush=True)
                continue
            bold = {i: "**" if r["claims"][i]["met"] else "" for i in ids}
            cells = [f"{bold[i]}{r['claims'][i]['value']:.2f}{bold[i]}" for i in ids]
            print(f"| {name}{' (deviates)' if dev else ''} | {r['met']} | " + " | ".join(cells) + " |", flush=True)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_suffix(".tmp")
    doc = {"schema": "hopper.calibration/1", "random": a.random, "candidates": rows}
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(a.out)
    print(f"wrote {a.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
