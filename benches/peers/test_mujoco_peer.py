"""Checks of the MuJoCo peer (benches/peers/mujoco_hopper.py), skipped without mujoco: pytest benches/peers"""

import math
import os
import sys

import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("scipy")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mujoco_hopper as M  # noqa: E402
import scipy_hopper as H  # noqa: E402


def test_masses_spring_and_start_are_the_papers():
    m = M.model()
    assert math.isclose(sum(m.body_mass), 0.80, rel_tol=1e-12)
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, M.initial_state(m, 2.7), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    # The knee at rest: the spring is exactly at its rest length d(120 deg) = 30 mm.
    assert d.ten_length[0] == pytest.approx(0.030, abs=1e-12)
    # The foot starts 3 cm above the floor, straight below the hip's nominal drop.
    foot = d.geom("foot").id
    assert d.geom_xpos[foot][2] == pytest.approx(0.03, abs=1e-12)
    knee_site = d.site("spring_bottom").xpos
    assert knee_site[0] > 0.0  # the knee points forward (+x), as MODEL.md's s2 = +1 says


def test_servo_torque_is_eq5():
    m = M.model()
    d = mujoco.MjData(m)
    d.qpos[:] = [0.0, 0.0, 0.3, -1.0]
    d.qvel[:] = [0.0, 0.0, 2.0, 0.5]
    thd, thd_dot = 0.5, -4.0
    d.ctrl[0] = 15.0 * thd + 0.01 * thd_dot
    mujoco.mj_forward(m, d)
    assert d.actuator_force[0] == pytest.approx(15.0 * (thd - 0.3) + 0.01 * (thd_dot - 2.0), rel=1e-12)


def test_first_flight_matches_the_scipy_peer():
    """Before the first contact both integrate the same rigid-body flight: the touchdown agrees to a step."""
    t, q, _, unstable = M.run([2.7], "RK4", 1e-4)
    assert not unstable
    ours = M.touchdowns(t, q, 1)[0]
    peer = H.simulate([2.7])["touchdowns"][0]
    assert abs(ours - peer) < 5e-4, (ours, peer)


def test_the_papers_knee_stops_are_too_stiff_for_a_1ms_euler_step():
    """What the comparison states: the stops' stiffness blows up at dt 1e-3, the softened stops do not."""
    assert M.run([2.7] * 3, "Euler", 1e-3)[3]
    assert not M.run([2.7] * 3, "Euler", 5e-4)[3]
    assert not M.run([2.7] * 3, "Euler", 1e-3, M.model("Euler", 1e-3, soft_stops=True))[3]
