#!/usr/bin/env python3
"""Search the reconstruction's free choices (MODEL.md §7) with optuna's NSGA-II for robots that
meet the paper's claims 1, 7 and 5 together (docs/fidelity.md, "The optimiser's search").

    python scripts/fidelity_search.py search --trials 1000 --random 40
    python scripts/fidelity_search.py export --out docs/calibration/fidelity-search.json
    python scripts/fidelity_search.py validate --top 6 --sets 5 --random 200 --add
    python scripts/fidelity_search.py figure --search docs/calibration/fidelity-search.json
    python scripts/fidelity_search.py fixed     # 2.7 Hz for 30 cycles: distance per cycle

Every candidate is scored by ``hopper.scorecard`` (the core's parallel runner, GIL released) on
the same random sequences (numbers 0..random−1: common random numbers), without the return map,
and the study maximises three continuous margins: claim 1 (share of the ten action frequencies
hopping forward for 30 cycles − 0.7), claim 7 (0.2 − share of random 50-step sequences that
survive 20 steps) and claim 5 (the step-limit margin of ``hopper.scorecard``). The study lives in
optuna's storage, so an interrupted search resumes where it stopped and a rerun with the same
seed and storage proposes the same candidates. No value the paper states is searched.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

import hopper
from hopper import _args as args

ROOT = Path(__file__).resolve().parents[1]
#: The repository's calibration records: read (the hand-staged candidates, the calibrated
#: preset's scorecard), never written.
CALIBRATION = ROOT / "docs" / "calibration"
#: Where the outputs go by default: docs/calibration under the current folder (the repository's
#: own when run from its root, as above), never the repository's from anywhere else.
OUT = Path("docs") / "calibration"
STUDY = "fidelity"
REST_DEG = 120.0  # Table I
TOTAL_MASS = 0.80  # kg, Table I
L0, L3, L4 = 0.150, 0.120, 0.110  # m, Table I
OBJECTIVES = ("self_stable", "learning_needed", "step_limit")
# Hypervolume reference: the worst value of each margin.
REFERENCE = (-0.7, -0.8, -1.0)


def overrides(p: dict[str, Any]) -> dict[str, Any]:
    """Robot overrides of one point of the search space (every one a reconstruction choice)."""
    flex, ext = REST_DEG - p["flex_width_deg"], REST_DEG + p["ext_width_deg"]
    mb = p["mb"]
    m1 = (TOTAL_MASS - mb) * p["m1_share"]
    m2 = TOTAL_MASS - mb - m1
    c1, c2 = p["c1_frac"] * L3, p["c2_frac"] * L0
    out: dict[str, Any] = {
        "flex_stop_deg": flex,
        "ext_stop_deg": ext,
        "k_stop": p["k_stop"],
        "c_stop": p["c_stop"],
        "fail_min_deg": flex - p["fail_gap_flex_deg"],
        "fail_max_deg": ext + p["fail_gap_ext_deg"],
        "mb": mb,
        "m1": m1,
        "m2": m2,
        "c1": c1,
        "c2": c2,
        # Inertias about the centre of mass, as a factor of a uniform rod's.
        "i1": p["i1_factor"] * m1 * L3 * L3 / 12.0,
        "i2": p["i2_factor"] * m2 * L0 * L0 / 12.0,
        "body_front": p["body_front"],
        "body_back": p["body_front"] - L4,
        "phase_deg": p["phase_deg"],
        "spring_side": p["spring_side"],
        "tension_only": p["tension_only"],
    }
    if p.get("torque_limited"):
        out["torque_limit"] = p["torque_limit"]
    return out


def suggest(trial: Any) -> dict[str, Any]:
    """The search space: MODEL.md §7's reconstruction choices, continuous where continuous."""
    p: dict[str, Any] = {
        "flex_width_deg": trial.suggest_float("flex_width_deg", 0.5, 15.0),
        "ext_width_deg": trial.suggest_float("ext_width_deg", 0.5, 15.0),
        "k_stop": trial.suggest_float("k_stop", 5.0, 2000.0, log=True),
        "c_stop": trial.suggest_float("c_stop", 0.01, 5.0, log=True),
        "fail_gap_flex_deg": trial.suggest_float("fail_gap_flex_deg", 1.0, 20.0),
        "fail_gap_ext_deg": trial.suggest_float("fail_gap_ext_deg", 1.0, 20.0),
        "mb": trial.suggest_float("mb", 0.40, 0.72),
        "m1_share": trial.suggest_float("m1_share", 0.2, 0.8),
        "c1_frac": trial.suggest_float("c1_frac", 0.15, 0.85),
        "c2_frac": trial.suggest_float("c2_frac", 0.15, 0.85),
        "i1_factor": trial.suggest_float("i1_factor", 0.25, 3.0, log=True),
        "i2_factor": trial.suggest_float("i2_factor", 0.25, 3.0, log=True),
        "body_front": trial.suggest_float("body_front", 0.0, L4),
        "phase_deg": trial.suggest_float("phase_deg", 0.0, 360.0),
        "spring_side": trial.suggest_categorical("spring_side", ["outside", "inside"]),
        "tension_only": trial.suggest_categorical("tension_only", [True, False]),
        "torque_limited": trial.suggest_categorical("torque_limited", [False, True]),
    }
    if p["torque_limited"]:
        p["torque_limit"] = trial.suggest_float("torque_limit", 1.0, 30.0, log=True)
    return p


# The two presets as points of the space (uniform rods, the body bar behind the hip).
PRESET_POINTS = {
    "paper": {"flex_width_deg": 2.0, "ext_width_deg": 2.0, "k_stop": 200.0, "c_stop": 0.3},
    "calibrated": {"flex_width_deg": 7.0, "ext_width_deg": 7.0, "k_stop": 50.0, "c_stop": 1.0},
}
for _name, _p in PRESET_POINTS.items():
    flex_stop = REST_DEG - _p["flex_width_deg"]
    ext_stop = REST_DEG + _p["ext_width_deg"]
    _p.update({
        "fail_gap_flex_deg": flex_stop - 103.0, "fail_gap_ext_deg": 137.0 - ext_stop, "mb": 0.58, "m1_share": 0.5,
        "c1_frac": 0.5, "c2_frac": 0.5, "i1_factor": 1.0, "i2_factor": 1.0, "body_front": 0.0, "phase_deg": 180.0,
        "spring_side": "outside", "tension_only": True, "torque_limited": False,
    })


def evaluate(robot: hopper.Robot, random: int, first: int = 0, return_map: bool = False,
             resamples: int = 0) -> dict[str, Any]:
    """The scorecard of one robot, reduced to what the study keeps."""
    card = hopper.scorecard(robot, random=random, first=first, return_map=return_map, resamples=resamples,
                            seed=first + 1)
    sc = card["scorecard"]
    return {
        "margins": card["margins"],
        "met": {c["id"]: c["met"] for c in sc["claims"]},
        "values": {c["id"]: c["value"] for c in sc["claims"]},
        "steps": sc["steps"],
        "confidence": card["confidence"],
    }


def objective_values(ev: dict[str, Any]) -> list[float]:
    return [ev["margins"][k] for k in OBJECTIVES]


def check_storage(url: str) -> None:
    """Refuses an SQLite storage whose folder does not exist (the default is relative to the
    current folder: run from the repository's root, or give --storage), naming it."""
    if url.startswith("sqlite:///"):
        folder = Path(url[len("sqlite:///"):]).parent
        if str(folder) and not folder.is_dir():
            raise OSError(f"--storage {url}: folder {folder} does not exist here (run from the repository's root, "
                          "or give --storage)")


def cmd_search(a: argparse.Namespace) -> int:
    import optuna

    check_storage(a.storage)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.NSGAIISampler(population_size=a.population, seed=a.seed)
    study = optuna.create_study(study_name=STUDY, storage=a.storage, sampler=sampler, load_if_exists=True,
                                directions=["maximize"] * len(OBJECTIVES))
    study.set_user_attr("random", a.random)
    if len(study.trials) == 0:
        for p in PRESET_POINTS.values():
            study.enqueue_trial(p)
    done = sum(t.state.name == "COMPLETE" for t in study.trials)
    deadline = None if a.until is None else time.time() + a.until

    def objective(trial: Any) -> list[float]:
        p = suggest(trial)
        try:
            robot = hopper.Robot.preset("paper").replace(**overrides(p))
        except ValueError as e:  # a point the robot's checks refuse
            trial.set_user_attr("invalid", str(e))
            raise optuna.TrialPruned() from e
        t0 = time.perf_counter()
        ev = evaluate(robot, a.random)
        trial.set_user_attr("seconds", time.perf_counter() - t0)
        for k in ("margins", "met", "values", "steps"):
            trial.set_user_attr(k, ev[k])
        return objective_values(ev)

    while done < a.trials and (deadline is None or time.time() < deadline):
        study.optimize(objective, n_trials=1)
        done = sum(t.state.name == "COMPLETE" for t in study.trials)
        t = study.trials[-1]
        if t.values is not None:
            print(f"trial {t.number}: {' '.join(f'{v:+.3f}' for v in t.values)} "
                  f"met {sum(t.user_attrs['met'].values())} ({t.user_attrs['seconds']:.1f} s)", flush=True)
    return 0


def hypervolume(points: list[list[float]], ref: tuple[float, ...] = REFERENCE) -> float:
    """Volume dominated by `points` (maximised, 3 objectives) above `ref`: exact, by slicing
    along the third objective and measuring each slice's 2-D staircase."""
    pts = sorted({tuple(max(v, r) for v, r in zip(p, ref)) for p in points}, key=lambda p: -p[2])
    vol = 0.0
    for i, p in enumerate(pts):
        z_next = pts[i + 1][2] if i + 1 < len(pts) else ref[2]
        if p[2] <= z_next:
            continue
        # The 2-D front of every point at or above this slice.
        area, best_y = 0.0, ref[1]
        for x, y, _ in sorted(pts[: i + 1], key=lambda q: -q[0]):
            if y > best_y:
                area += (x - ref[0]) * (y - best_y)
                best_y = y
        vol += area * (p[2] - z_next)
    return vol


def pareto(points: list[list[float]]) -> list[int]:
    """Indices of the points no other point dominates (maximised)."""
    out = []
    for i, p in enumerate(points):
        if not any(all(q[k] >= p[k] for k in range(len(p))) and q != p for q in points):
            out.append(i)
    return out


def cmd_export(a: argparse.Namespace) -> int:
    import optuna

    check_storage(a.storage)
    study = optuna.load_study(study_name=STUDY, storage=a.storage)
    rows = []
    for t in study.trials:
        if t.state.name != "COMPLETE":
            continue
        rows.append({"number": t.number, "params": t.params, "overrides": overrides(t.params),
                     **{k: t.user_attrs[k] for k in ("margins", "met", "values", "steps", "seconds")}})
    points = [[r["margins"][k] for k in OBJECTIVES] for r in rows]
    history = [{"trials": n, "hypervolume": hypervolume(points[:n])}
               for n in list(range(100, len(points) + 1, 100)) + ([len(points)] if len(points) % 100 else [])]
    doc = {"schema": "hopper.fidelity-search/2", "random": study.user_attrs.get("random"),
           "objectives": list(OBJECTIVES), "reference": list(REFERENCE), "hypervolume": history,
           "pareto": [rows[i]["number"] for i in pareto(points)], "trials": rows}
    write_json(a.out, doc)
    for h in history:
        print(f"{h['trials']} trials: hypervolume {h['hypervolume']:.5f}")
    print(f"{len(rows)} trials, {len(doc['pareto'])} on the frontier; wrote {a.out}", file=sys.stderr)
    return 0


def write_json(path: Path, doc: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(path)


def cmd_validate(a: argparse.Namespace) -> int:
    """The full scorecard (return map included) of the presets and the frontier's best, on
    `sets` independent sets of random sequences, with bootstrap intervals."""
    search = json.loads(a.search.read_text())
    by_number = {r["number"]: r for r in search["trials"]}
    front = [by_number[n] for n in search["pareto"]]
    # The frontier's candidates meeting both claim 1 and 7 on the search sample first, then by
    # their met count, then the sum of the three margins.
    front.sort(key=lambda r: (-(r["met"]["self_stable"] and r["met"]["learning_needed"]),
                              -sum(r["met"].values()), -sum(r["margins"][k] for k in OBJECTIVES)))
    # NSGA-II proposes some points again; each robot is validated once, under its first number.
    unique: dict[str, dict[str, Any]] = {}
    for r in front:
        unique.setdefault(json.dumps(r["overrides"], sort_keys=True), r)
    cands: list[tuple[str, dict[str, Any] | None]] = [] if a.no_presets else [("paper", {}), ("calibrated", None)]
    cands += [(f"trial {r['number']}", r["overrides"]) for r in list(unique.values())[: a.top]]
    # With --add, the robots already in the output file keep their sets and only new ones run.
    out = json.loads(a.out.read_text())["candidates"] if a.add and a.out.exists() else []
    done = {c["name"] for c in out}
    for name, ov in cands:
        if name in done:
            continue
        robot = hopper.Robot.preset("calibrated") if ov is None else hopper.Robot.preset("paper").replace(**ov)
        sets = []
        for s in range(a.sets):
            ev = evaluate(robot, a.random, first=s * a.random, return_map=True, resamples=a.resamples)
            sets.append(ev)
            print(f"{name} set {s}: met {sum(ev['met'].values())} "
                  + " ".join(f"{k}={'Y' if v else 'n'}" for k, v in ev["met"].items()), flush=True)
        robust = {k: all(e["met"][k] for e in sets) for k in sets[0]["met"]}
        out.append({"name": name, "overrides": ov, "random": a.random, "sets": sets,
                    "met_in_every_set": robust, "claims_met_robustly": sum(robust.values())})
    write_json(a.out, {"schema": "hopper.fidelity-validation/2", "random": a.random, "sets": a.sets,
                       "resamples": a.resamples, "candidates": out})
    return 0


def cmd_fixed(a: argparse.Namespace) -> int:
    """The paper's own baseline: 30 cycles at a fixed 2.7 Hz, distance per cycle, per robot."""
    robots: list[tuple[str, hopper.Robot]] = [(n, hopper.Robot.preset(n)) for n in ("paper", "calibrated")]
    if a.validation is not None and a.validation.exists():
        for c in json.loads(a.validation.read_text())["candidates"]:
            if c["overrides"]:
                robots.append((c["name"], hopper.Robot.preset("paper").replace(**c["overrides"])))
    print("| robot | status | cycles | distance (m) | speed (m/s) | distance per cycle, cycles 1–30 (mm) |")
    print("|---|---|---|---|---|---|")
    for name, robot in robots:
        run = hopper.simulate([a.omega] * a.cycles, robot=robot, sample_rate=None)
        xs = [0.0] + [c["x_end"] for c in run.cycles if c["completed"]]
        per = " ".join(f"{1000 * (x1 - x0):+.0f}" for x0, x1 in zip(xs, xs[1:]))
        o = run.outcome
        print(f"| {name} | {o['status']} | {o['cycles_completed']} | {o['distance']:+.2f} | {o['speed']:+.3f} "
              f"| {per} |")
    return 0


_RATES = re.compile(r"m: ([\d/]+)%; a −0\.05 m drop: (\d+)%")


def earlier_points() -> list[tuple[str, list[float]]]:
    """The 89 hand-staged candidates of the earlier staged search (docs/fidelity.md), as margins (their scorecards at
    100 random sequences)."""
    out = []
    for f in ("search.json", "search-stage2.json", "search-stage3.json"):
        for c in json.loads((CALIBRATION / f).read_text())["candidates"]:
            if "claims" not in c:
                continue
            cl = c["claims"]
            m = _RATES.search(cl["step_limit"]["ours"])
            rates = [int(v) / 100 for v in m.group(1).split("/")] + [int(m.group(2)) / 100]
            low, tall = sum(rates[:3]) / 3, (rates[3] + rates[4]) / 2
            step = min(0.5 * low - tall, rates[0], rates[1], rates[2], rates[5])
            out.append((c["name"], [cl["self_stable"]["value"] - 0.7, 0.2 - cl["learning_needed"]["value"], step]))
    return out


def cmd_figure(a: argparse.Namespace) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    search = json.loads(a.search.read_text())
    rows = search["trials"]
    pts = [[r["margins"][k] for k in OBJECTIVES] for r in rows]
    front = set(search["pareto"])
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6))
    share = [0.7 + p[0] for p in pts]
    survive = [0.2 - p[1] for p in pts]
    sc = ax.scatter(survive, share, c=[p[2] for p in pts], cmap="viridis", s=10, alpha=0.6,
                    label=f"optimiser ({len(rows)} candidates)")
    fr = [i for i, r in enumerate(rows) if r["number"] in front]
    ax.scatter([survive[i] for i in fr], [share[i] for i in fr], facecolors="none", edgecolors="red", s=40,
               label="optimiser's Pareto frontier")
    early = earlier_points()
    ax.scatter([0.2 - p[1] for _, p in early], [0.7 + p[0] for _, p in early], marker="x", color="grey", s=25,
               label="89 hand-staged candidates")
    for name, p in early:
        if name in ("paper",):
            ax.scatter([0.2 - p[1]], [0.7 + p[0]], marker="*", color="black", s=160, label="paper (100)")
    cal = json.loads((CALIBRATION / "scorecard-calibrated.json").read_text())["scorecard"]["claims"]
    cv = {c["id"]: c["value"] for c in cal}
    ax.scatter([cv["learning_needed"]], [cv["self_stable"]], marker="P", color="orange", s=160,
               edgecolors="black", label="calibrated (1,000 sequences)")
    if a.validation.exists():
        by_number = {r["number"]: i for i, r in enumerate(rows)}
        # Validated candidates often share a grid point: one label per point, listing each
        # candidate's number and the claims it meets in every set.
        at: dict[tuple[float, float], list[str]] = {}
        for c in json.loads(a.validation.read_text())["candidates"]:
            n = int(c["name"].split()[1]) if c["name"].startswith("trial ") else None
            if n in by_number:
                i = by_number[n]
                at.setdefault((survive[i], share[i]), []).append(f"{n} ({c['claims_met_robustly']})")
        # In a column right of the green corner, top to bottom, so labels never overlap.
        for k, ((x, y), names) in enumerate(sorted(at.items(), key=lambda p: (-p[0][1], p[0][0]))):
            ax.annotate(", ".join(names), (x, y), xytext=(0.45, 0.97 - 0.065 * k), fontsize=7,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "grey", "lw": 0.4},
                        arrowprops={"arrowstyle": "-", "lw": 0.5, "color": "grey"})
    ax.axhline(0.7, color="k", lw=0.8, ls="--")
    ax.axvline(0.2, color="k", lw=0.8, ls="--")
    ax.fill_between([0, 0.2], 0.7, 1.02, color="green", alpha=0.08)
    ax.text(0.01, 1.03, "claims 1 and 7 met", fontsize=8, color="green")
    ax.set_xlabel("claim 7: share of random 50-step sequences surviving 20 steps")
    ax.set_ylabel("claim 1: share of action frequencies stable for 30 cycles")
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.05, 1.05)
    fig.colorbar(sc, ax=ax, label="claim 5 margin (> 0: met)")
    ax.legend(fontsize=7, loc="lower right")
    hv = search["hypervolume"]
    ax2.plot([h["trials"] for h in hv], [h["hypervolume"] for h in hv], "o-")
    ax2.set_xlabel("trials")
    ax2.set_ylabel("hypervolume of the frontier (claims 1, 7, 5 margins)")
    ax2.set_title("does the frontier still move?", fontsize=9)
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}", file=sys.stderr)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("search", help="run (or resume) the study")
    s.add_argument("--storage", default="sqlite:///docs/calibration/fidelity.db", help="optuna storage URL")
    s.add_argument("--trials", type=args.int_in("--trials", 1, 10_000_000), default=1000,
                   help="stop at this many completed trials")
    s.add_argument("--until", type=args.finite("--until", positive=True), default=None,
                   help="or after this many seconds")
    s.add_argument("--random", type=args.int_in("--random", 1, 100_000), default=40,
                   help="random sequences per claim (common to all trials)")
    s.add_argument("--population", type=args.int_in("--population", 2, 100_000), default=40, help="NSGA-II population")
    s.add_argument("--seed", type=args.int_in("--seed", 0, 2**32 - 1), default=16)
    e = sub.add_parser("export", help="the study's trials, frontier and hypervolume as JSON")
    e.add_argument("--storage", default="sqlite:///docs/calibration/fidelity.db")
    e.add_argument("--out", type=Path, default=OUT / "fidelity-search.json")
    v = sub.add_parser("validate", help="full scorecards of the frontier's best on independent sets")
    v.add_argument("--search", type=Path, default=OUT / "fidelity-search.json")
    v.add_argument("--out", type=Path, default=OUT / "fidelity-validation.json")
    v.add_argument("--top", type=args.int_in("--top", 1, 100_000), default=4, help="frontier candidates to validate")
    v.add_argument("--no-presets", action="store_true", help="leave out paper and calibrated")
    v.add_argument("--sets", type=args.int_in("--sets", 1, 10_000), default=5)
    v.add_argument("--random", type=args.int_in("--random", 1, 100_000), default=200)
    v.add_argument("--resamples", type=args.int_in("--resamples", 0, 1_000_000), default=1000)
    v.add_argument("--add", action="store_true", help="keep the robots already in --out, validate only new ones")
    f = sub.add_parser("figure", help="the frontier figure")
    f.add_argument("--search", type=Path, default=OUT / "fidelity-search.json")
    f.add_argument("--validation", type=Path, default=OUT / "fidelity-validation.json")
    f.add_argument("--out", type=Path, default=Path("docs") / "figures" / "fidelity_frontier.png")
    x = sub.add_parser("fixed", help="distance per cycle at a fixed frequency, per preset and validated candidate")
    x.add_argument("--validation", type=Path, default=OUT / "fidelity-validation.json")
    x.add_argument("--omega", type=args.finite("--omega", positive=True), default=2.7)
    x.add_argument("--cycles", type=args.int_in("--cycles", 1, 1_000_000), default=30)
    a = ap.parse_args(argv)
    cmds = {"search": cmd_search, "export": cmd_export, "validate": cmd_validate, "figure": cmd_figure,
            "fixed": cmd_fixed}
    return cmds[a.cmd](a)


if __name__ == "__main__":
    sys.exit(args.run(main))
