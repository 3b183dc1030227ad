"""Plain-Python peer of the hopper model (docs/MODEL.md) on scipy's solve_ivp.

What a careful user would write without the Rust crate: the equations of MODEL.md in scalar `math`,
RK45 (Dormand-Prince 5(4)) with rtol 1e-6, atol 1e-9, max_step 0.01 s, and every mode switch, failure
and the apex as a solve_ivp event (`.terminal`, `.direction`).  Flat ground (h = 0) only.
The motor-cycle boundary t_k + 1/w_k is the end of each solve_ivp span (it stops there exactly).
An event's state is solve_ivp's dense-output value at the root (brentq, ~1e-15 s), not a redone
step.  The start state (t = 0) is an apex but is not listed in `apexes`; apex = body ydot crossing 0
downward in flight, so one flight can hold two apexes when the leg swing lifts the body again.

Internally the mass matrix is built in the absolute segment angles (x, y, a1, a2); since
a1 = s1*th1 and a2 = a1 - s2*(pi - th2) are a constant linear map of q = (x, y, th1, th2), the
accelerations are mapped back exactly (th1'' = s1*a1'', th2'' = s2*(a2'' - a1'')).  The 4x4 solve is
Gaussian elimination by hand (pivots x, y first: their block is mt*I, so only a 2x2 Schur complement
remains, two of whose entries are constants).

    python3 benches/peers/scipy_hopper.py      # 2.7 Hz, 20 cycles, flat ground
"""

import math
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

PI = math.pi
DEG = PI / 180.0

DEFAULTS = {
    # geometry (m)
    "l0": 0.150, "l3": 0.120, "l1": 0.030, "l2": 0.030,
    "body_back": -0.110, "body_front": 0.0,
    # masses (kg); c1, c2 (m) and I1, I2 (kg m^2) default to uniform rods when None
    "mb": 0.58, "m1": 0.11, "m2": 0.11,
    "c1": None, "c2": None, "I1": None, "I2": None,
    "g": 9.81,
    # signs: a1 = s1*th1, a2 = a1 - s2*(pi - th2)
    "s1": 1.0, "s2": 1.0,
    # hip servo
    "Kp": 15.0, "Kd": 0.01, "A_deg": 35.0, "B_deg": 40.0, "phase_deg": 180.0,
    "torque_limit": None,
    # knee spring, sigma = -1 outside, +1 inside
    "K": 600.0, "D": 10.0, "theta2_rest_deg": 120.0, "sigma": -1.0, "tension_only": True,
    # knee stops
    "flex_stop_deg": 118.0, "ext_stop_deg": 122.0, "k_stop": 200.0, "c_stop": 0.3,
    # failure thresholds on th2
    "fail_min_deg": 103.0, "fail_max_deg": 137.0,
    # ground and friction
    "a": 2.5e5, "b": 3.3, "mu_stick": 0.6, "mu_slide": 0.5,
    # switches for tests: ground=False gives free flight; failures=False drops the failure events
    "ground": True, "failures": True,
}

FLIGHT, SLIDE, STICK = 0, 1, 2


class Model:
    """All constants of one parameter set, and the scalar dynamics."""

    def __init__(self, params=None):
        p = dict(DEFAULTS)
        if params:
            unknown = set(params) - set(DEFAULTS)
            if unknown:
                raise KeyError("unknown parameter(s): %s" % sorted(unknown))
            p.update(params)
        self.p = p
        self.l0, self.l3, self.l1, self.l2 = p["l0"], p["l3"], p["l1"], p["l2"]
        self.body_back, self.body_front = p["body_back"], p["body_front"]
        mb, m1, m2 = p["mb"], p["m1"], p["m2"]
        c1 = self.l3 / 2 if p["c1"] is None else p["c1"]
        c2 = self.l0 / 2 if p["c2"] is None else p["c2"]
        I1 = m1 * self.l3 ** 2 / 12 if p["I1"] is None else p["I1"]
        I2 = m2 * self.l0 ** 2 / 12 if p["I2"] is None else p["I2"]
        self.mb, self.m1, self.m2, self.c1, self.c2, self.I1, self.I2 = mb, m1, m2, c1, c2, I1, I2
        self.mt = mb + m1 + m2
        self.e1 = m1 * c1 + m2 * self.l3          # first moment of the leg about the hip, a1 part
        self.e2 = m2 * c2                          # a2 part
        self.e3 = m2 * self.l3 * c2                # a1-a2 coupling
        self.C11 = m1 * c1 * c1 + I1 + m2 * self.l3 ** 2
        self.C22 = m2 * c2 * c2 + I2
        self.S11 = self.C11 - self.e1 ** 2 / self.mt   # Schur complement, constant parts
        self.S22 = self.C22 - self.e2 ** 2 / self.mt
        self.S12k = self.e3 - self.e1 * self.e2 / self.mt  # S12 = S12k * cos(a1 - a2)
        self.g = p["g"]
        self.s1, self.s2 = float(p["s1"]), float(p["s2"])
        self.Kp, self.Kd = p["Kp"], p["Kd"]
        self.A, self.B, self.phi0 = p["A_deg"] * DEG, p["B_deg"] * DEG, p["phase_deg"] * DEG
        self.tlim = p["torque_limit"]
        self.K, self.D, self.sigma, self.tension_only = p["K"], p["D"], float(p["sigma"]), bool(p["tension_only"])
        self.th2rest = p["theta2_rest_deg"] * DEG
        self.dd0 = self.l1 ** 2 + self.l2 ** 2
        self.dd1 = 2.0 * self.sigma * self.l1 * self.l2
        self.drest = self.spring_length(self.th2rest)
        self.flex, self.ext = p["flex_stop_deg"] * DEG, p["ext_stop_deg"] * DEG
        self.kst, self.cst = p["k_stop"], p["c_stop"]
        self.fail_min, self.fail_max = p["fail_min_deg"] * DEG, p["fail_max_deg"] * DEG
        self.ga, self.gb = p["a"], p["b"]
        self.mu_stick, self.mu_slide = p["mu_stick"], p["mu_slide"]
        self.ground, self.failures = bool(p["ground"]), bool(p["failures"])
        self.accel = self._make_accel()

    # ---- kinematics -------------------------------------------------------------------------
    def spring_length(self, th2):
        return math.sqrt(self.dd0 - self.dd1 * math.cos(th2))

    def angles(self, th1, th2):
        a1 = self.s1 * th1
        return a1, a1 - self.s2 * (PI - th2)

    def nominal_drop(self):
        """L_nom: hip-to-foot drop at th1 = B, th2 = th2rest."""
        a1, a2 = self.angles(self.B, self.th2rest)
        return self.l3 * math.cos(a1) + self.l0 * math.cos(a2)

    def foot(self, Y):
        x, y, t1, t2, vx, vy, w1, w2 = Y[0], Y[1], Y[2], Y[3], Y[4], Y[5], Y[6], Y[7]
        a1 = self.s1 * t1
        a2 = a1 - self.s2 * (PI - t2)
        da1 = self.s1 * w1
        da2 = da1 + self.s2 * w2
        l3, l0 = self.l3, self.l0
        ca1, sa1, ca2, sa2 = math.cos(a1), math.sin(a1), math.cos(a2), math.sin(a2)
        return (x + l3 * sa1 + l0 * sa2, y - l3 * ca1 - l0 * ca2,
                vx + l3 * ca1 * da1 + l0 * ca2 * da2, vy + l3 * sa1 * da1 + l0 * sa2 * da2)

    def mass_matrix(self, q):
        """M(q) in the coordinates q = (x, y, th1, th2), as nested lists (for tests)."""
        a1, a2 = self.angles(q[2], q[3])
        e1, e2 = self.e1, self.e2
        Ma = [[self.mt, 0.0, e1 * math.cos(a1), e2 * math.cos(a2)],
              [0.0, self.mt, e1 * math.sin(a1), e2 * math.sin(a2)],
              [0.0, 0.0, self.C11, self.e3 * math.cos(a1 - a2)],
              [0.0, 0.0, 0.0, self.C22]]
        for i in range(4):
            for j in range(i):
                Ma[i][j] = Ma[j][i]
        s1, s2 = self.s1, self.s2
        T = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, s1, 0], [0, 0, s1, s2]]  # a_dot = T q_dot
        return [[sum(T[k][i] * Ma[k][m] * T[m][j] for k in range(4) for m in range(4))
                 for j in range(4)] for i in range(4)]

    def energy(self, Y):
        """Kinetic + gravitational + knee-spring potential energy (stops not included)."""
        x, y, t1, t2, vx, vy, w1, w2 = [float(v) for v in Y]
        a1, a2 = self.angles(t1, t2)
        da1 = self.s1 * w1
        da2 = da1 + self.s2 * w2
        e1, e2 = self.e1, self.e2
        ke = 0.5 * self.mt * (vx * vx + vy * vy) + 0.5 * self.C11 * da1 * da1 + 0.5 * self.C22 * da2 * da2
        ke += (e1 * da1 * (math.cos(a1) * vx + math.sin(a1) * vy)
               + e2 * da2 * (math.cos(a2) * vx + math.sin(a2) * vy)
               + self.e3 * math.cos(a1 - a2) * da1 * da2)
        pe = self.g * (self.mt * y - e1 * math.cos(a1) - e2 * math.cos(a2))
        ext = self.spring_length(t2) - self.drest
        if not self.tension_only or ext > 0.0:
            pe += 0.5 * self.K * ext * ext
        return ke, pe

    # ---- dynamics ---------------------------------------------------------------------------
    def _make_accel(self):
        """The dynamics as a closure over the constants (cell loads, no attribute look-ups)."""
        sin, cos, sqrt = math.sin, math.cos, math.sqrt
        A = self.A
        B = self.B
        D = self.D
        K = self.K
        Kd = self.Kd
        Kp = self.Kp
        S11 = self.S11
        S12k = self.S12k
        S22 = self.S22
        cst = self.cst
        dd0 = self.dd0
        dd1 = self.dd1
        drest = self.drest
        e1 = self.e1
        e2 = self.e2
        e3 = self.e3
        ext = self.ext
        flex = self.flex
        g = self.g
        ga = self.ga
        gb = self.gb
        kst = self.kst
        l0 = self.l0
        l3 = self.l3
        mt = self.mt
        mu_slide = self.mu_slide
        phi0 = self.phi0
        s1 = self.s1
        s2 = self.s2
        tension_only = self.tension_only
        tlim = self.tlim

        def accel(t, Y, mode, s, tk, om):
            """(xdd, ydd, th1dd, th2dd, lambda, Gy) in mode, slide direction s, motor cycle (tk, om)."""
            x, y, t1, t2, vx, vy, w1, w2 = Y
            a1 = s1 * t1
            a2 = a1 - s2 * (PI - t2)
            da1 = s1 * w1
            da2 = da1 + s2 * w2
            sa1 = sin(a1)
            ca1 = cos(a1)
            sa2 = sin(a2)
            ca2 = cos(a2)
            c12 = ca1 * ca2 + sa1 * sa2          # cos(a1 - a2)
            s21 = sa2 * ca1 - ca2 * sa1          # sin(a2 - a1)
            q1 = da1 * da1
            q2 = da2 * da2
            # f = Q - h (velocity-product terms), gravity
            fx = e1 * q1 * sa1 + e2 * q2 * sa2
            fy = -e1 * q1 * ca1 - e2 * q2 * ca2 - mt * g
            f1 = e3 * q2 * s21 - g * e1 * sa1
            f2 = -e3 * q1 * s21 - g * e2 * sa2
            # hip servo on th1
            w = 2.0 * PI * om
            ph = w * (t - tk) + phi0
            tau = Kp * (B + A * sin(ph) - t1) + Kd * (w * A * cos(ph) - w1)
            tl = tlim
            if tl is not None:
                if tau > tl:
                    tau = tl
                elif tau < -tl:
                    tau = -tl
            # knee spring and stops on th2
            d = sqrt(dd0 - dd1 * cos(t2))
            dd = 0.5 * dd1 * sin(t2) / d      # dd/dth2 = sigma l1 l2 sin th2 / d
            F = K * (d - drest) + D * dd * w2
            if F < 0.0 and tension_only:
                F = 0.0
            tau2 = -F * dd
            if t2 < flex:
                ts = -kst * (t2 - flex) - cst * w2
                if ts > 0.0:
                    tau2 += ts
            elif t2 > ext:
                ts = -kst * (t2 - ext) - cst * w2
                if ts < 0.0:
                    tau2 += ts
            f1 += s1 * tau - s2 * tau2
            f2 += s2 * tau2
            # ground
            Gy = 0.0
            lam = 0.0
            jx1 = l3 * ca1
            jx2 = l0 * ca2
            if mode:
                yc = y - l3 * ca1 - l0 * ca2
                if yc < 0.0:
                    jy1 = l3 * sa1
                    jy2 = l0 * sa2
                    fac = 1.0 - gb * (vy + jy1 * da1 + jy2 * da2)
                    if fac > 0.0:
                        Gy = ga * (-yc) ** 3 * fac
                        fy += Gy
                        f1 += jy1 * Gy
                        f2 += jy2 * Gy
                if mode == SLIDE:
                    Gx = -s * mu_slide * Gy
                    fx += Gx
                    f1 += jx1 * Gx
                    f2 += jx2 * Gx
            # Gaussian elimination, pivots x and y first
            bx1 = e1 * ca1
            by1 = e1 * sa1
            bx2 = e2 * ca2
            by2 = e2 * sa2
            S12 = S12k * c12
            det = S11 * S22 - S12 * S12
            r1 = f1 - (bx1 * fx + by1 * fy) / mt
            r2 = f2 - (bx2 * fx + by2 * fy) / mt
            u1 = (S22 * r1 - S12 * r2) / det
            u2 = (S11 * r2 - S12 * r1) / det
            ux = (fx - bx1 * u1 - bx2 * u2) / mt
            uy = (fy - by1 * u1 - by2 * u2) / mt
            if mode == STICK:
                # second solve: M w = Jx^T = (1, 0, jx1, jx2)
                r1 = jx1 - bx1 / mt
                r2 = jx2 - bx2 / mt
                v1 = (S22 * r1 - S12 * r2) / det
                v2 = (S11 * r2 - S12 * r1) / det
                vx_ = (1.0 - bx1 * v1 - bx2 * v2) / mt
                vy_ = (-by1 * v1 - by2 * v2) / mt
                jdot = -(l3 * q1 * sa1 + l0 * q2 * sa2)   # Jx_dot q_dot
                lam = -(ux + jx1 * u1 + jx2 * u2 + jdot) / (vx_ + jx1 * v1 + jx2 * v2)
                ux += lam * vx_
                uy += lam * vy_
                u1 += lam * v1
                u2 += lam * v2
            return ux, uy, s1 * u1, s2 * (u2 - u1), lam, Gy
        return accel

    def make_rhs(self, mode, s, tk, om):
        accel = self.accel

        def rhs(t, Y):
            Yl = Y.tolist()
            ux, uy, u1, u2, _, _ = accel(t, Yl, mode, s, tk, om)
            return [Yl[4], Yl[5], Yl[6], Yl[7], ux, uy, u1, u2]
        return rhs

    # ---- events -----------------------------------------------------------------------------
    def make_events(self, mode, s, tk, om):
        """[(name, fn)] for a mode; fn has .terminal and .direction."""
        s1, s2, l3, l0 = self.s1, self.s2, self.l3, self.l0
        cos = math.cos
        evs = []

        def ev(name, terminal, direction):
            def deco(fn):
                fn.terminal = terminal
                fn.direction = direction
                evs.append((name, fn))
                return fn
            return deco

        if self.ground:
            def foot_y(t, Y):
                a1 = s1 * Y[2]
                return Y[1] - l3 * cos(a1) - l0 * cos(a1 - s2 * (PI - Y[3]))
            if mode == FLIGHT:
                ev("touchdown", True, -1)(foot_y)
            else:
                ev("liftoff", True, 1)(foot_y)
        if mode == FLIGHT:
            @ev("apex", False, -1)
            def apex(t, Y):
                return Y[5]
        elif mode == SLIDE:
            @ev("foot_stop", True, -s)
            def foot_vx(t, Y):
                a1 = s1 * Y[2]
                a2 = a1 - s2 * (PI - Y[3])
                da1 = s1 * Y[6]
                return Y[4] + l3 * cos(a1) * da1 + l0 * cos(a2) * (da1 + s2 * Y[7])
        elif mode == STICK:
            accel, mu = self.accel, self.mu_stick

            @ev("slip", True, -1)
            def slip(t, Y):
                r = accel(t, Y.tolist(), STICK, 0.0, tk, om)
                return mu * r[5] - abs(r[4])
        if self.failures:
            @ev("knee_touch", True, -1)
            def knee_y(t, Y):
                return Y[1] - l3 * cos(s1 * Y[2])

            @ev("body_touch", True, -1)
            def body_y(t, Y):
                # hip and both body ends (x + body_back, x + body_front) are at hip height, and the
                # ground is flat, so one test covers all three
                return Y[1]
            fmin, fmax = self.fail_min, self.fail_max

            @ev("knee_flex_limit", True, -1)
            def flex(t, Y):
                return Y[3] - fmin

            @ev("knee_ext_limit", True, 1)
            def ext(t, Y):
                return Y[3] - fmax
        return evs

    def initial_state(self, om1, y0=0.03, xdot0=0.0):
        return [0.0, self.nominal_drop() + y0, self.B, self.th2rest, xdot0, 0.0,
                2.0 * PI * om1 * self.A * math.cos(self.phi0), 0.0]


def simulate(omegas, y0=0.03, xdot0=0.0, rtol=1e-6, atol=1e-9, max_step=0.01, params=None,
             record=False, max_segments=200000):
    """Run the policy `omegas` (Hz, one per motor cycle) from the standard start state."""
    m = Model(params)
    omegas = [float(w) for w in omegas]
    Y = m.initial_state(omegas[0], y0, xdot0)
    x_start = Y[0]
    t = 0.0
    mode, s = FLIGHT, 0.0
    events, apexes, touchdowns, cycles, traj = [], [], [], [], []
    nfev = 0
    nseg = 0
    outcome = "completed"
    error = None
    tk = 0.0
    for om in omegas:
        tend = tk + 1.0 / om
        cyc = {"omega": om, "t_start": tk, "t_end": None, "completed": False, "failure": None,
               "gait": None}
        cycles.append(cyc)
        while outcome == "completed" and tend - t > 1e-12:
            nseg += 1
            if nseg > max_segments:
                outcome, error = "error", "more than %d segments at t=%.9f" % (max_segments, t)
                break
            evs = m.make_events(mode, s, tk, om)
            sol = solve_ivp(m.make_rhs(mode, s, tk, om), (t, tend), np.array(Y), method="RK45", rtol=rtol,
                            atol=atol, max_step=max_step, events=[fn for _, fn in evs] or None)
            nfev += sol.nfev
            if record:
                traj.append((sol.t, sol.y))
            if sol.status == -1:
                outcome, error = "error", "solver failed at t=%.9f: %s" % (sol.t[-1], sol.message)
                break
            t0 = t
            hit = None
            for i, (name, fn) in enumerate(evs):
                te = sol.t_events[i]
                if name == "apex":
                    for tt, yy in zip(te, sol.y_events[i]):
                        if tt > t0 + 1e-12:   # the start state is an apex itself: not re-recorded
                            apexes.append((float(tt), m.foot(yy.tolist())[1]))
                            events.append((float(tt), "apex"))
                elif fn.terminal and len(te):
                    hit = (name, float(te[0]), sol.y_events[i][0].tolist())
            if sol.status == 1 and hit is not None:
                name, t, Y = hit
                events.append((t, name))
                if name == "touchdown":
                    touchdowns.append(t)
                    s = 1.0 if m.foot(Y)[2] >= 0.0 else -1.0
                    mode = SLIDE
                    if cyc["gait"] is None:
                        thd = 2 * PI * om * m.A * math.cos(2 * PI * om * (t - tk) + m.phi0)
                        cyc["gait"] = 1 if m.s1 * thd < 0 else 2
                elif name == "liftoff":
                    mode = FLIGHT
                elif name == "foot_stop":
                    _, _, _, _, lam, Gy = m.accel(t, Y, STICK, 0.0, tk, om)
                    if abs(lam) <= m.mu_stick * Gy:
                        mode = STICK
                        events[-1] = (t, "stick")
                    else:
                        s = -s
                        events[-1] = (t, "slide_reverse")
                elif name == "slip":
                    _, _, _, _, lam, Gy = m.accel(t, Y, STICK, 0.0, tk, om)
                    mode, s = SLIDE, (-1.0 if lam > 0 else 1.0)
                else:
                    outcome = name
            else:
                t, Y = tend, sol.y[:, -1].tolist()
        cyc["t_end"] = t
        if outcome != "completed":
            cyc["failure"] = outcome
            break
        cyc["completed"] = True
        events.append((t, "cycle_end"))
        tk = tend
    out = {"events": events, "apexes": apexes, "touchdowns": touchdowns, "cycles": cycles,
           "outcome": outcome, "distance": Y[0] - x_start, "nfev": nfev, "t_end": t, "state": Y,
           "segments": nseg}
    if error:
        out["error"] = error
    if record:
        out["trajectory"] = traj
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    om = float(argv[0]) if argv else 2.7
    n = int(argv[1]) if len(argv) > 1 else 20
    t0 = time.perf_counter()
    r = simulate([om] * n)
    wall = time.perf_counter() - t0
    done = sum(c["completed"] for c in r["cycles"])
    print("omega %.3g Hz x %d cycles: outcome %s, %d cycles completed, t_end %.6f s"
          % (om, n, r["outcome"], done, r["t_end"]))
    print("apex heights (m): " + ", ".join("%.6f@%.6f" % (h, t) for t, h in r["apexes"]))
    print("touchdown times (s): " + ", ".join("%.6f" % t for t in r["touchdowns"]))
    print("gaits: " + " ".join(str(c["gait"]) for c in r["cycles"]))
    print("distance %.6f m, speed %.4f m/s" % (r["distance"], r["distance"] / r["t_end"]))
    print("nfev %d (%.0f per simulated s), segments %d, wall %.3f s"
          % (r["nfev"], r["nfev"] / r["t_end"], r["segments"], wall))
    if "error" in r:
        print("error:", r["error"])


if __name__ == "__main__":
    main()
