"""DAgger students (`hopper.dagger`) and the benchmark protocol they train on: the network the
core plays is the classifier scikit-learn trained, a seed gives the same bytes twice, a student
file written by the trainer is what the CLI and the env replay, and damaged datasets are refused."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import hopper
import numpy as np
import pytest
from conftest import ROOT, run_cli
from hopper import _hopper

pytest.importorskip("sklearn")
from hopper import dagger as dg  # noqa: E402

# A toy run: a two-level controller, short episodes, few rollouts.
TOY = dict(rounds=2, episodes=6, seed=3, mpc_settings="depth = 2\n", max_cycles=10, max_iter=60,
           train_seeds=(0, 19), jobs=2, progress=False)


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """One toy DAgger run and its folder."""
    d = tmp_path_factory.mktemp("dagger")
    res = dg.dagger(d / "student.json", data=d / "data", **TOY)
    return d, res


def test_the_protocol_is_the_benchmarks_terrains_and_starts():
    p = hopper.benchmark_protocol(train_seeds=(0, 9), test_seeds=(1000, 1004), max_height_m=0.05, max_cycles=30)
    assert p["train_seeds"] == list(range(10)) and p["test_seeds"] == list(range(1000, 1005))
    for s, t in zip(p["test_seeds"], p["test_terrains"]):
        # Seed s caps its obstacles at (s mod 5 + 1) / 5 of the largest, as the study's terrains.
        want = hopper.Terrain.random(seed=s, kind="mixed", max_height=0.05 * (s % 5 + 1) / 5)
        assert t.to_json() == want.to_json()
        rec = p["test_records"][s - 1000]
        level, largest = 0.0, 0.0
        for h in [st["height"] for st in t.to_dict()["edge"]]:
            largest, level = max(largest, abs(h - level)), h
        assert (rec["seed"], rec["largest_obstacle_m"]) == (s, largest)
    assert len(p["starts"]) == 12 and p["starts"][1] == (0.02, 0.1)
    assert p["protocol"]["max_cycles"] == 30 and p["max_cycles"] == 30
    assert [b[0] for b in p["height_bins"]][-1] == "0–3"
    with pytest.raises(ValueError, match="test_seeds = 5:20"):
        hopper.benchmark_protocol(train_seeds=(0, 9), test_seeds=(5, 20))
    with pytest.raises(ValueError, match="max_height"):
        hopper.benchmark_protocol(max_height_m=0.5)
    with pytest.raises(TypeError, match="train_seeds"):
        hopper.benchmark_protocol(train_seeds=(0.5, 3))


def _rust_play(policy: dict, starts: int = 150, cycles: int = 30):
    """The core playing ``policy`` alone on the protocol's training terrains from many starts:
    every visited observation and the action it played there."""
    p = hopper.benchmark_protocol(train_seeds=(0, 19))
    rng = np.random.default_rng(0)
    eps = [(int(rng.integers(20)), float(rng.uniform(0.02, 0.05)), float(rng.uniform(0, 0.2)), 0, 0)
           for _ in range(starts)]
    r = _hopper.dagger_rollouts([hopper.Robot()], p["train_terrains"], eps, student=json.dumps(policy),
                                expert=False, max_cycles=cycles, ahead_m=list(policy["ahead_m"]), jobs=2)
    return r["observations"], r["played"]


def test_the_core_plays_the_argmax_of_the_trained_classifier(toy):
    _, res = toy
    clf = res["classifier"]
    obs, played = _rust_play(res["doc"]["policy"])
    assert len(played) >= 1000
    predicted = clf.predict((obs - clf.input_mean) / clf.input_scale)
    assert (predicted == played).all(), f"{(predicted != played).sum()} of {len(played)} differ"


def _controller_rule(cycles, nxt, progress, depth):
    """The controller's rule over one state's scores (ActionScore::best): a scored action first,
    then more next survivors, then a surviving first cycle, then more progress; ties low."""
    key = [(depth > 1 and c + 1 >= depth, k, c > 0, p) for c, k, p in zip(cycles, nxt, progress)]
    return max(range(len(key)), key=lambda a: (key[a], -a))


def test_the_recorded_scores_rank_the_label_first_and_leave_the_labels_alone(toy):
    d, _ = toy
    for r in range(2):
        arrays, meta = dg.load_round(d / "data" / f"round-{r}.npz")
        assert meta["schema"] == dg.DATA_SCHEMA
        c, k, p, y = arrays["score_cycles"], arrays["score_next"], arrays["score_progress_m"], arrays["labels"]
        assert c.shape == k.shape == p.shape == (len(y), 10)
        assert [_controller_rule(*row, 2) for row in zip(c, k, p)] == y.tolist()
        # Failed first cycles and only they have no progress; depth 2 bounds the cycles.
        assert ((c == 0) == np.isneginf(p)).all() and c.max() <= 2 and (k[c < 2] == 0).all()
        # The regression target ranks the label first too.
        v = dg.score_values(c, k, p, y, 2)
        assert (v[np.arange(len(y)), y] == v.max(axis=1)).all() and (v[c == 0] == -1).all()
    # The labels recorded with the scores are the controller's own choices, played alone from
    # the same states, and its work is the rollouts' work.
    r0, meta = dg.load_round(d / "data" / "round-0.npz")
    p = hopper.benchmark_protocol(train_seeds=(0, 19), max_cycles=10)
    plan = dg._plan(0, TOY["episodes"], TOY["seed"], p["train_seeds"], 0.25)
    cycles = 0
    for e, (t, _, _) in enumerate(plan):
        terrain = hopper.Terrain.flat() if t < 0 else p["train_terrains"][t]
        expert = _hopper.ModelPredictive(hopper.Robot(), terrain, meta["settings"]["expert_settings"])
        assert expert.depth == 2
        at = r0["episode"] == e
        assert [expert.decide(k, s) for k, s in enumerate(r0["states"][at])] == r0["labels"][at].tolist()
        cycles += expert.work()["cycles_simulated"]
    assert cycles == meta["work"]["cycles_simulated"]


@pytest.fixture(scope="module")
def toy_scores(tmp_path_factory):
    """The toy run trained on the controller's scores."""
    d = tmp_path_factory.mktemp("dagger-scores")
    res = dg.dagger(d / "student.json", data=d / "data", target="scores", **TOY)
    return d, res


def test_the_core_plays_the_argmax_of_the_trained_score_regressor(toy_scores):
    d, res = toy_scores
    reg = res["classifier"]
    assert type(reg).__name__ == "MLPRegressor" and res["doc"]["training"]["settings"]["target"] == "scores"
    obs, played = _rust_play(res["doc"]["policy"])
    assert len(played) >= 1000 and len(set(played.tolist())) > 1
    predicted = dg.student_actions(reg, obs)
    assert (predicted == played).all(), f"{(predicted != played).sum()} of {len(played)} differ"
    # A folder of the other target is refused naming the setting.
    with pytest.raises(ValueError, match=r"settings.target = 'scores', this run asks 'action'"):
        dg.dagger(d / "other.json", data=d / "data", **TOY)


def test_a_first_schema_dataset_is_read_but_has_no_scores_to_train_on(toy, tmp_path, monkeypatch):
    d, _ = toy
    arrays, meta = dg.load_round(d / "data" / "round-0.npz")
    # The first schema's writer: the same arrays without the scores (episode_cycles under its old
    # name), tagged /1, no target setting.
    old = {("episode_steps" if k == "episode_cycles" else k): v
           for k, v in arrays.items() if not k.startswith("score_")}
    meta = {k: v for k, v in meta.items() if k not in ("schema", "digests")}
    meta["settings"] = {k: v for k, v in meta["settings"].items() if k != "target"}
    with monkeypatch.context() as m:
        m.setattr(dg, "_FIELDS", dg._FIELDS_1)
        m.setattr(dg, "DATA_SCHEMA", dg.DATA_SCHEMA_1)
        (tmp_path / "data").mkdir()
        dg.save_round(tmp_path / "data" / "round-0.npz", old, meta)
    read, m = dg.load_round(tmp_path / "data" / "round-0.npz")
    assert m["schema"] == "hopper.dagger-data/1" and set(read) == {k for k in arrays if not k.startswith("score_")}
    assert all((read[k] == arrays[k]).all() for k in read)
    with pytest.raises(ValueError, match=r"round-0.npz: schema = 'hopper.dagger-data/1' holds no scores"):
        dg.dagger(tmp_path / "s.json", data=tmp_path / "data", target="scores", **dict(TOY, rounds=1))
    # The classifier still trains on it: the folder's missing target ran as "action".
    res = dg.dagger(tmp_path / "s.json", data=tmp_path / "data", **dict(TOY, rounds=1))
    assert res["rounds"][0]["labels_per_s"] is None and res["labelled_states"] == len(old["labels"])


def test_a_second_schema_dataset_reads_its_episode_steps_as_episode_cycles(toy, tmp_path, monkeypatch):
    d, _ = toy
    arrays, meta = dg.load_round(d / "data" / "round-0.npz")
    assert meta["schema"] == dg.DATA_SCHEMA and "episode_cycles" in arrays and "episode_steps" not in arrays
    # The second schema's writer: the same arrays, the rollouts' cycles under episode_steps, tagged /2.
    old = {("episode_steps" if k == "episode_cycles" else k): v for k, v in arrays.items()}
    meta = {k: v for k, v in meta.items() if k not in ("schema", "digests")}
    with monkeypatch.context() as m:
        m.setattr(dg, "_FIELDS", dg._FIELDS_2)
        m.setattr(dg, "DATA_SCHEMA", dg.DATA_SCHEMA_2)
        dg.save_round(tmp_path / "round-0.npz", old, meta)
    read, m = dg.load_round(tmp_path / "round-0.npz")
    assert m["schema"] == "hopper.dagger-data/2" and set(read) == set(arrays)
    assert all((read[k] == arrays[k]).all() for k in arrays)
    # Its digests are over the names it was written with: a renamed array is missing.
    with zipfile.ZipFile(tmp_path / "round-0.npz") as z, zipfile.ZipFile(tmp_path / "bad.npz", "w") as out:
        for info in z.infolist():
            name = "episode_cycles.npy" if info.filename == "episode_steps.npy" else info.filename
            out.writestr(name, z.read(info))
    with pytest.raises(ValueError, match="episode_steps: missing"):
        dg.load_round(tmp_path / "bad.npz")


@pytest.mark.parametrize("labels", [(2, 7), (0, 3, 5)])
def test_binary_and_subset_classifiers_export_to_the_same_argmax(toy, labels):
    d, _ = toy
    arrays, _ = dg.load_round(d / "data" / "round-0.npz")
    x = arrays["observations"]
    # Labels of the real states by a rule the net can learn: the bins of forward speed.
    edges = np.quantile(x[:, 1], np.linspace(0, 1, len(labels) + 1)[1:-1])
    y = np.array(labels)[np.searchsorted(edges, x[:, 1])]
    clf, mean, scale = dg.fit(x, y, (8,), seed=0, max_iter=300)
    policy = dg.export(clf, mean, scale, list(dg.DEFAULT_AHEAD_M), hopper._hopper.PAPER_ACTIONS_HZ)
    last = policy["layers"][-1]
    assert [b == dg.NEVER for b in last["biases"]] == [a not in labels for a in range(10)]
    if len(labels) == 2:
        assert last["weights"][labels[0]] == [0.0] * 8 and last["biases"][labels[0]] == 0.0
    obs, played = _rust_play(policy, starts=60, cycles=20)
    assert set(played.tolist()) <= set(labels) and len(set(played.tolist())) == len(labels)
    assert (clf.predict((obs - mean) / scale) == played).all()


def test_a_seed_gives_the_same_datasets_and_student_bytes(toy, tmp_path):
    d, res = toy
    again = dg.dagger(tmp_path / "student.json", data=tmp_path / "data", **TOY)
    assert (tmp_path / "student.json").read_bytes() == (d / "student.json").read_bytes()
    for r in range(2):
        name = f"round-{r}.npz"
        assert (tmp_path / "data" / name).read_bytes() == (d / "data" / name).read_bytes(), name
    assert [r["labels"] for r in again["rounds"]] == [r["labels"] for r in res["rounds"]]
    # Resumed on a folder holding every round: nothing is rolled out again, the same student.
    resumed = dg.dagger(tmp_path / "resumed.json", data=tmp_path / "data", **TOY)
    assert [r["labels_per_s"] for r in resumed["rounds"]] == [None, None]
    assert (tmp_path / "resumed.json").read_bytes() == (d / "student.json").read_bytes()
    # Round 0 is the expert alone (behaviour cloning); round 1 mixes in the student.
    r0, _ = dg.load_round(d / "data" / "round-0.npz")
    r1, m1 = dg.load_round(d / "data" / "round-1.npz")
    assert (r0["played"] == r0["labels"]).all() and m1["beta"] == 0.5 and m1["student"] is not None
    assert not (r1["played"] == r1["labels"]).all()
    assert res["doc"]["training"]["labelled_states"] == len(r0["labels"]) + len(r1["labels"])


def test_a_student_file_replays_in_the_cli_and_the_env(toy, hopper_bin, tmp_path):
    d, res = toy
    doc = json.loads((d / "student.json").read_text())
    assert doc["schema"] == "hopper.mlp/3" and doc["training"]["rounds"] == 2
    proc = run_cli(hopper_bin, "simulate", "--policy", str(d / "student.json"), "--out", "s.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    sim = json.loads((tmp_path / "s.json").read_text())
    assert sim["outcome"]["distance"] == doc["replay"]["distance"]
    assert sim["outcome"]["cycles_completed"] == doc["replay"]["cycles"]
    gym = pytest.importorskip("hopper.gym")
    terrain = hopper.benchmark_protocol(train_seeds=(0, 19))["train_terrains"][0]
    env = gym.HopEnv(terrain=terrain, y0=doc["start"]["y0"], xdot0=doc["start"]["xdot0"], max_steps=doc["max_cycles"])
    obs, _ = env.reset(seed=0)
    net = doc["policy"]
    for _ in range(doc["max_cycles"]):
        h = (np.asarray(obs, dtype=float) - net["input_mean"]) / net["input_scale"]
        for i, layer in enumerate(net["layers"]):
            h = np.asarray(layer["weights"]) @ h + layer["biases"]
            h = np.maximum(h, 0) if i + 1 < len(net["layers"]) else h
        obs, _, terminated, truncated, info = env.step(int(np.argmax(h)))
        if terminated or truncated:
            break
    assert env.frequencies == [c["omega_hz"] for c in sim["cycles"]]


def test_a_damaged_dataset_or_another_runs_folder_is_refused(toy, tmp_path):
    d, _ = toy
    data = tmp_path / "data"
    shutil.copytree(d / "data", data)
    src = data / "round-1.npz"
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["labels"] = arrays["labels"].copy()
    arrays["labels"][0] = (arrays["labels"][0] + 1) % 10
    with zipfile.ZipFile(src, "w") as zf:
        for k, a in arrays.items():
            with zf.open(f"{k}.npy", "w") as f:
                np.lib.format.write_array(f, a)
    with pytest.raises(ValueError, match=r"round-1.npz: labels: does not match its digest"):
        dg.dagger(tmp_path / "s.json", data=data, **TOY)
    with pytest.raises(ValueError, match=r"round-0.npz: settings.flat_share = 0.25, this run asks 0.5"):
        dg.dagger(tmp_path / "s.json", data=data, **dict(TOY, flat_share=0.5))
    (tmp_path / "other.json").write_text('{"schema": "hopper.sim/1"}\n')
    with pytest.raises(OSError, match="hopper.sim/1"):
        dg.dagger(tmp_path / "other.json", data=data, **TOY)
    with pytest.raises(ValueError, match="rounds = 11"):
        dg.dagger(tmp_path / "s.json", **dict(TOY, rounds=11))
    # The command line: one line naming the flag, exit 2.
    for args, flag in ((["--rounds", "0"], "--rounds"), (["--out", "x.json", "--flat-share", "2"], "flat_share")):
        p = subprocess.run([sys.executable, "-m", "hopper.dagger", *args], capture_output=True, text=True,
                           cwd=tmp_path)
        assert p.returncode == 2 and flag in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr


@pytest.mark.parametrize("name", ["dagger-student.json", "dagger-student-blind.json"])
def test_the_committed_students_replay_what_they_record(hopper_bin, tmp_path, name):
    path = Path(__file__).resolve().parents[2] / "examples" / "policies" / name
    doc = json.loads(path.read_text())
    assert doc["training"]["rounds"] == 10 and doc["training"]["labelled_states"] <= 50_000
    assert (doc["policy"]["ahead_m"] == []) == (name == "dagger-student-blind.json")
    proc = run_cli(hopper_bin, "simulate", "--policy", str(path), "--out", "s.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    sim = json.loads((tmp_path / "s.json").read_text())
    assert (sim["outcome"]["distance"], sim["outcome"]["cycles_completed"]) == (
        doc["replay"]["distance"], doc["replay"].get("cycles", doc["replay"].get("steps")))  # "steps" before /3


def test_a_robot_distribution_rolls_out_on_its_robots_and_the_privileged_teacher_plans_on_each(tmp_path):
    path = Path(__file__).resolve().parents[2] / "examples" / "robots" / "distribution.toml"
    dist = hopper.RobotDistribution.from_toml(path)
    nominal = hopper.Robot()
    kw = dict(TOY, rounds=1, episodes=4)
    protocol = hopper.benchmark_protocol(train_seeds=kw["train_seeds"], max_cycles=kw["max_cycles"])
    terrains = [hopper.Terrain.flat(), *protocol["train_terrains"]]
    labelled = {}
    for teacher in ("plant", "nominal"):
        dg.dagger(tmp_path / f"{teacher}.json", data=tmp_path / teacher, robot_distribution=path, teacher=teacher,
                  **kw)
        arrays, meta = dg.load_round(tmp_path / teacher / "round-0.npz")
        assert meta["settings"]["teacher"] == teacher and meta["settings"]["robot_distribution"] is not None
        plants = [dist.sample(kw["seed"], e) for e in range(kw["episodes"])]
        assert len({p.to_json() for p in plants}) == kw["episodes"]
        for e, (plant, model) in enumerate(meta["robots"]):
            # Rollout e of round 0 plays robot e of the run's seed; the teacher plans on it or on the nominal robot.
            assert plant == plants[e].to_json()
            assert model == (plant if teacher == "plant" else nominal.to_json())
            rows = arrays["episode"] == e
            t = int(arrays["episode_terrain_seed"][e])
            want, _ = _hopper.label_states(plants[e] if teacher == "plant" else nominal, terrains,
                                           [(0 if t < 0 else t + 1, 0, arrays["states"][rows].tolist())],
                                           settings=meta["settings"]["expert_settings"])
            assert (want[0] == arrays["labels"][rows]).all(), (teacher, e)
        labelled[teacher] = arrays
    # The two teachers' rollouts part: the plant is not the nominal robot.
    assert labelled["plant"]["states"].shape != labelled["nominal"]["states"].shape or not np.array_equal(
        labelled["plant"]["states"], labelled["nominal"]["states"])
    # Resuming with the other teacher, or without the distribution, is refused naming the setting.
    with pytest.raises(ValueError, match=r"settings.teacher = 'plant', this run asks 'nominal'"):
        dg.dagger(tmp_path / "x.json", data=tmp_path / "plant", robot_distribution=path, teacher="nominal", **kw)
    with pytest.raises(ValueError, match=r"settings.robot_distribution = '[0-9a-f]{64}', this run asks None"):
        dg.dagger(tmp_path / "x.json", data=tmp_path / "plant", **kw)
    with pytest.raises(ValueError, match="teacher = 'oracle'"):
        dg.dagger(tmp_path / "x.json", robot_distribution=path, teacher="oracle", **kw)
    p = subprocess.run([sys.executable, "-m", "hopper.dagger", "--out", "x.json", "--teacher", "nominal"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 2 and "--teacher = nominal: needs --robot-distribution" in p.stderr, p.stderr


def test_a_history_student_trains_on_what_was_played_and_the_core_plays_its_classifier(hopper_bin, tmp_path):
    res = dg.dagger(tmp_path / "h.json", data=tmp_path / "h", history=1, **TOY)
    doc = json.loads((tmp_path / "h.json").read_text())
    assert doc["policy"]["history_cycles"] == 1 and doc["training"]["settings"]["history_cycles"] == 1
    width = 7 + len(doc["policy"]["ahead_m"])
    for r in range(2):
        arrays, meta = dg.load_round(tmp_path / "h" / f"round-{r}.npz")
        obs, played, ep, cyc = arrays["observations"], arrays["played"], arrays["episode"], arrays["cycle"]
        assert obs.shape[1] == width + 8
        hz = np.array(res["doc"]["policy"]["actions_hz"])
        for i in range(len(obs)):
            # The past cycle's entries: its start state and the frequency played, whoever chose it.
            want = np.zeros(8) if cyc[i] == 0 else np.r_[obs[i - 1, :7], hz[played[i - 1]]]
            assert cyc[i] == 0 or ep[i - 1] == ep[i]
            assert np.array_equal(obs[i, width:], want), (r, i)
        if r == 1:
            assert not (played == arrays["labels"]).all(), "round 1 must mix in the student"
    # The core playing the file alone feeds the classifier the inputs it was trained on.
    clf = res["classifier"]
    obs, played = _rust_play(doc["policy"], starts=60)
    assert obs.shape[1] == width + 8 and len(played) >= 300
    assert (clf.predict((obs - clf.input_mean) / clf.input_scale) == played).all()
    proc = run_cli(hopper_bin, "simulate", "--policy", str(tmp_path / "h.json"), "--out", "s.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    sim = json.loads((tmp_path / "s.json").read_text())
    assert (sim["outcome"]["distance"], sim["outcome"]["cycles_completed"]) == (
        doc["replay"]["distance"], doc["replay"]["cycles"])
    with pytest.raises(ValueError, match="history = 9"):
        dg.dagger(tmp_path / "x.json", history=9, **TOY)


SHIELDED = dict(TOY, max_iter=5, target="shielded")


@pytest.fixture(scope="module")
def toy_shielded(tmp_path_factory):
    """A toy shielded run fine-tuning the committed look-ahead student, and its folder."""
    d = tmp_path_factory.mktemp("shielded")
    init = ROOT / "examples" / "policies" / "student.json"
    res = dg.dagger(d / "student.json", data=d / "data", init=init, **SHIELDED)
    return d, res, init


def test_a_shielded_student_starts_from_its_file_and_learns_what_its_rollouts_played(toy_shielded):
    d, res, init = toy_shielded
    start = json.loads(init.read_text())["policy"]
    for r in range(2):
        arrays, meta = dg.load_round(d / "data" / f"round-{r}.npz")
        played, sh = arrays["played"], arrays["shielded"]
        assert meta["beta"] == 0.0 and "shielded" in meta["digests"] and sh.shape == played.shape
        assert res["rounds"][r]["shielded"] == int(sh.sum())
        if r == 0:
            # Round 0 rolled out the file itself: its own action wherever the shield let it be.
            as_file, _ = dg.fine_tune(start, arrays["observations"], played, 0, 0, 1e-4)
            own = dg.student_actions(as_file, arrays["observations"])
            assert sh.any(), "the toy must need the shield"
            assert (played[~sh] == own[~sh]).all() and (played[sh] != own[sh]).all()
    doc = json.loads((d / "student.json").read_text())
    tuned = doc["policy"]
    for key in ("ahead_m", "input_mean", "input_scale", "input_clip", "hidden_activation", "actions_hz"):
        assert tuned[key] == start[key], key
    assert tuned["layers"] != start["layers"], "fine-tuning moved the weights"
    settings = doc["training"]["settings"]
    assert settings["init"] == dg._sha256(json.dumps(start, separators=(",", ":")).encode())
    assert doc["training"]["labelled_states"] == sum(r["labels"] for r in res["rounds"])
    # Weights: all ones is no weighting, and a weight on the shielded states changes the fit.
    arrays, _ = dg.load_round(d / "data" / "round-0.npz")
    x, y, sh = arrays["observations"], arrays["played"], arrays["shielded"]
    plain = dg.fine_tune(start, x, y, 0, 20, 1e-3)[1]
    assert dg.fine_tune(start, x, y, 0, 20, 1e-3, np.ones(len(y)))[1] == plain
    assert dg.fine_tune(start, x, y, 0, 20, 1e-3, np.where(sh, 50.0, 1.0))[1] != plain
    # The core plays the fine-tuned classifier, clipped inputs and tanh units included.
    obs, played = _rust_play(tuned)
    assert len(played) >= 1000
    got = dg.student_actions(res["classifier"], obs)
    assert (got == played).all(), f"{(got != played).sum()} of {len(played)} differ"


def test_a_shielded_run_gives_the_same_bytes_twice_and_refuses_what_it_cannot_start_from(toy_shielded, tmp_path):
    d, _, init = toy_shielded
    dg.dagger(tmp_path / "student.json", data=tmp_path / "data", init=init, **SHIELDED)
    assert (tmp_path / "student.json").read_bytes() == (d / "student.json").read_bytes()
    for r in range(2):
        assert (tmp_path / "data" / f"round-{r}.npz").read_bytes() == (d / "data" / f"round-{r}.npz").read_bytes()
    # A changed shield record is refused naming the array.
    src = tmp_path / "data" / "round-1.npz"
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["shielded"] = ~arrays["shielded"]
    with zipfile.ZipFile(src, "w") as zf:
        for k, a in arrays.items():
            with zf.open(f"{k}.npy", "w") as f:
                np.lib.format.write_array(f, a)
    with pytest.raises(ValueError, match=r"round-1.npz: shielded: does not match its digest"):
        dg.load_round(src)
    with pytest.raises(ValueError, match="init = None"):
        dg.dagger(tmp_path / "x.json", **SHIELDED)
    with pytest.raises(ValueError, match="only target = 'shielded'"):
        dg.dagger(tmp_path / "x.json", init=init, **TOY)
    with pytest.raises(ValueError, match=r"ahead_m = \[\]: the init file reads"):
        dg.dagger(tmp_path / "x.json", init=init, blind=True, **SHIELDED)
    with pytest.raises(ValueError, match="learning_rate = 0.0"):
        dg.dagger(tmp_path / "x.json", init=init, learning_rate=0.0, **SHIELDED)
    sim = tmp_path / "sim.json"
    sim.write_text('{"schema": "hopper.sim/2"}\n')
    with pytest.raises(ValueError):
        dg.dagger(tmp_path / "x.json", init=sim, **SHIELDED)


def test_evaluate_with_the_shield_counts_where_the_controller_acted():
    f = ROOT / "examples" / "policies" / "student-blind.json"
    kw = dict(test_seeds=(1000, 1002), max_cycles=6, jobs=2)
    alone, shielded = dg.evaluate(f, **kw), dg.evaluate(f, shield=True, **kw)
    assert "shielded" not in alone
    steps = shielded["terrains"]["steps"] + shielded["starts"]["steps"]
    # One decision a cycle begun: the completed ones, and the failing one where an episode failed.
    assert sum(steps) <= shielded["cycles"] <= sum(steps) + len(steps)
    assert 0 <= shielded["shielded"] <= shielded["cycles"]
    # Where the shield never acted, the student played alone.
    if shielded["shielded"] == 0:
        assert shielded["terrains"] == alone["terrains"] and shielded["starts"] == alone["starts"]
