"""hopper.figures read documents made by the real writers (the Rust core through the module).

test_figures.py draws hand-made documents: a reader that followed a stale layout would pass
there. Here each reader gets what ``hopper`` itself writes, and what it draws is compared with
the same document read back by the module's typed API, so a key renamed or moved on either side
fails.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("matplotlib")
hopper = pytest.importorskip("hopper")
if not hasattr(hopper, "simulate"):
    pytest.skip("the hopper extension is not built", allow_module_level=True)

from hopper import figures


def _by_label(artists):
    return {a.get_label(): a for a in artists}


def test_return_map_draws_the_written_rows():
    rm = hopper.return_map(y0=[0.02, 0.04], xdot0=[0.0], omega=[1.8, 2.4, 3.0], jobs=1)
    fig = figures.return_map(json.loads(rm.to_json()))
    ax_a, ax_b = fig.axes[:2]
    ok = np.array([o == "ok" for o in rm.outcome])
    assert ok.any()
    drawn = 0
    for gait in (1, 2):
        sel = ok & (rm.gait == gait)
        if not sel.any():
            continue
        pts_a = _by_label(ax_a.collections)[f"Gait {gait}"].get_offsets()
        pts_b = _by_label(ax_b.collections)[f"Gait {gait}"].get_offsets()
        np.testing.assert_allclose(pts_a, np.column_stack([rm.y0[sel], rm.y1[sel]]))
        np.testing.assert_allclose(pts_b, np.column_stack([rm.y0[sel], rm.omega[sel]]))
        drawn += len(pts_a)
    assert drawn == ok.sum()


def test_sweep_draws_the_written_speeds_and_cycles():
    sw = hopper.sweep(omega=[1.5, 2.7, 3.5], cycles=4, jobs=1)
    fig = figures.sweep(json.loads(sw.to_json()))
    ax_a, ax_b = fig.axes[:2]
    order = np.argsort(sw.omega)
    np.testing.assert_allclose(_by_label(ax_a.lines)["all ω"].get_xdata(), sw.omega[order])
    np.testing.assert_allclose(_by_label(ax_a.lines)["all ω"].get_ydata(), sw.speed[order])
    np.testing.assert_allclose(_by_label(ax_b.lines)["all ω"].get_ydata(), sw.cycles_completed[order])


def test_learning_figures_draw_the_written_campaign():
    campaign = hopper.optimize(seeds=2, episodes=4, jobs=1)
    doc = json.loads(campaign.to_json())
    fig = figures.learning_curves(doc)
    best = campaign.summary.best_run
    for ax, run_values, mean in (
        (fig.axes[0], campaign.runs[best].distance, campaign.summary.distance_mean),
        (fig.axes[1], campaign.runs[best].steps, campaign.summary.steps_mean),
    ):
        lines = _by_label(ax.lines)
        np.testing.assert_allclose(lines["mean over 2 runs"].get_ydata(), mean)
        np.testing.assert_allclose(lines[f"run {best} (seed {best})"].get_ydata(), run_values)
    image = figures.learning_process(doc).axes[0].images[0].get_array()
    hz = np.asarray(campaign.config["learner"]["actions_hz"])
    for e, acts in enumerate(campaign.runs[best].actions):
        np.testing.assert_allclose(image[: len(acts), e], hz[acts])
        assert np.ma.getmaskarray(image)[len(acts) :, e].all()


def test_stick_points_of_a_written_simulation_match_its_foot_track():
    run = hopper.simulate([2.7] * 3, robot=hopper.Robot(forward_positive=False, bends="backward"))
    doc = json.loads(run.to_json())
    pts = figures.stick_points(doc)
    np.testing.assert_allclose(pts["foot"][:, 0], run.foot_x, atol=1e-9)
    np.testing.assert_allclose(pts["foot"][:, 1], run.foot_y, atol=1e-9)
