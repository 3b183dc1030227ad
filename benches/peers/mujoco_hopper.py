"""MuJoCo peer of the hopper model (docs/MODEL.md, the `paper` robot): an MJCF as close as MuJoCo allows.

What carries over exactly: the geometry, the three masses, centres of mass and inertias, the translating
(non-rotating) body, the hip servo of eq. 5 as an affine actuator (torque = Kp*(thd - th1) + Kd*(thd' - th1'),
with Kp*thd + Kd*thd' fed as the control at every step), the knee spring's length d(th2) (a spatial tendon
between a site l1 beyond the knee on the upper segment and one l2 down the lower segment), its slack below
the rest length (a deadband spring length [0, d_rest]) and gravity.

What MuJoCo cannot express, and what stands in for it:
- the cubic ground law Gy = a*pen^3*max(0, 1 - b*ydot): MuJoCo's contact is a soft constraint with a linear
  reference spring-damper; it is set (solref = (-k, -c) per unit mass) to the same static sink under the
  robot's weight, (m*g/a)^(1/3) = 3.2 cm, and the same damping force at that sink;
- two friction coefficients and exact stick: one coefficient (mu_stick, 0.6) on a pyramidal friction cone,
  solved as a soft constraint, so a "sticking" foot creeps;
- one-sided dampers: the knee spring's damping D acts also while the spring is slack, and the knee stops are
  joint-limit constraints (solreflimit = (-k_stop, -c_stop)) whose force can only push, not the exact
  one-sided spring-damper;
- exact events: MuJoCo steps at a fixed dt; touchdown and lift-off fall between steps.

    python3 benches/peers/mujoco_hopper.py      # 2.7 Hz, 10 s, Euler dt 1e-3 .. 1.25e-4
"""

from __future__ import annotations

import math
import sys

import mujoco
import numpy as np
from mujoco import rollout

DEG = math.pi / 180.0
# The `paper` preset (examples/robots/paper.toml), uniform rods.
P = dict(l0=0.150, l3=0.120, l1=0.030, l2=0.030, mb=0.58, m1=0.11, m2=0.11, g=9.81,
         Kp=15.0, Kd=0.01, A=35.0 * DEG, B=40.0 * DEG, phase=180.0 * DEG,
         K=600.0, D=10.0, rest=120.0 * DEG, flex_stop=118.0 * DEG, ext_stop=122.0 * DEG,
         k_stop=200.0, c_stop=0.3, a=2.5e5, b=3.3, mu_stick=0.6, y0=0.03)


def derived(p=P):
    """Centres of mass, inertias, the spring's rest length and the nominal hip height (m, kg m^2)."""
    c1, c2 = p["l3"] / 2, p["l0"] / 2
    i1, i2 = p["m1"] * p["l3"] ** 2 / 12, p["m2"] * p["l0"] ** 2 / 12
    # sigma = -1 (outside): d^2 = l1^2 + l2^2 + 2 l1 l2 cos(th2)
    d_rest = math.sqrt(p["l1"] ** 2 + p["l2"] ** 2 + 2 * p["l1"] * p["l2"] * math.cos(p["rest"]))
    a1, a2 = p["B"], p["B"] - (math.pi - p["rest"])
    l_nom = p["l3"] * math.cos(a1) + p["l0"] * math.cos(a2)
    mt = p["mb"] + p["m1"] + p["m2"]
    return dict(c1=c1, c2=c2, i1=i1, i2=i2, d_rest=d_rest, l_nom=l_nom, mt=mt)


def mjcf(integrator: str = "Euler", dt: float = 1e-3, p=P, inv_foot: float = 1.0, inv_knee: float = 1.0,
         soft_stops: bool = False) -> str:
    """The MJCF text: x forward, z up (hopper's y), hinges about -y so a positive angle swings toward +x.

    MuJoCo's negative solref is a stiffness and damping per unit constraint mass; `inv_foot` (1/kg) and
    `inv_knee` (1/(kg m^2)) are MuJoCo's own inverse weights of the foot and the knee, which turn the
    robot's N/m and N m/rad into those units (see `model`). The knee stops' 200 N m/rad on the lower
    leg ring at about 1,200 rad/s, beyond what a 1 ms step holds: `soft_stops` replaces them with
    MuJoCo's stable minimum, a critically damped limit of time constant 2 dt.
    """
    d = derived(p)
    mt, g = d["mt"], p["g"]
    sink = (mt * g / p["a"]) ** (1 / 3)
    # The ground's linear stand-in: the same static sink and damping force under the robot's weight.
    k_acc, c_acc = mt * g / sink * inv_foot, mt * g * p["b"] * inv_foot
    k_lim, c_lim = p["k_stop"] * inv_knee, p["c_stop"] * inv_knee
    z0 = d["l_nom"] + p["y0"]
    limit = (f'solreflimit="{2 * dt} 1"' if soft_stops
             else f'solreflimit="{-k_lim} {-c_lim}" solimplimit="0.99 0.99 0.001"')
    return f"""<mujoco model="hopper-paper">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{dt}" integrator="{integrator}" gravity="0 0 {-g}" cone="pyramidal"/>
  <worldbody>
    <geom name="floor" type="plane" size="50 1 0.1" contype="0" conaffinity="1"
          friction="{p['mu_stick']} 0 0" solref="{-k_acc} {-c_acc}" solimp="0.99 0.99 0.001"/>
    <body name="body" pos="0 0 {z0}">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="{p['mb']}" diaginertia="1e-6 1e-6 1e-6"/>
      <body name="upper">
        <joint name="hip" type="hinge" axis="0 -1 0"/>
        <inertial pos="0 0 {-d['c1']}" mass="{p['m1']}" diaginertia="{d['i1']} {d['i1']} {d['i1']}"/>
        <geom type="capsule" fromto="0 0 0 0 0 {-p['l3']}" size="0.004" contype="0" conaffinity="0" mass="0"/>
        <site name="spring_top" pos="0 0 {-(p['l3'] + p['l1'])}"/>
        <body name="lower" pos="0 0 {-p['l3']}">
          <joint name="knee" type="hinge" axis="0 -1 0"
                 range="{p['flex_stop'] - math.pi} {p['ext_stop'] - math.pi}"
                 {limit}/>
          <inertial pos="0 0 {-d['c2']}" mass="{p['m2']}" diaginertia="{d['i2']} {d['i2']} {d['i2']}"/>
          <geom type="capsule" fromto="0 0 0 0 0 {-p['l0']}" size="0.004" contype="0" conaffinity="0" mass="0"/>
          <site name="spring_bottom" pos="0 0 {-p['l2']}"/>
          <geom name="foot" type="sphere" pos="0 0 {-p['l0']}" size="0.002" contype="1" conaffinity="0"
                mass="0" condim="3"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <spatial name="knee_spring" stiffness="{p['K']}" damping="{p['D']}" springlength="0 {d['d_rest']}">
      <site site="spring_top"/>
      <site site="spring_bottom"/>
    </spatial>
  </tendon>
  <actuator>
    <general name="hip_servo" joint="hip" gainprm="1" biastype="affine" biasprm="0 {-p['Kp']} {-p['Kd']}"/>
  </actuator>
</mujoco>
"""


def model(integrator: str = "Euler", dt: float = 1e-3, soft_stops: bool = False) -> mujoco.MjModel:
    """The compiled model, its constraint stiffnesses scaled by the inverse weights of a first build."""
    first = mujoco.MjModel.from_xml_string(mjcf(integrator, dt))
    foot = first.body("lower").id
    knee = first.jnt_dofadr[first.joint("knee").id]
    inv_foot, inv_knee = float(first.body_invweight0[foot, 0]), float(first.dof_invweight0[knee])
    text = mjcf(integrator, dt, inv_foot=inv_foot, inv_knee=inv_knee, soft_stops=soft_stops)
    return mujoco.MjModel.from_xml_string(text)


def initial_state(m: mujoco.MjModel, omega: float, p=P) -> np.ndarray:
    """MODEL.md §5's start: an apex at rest, hip at B, knee at rest, the hip's rate the target's."""
    d = mujoco.MjData(m)
    d.qpos[:] = [0.0, 0.0, p["B"], p["rest"] - math.pi]
    d.qvel[:] = [0.0, 0.0, 2 * math.pi * omega * p["A"] * math.cos(p["phase"]), 0.0]
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, s, spec)
    return s


def controls(omegas, dt: float, p=P) -> np.ndarray:
    """Kp*thd + Kd*thd' of eq. 5 at the start of every step of the policy `omegas` (Hz)."""
    t_ends = np.cumsum([1.0 / w for w in omegas])
    t = np.arange(int(round(t_ends[-1] / dt))) * dt
    k = np.minimum(np.searchsorted(t_ends, t, side="right"), len(omegas) - 1)
    w = 2 * math.pi * np.asarray(omegas)[k]
    t_k = np.concatenate([[0.0], t_ends])[k]
    phase = w * (t - t_k) + p["phase"]
    thd = p["B"] + p["A"] * np.sin(phase)
    thd_dot = p["A"] * w * np.cos(phase)
    return (p["Kp"] * thd + p["Kd"] * thd_dot)[:, None]


def run(omegas, integrator: str = "Euler", dt: float = 1e-3, m: mujoco.MjModel | None = None):
    """Rolls the policy out in C (no Python per step); returns (t, qpos, qvel) after every step and
    whether MuJoCo found the simulation unstable (it then resets the state and goes on)."""
    m = m or model(integrator, dt)
    d = mujoco.MjData(m)
    s0 = initial_state(m, omegas[0])
    u = controls(omegas, dt)
    state, _ = rollout.rollout(m, d, s0, u)
    state = state[0]
    unstable = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0
    return state[:, 0], state[:, 1:1 + m.nq], state[:, 1 + m.nq:1 + m.nq + m.nv], unstable


def foot_height(qpos: np.ndarray, p=P) -> np.ndarray:
    """Foot height above the floor (m) for rows of qpos = (x, z offset, hip, knee)."""
    z0 = derived(p)["l_nom"] + p["y0"]
    a1 = qpos[:, 2]
    a2 = a1 + qpos[:, 3]
    return z0 + qpos[:, 1] - p["l3"] * np.cos(a1) - p["l0"] * np.cos(a2)


def touchdowns(t: np.ndarray, qpos: np.ndarray, n: int = 5) -> list[float]:
    """The first n times (s) the foot reaches the floor (the end of the step that crosses)."""
    h = foot_height(qpos)
    idx = np.nonzero((h[1:] <= 0.0) & (h[:-1] > 0.0))[0] + 1
    return [float(t[i]) for i in idx[:n]]


def main() -> int:
    policy = [2.7] * 27
    print("MuJoCo", mujoco.__version__, "- 10 s at 2.7 Hz, paper robot: distance and first touchdowns by dt")
    for integrator in ["Euler", "RK4"]:
        for dt in [1e-3, 5e-4, 2.5e-4, 1.25e-4]:
            t, q, _, unstable = run(policy, integrator, dt)
            tds = ", ".join(f"{x:.4f}" for x in touchdowns(t, q))
            note = " (UNSTABLE: MuJoCo reset the state)" if unstable else ""
            print(f"  {integrator:5s} dt {dt:.2e}: x(10 s) = {q[-1, 0]:+.4f} m; touchdowns {tds} s{note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
