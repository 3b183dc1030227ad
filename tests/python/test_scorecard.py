"""`hopper.scorecard`: the same scorecard as `hopper scorecard`, its margins on the side of the
verdicts, independent sequence sets, and bad arguments refused."""

from __future__ import annotations

import json

import hopper
import pytest
from conftest import run_cli


def test_scorecard_matches_the_cli(hopper_bin, tmp_path):
    robot = hopper.Robot.preset("calibrated")
    out = tmp_path / "card.json"
    p = run_cli(hopper_bin, "scorecard", "--random", "4", "--jobs", "2", "--out", str(out), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    cli = json.loads(out.read_text())["scorecard"]
    ours = hopper.scorecard(robot, random=4, jobs=2)
    assert ours["scorecard"] == cli
    # Same robot, same tasks: the thread count does not matter.
    assert hopper.scorecard(robot, random=4, jobs=1)["scorecard"] == cli


def test_margins_agree_with_the_verdicts():
    card = hopper.scorecard(hopper.Robot.preset("paper"), random=6, return_map=False, resamples=50, seed=3)
    met = {c["id"]: c["met"] for c in card["scorecard"]["claims"]}
    m = card["margins"]
    for cid in ("self_stable", "sequences_beat_fixed", "knee_spring", "learning_needed"):
        assert met[cid] == (m[cid] >= 0.0), (cid, m[cid])
    assert met["step_limit"] == (m["step_limit"] > 0.0)
    # Without the return map, claims 2 and 3 have nothing to stand on.
    assert not met["hold_apex"] and not met["gait_clusters"]
    conf = {c["id"]: c for c in card["confidence"]}
    assert set(conf) == set(met)
    for c in conf.values():
        assert c["lo"] <= c["hi"]
        assert 0.0 <= c["met_share"] <= 1.0
    # A claim no random sequence enters keeps its value in every resample.
    s = conf["self_stable"]
    assert s["lo"] == s["hi"] == s["value"] and s["met_share"] == float(met["self_stable"])


def test_first_picks_an_independent_set():
    robot = hopper.Robot.preset("paper")
    a = hopper.scorecard(robot, random=4, return_map=False)
    b = hopper.scorecard(robot, random=4, first=4, return_map=False)
    assert a["first"] == 0 and b["first"] == 4
    fixed = lambda c: c["scorecard"]["claims"][0]  # noqa: E731
    assert fixed(a) == fixed(b)  # the fixed frequencies do not depend on the set
    assert (a["scorecard"]["claims"][6]["ours"], a["scorecard"]["steps"]) != (
        b["scorecard"]["claims"][6]["ours"],
        b["scorecard"]["steps"],
    )


@pytest.mark.parametrize(
    ("kwargs", "error", "words"),
    [
        ({"random": 0}, ValueError, "random = 0"),
        ({"random": -1}, ValueError, "random = -1"),
        ({"random": 2.5}, TypeError, "random"),
        ({"first": True}, TypeError, "first"),
        ({"resamples": 2_000_000}, ValueError, "resamples = 2000000"),
        ({"jobs": 0}, ValueError, "jobs = 0"),
    ],
)
def test_bad_arguments(kwargs, error, words):
    with pytest.raises(error, match=words):
        hopper.scorecard(**kwargs)
