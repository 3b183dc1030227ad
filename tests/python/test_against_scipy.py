"""The compiled simulator against the plain scipy implementation of MODEL.md (benches/peers):
an independent check of the dynamics."""

from __future__ import annotations

import sys

import hopper
import pytest
from conftest import ROOT

pytest.importorskip("scipy")
sys.path.insert(0, str(ROOT / "benches" / "peers"))
import scipy_hopper  # noqa: E402


@pytest.mark.parametrize("omega", [2.0, 2.7])
def test_first_touchdowns_and_apexes_agree(omega: float) -> None:
    peer = scipy_hopper.simulate([omega] * 4, rtol=1e-8, atol=1e-11)
    # The peer implements MODEL.md's defaults: the paper preset.
    robot = hopper.Robot.preset("paper").replace(rtol=1e-8, atol=1e-11)
    ours = hopper.simulate([omega] * 4, robot=robot, sample_rate=None)
    td_ours = [e["t"] for e in ours.events if e["kind"] == "touchdown"]
    td_peer = list(peer["touchdowns"])
    n = min(5, len(td_ours), len(td_peer))
    assert n >= 3
    worst = max(abs(a - b) for a, b in zip(td_ours[:n], td_peer[:n]))
    assert worst < 1e-5, f"touchdown times differ by {worst} s"
    ap_ours = [e for e in ours.events if e["kind"] == "apex"]
    m = min(3, len(ap_ours), len(peer["apexes"]))
    for e, (t_peer, _h_peer) in zip(ap_ours[:m], peer["apexes"][:m]):
        assert abs(e["t"] - t_peer) < 1e-5
    assert ours.outcome["status"] == peer["outcome"]
