#!/usr/bin/env python3
"""Work against precision: hopper, scipy's solve_ivp and MuJoCo on the same 10 s at 2.7 Hz.

    python benches/work_precision.py [--repeat 10] [--scipy-repeat 2] [--out docs/figures/work_precision] [--replot]

For each contender and setting (hopper and the scipy peer at rtol 1e-3 … 1e-10, atol = rtol / 1000, the
default pair 1e-6 / 1e-9 scaled; MuJoCo's Euler and RK4 at dt 1e-3 … 1.5625e-5, halving, with the robot's
own knee stops) it measures the CPU time of the run (process time, best of `--repeat`, or of as many as fit
in `--budget` seconds, at least one) and two errors against a tight reference, hopper at rtol 1e-13
(atol 1e-16):
- the touchdown error: the largest difference of the first five touchdown times, s;
- the distance error: the difference of the distance travelled after 10 s, m.
The reference is cross-checked against hopper at rtol 1e-12 and 1e-14 and the scipy peer at rtol 1e-12;
their largest difference is the floor below which an error is not resolved. MuJoCo's touchdowns are the
foot's crossings of the floor, interpolated linearly between steps; MuJoCo is also compared with its own
finest step of the same integrator, which says whether it converges to anything as dt shrinks.

Writes OUT.json (the measured points), OUT.png and OUT.svg (two log-log panels, error against CPU time,
one line per contender) and prints a Markdown table and, for each stated accuracy, the cheapest setting
of each contender that reaches it and the CPU-time ratios. Needs `pip install ./crates/hopper-py scipy
matplotlib`; MuJoCo (`pip install mujoco`) is left out when it is not installed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import hopper
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import scipy_hopper  # noqa: E402

SCHEMA = "hopper.work-precision/2"
OLDER_SCHEMAS = ("hopper.work_precision/1",)  # the same keys under the old tag separator, still redrawn
POLICY = [2.7] * 27  # 10.0 s at 2.7 Hz, compare.py's run
RTOLS = [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10]
MUJOCO_DTS = [1e-3 / 2**k for k in range(7)]  # 1e-3 … 1.5625e-5 s
INTEGRATORS = ["Euler", "RK4"]
ATOL_PER_RTOL = 1e-3
REFERENCE_RTOL = 1e-13
CROSS_CHECK_RTOLS = [1e-12, 1e-14]
SCIPY_REFERENCE_RTOL = 1e-12
TOUCHDOWNS = 5
# (touchdown error, s; distance error, m or None for no bound) at which the CPU times are compared.
ACCURACIES = [(1e-4, None), (1e-4, 1e-3), (1e-6, 1e-5), (1e-8, 1e-6)]


def best_time(fn: Callable[[], Any], repeat: int, budget_s: float) -> tuple[float, int, Any]:
    """The fastest of up to `repeat` calls in CPU seconds of this process (every thread's), how many
    calls were made (at least one, then no more than fit in `budget_s`), and the last result."""
    best, out, n = float("inf"), None, 0
    spent = 0.0
    while n < repeat and (n == 0 or spent + best <= budget_s):
        t0 = time.process_time()
        out = fn()
        dt = time.process_time() - t0
        best, spent, n = min(best, dt), spent + dt, n + 1
    return best, n, out


def hopper_robot(rtol: float) -> hopper.Robot:
    """The `paper` robot (what the peers implement) with `[solver] rtol` and atol = rtol / 1000."""
    return hopper.Robot.preset("paper").replace(**{"solver.rtol": rtol, "solver.atol": rtol * ATOL_PER_RTOL})


def run_hopper(policy: Sequence[float], rtol: float, repeat: int, budget_s: float) -> dict[str, Any]:
    """One hopper setting: CPU time, touchdown times (s), distance (m), status and RHS evaluations."""
    robot = hopper_robot(rtol)
    cpu, n, sim = best_time(lambda: hopper.simulate(policy, robot=robot, sample_rate=None), repeat, budget_s)
    return {
        "contender": "hopper", "setting": "rtol", "value": rtol, "cpu_s": cpu, "runs": n,
        "touchdowns_s": [e["t"] for e in sim.events if e["kind"] == "touchdown"][:TOUCHDOWNS],
        "distance_m": sim.outcome["distance"], "completed": sim.outcome["status"] == "completed",
        "status": sim.outcome["status"], "work": {"rhs_evals": sim.counters["rhs_evals"]},
    }


def run_scipy(policy: Sequence[float], rtol: float, repeat: int, budget_s: float) -> dict[str, Any]:
    """One setting of the scipy peer (RK45, max_step 0.01 s), as `run_hopper`."""
    cpu, n, r = best_time(lambda: scipy_hopper.simulate(policy, rtol=rtol, atol=rtol * ATOL_PER_RTOL),
                          repeat, budget_s)
    return {
        "contender": "scipy", "setting": "rtol", "value": rtol, "cpu_s": cpu, "runs": n,
        "touchdowns_s": list(r["touchdowns"][:TOUCHDOWNS]), "distance_m": r["distance"],
        "completed": r["outcome"] == "completed", "status": r["outcome"], "work": {"rhs_evals": r["nfev"]},
    }


def crossings(t: np.ndarray, height: np.ndarray, n: int) -> list[float]:
    """The first n times (s) `height` (m) falls through 0, linearly interpolated between samples."""
    i = np.nonzero((height[1:] <= 0.0) & (height[:-1] > 0.0))[0][:n]
    h0, h1 = height[i], height[i + 1]
    return [float(x) for x in t[i] + (t[i + 1] - t[i]) * h0 / (h0 - h1)]


def run_mujoco(policy: Sequence[float], integrator: str, dt: float, repeat: int, budget_s: float) -> dict[str, Any]:
    """One MuJoCo setting (benches/peers/mujoco_hopper.py, the robot's knee stops), as `run_hopper`;
    a run MuJoCo found unstable (it resets the state) has no touchdowns or distance."""
    import mujoco_hopper

    m = mujoco_hopper.model(integrator, dt)
    cpu, n, (t, q, _, unstable) = best_time(lambda: mujoco_hopper.run(policy, integrator, dt, m), repeat, budget_s)
    # rollout's rows are the states after each step; the start state is the apex at rest, foot 3 cm up.
    t = np.concatenate([[0.0], t])
    h = np.concatenate([[mujoco_hopper.P["y0"]], mujoco_hopper.foot_height(q)])
    steps = len(q)
    return {
        "contender": f"MuJoCo {integrator}", "setting": "dt", "value": dt, "cpu_s": cpu, "runs": n,
        "touchdowns_s": [] if unstable else crossings(t, h, TOUCHDOWNS),
        "distance_m": None if unstable else float(q[-1, 0]), "completed": not unstable,
        "status": "unstable" if unstable else "completed",
        "work": {"steps": steps, "rhs_evals": steps * (4 if integrator == "RK4" else 1)},
    }


def errors(point: dict[str, Any], ref: dict[str, Any]) -> tuple[float | None, float | None]:
    """(touchdown error, s; distance error, m) of `point` against `ref`; None where the point has
    fewer touchdowns than the reference or did not complete the policy."""
    td, td_ref = point["touchdowns_s"], ref["touchdowns_s"]
    td_err = max(abs(a - b) for a, b in zip(td, td_ref)) if len(td) >= len(td_ref) else None
    dist_err = abs(point["distance_m"] - ref["distance_m"]) if point["completed"] else None
    return td_err, dist_err


def measure(policy: Sequence[float] = POLICY, hopper_rtols: Sequence[float] = RTOLS,
            scipy_rtols: Sequence[float] = RTOLS, mujoco_dts: Sequence[float] = MUJOCO_DTS,
            integrators: Sequence[str] = INTEGRATORS, repeat: int = 10, scipy_repeat: int = 2,
            budget_s: float = 3.0, cross_check: bool = True) -> dict[str, Any]:
    """Every contender's points with their errors against hopper at REFERENCE_RTOL; the document
    OUT.json holds. MuJoCo is skipped (and says so) where it is not installed. `cross_check` adds the
    reference's own check (hopper at CROSS_CHECK_RTOLS, scipy at SCIPY_REFERENCE_RTOL)."""
    ref = run_hopper(policy, REFERENCE_RTOL, 1, budget_s)
    if not ref["completed"] or len(ref["touchdowns_s"]) < TOUCHDOWNS:
        raise RuntimeError(f"the reference (hopper, rtol {REFERENCE_RTOL:g}) ended {ref['status']!r} "
                           f"with {len(ref['touchdowns_s'])} touchdowns")
    checks = []
    if cross_check:
        checks = [run_hopper(policy, r, 1, budget_s) for r in CROSS_CHECK_RTOLS]
        checks.append(run_scipy(policy, SCIPY_REFERENCE_RTOL, 1, budget_s))
    points = [run_hopper(policy, r, repeat, budget_s) for r in hopper_rtols]
    points += [run_scipy(policy, r, scipy_repeat, budget_s) for r in scipy_rtols]
    try:
        import mujoco
        mujoco_version = mujoco.__version__
    except ImportError:
        mujoco_version = None
    if mujoco_version is not None:
        for integrator in integrators:
            own = [run_mujoco(policy, integrator, dt, repeat, budget_s) for dt in mujoco_dts]
            finest = min((p for p in own if p["completed"]), key=lambda p: p["value"], default=None)
            for p in own:
                p["against_own_finest"] = dict(zip(("touchdown_s", "distance_m"), errors(p, finest)))
                p["against_own_finest"]["dt"] = finest["value"]
            points += own
    for p in points + checks:
        p["touchdown_error_s"], p["distance_error_m"] = errors(p, ref)
    floor = [max(c["touchdown_error_s"] for c in checks), max(c["distance_error_m"] for c in checks)] if checks \
        else [None, None]
    return {
        "schema": SCHEMA,
        "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}",
        "mujoco": mujoco_version,
        "policy_hz": list(policy), "simulated_s": float(sum(1.0 / w for w in policy)), "touchdowns": TOUCHDOWNS,
        "atol_per_rtol": ATOL_PER_RTOL, "repeat": repeat, "scipy_repeat": scipy_repeat, "budget_s": budget_s,
        "reference": ref, "cross_checks": checks,
        "reference_floor": {"touchdown_s": floor[0], "distance_m": floor[1]},
        "points": points,
    }


def contenders(doc: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """The points grouped by contender, in the document's order."""
    out: dict[str, list[dict[str, Any]]] = {}
    for p in doc["points"]:
        out.setdefault(p["contender"], []).append(p)
    return out


def cheapest(points: Sequence[dict[str, Any]], td_tol: float, dist_tol: float | None) -> dict[str, Any] | None:
    """The point of least CPU time whose touchdown error is within `td_tol` (s) and distance error within
    `dist_tol` (m; None: any distance, even of a run that did not complete)."""
    ok = [p for p in points if p["touchdown_error_s"] is not None and p["touchdown_error_s"] <= td_tol
          and (dist_tol is None or (p["distance_error_m"] is not None and p["distance_error_m"] <= dist_tol))]
    return min(ok, key=lambda p: p["cpu_s"], default=None)


def label(p: dict[str, Any]) -> str:
    """A point's setting: "rtol 1e-6" or "dt 62.5 µs"."""
    if p["setting"] == "rtol":
        return "rtol " + f"{p['value']:.0e}".replace("e-0", "e-")
    return f"dt {p['value'] * 1e6:g} µs"


def fmt(x: float | None, spec: str = ".1e") -> str:
    return "—" if x is None else format(x, spec)


def table(doc: dict[str, Any]) -> str:
    """The Markdown table of every point and, below it, the ratios at the stated accuracies."""
    lines = ["| contender | setting | CPU time, ms | RHS evaluations | touchdown error, s | distance error, m | "
             "x at the end, m | 2nd touchdown, s | against its own finest dt: touchdown, distance |",
             "|---|---|---|---|---|---|---|---|---|"]
    for p in doc["points"]:
        own = p.get("against_own_finest")
        own_s = "—" if own is None else f"{fmt(own['touchdown_s'])} s, {fmt(own['distance_m'])} m"
        td2 = p["touchdowns_s"][1] if len(p["touchdowns_s"]) > 1 else None
        status = "" if p["completed"] else f" ({p['status']})"
        lines.append(f"| {p['contender']} | {label(p)}{status} | {p['cpu_s'] * 1e3:,.1f} | {p['work']['rhs_evals']:,} "
                     f"| {fmt(p['touchdown_error_s'])} | {fmt(p['distance_error_m'])} | {fmt(p['distance_m'], '+.4f')} "
                     f"| {fmt(td2, '.4f')} | {own_s} |")
    return "\n".join(lines)


def ratios(doc: dict[str, Any]) -> str:
    """For each of ACCURACIES, each contender's cheapest point that reaches it and its time over hopper's."""
    groups = contenders(doc)
    lines = []
    for td_tol, dist_tol in ACCURACIES:
        best = {name: cheapest(pts, td_tol, dist_tol) for name, pts in groups.items()}
        ours = best.get("hopper")
        parts = []
        for name, p in best.items():
            if p is None:
                parts.append(f"{name}: at no setting tried")
            elif name == "hopper" or ours is None:
                parts.append(f"{name}: {label(p)}, {p['cpu_s'] * 1e3:,.1f} ms")
            else:
                ratio = p["cpu_s"] / ours["cpu_s"]
                parts.append(f"{name}: {label(p)}, {p['cpu_s'] * 1e3:,.1f} ms ({ratio:.0f}× hopper)")
        bound = "any distance" if dist_tol is None else f"distance within {dist_tol:g} m"
        lines.append(f"touchdowns within {td_tol:g} s and {bound}: " + "; ".join(parts))
    return "\n".join(lines)


COLOURS = {"hopper": "tab:blue", "scipy": "tab:orange", "MuJoCo Euler": "tab:green", "MuJoCo RK4": "tab:red"}


def short(p: dict[str, Any]) -> str:
    """A point's label in the figure: its rtol, or its dt in µs, and how it ended if it did not complete."""
    text = label(p).split(" ")[1]
    return text if p["completed"] else f"{text} ({p['status'].replace('_', ' ')})"


def figure(doc: dict[str, Any], out: Path) -> None:
    """OUT.png and OUT.svg: touchdown error and distance error against CPU time, log-log."""
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    matplotlib.rcParams["svg.hashsalt"] = "work_precision"  # the same SVG ids every time
    fig = Figure(figsize=(12.0, 6.0), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2)
    panels = [("touchdown_error_s", "touchdown_s", "largest error of the first five touchdown times, s"),
              ("distance_error_m", "distance_m", f"error of the distance after {doc['simulated_s']:.0f} s, m")]
    bounds = [(1e-4, "touchdowns within 1e-4 s"), (1e-3, "distance within 1 mm")]
    for col, (key, own_key, ylabel) in enumerate(panels):
        ax = axes[col]
        for name, pts in contenders(doc).items():
            colour = COLOURS.get(name, "tab:gray")
            shown = [p for p in pts if p[key] is not None and p[key] > 0]
            ax.plot([p["cpu_s"] for p in shown], [p[key] for p in shown], "o-", color=colour, label=name, ms=4)
            for i, p in enumerate(shown):
                # Alternate above and below: MuJoCo's points lie along one flat line.
                ax.annotate(short(p), (p["cpu_s"], p[key]), textcoords="offset points",
                            xytext=(3, 4 if i % 2 == 0 else -10), fontsize=6, color=colour)
            own = [p for p in shown if p.get("against_own_finest", {}).get(own_key)]
            if own:
                ax.plot([p["cpu_s"] for p in own], [p["against_own_finest"][own_key] for p in own], "x--",
                        color=colour, alpha=0.6, ms=4, label=f"{name} against its own finest dt")
        floor = doc["reference_floor"][own_key]
        if floor:
            ax.axhline(floor, color="k", lw=0.8, ls=":", label="reference floor (spread of the cross-checks)")
        ax.axhline(bounds[col][0], color="gray", lw=0.8, ls="-.", label="stated accuracy")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"CPU time for {doc['simulated_s']:.0f} simulated s at 2.7 Hz, s "
                      f"(process time, best of up to {doc['repeat']})")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="major", lw=0.3)
        ax.set_title(f"{('touchdown times', 'distance')[col]} against hopper at rtol 1e-13; "
                     f"dash-dot: {bounds[col][1]}", fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    labels = [lab.replace("stated accuracy", "stated accuracy (1e-4 s, 1 mm)") for lab in labels]
    fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8)
    fig.suptitle("Work against precision, 10 s at 2.7 Hz on the paper robot (labels: rtol for hopper and scipy, "
                 "dt in µs for MuJoCo)", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    for suffix in (".png", ".svg"):
        path = out.with_suffix(suffix)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=suffix)
        os.close(fd)
        try:
            fig.savefig(tmp, dpi=120, metadata={"Date": None} if suffix == ".svg" else None)
            os.chmod(tmp, 0o644)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise


def read(path: Path) -> dict:
    """A measurement file of this script (``SCHEMA`` or one of ``OLDER_SCHEMAS``); ValueError if not."""
    doc = json.loads(path.read_text())
    if doc.get("schema") != SCHEMA and doc.get("schema") not in OLDER_SCHEMAS:
        raise ValueError(f"{path}: schema {doc.get('schema')!r} is not {SCHEMA!r}")
    return doc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=10, help="best of this many runs for hopper and MuJoCo (10)")
    ap.add_argument("--scipy-repeat", type=int, default=2, help="best of this many runs for scipy (2)")
    ap.add_argument("--budget", type=float, default=3.0,
                    help="no more repeats of one setting than fit in this many CPU seconds (3)")
    ap.add_argument("--out", type=Path, default=Path("docs/figures/work_precision"),
                    help="writes OUT.json, OUT.png, OUT.svg (docs/figures/work_precision)")
    ap.add_argument("--replot", action="store_true", help="measure nothing: redraw OUT.png, OUT.svg from OUT.json")
    a = ap.parse_args()
    for name in ("repeat", "scipy_repeat"):
        if getattr(a, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be at least 1, got {getattr(a, name)}")
    if not a.budget > 0:
        ap.error(f"--budget must be positive, got {a.budget}")
    if a.replot:
        try:
            doc = read(a.out.with_suffix(".json"))
        except ValueError as e:
            ap.error(str(e))
    else:
        doc = measure(repeat=a.repeat, scipy_repeat=a.scipy_repeat, budget_s=a.budget)
        a.out.parent.mkdir(parents=True, exist_ok=True)
        hopper._hopper.write_atomic(str(a.out.with_suffix(".json")), json.dumps(doc, indent=1) + "\n")
    figure(doc, a.out)
    floor = doc["reference_floor"]
    print(f"{doc['machine']}; MuJoCo {doc['mujoco'] or 'not installed'}; reference hopper rtol {REFERENCE_RTOL:g}: "
          f"distance {doc['reference']['distance_m']:+.9f} m, touchdowns "
          f"{', '.join(f'{t:.9f}' for t in doc['reference']['touchdowns_s'])} s; cross-checks within "
          f"{floor['touchdown_s']:.1e} s, {floor['distance_m']:.1e} m")
    print(table(doc))
    print(ratios(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
