"""Checks of benches/work_precision.py's measuring function at toy size (two rtols, 1.1 s simulated):
pytest benches/peers. The MuJoCo part skips without mujoco."""

import os
import sys

import pytest

np = pytest.importorskip("numpy")
pytest.importorskip("scipy")
hopper = pytest.importorskip("hopper")
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import work_precision as W  # noqa: E402

POLICY = [2.7] * 3  # 1.11 s, five touchdowns


@pytest.fixture(scope="module")
def doc():
    return W.measure(policy=POLICY, hopper_rtols=[1e-4, 1e-7], scipy_rtols=[1e-4, 1e-7], mujoco_dts=[],
                     integrators=[], repeat=1, scipy_repeat=1, cross_check=False)


def test_errors_are_against_hopper_at_the_reference_tolerance(doc):
    ref = hopper.simulate(POLICY, robot=W.hopper_robot(W.REFERENCE_RTOL), sample_rate=None)
    loose = hopper.simulate(POLICY, robot=W.hopper_robot(1e-4), sample_rate=None)
    td = [[e["t"] for e in r.events if e["kind"] == "touchdown"][:W.TOUCHDOWNS] for r in (ref, loose)]
    assert len(td[0]) == W.TOUCHDOWNS
    point = W.contenders(doc)["hopper"][0]
    assert point["value"] == 1e-4
    assert point["touchdown_error_s"] == max(abs(a - b) for a, b in zip(*td))
    assert point["distance_error_m"] == abs(loose.outcome["distance"] - ref.outcome["distance"])


@pytest.mark.parametrize("contender", ["hopper", "scipy"])
def test_errors_shrink_as_rtol_tightens(doc, contender):
    loose, tight = W.contenders(doc)[contender]
    assert (loose["value"], tight["value"]) == (1e-4, 1e-7)
    assert loose["completed"] and tight["completed"]
    assert 0 < tight["touchdown_error_s"] < loose["touchdown_error_s"] / 10
    assert 0 < tight["distance_error_m"] < loose["distance_error_m"] / 10
    assert tight["work"]["rhs_evals"] > loose["work"]["rhs_evals"]


def test_cheapest_is_the_fastest_point_within_both_bounds(doc):
    pts = doc["points"]
    best = W.cheapest(pts, 1e-4, 1e-3)
    ok = [p for p in pts if p["touchdown_error_s"] <= 1e-4 and p["distance_error_m"] <= 1e-3]
    assert best in ok and all(best["cpu_s"] <= p["cpu_s"] for p in ok)
    assert W.cheapest(pts, 0.0, 0.0) is None


def test_crossings_are_interpolated_between_samples():
    t = np.linspace(0.0, 1.0, 11)
    h = 0.33 - t  # falls through 0 at 0.33 s, between the samples at 0.3 and 0.4 s
    assert W.crossings(t, h, 5) == [pytest.approx(0.33, abs=1e-12)]


def test_mujoco_first_flight_agrees_and_an_unstable_run_has_no_errors():
    pytest.importorskip("mujoco")
    d = W.measure(policy=POLICY, hopper_rtols=[1e-6], scipy_rtols=[], mujoco_dts=[1e-3, 5e-4],
                  integrators=["Euler"], repeat=1, cross_check=False)
    unstable, stable = W.contenders(d)["MuJoCo Euler"]
    assert unstable["status"] == "unstable" and unstable["touchdown_error_s"] is None
    assert unstable["distance_error_m"] is None
    assert stable["completed"] and stable["against_own_finest"]["dt"] == 5e-4
    # The first flight is the same free fall in both: the interpolated touchdown agrees well within a step.
    assert abs(stable["touchdowns_s"][0] - d["reference"]["touchdowns_s"][0]) < 5e-4


def test_the_committed_measurement_of_the_older_tag_is_read(tmp_path):
    committed = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                             "docs", "figures", "work_precision.json")
    doc = W.read(W.Path(committed))
    assert doc["schema"] in W.OLDER_SCHEMAS and W.contenders(doc)["hopper"]
    other = tmp_path / "other.json"
    other.write_text('{"schema": "hopper.sweep/1"}')
    with pytest.raises(ValueError, match="hopper.sweep/1"):
        W.read(other)
