#!/usr/bin/env python3
"""hopper against the plain scipy implementation of MODEL.md (benches/peers/scipy_hopper.py),
side by side in one process: the same robot, start, policies and tolerances.

    python benches/compare.py [--repeat 10]

Times are CPU seconds of this process, best of `--repeat` (10; one run for scipy): every contender runs
on one thread. Prints, for 10 simulated seconds at 2.7 Hz and for a small campaign's worth of episodes (20
random 20-step policies over the paper's ten actions): the wall-time ratio, the RHS-evaluation
ratio, and the agreement of the first five cycles' apex heights and touchdown times (largest
difference; they must agree to 1e-4). Needs `pip install ./crates/hopper-py scipy`. With `pip install
mujoco` it also times MuJoCo on the same 10 s (benches/peers/mujoco_hopper.py) at several integrators
and steps, and prints where each lands, which shows that its answers do not converge as dt shrinks.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import hopper
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))
import scipy_hopper  # noqa: E402

ACTIONS = hopper._hopper.PAPER_ACTIONS_HZ


def best_of(fn, repeat: int) -> tuple[float, object]:
    """The fastest of `repeat` calls in CPU seconds of this process, and the last result.

    Every contender runs on one thread, so on a quiet machine this is the wall time; on a loaded one
    it leaves out the time spent waiting for a core (and MuJoCo's rollout runs in a worker thread).
    """
    clock = time.process_time
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = clock()
        out = fn()
        best = min(best, clock() - t0)
    return best, out


def first_cycles(ours, peer, n: int = 5) -> tuple[float, float]:
    """Largest differences of the first n touchdown times (s) and apex heights (m)."""
    td_ours = [e["t"] for e in ours.events if e["kind"] == "touchdown"][:n]
    td_peer = list(peer["touchdowns"])[:n]
    ap_ours = [c["apex_height_m"] for c in ours.cycles[:n]]
    # The peer lists every apex; a cycle's first apex after lift-off is what hopper records.
    ap_peer = []
    for c in peer["cycles"][:n]:
        hs = [h for t, h in peer["apexes"] if c["t_start"] <= t < c["t_end"]]
        ap_peer.append(hs[0] if hs else None)
    dt = max(abs(a - b) for a, b in zip(td_ours, td_peer))
    dh = max(abs(a - b) for a, b in zip(ap_ours, ap_peer) if a is not None and b is not None)
    return dt, dh


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=10, help="best of this many runs for hopper and MuJoCo")
    a = ap.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, one thread each")

    paper = hopper.Robot.preset("paper")  # the peer implements MODEL.md's defaults
    policy = [2.7] * 27  # 10.0 s
    t_ours, ours = best_of(lambda: hopper.simulate(policy, robot=paper, sample_rate=None), a.repeat)
    t_peer, peer = best_of(lambda: scipy_hopper.simulate(policy), 1)
    dt, dh = first_cycles(ours, peer)
    ok = dt < 1e-4 and dh < 1e-4
    print(f"10 s at 2.7 Hz, rtol 1e-6: hopper {t_ours * 1e3:.1f} ms, scipy {t_peer * 1e3:.0f} ms: "
          f"{t_peer / t_ours:.0f}× faster")
    nfev_ours = ours.counters["rhs_evals"]
    print(f"  RHS evaluations: hopper {nfev_ours}, scipy {peer['nfev']} (ratio {peer['nfev'] / nfev_ours:.2f})")
    print(f"  first five cycles agree: touchdown times within {dt:.1e} s, apex heights within {dh:.1e} m "
          f"({'ok' if ok else 'DISAGREE'})")

    rng = np.random.default_rng(7)
    policies = [[ACTIONS[i] for i in rng.integers(0, len(ACTIONS), 20)] for _ in range(20)]
    t_ours_c, ours_c = best_of(
        lambda: [hopper.simulate(p, robot=paper, sample_rate=None, record_events=False) for p in policies], a.repeat
    )
    t_peer_c, peer_c = best_of(lambda: [scipy_hopper.simulate(p) for p in policies], 1)
    nfev_o = sum(r.counters["rhs_evals"] for r in ours_c)
    nfev_p = sum(r["nfev"] for r in peer_c)
    same = sum(
        r.outcome["cycles_completed"] == sum(1 for c in p["cycles"] if c.get("completed"))
        for r, p in zip(ours_c, peer_c)
    )
    print(f"20 episodes of random 20-step policies: hopper {t_ours_c * 1e3:.0f} ms, scipy {t_peer_c:.1f} s: "
          f"{t_peer_c / t_ours_c:.0f}× faster")
    print(f"  RHS evaluations: hopper {nfev_o}, scipy {nfev_p} (ratio {nfev_p / nfev_o:.2f}); "
          f"same cycles completed in {same} of 20 episodes")
    compare_mujoco(paper, policy, a.repeat)
    return 0 if ok else 1


def compare_mujoco(paper, policy, repeat: int) -> None:
    """hopper against MuJoCo on the same 10 s (benches/peers/mujoco_hopper.py), if MuJoCo is installed."""
    try:
        import mujoco_hopper
    except ImportError:
        print("MuJoCo: not installed (pip install mujoco), skipped")
        return
    seconds = sum(1.0 / w for w in policy)
    t_ours, ours = best_of(lambda: hopper.simulate(policy, robot=paper, sample_rate=None), repeat)
    t_samp, _ = best_of(lambda: hopper.simulate(policy, robot=paper), repeat)
    td_ours = [e["t"] for e in ours.events if e["kind"] == "touchdown"][:3]
    print(f"MuJoCo {mujoco_hopper.mujoco.__version__} on the same 10 s (rollout in C, one thread, CPU time); "
          f"hopper {t_ours / seconds * 1e3:.2f} ms per simulated s "
          f"({t_samp / seconds * 1e3:.2f} with its trajectory sampled), x(10 s) = {ours.outcome['distance']:+.4f} m, "
          f"touchdowns {', '.join(f'{x:.4f}' for x in td_ours)} s")
    settings = [("Euler", 1e-3, True), ("implicitfast", 1e-3, True), ("RK4", 1e-3, True), ("Euler", 1e-3, False),
                ("RK4", 1e-3, False), ("Euler", 5e-4, False), ("Euler", 2.5e-4, False), ("Euler", 1.25e-4, False),
                ("RK4", 5e-4, False), ("RK4", 2.5e-4, False)]
    for integrator, dt, soft in settings:
        m = mujoco_hopper.model(integrator, dt, soft_stops=soft)
        def roll(integrator=integrator, dt=dt, m=m):
            return mujoco_hopper.run(policy, integrator, dt, m)

        t_mj, (t, q, _, unstable) = best_of(roll, repeat)
        tds = ", ".join(f"{x:.4f}" for x in mujoco_hopper.touchdowns(t, q, 3))
        stops = "soft stops" if soft else "the stops"
        if unstable:
            print(f"  {integrator:12s} dt {dt:.2e}, {stops}: unstable (MuJoCo reset the state), not timed")
            continue
        print(f"  {integrator:12s} dt {dt:.2e}, {stops}: {t_mj / seconds * 1e3:6.2f} ms per simulated s "
              f"(hopper {t_mj / t_ours:5.1f}× faster), x(10 s) = {q[-1, 0]:+.4f} m, touchdowns {tds} s")


if __name__ == "__main__":
    sys.exit(main())
