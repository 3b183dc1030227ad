"""hopper.figures: every figure from small documents of each schema, and the command line."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import hopper
from hopper import _hopper, figures, servo

CLI = [sys.executable, "-m", "hopper.figures"]
HAVE_HOPPER = True


# --------------------------------------------------------------------------------------------
# Documents
# --------------------------------------------------------------------------------------------

ROBOT = {
    "name": "default",
    "geometry": {"l0": 0.15, "l1": 0.03, "l2": 0.03, "l3": 0.12, "body_back": -0.11, "body_front": 0.0},
    "mass": {"mb": 0.58, "m1": 0.11, "m2": 0.11},
    "knee": {"rest_deg": 120.0, "bends": "forward"},
    "hip": {"amplitude_deg": 35.0, "offset_deg": 40.0, "forward_positive": True},
    "ground": {"a": 2.5e5, "b": 3.3},
    "solver": {"rtol": 1e-6},
}


def return_map_doc():
    rows = []
    for y0 in (0.02, 0.03, 0.04, 0.05):
        for omega in (1.5, 2.0, 2.5, 3.0):
            ok = not (y0 == 0.05 and omega == 1.5)
            gait = 1 if omega < 2.2 else 2
            rows.append(
                {
                    "y0": y0,
                    "xdot0": 0.0,
                    "omega": omega,
                    "y1": round(y0 + 0.01 * (omega - 2.0), 4) if ok else None,
                    "xdot1": 0.1 if ok else None,
                    "gait": gait if ok else None,
                    "outcome": "ok" if ok else "knee_touch",
                }
            )
    return {
        "schema": _hopper.RETURN_MAP_SCHEMA,
        "version": "0.1.0",
        "robot": ROBOT,
        "grid": {"y0": [0.02, 0.03, 0.04, 0.05], "xdot0": [0.0], "omega": [1.5, 2.0, 2.5, 3.0]},
        "rows": rows,
    }


def sim_doc(steps=None):
    t = np.linspace(0.0, 0.4, 21)
    x = 0.3 * t
    y = 0.26 - 0.2 * t
    theta1 = np.radians(40.0 + 35.0 * np.sin(2 * np.pi * 2.5 * t))
    theta2 = np.radians(120.0 + 3.0 * np.sin(10 * t))
    traj = {k: v.tolist() for k, v in {"t": t, "x": x, "y": y, "theta1": theta1, "theta2": theta2}.items()}
    zeros = [0.0] * t.size
    traj.update(
        xdot=zeros,
        ydot=zeros,
        theta1dot=zeros,
        theta2dot=zeros,
        foot_x=zeros,
        foot_y=zeros,
        mode=[0] * t.size,
        mode_legend=["flight", "slide_forward", "slide_backward", "stick"],
    )
    return {
        "schema": "hopper.sim/1",
        "version": "0.1.0",
        "robot": ROBOT,
        "terrain": {
            "name": "steps",
            "step": steps if steps is not None else [{"x": 0.05, "height": 0.02}, {"x": 0.09, "height": -0.01}],
        },
        "start": {"y0": 0.03, "xdot0": 0.0},
        "policy": [2.5],
        "events": [],
        "cycles": [],
        "outcome": {"status": "completed", "distance": 0.12, "cycles_completed": 1, "duration": 0.4, "speed": 0.3},
        "counters": {},
        "trajectory": traj,
    }


ACTIONS_HZ = [1.5, 1.7, 1.9, 2.1]
MAX_STEPS = 6


def campaign_doc(summary=True):
    runs = []
    for r in range(3):
        steps = [(e + r) % MAX_STEPS for e in range(5)]
        actions = [[(e + k + r) % len(ACTIONS_HZ) for k in range(min(s + 1, MAX_STEPS))] for e, s in enumerate(steps)]
        dist = [0.1 * s + 0.01 * r for s in steps]
        best = int(np.argmax(dist))
        runs.append(
            {
                "seed": r,
                "distance": dist,
                "steps": steps,
                "outcome": ["knee_touch"] * 5,
                "actions": actions,
                "best": {
                    "episode": best,
                    "distance": dist[best],
                    "steps": steps[best],
                    "speed": 0.2,
                    "policy": [ACTIONS_HZ[a] for a in actions[best]],
                },
                "q": [[0.0] * len(ACTIONS_HZ)] * MAX_STEPS,
            }
        )
    dist = np.array([r["distance"] for r in runs])
    steps = np.array([r["steps"] for r in runs])
    doc = {
        "schema": "hopper.campaign/1",
        "config": {
            "robot": ROBOT,
            "terrain": {"name": "flat", "step": []},
            "learner": {"actions_hz": ACTIONS_HZ, "max_steps": MAX_STEPS, "alpha": 0.5},
            "start": {"y0": 0.03, "xdot0": 0.0},
            "seeds": 3,
            "episodes": 5,
            "seed": 0,
            "hopper_version": "0.1.0",
        },
        "partial": not summary,
        "runs": runs,
        "summary": None,
    }
    if summary:
        doc["summary"] = {
            "distance_mean": dist.mean(0).tolist(),
            "distance_max": dist.max(0).tolist(),
            "steps_mean": steps.mean(0).tolist(),
            "steps_max": steps.max(0).tolist(),
            "best_run": 1,
            "best": runs[1]["best"],
        }
    return doc


def study_doc():
    heights = []
    for h in (0.03, -0.02, 0.0, 0.01):  # unsorted on purpose
        stats = {
            "distance_max": 2.0 - h,
            "distance_mean": 1.0 - h,
            "steps_max": 20 + 100 * h,
            "steps_mean": 10 + 100 * h,
        }
        heights.append(
            {
                "height": h,
                "terrain": {"name": f"h{h}", "step": []},
                "final": stats,
                "best": {k: v * 1.5 for k, v in stats.items()},
                "summary": {"distance_mean": [1.0], "distance_max": [2.0], "steps_mean": [10.0], "steps_max": [20]},
            }
        )
    return {"schema": "hopper.study/1", "version": "0.1.0", "config": {}, "heights": heights}


def sweep_doc():
    rows = []
    for i, om in enumerate((1.5, 2.0, 2.5, 3.0, 3.5)):
        failed = i in (1, 3)
        rows.append(
            {
                "omega": om,
                "status": "knee_touch" if failed else "completed",
                "cycles_completed": 4 if failed else 10,
                "distance": 0.5 * om,
                "speed": 0.1 * om,
                "apex_mean": 0.03,
                "apex_std": 0.002,
                "gait1_fraction": 0.5,
                "gait2_fraction": 0.5,
            }
        )
    return {
        "schema": "hopper.sweep/1",
        "version": "0.1.0",
        "robot": ROBOT,
        "terrain": {"name": "flat", "step": []},
        "start": {"y0": 0.03, "xdot0": 0.0},
        "cycles": 10,
        "rows": rows,
        "best": {"omega": 3.5, "speed": 0.35, "distance": 1.75},
    }


def servo_doc():
    """A servo log as the real writer saves it: a dry run of one 10 Hz cycle, ServoLog.save."""
    with servo.open("dynamixel", dry_run=os.devnull, min_angle_deg=-10, max_angle_deg=90, max_rate_deg_s=5000) as hip:
        log = hip.play([10.0], rate_hz=200.0)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hip-log.json"
        log.save(path)
        return json.loads(path.read_text())


def partial_campaign():
    """A partial campaign from the real writer holding runs 0 and 2 of 3 (run 1 missing)."""
    cfg = _hopper.campaign_config(runs=3, episodes=4, config={"max_steps": MAX_STEPS, "actions_hz": ACTIONS_HZ})
    return json.loads(_hopper.Campaign.from_runs(cfg, [_hopper.run_one(cfg, i) for i in (0, 2)]).to_json())


def _write(tmp_path, name, doc):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


def _by_label(artists):
    return {a.get_label(): a for a in artists}


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def test_return_map_points_per_gait(tmp_path):
    doc = return_map_doc()
    fig = figures.return_map(doc, out=tmp_path / "rm.png")
    assert (tmp_path / "rm.png").stat().st_size > 0
    ax_a, ax_b = fig.axes[:2]
    assert ax_a.get_xlabel() == "$y_0$ (m)" and ax_a.get_ylabel() == "$y_1$ (m)"
    assert ax_b.get_xlabel() == "$y_0$ (m)" and ax_b.get_ylabel() == "ω (Hz)"
    ok = [r for r in doc["rows"] if r["outcome"] == "ok"]
    for gait in (1, 2):
        rows = [r for r in ok if r["gait"] == gait]
        pts_a = _by_label(ax_a.collections)[f"Gait {gait}"].get_offsets()
        pts_b = _by_label(ax_b.collections)[f"Gait {gait}"].get_offsets()
        assert len(pts_a) == len(rows) == len(pts_b)
        np.testing.assert_allclose(pts_a, [[r["y0"], r["y1"]] for r in rows])
        np.testing.assert_allclose(pts_b, [[r["y0"], r["omega"]] for r in rows])
    identity = _by_label(ax_a.lines)["$y_1 = y_0$"]
    np.testing.assert_allclose(identity.get_xdata(), identity.get_ydata())


FIXTURES = Path(__file__).resolve().parents[2] / "crates" / "hopper-cli" / "tests" / "e2e" / "fixtures"


def test_campaign_and_study_files_of_older_revisions_draw_as_the_current_ones():
    # Written by the binary from before the edges and the leg cycles were named so (the fixtures' README).
    text = (FIXTURES / "campaign-2.json").read_text()
    old = json.loads(text)
    assert old["schema"] == "hopper.campaign/2" and '"cycles"' not in text
    assert _hopper.Campaign.load(str(FIXTURES / "campaign-2.json")).to_json() == text  # written back as read
    run = hopper.Campaign.from_json(text).runs[old["summary"]["best_run"]]
    assert run.cycles.tolist() == old["runs"][old["summary"]["best_run"]]["steps"]
    drawn = figures.learning_curves(old).axes[1].lines[0].get_ydata()
    assert drawn.tolist() == run.cycles.tolist()
    study = json.loads((FIXTURES / "study-1.json").read_text())
    assert study["schema"] == "hopper.study/1"
    means = figures.step_heights(study).axes[1].lines[1].get_ydata()
    assert means.tolist() == [h["final"]["steps_mean"] for h in sorted(study["heights"], key=lambda h: h["height"])]


def test_campaign_and_generalization_files_of_revision_4_draw_as_the_current_ones():
    # Written by the binary from before max_steps, greedy.steps and the studies' steps were named cycles.
    text = (FIXTURES / "campaign-4.json").read_text()
    old = json.loads(text)
    assert old["schema"] == "hopper.campaign/4" and '"max_steps":6' in text
    assert _hopper.Campaign.load(str(FIXTURES / "campaign-4.json")).to_json() == text  # written back as read
    rows = figures.learning_process(old).axes[0].images[0].get_array().shape[0]
    assert rows == old["config"]["learner"]["max_steps"]
    study = json.loads((FIXTURES / "study-3.json").read_text())
    assert study["schema"] == "hopper.study/3" and "max_steps" in study["config"]["learner"]
    assert figures.figures_for(study) == figures.figures_for(json.loads((FIXTURES / "study.json").read_text()))
    gen = json.loads((FIXTURES / "generalization-4.json").read_text())
    assert gen["schema"] == "hopper.generalization/4"
    drawn = figures.generalization(gen).axes[1].lines[0].get_ydata()
    want = [c["median_steps"] for c in gen["methods"][0]["bins"] if c["cm"] != "0–3"]
    assert drawn.tolist() == want


def test_return_maps_of_the_older_and_the_current_tag_draw_alike(tmp_path):
    # return-map.json: written by the binary from before the tags took the hyphen (its README).
    old = json.loads((FIXTURES / "return-map.json").read_text())
    assert old["schema"] == "hopper.return_map/1" and _hopper.OLDER_SCHEMAS[old["schema"]] == _hopper.RETURN_MAP_SCHEMA
    new = hopper.return_map([0.03, 0.05], [0.0, 0.2], [2.5, 2.7], jobs=1).to_json()
    assert json.loads(new) == {**old, "schema": _hopper.RETURN_MAP_SCHEMA}
    assert figures.figures_for(old) == figures.figures_for(json.loads(new))
    drawn = [figures.return_map(d).axes[0].collections for d in (old, new)]
    assert [c.get_offsets().tolist() for c in drawn[0]] == [c.get_offsets().tolist() for c in drawn[1]]
    over = tmp_path / "map.json"
    over.write_text((FIXTURES / "return-map.json").read_text())
    hopper.return_map([0.03], [0.0], [2.5], jobs=1).save(over)  # its own kind: no force needed
    assert json.loads(over.read_text())["schema"] == _hopper.RETURN_MAP_SCHEMA


def test_return_map_into_given_axes_and_xdot0_filter(tmp_path):
    from matplotlib.figure import Figure

    fig = Figure()
    axes = fig.subplots(1, 2)
    assert figures.return_map(return_map_doc(), ax=axes, xdot0=0.0) is fig
    assert sum(len(c.get_offsets()) for c in axes[0].collections) == 15
    fig2 = figures.return_map(return_map_doc(), xdot0=0.4)
    assert sum(len(c.get_offsets()) for c in fig2.axes[0].collections) == 0
    with pytest.raises(ValueError, match="2 axes"):
        figures.return_map(return_map_doc(), ax=axes[0])


def test_stick_points_follow_the_model_geometry():
    doc = sim_doc()
    pts = figures.stick_points(doc)
    tr = doc["trajectory"]
    i = 7
    a1 = tr["theta1"][i]
    a2 = a1 - (math.pi - tr["theta2"][i])
    knee = (tr["x"][i] + 0.12 * math.sin(a1), tr["y"][i] - 0.12 * math.cos(a1))
    foot = (knee[0] + 0.15 * math.sin(a2), knee[1] - 0.15 * math.cos(a2))
    np.testing.assert_allclose(pts["knee"][i], knee)
    np.testing.assert_allclose(pts["foot"][i], foot)
    np.testing.assert_allclose(pts["body_back"][i], (tr["x"][i] - 0.11, tr["y"][i]))
    # the other signs: hip swinging back, knee bending backward
    flipped = sim_doc()
    flipped["robot"] = json.loads(json.dumps(ROBOT))
    flipped["robot"]["hip"]["forward_positive"] = False
    flipped["robot"]["knee"]["bends"] = "backward"
    pf = figures.stick_points(flipped)
    b1 = -a1
    b2 = b1 + (math.pi - tr["theta2"][i])
    kb = (tr["x"][i] + 0.12 * math.sin(b1), tr["y"][i] - 0.12 * math.cos(b1))
    np.testing.assert_allclose(pf["foot"][i], (kb[0] + 0.15 * math.sin(b2), kb[1] - 0.15 * math.cos(b2)))


def test_stick_figure_draws_segments_and_terrain(tmp_path):
    doc = sim_doc()
    fig = figures.stick_figure(doc, every=0.1, out=tmp_path / "stick")  # no suffix: png and svg
    assert (tmp_path / "stick.png").stat().st_size > 0 and (tmp_path / "stick.svg").stat().st_size > 0
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    segs = _by_label(ax.collections)
    pts = figures.stick_points(doc)
    drawn = [0, 5, 10, 15, 20]  # samples every 0.02 s, one figure every 0.1 s
    for label, (p, q) in {
        "body": ("body_back", "body_front"),
        "upper segment": ("hip", "knee"),
        "lower segment": ("knee", "foot"),
    }.items():
        lines = np.array(segs[label].get_segments())
        assert lines.shape == (len(drawn), 2, 2)
        np.testing.assert_allclose(lines[:, 0], pts[p][drawn])
        np.testing.assert_allclose(lines[:, 1], pts[q][drawn])
    terrain = _by_label(ax.lines)["terrain"]
    tx, th = np.asarray(terrain.get_xdata()), np.asarray(terrain.get_ydata())
    for x, h in ((0.0, 0.0), (0.07, 0.02), (0.1, -0.01)):
        k = np.searchsorted(tx, x, side="right") - 1
        assert th[k] == pytest.approx(h)
    assert th[0] == 0.0 and th[-1] == pytest.approx(-0.01)


def test_stick_figure_without_trajectory_is_an_error():
    doc = sim_doc()
    doc["trajectory"] = None
    with pytest.raises(figures.FigureError, match="no trajectory"):
        figures.stick_figure(doc)


@pytest.mark.skipif(not HAVE_HOPPER, reason="the compiled hopper module is not installed")
def test_stick_figure_of_a_real_simulation(tmp_path):
    doc = json.loads(hopper.simulate([2.5] * 4).to_json())
    pts = figures.stick_points(doc)
    np.testing.assert_allclose(pts["foot"][:, 0], doc["trajectory"]["foot_x"], atol=1e-9)
    np.testing.assert_allclose(pts["foot"][:, 1], doc["trajectory"]["foot_y"], atol=1e-9)
    figures.stick_figure(doc, out=tmp_path / "real.png")
    assert (tmp_path / "real.png").stat().st_size > 0


def test_animate_writes_a_gif(tmp_path):
    path = figures.animate(sim_doc(), tmp_path / "run.gif", max_frames=4)
    assert path.read_bytes()[:4] == b"GIF8"
    with pytest.raises(ValueError, match=".gif or .mp4"):
        figures.animate(sim_doc(), tmp_path / "run.avi")


def test_learning_curves_follow_the_summary(tmp_path):
    doc = campaign_doc()
    fig = figures.learning_curves(doc, out=tmp_path / "lc.svg")
    assert (tmp_path / "lc.svg").read_text().lstrip().startswith("<?xml")
    ax_a, ax_b = fig.axes[:2]
    assert ax_a.get_ylabel() == "distance (m)" and ax_b.get_ylabel() == "leg steps"
    assert ax_b.get_xlabel() == "episode"
    for ax, key, run_key in ((ax_a, "distance_mean", "distance"), (ax_b, "steps_mean", "steps")):
        lines = _by_label(ax.lines)
        mean = lines["mean over 3 runs"]
        np.testing.assert_allclose(mean.get_ydata(), doc["summary"][key])
        np.testing.assert_allclose(mean.get_xdata(), [1, 2, 3, 4, 5])
        run = lines["run 1 (seed 1)"]  # the summary's best_run
        np.testing.assert_allclose(run.get_ydata(), doc["runs"][1][run_key])
    other = figures.learning_curves(doc, run=2)
    assert "run 2 (seed 2)" in _by_label(other.axes[0].lines)


def test_learning_curves_of_a_partial_campaign_pick_runs_by_index():
    doc = partial_campaign()
    assert [r["seed"] for r in doc["runs"]] == [0, 2] and doc["partial"]
    best = doc["summary"]["best_run"]
    lines = _by_label(figures.learning_curves(doc).axes[0].lines)
    position = [0, 2].index(best)
    assert f"run {position} (seed {best})" in lines
    np.testing.assert_allclose(lines[f"run {position} (seed {best})"].get_ydata(), doc["runs"][position]["distance"])
    # run=2 is run index 2, the second entry, as in `hopper simulate --policy FILE#2`.
    lines = _by_label(figures.learning_curves(doc, run=2).axes[0].lines)
    np.testing.assert_allclose(lines["run 1 (seed 2)"].get_ydata(), doc["runs"][1]["distance"])
    with pytest.raises(figures.FigureError, match="0, 2"):
        figures.learning_process(doc, run=1)
    mean = np.asarray(lines["mean over 2 runs"].get_ydata())
    np.testing.assert_allclose(mean, doc["summary"]["distance_mean"])


def test_learning_process_tiles(tmp_path):
    doc = campaign_doc()
    fig = figures.learning_process(doc, out=tmp_path / "lp.png")
    assert (tmp_path / "lp.png").stat().st_size > 0
    ax = fig.axes[0]
    assert ax.get_xlabel() == "episode" and ax.get_ylabel() == "leg step N"
    image = ax.images[0].get_array()
    assert image.shape == (MAX_STEPS, 5)
    actions = doc["runs"][1]["actions"]
    for e, acts in enumerate(actions):
        np.testing.assert_allclose(image[: len(acts), e], [ACTIONS_HZ[a] for a in acts])
        assert np.ma.getmaskarray(image)[len(acts) :, e].all()  # blank after the episode ended
    colourbar_axes = [a for a in fig.axes if a is not ax]
    assert colourbar_axes and colourbar_axes[0].get_ylabel() == "ω (Hz)"


def test_learning_process_rejects_a_bad_action_index():
    doc = campaign_doc()
    doc["runs"][1]["actions"][0] = [0, 99]
    with pytest.raises(figures.FigureError, match="action index"):
        figures.learning_process(doc)


def test_step_heights(tmp_path):
    doc = study_doc()
    fig = figures.step_heights(doc, out=tmp_path / "sh.png")
    assert (tmp_path / "sh.png").stat().st_size > 0
    ax_a, ax_b = fig.axes[:2]
    assert ax_b.get_xlabel() == "step height (m)"
    assert ax_a.get_ylabel() == "distance (m)" and ax_b.get_ylabel() == "leg steps"
    rows = sorted(doc["heights"], key=lambda h: h["height"])
    for ax, key in ((ax_a, "distance"), (ax_b, "steps")):
        lines = _by_label(ax.lines)
        assert lines["max"].get_linestyle() == "--" and lines["mean"].get_linestyle() == "-"
        np.testing.assert_allclose(lines["max"].get_xdata(), [r["height"] for r in rows])
        np.testing.assert_allclose(lines["max"].get_ydata(), [r["final"][f"{key}_max"] for r in rows])
        np.testing.assert_allclose(lines["mean"].get_ydata(), [r["final"][f"{key}_mean"] for r in rows])
    best = figures.step_heights(doc, which="best")
    np.testing.assert_allclose(
        _by_label(best.axes[0].lines)["max"].get_ydata(), [r["best"]["distance_max"] for r in rows]
    )


def test_sweep_marks_failures(tmp_path):
    doc = sweep_doc()
    fig = figures.sweep(doc, out=tmp_path / "sw.png")
    assert (tmp_path / "sw.png").stat().st_size > 0
    ax_a, ax_b = fig.axes[:2]
    assert ax_a.get_ylabel() == "speed (m/s)" and ax_b.get_ylabel() == "cycles completed"
    assert ax_b.get_xlabel() == "ω (Hz)"
    np.testing.assert_allclose(_by_label(ax_a.lines)["all ω"].get_ydata(), [r["speed"] for r in doc["rows"]])
    np.testing.assert_allclose(_by_label(ax_b.collections)["failed"].get_offsets(), [[2.0, 4], [3.0, 4]])
    assert len(_by_label(ax_a.collections)["failed"].get_offsets()) == 2


def test_servo_log_in_degrees_with_simulation(tmp_path):
    doc = servo_doc()
    log = servo.ServoLog.from_dict(doc)
    fig = figures.servo_log(doc, sim_doc(), out=tmp_path / "servo.png")
    assert (tmp_path / "servo.png").stat().st_size > 0
    ax_a, ax_b = fig.axes[:2]
    assert ax_a.get_ylabel() == "hip angle (deg)" and ax_b.get_xlabel() == "t (s)"
    lines = _by_label(ax_a.lines)
    # One 10 Hz cycle at 200 Hz is 20 samples; a loaded machine may skip some, never add any.
    assert len(log) >= 2 and len(log) + log.skipped == 20
    np.testing.assert_allclose(lines["target"].get_xdata(), log.t)
    np.testing.assert_allclose(lines["target"].get_ydata(), np.degrees(log.target))
    assert np.isnan(np.asarray(lines["measured"].get_ydata(), dtype=float)).all()  # a dry run reads nothing back
    np.testing.assert_allclose(lines["simulated θ1"].get_ydata(), np.degrees(sim_doc()["trajectory"]["theta1"]))
    np.testing.assert_allclose(ax_b.lines[0].get_ydata(), log.late * 1e3)
    assert "simulated θ1" not in _by_label(figures.servo_log(doc).axes[0].lines)


def test_the_log_of_servo_play_is_drawn(tmp_path):
    """The files of `python -m hopper.servo play --out` go straight into `python -m hopper.figures`."""
    sim = tmp_path / "sim.json"
    sim.write_text(hopper.simulate([10.0, 10.0], sample_rate=100.0).to_json())
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    play = subprocess.run(
        [sys.executable, "-m", "hopper.servo", "play", str(sim), "--protocol", "dynamixel",
         "--dry-run", str(tmp_path / "stream.txt"), "--max-rate-deg-s", "5000",
         "--out", str(tmp_path / "hip-log.json")],
        capture_output=True, text=True, timeout=120, env=env, check=False,
    )
    assert play.returncode == 0, play.stderr
    done = subprocess.run([*CLI, str(tmp_path / "hip-log.json"), "--sim", str(sim), "--out", str(tmp_path / "figs")],
                          capture_output=True, text=True, timeout=300, env=env, check=False)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "figs" / "hip-log_servo_log.png").stat().st_size > 0


def test_wrong_schema_is_refused():
    expected = f"expected a '{_hopper.SWEEP_SCHEMA}' document, got schema 'hopper.study/1'"
    with pytest.raises(figures.FigureError, match=expected):
        figures.sweep(study_doc())


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

EXPECTED = {
    "rm.json": (return_map_doc, ["return_map"]),
    "sim.json": (sim_doc, ["stick_figure"]),
    "campaign.json": (campaign_doc, ["learning_curves", "learning_process"]),
    "study.json": (study_doc, ["step_heights"]),
    "sweep.json": (sweep_doc, ["sweep"]),
    "servo.json": (servo_doc, ["servo_log"]),
}


def test_cli_writes_png_and_svg_of_every_figure(tmp_path, capsys):
    files = [str(_write(tmp_path, name, make())) for name, (make, _) in EXPECTED.items()]
    out = tmp_path / "figs"
    assert figures.main([*files, "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    expected = [
        out / f"{Path(n).stem}_{fig}.{fmt}"
        for n, (_, figs) in EXPECTED.items()
        for fig in figs
        for fmt in ("png", "svg")
    ]
    assert sorted(printed) == sorted(str(p) for p in expected)
    for p in expected:
        assert p.stat().st_size > 0
        if p.suffix == ".png":
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_exits_2_naming_the_bad_file(tmp_path, capsys):
    good = _write(tmp_path, "sweep.json", sweep_doc())
    unknown = _write(tmp_path, "unknown.json", {"schema": "hopper.nonsense/7"})
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    missing = tmp_path / "missing.json"
    no_traj = sim_doc()
    no_traj["trajectory"] = None
    no_traj = _write(tmp_path, "notraj.json", no_traj)
    truncated = _write(tmp_path, "truncated.json", {"schema": "hopper.sweep/1", "rows": [{"omega": 2.0}]})
    for bad, message in (
        (unknown, "unknown schema 'hopper.nonsense/7'"),
        (broken, "not valid JSON"),
        (missing, "cannot read"),
        (no_traj, "no trajectory"),
        (truncated, "missing field"),
    ):
        assert figures.main([str(bad), "--out", str(tmp_path / "figs")]) == 2
        err = capsys.readouterr().err
        assert str(bad) in err and message in err
    # a bad file does not stop the good ones
    assert figures.main([str(good), str(unknown), "--out", str(tmp_path / "figs")]) == 2
    assert (tmp_path / "figs" / "sweep_sweep.png").exists()
    assert not list((tmp_path / "figs").glob("unknown_*"))


def test_cli_as_a_program(tmp_path):
    campaign = _write(tmp_path, "c.json", campaign_doc())
    out = tmp_path / "figs"
    done = subprocess.run(
        [*CLI, str(campaign), "--out", str(out)], check=False, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.split()) == 4
    assert {p.name for p in out.iterdir()} == {
        "c_learning_curves.png",
        "c_learning_curves.svg",
        "c_learning_process.png",
        "c_learning_process.svg",
    }
    bad = subprocess.run(
        [*CLI, str(tmp_path / "nope.json"), "--out", str(out)], check=False, capture_output=True, text=True, timeout=300
    )
    assert bad.returncode == 2 and "nope.json" in bad.stderr


def test_import_without_matplotlib_hints_at_the_extra():
    code = (
        "import sys\n"
        "sys.modules['matplotlib'] = None\n"
        "try:\n"
        "    import hopper.figures\n"
        "except ImportError as exc:\n"
        "    print(exc)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120)
    assert "pip install hopper-sim[figures]" in done.stdout, done.stderr
