//! The planar dynamics of eq. 1: `M(q) q̈ = V + E + G + T`, with the knee spring of eq. 2, the
//! ground of eq. 3–4 and the hip servo of eq. 5 (MODEL.md §1–3).
//!
//! State `y = [x, y, θ1, θ2, ẋ, ẏ, θ̇1, θ̇2]` (m, m, rad, rad, m/s, m/s, rad/s, rad/s). The body
//! translates only; `θ1` is the hip angle of the upper segment from straight down, `θ2` the
//! knee's interior angle. Absolute segment angles: `a1 = s1·θ1`, `a2 = a1 − s2·(π − θ2)`.
//!
//! Every switch in the force laws (a stop engaging, the tension spring going slack, the ground
//! damping factor reaching zero, the servo saturating) is held fixed by a [`Regime`] while the
//! integrator steps and changed only at located events, so no step straddles a kink.

use std::f64::consts::PI;

use crate::params::{KneeBend, RobotParams, SpringSide};

/// Number of state components.
pub const DIM: usize = 8;

/// The robot compiled to SI values, with the constants the force laws use precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Lower segment l0, m.
    pub l0: f64,
    /// Upper segment l3, m.
    pub l3: f64,
    /// Spring attachments l1, l2, m.
    pub l1: f64,
    /// See `l1`.
    pub l2: f64,
    /// Body bar ends relative to the hip, m.
    pub body_back: f64,
    /// See `body_back`.
    pub body_front: f64,
    /// Masses, kg.
    pub mb: f64,
    /// Upper segment mass, kg.
    pub m1: f64,
    /// Lower segment mass, kg.
    pub m2: f64,
    /// Centres of mass: c1 from the hip, c2 from the knee, m.
    pub c1: f64,
    /// See `c1`.
    pub c2: f64,
    /// Segment inertias about their centres of mass, kg·m².
    pub i1: f64,
    /// See `i1`.
    pub i2: f64,
    /// Hip sign s1 (+1: increasing θ1 swings the knee toward +x).
    pub s1: f64,
    /// Knee sign s2 (+1: the knee points toward +x).
    pub s2: f64,
    /// Knee rest angle θ2rest, rad.
    pub rest: f64,
    /// Spring constant, N/m, and damping, N·s/m.
    pub k: f64,
    /// See `k`.
    pub d: f64,
    /// Spring side σ: −1 outside, +1 inside.
    pub sigma: f64,
    /// Whether the spring goes slack below its rest length.
    pub tension_only: bool,
    /// Stop angles, rad.
    pub flex_stop: f64,
    /// See `flex_stop`.
    pub ext_stop: f64,
    /// Stop stiffness N·m/rad and damping N·m·s/rad.
    pub k_stop: f64,
    /// See `k_stop`.
    pub c_stop: f64,
    /// Failure thresholds, rad.
    pub fail_min: f64,
    /// See `fail_min`.
    pub fail_max: f64,
    /// Ground stiffness a, N/m³, and damping b, s/m.
    pub a: f64,
    /// See `a`.
    pub b: f64,
    /// Friction coefficients.
    pub mu_stick: f64,
    /// See `mu_stick`.
    pub mu_slide: f64,
    /// Gravity, m/s².
    pub g: f64,
    /// Servo gains Kp, N·m/rad, and Kd, N·m·s/rad.
    pub kp: f64,
    /// See `kp`.
    pub kd: f64,
    /// Servo amplitude A, offset B and cycle-start phase φ0, rad.
    pub amplitude: f64,
    /// See `amplitude`.
    pub offset: f64,
    /// See `amplitude`.
    pub phase: f64,
    /// Servo torque limit, N·m (∞ for none).
    pub torque_limit: f64,
    /// Servo delay, s: the servo tracks the target of `delay` s ago.
    pub delay: f64,
    /// Spring rest length d(θ2rest), m.
    pub d_rest: f64,
    /// Hip-to-foot drop at θ1 = B, θ2 = θ2rest, m (MODEL.md §5).
    pub l_nom: f64,
    // Mass-matrix constants: total mass, m1·c1 + m2·l3, m2·c2, and the constant inertia terms.
    mt: f64,
    p: f64,
    q: f64,
    m22c: f64,
    m2l3c2: f64,
    m33: f64,
}

impl Model {
    /// Compiles validated parameters (see [`RobotParams::resolved`]).
    pub fn new(p: &RobotParams) -> Self {
        let deg = PI / 180.0;
        let (g, m, k, h, gr) = (&p.geometry, &p.mass, &p.knee, &p.hip, &p.ground);
        let c1 = m.c1.unwrap_or(g.l3 / 2.0);
        let c2 = m.c2.unwrap_or(g.l0 / 2.0);
        let i1 = m.i1.unwrap_or(m.m1 * g.l3 * g.l3 / 12.0);
        let i2 = m.i2.unwrap_or(m.m2 * g.l0 * g.l0 / 12.0);
        let sigma = match k.spring_side {
            SpringSide::Outside => -1.0,
            SpringSide::Inside => 1.0,
        };
        let s2 = match k.bends {
            KneeBend::Forward => 1.0,
            KneeBend::Backward => -1.0,
        };
        let s1 = if h.forward_positive { 1.0 } else { -1.0 };
        let rest = k.rest_deg * deg;
        let spring_len = |th: f64| (g.l1 * g.l1 + g.l2 * g.l2 - 2.0 * sigma * g.l1 * g.l2 * th.cos()).sqrt();
        let a1 = s1 * h.offset_deg * deg;
        let a2 = a1 - s2 * (PI - rest);
        let l_nom = g.l3 * a1.cos() + g.l0 * a2.cos();
        Model {
            l0: g.l0,
            l3: g.l3,
            l1: g.l1,
            l2: g.l2,
            body_back: g.body_back,
            body_front: g.body_front,
            mb: m.mb,
            m1: m.m1,
            m2: m.m2,
            c1,
            c2,
            i1,
            i2,
            s1,
            s2,
            rest,
            k: k.k,
            d: k.d,
            sigma,
            tension_only: k.tension_only,
            flex_stop: k.flex_stop_deg * deg,
            ext_stop: k.ext_stop_deg * deg,
            k_stop: k.k_stop,
            c_stop: k.c_stop,
            fail_min: k.fail_min_deg * deg,
            fail_max: k.fail_max_deg * deg,
            a: gr.a,
            b: gr.b,
            mu_stick: gr.mu_stick,
            mu_slide: gr.mu_slide,
            g: gr.gravity,
            kp: h.kp,
            kd: h.kd,
            amplitude: h.amplitude_deg * deg,
            offset: h.offset_deg * deg,
            phase: h.phase_deg * deg,
            torque_limit: h.torque_limit.unwrap_or(f64::INFINITY),
            delay: h.delay_s,
            d_rest: spring_len(rest),
            l_nom,
            mt: m.mb + m.m1 + m.m2,
            p: m.m1 * c1 + m.m2 * g.l3,
            q: m.m2 * c2,
            m22c: m.m1 * c1 * c1 + i1 + m.m2 * (g.l3 * g.l3 + c2 * c2) + i2,
            m2l3c2: m.m2 * g.l3 * c2,
            m33: m.m2 * c2 * c2 + i2,
        }
    }

    /// Knee spring length d(θ2) of eq. 2, m.
    pub fn spring_length(&self, theta2: f64) -> f64 {
        (self.l1 * self.l1 + self.l2 * self.l2 - 2.0 * self.sigma * self.l1 * self.l2 * theta2.cos()).sqrt()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.mt
    }

    /// Knee and foot positions (x, y) of state `y`, m.
    pub fn knee_and_foot(&self, y: &[f64; DIM]) -> ([f64; 2], [f64; 2]) {
        let a1 = self.s1 * y[2];
        let a2 = a1 - self.s2 * (PI - y[3]);
        let knee = [y[0] + self.l3 * a1.sin(), y[1] - self.l3 * a1.cos()];
        (knee, [knee[0] + self.l0 * a2.sin(), knee[1] - self.l0 * a2.cos()])
    }
}

/// The hip servo's target for one motor cycle (eq. 5, MODEL.md §3), as the servo sees it: a
/// servo with a delay ([`Model::delay`]) follows cycle k from `t_start + delay` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Oscillation frequency ω of this cycle, Hz.
    pub omega_hz: f64,
    /// Start time t_k of this cycle, s.
    pub t_start: f64,
}

impl Drive {
    /// Target angle θd (rad) and rate θ̇d (rad/s) the servo tracks at time `t` (s): eq. 5 at
    /// `t − delay`.
    #[inline]
    pub fn target(&self, m: &Model, t: f64) -> (f64, f64) {
        // With no delay, t − 0 is t exactly: undelayed results keep every bit.
        crate::hip::target(m.offset, m.amplitude, m.phase, self.omega_hz, t - m.delay - self.t_start)
    }
}

/// Contact state of the foot (MODEL.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Contact {
    /// No ground contact.
    Flight,
    /// Sliding toward +x (`Forward`) or −x, kinetic friction opposing.
    Slide(SlideDir),
    /// Foot fixed horizontally by static friction.
    Stick,
}

/// Direction of a sliding foot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlideDir {
    /// Toward +x.
    Forward,
    /// Toward −x.
    Backward,
}

impl SlideDir {
    /// +1 or −1.
    pub fn sign(self) -> f64 {
        match self {
            SlideDir::Forward => 1.0,
            SlideDir::Backward => -1.0,
        }
    }

    /// The direction of a velocity (m/s); zero counts as forward.
    pub fn of(v: f64) -> Self {
        if v < 0.0 {
            SlideDir::Backward
        } else {
            SlideDir::Forward
        }
    }
}

/// Which branch of each switching force law is in force (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Regime {
    /// The flexion stop pushes.
    pub flex_stop: bool,
    /// The extension stop pushes.
    pub ext_stop: bool,
    /// The spring pulls (always true for a bilateral spring).
    pub taut: bool,
    /// The ground's damping factor `1 − b·ẏ_foot` is positive (else the normal force is 0).
    pub ground_damped: bool,
    /// The servo torque is saturated: −1 at −limit, +1 at +limit, 0 free.
    pub hip_saturated: i8,
}

/// Everything the dynamics computes at one state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Eval {
    /// Accelerations q̈ = [ẍ, ÿ, θ̈1, θ̈2].
    pub qdd: [f64; 4],
    /// Knee and foot positions (x, y), m.
    pub knee: [f64; 2],
    /// See `knee`.
    pub foot: [f64; 2],
    /// Foot velocity (ẋ, ẏ), m/s.
    pub foot_vel: [f64; 2],
    /// Ground reaction: horizontal Gx (friction; λ when sticking) and normal Gy, N.
    pub gx: f64,
    /// See `gx`.
    pub gy: f64,
    /// Switching functions of the regime: flexion stop `min(flex_stop − θ2, τ_flex)`,
    /// extension stop `min(θ2 − ext_stop, −τ_ext)`, spring tension before the slack clip (N),
    /// ground damping factor `1 − b·ẏ_foot`, servo torque before the clip (N·m; left at 0 by
    /// [`Model::eval_guards`] when there is no torque limit to watch).
    pub sw_flex: f64,
    /// See `sw_flex`.
    pub sw_ext: f64,
    /// See `sw_flex`.
    pub sw_spring: f64,
    /// See `sw_flex`.
    pub sw_ground: f64,
    /// See `sw_flex`.
    pub hip_torque_raw: f64,
}

/// The regime a state is in when nothing is held fixed: each flag from the strict inequality.
pub fn regime_of(e: &Eval, m: &Model) -> Regime {
    Regime {
        flex_stop: e.sw_flex > 0.0,
        ext_stop: e.sw_ext > 0.0,
        taut: !m.tension_only || e.sw_spring > 0.0,
        ground_damped: e.sw_ground > 0.0,
        hip_saturated: if e.hip_torque_raw > m.torque_limit {
            1
        } else if e.hip_torque_raw < -m.torque_limit {
            -1
        } else {
            0
        },
    }
}

/// Solves `M x = b` for the hopper's mass matrix in closed form. M has the block structure
/// `[[m_t·I, B], [Bᵀ, C]]` (the body only translates), so one 2×2 Schur complement
/// `S = C − BᵀB/m_t` replaces a general factorisation.
#[derive(Debug, Clone, Copy)]
pub struct MassSolver {
    mt: f64,
    b: [[f64; 2]; 2],
    s_inv: [[f64; 2]; 2],
}

impl MassSolver {
    /// Prepares the solve; `None` unless `m` is positive definite.
    pub fn new(m: &[[f64; 4]; 4]) -> Option<Self> {
        let mt = m[0][0];
        let b = [[m[0][2], m[0][3]], [m[1][2], m[1][3]]];
        let s00 = m[2][2] - (b[0][0] * b[0][0] + b[1][0] * b[1][0]) / mt;
        let s01 = m[2][3] - (b[0][0] * b[0][1] + b[1][0] * b[1][1]) / mt;
        let s11 = m[3][3] - (b[0][1] * b[0][1] + b[1][1] * b[1][1]) / mt;
        let det = s00 * s11 - s01 * s01;
        // A block matrix is positive definite iff m_t > 0 and its Schur complement is.
        if !(mt > 0.0 && s00 > 0.0 && det > 0.0) {
            return None;
        }
        let s_inv = [[s11 / det, -s01 / det], [-s01 / det, s00 / det]];
        Some(MassSolver { mt, b, s_inv })
    }

    /// Solves `M x = f`.
    #[inline]
    pub fn solve(&self, f: &[f64; 4]) -> [f64; 4] {
        let (b, si) = (&self.b, &self.s_inv);
        let r0 = f[2] - (b[0][0] * f[0] + b[1][0] * f[1]) / self.mt;
        let r1 = f[3] - (b[0][1] * f[0] + b[1][1] * f[1]) / self.mt;
        let w0 = si[0][0] * r0 + si[0][1] * r1;
        let w1 = si[1][0] * r0 + si[1][1] * r1;
        [(f[0] - b[0][0] * w0 - b[0][1] * w1) / self.mt, (f[1] - b[1][0] * w0 - b[1][1] * w1) / self.mt, w0, w1]
    }
}

impl Model {
    /// Mass matrix M(q) of eq. 1 from the three bodies' kinetic energy.
    pub fn mass_matrix(&self, theta1: f64, theta2: f64) -> [[f64; 4]; 4] {
        let a1 = self.s1 * theta1;
        let a2 = a1 - self.s2 * (PI - theta2);
        let (sa1, ca1) = a1.sin_cos();
        let (sa2, ca2) = a2.sin_cos();
        self.mass_matrix_trig(sa1, ca1, sa2, ca2)
    }

    #[inline]
    fn mass_matrix_trig(&self, sa1: f64, ca1: f64, sa2: f64, ca2: f64) -> [[f64; 4]; 4] {
        let c12 = ca1 * ca2 + sa1 * sa2; // cos(a1 − a2)
        let m02 = self.s1 * (self.p * ca1 + self.q * ca2);
        let m03 = self.s2 * self.q * ca2;
        let m12 = self.s1 * (self.p * sa1 + self.q * sa2);
        let m13 = self.s2 * self.q * sa2;
        let m22 = self.m22c + 2.0 * self.m2l3c2 * c12;
        let m23 = self.s1 * self.s2 * (self.m33 + self.m2l3c2 * c12);
        [[self.mt, 0.0, m02, m03], [0.0, self.mt, m12, m13], [m02, m12, m22, m23], [m03, m13, m23, self.m33]]
    }

    /// Total mechanical energy: kinetic plus gravitational plus the knee spring's and stops'
    /// elastic energy (as if every stop and the spring were engaged where they would push), J.
    pub fn energy(&self, y: &[f64; DIM]) -> f64 {
        let mm = self.mass_matrix(y[2], y[3]);
        let v = [y[4], y[5], y[6], y[7]];
        let mut ke = 0.0;
        for i in 0..4 {
            for j in 0..4 {
                ke += 0.5 * v[i] * mm[i][j] * v[j];
            }
        }
        let a1 = self.s1 * y[2];
        let a2 = a1 - self.s2 * (PI - y[3]);
        let h1 = y[1] - self.c1 * a1.cos();
        let h2 = y[1] - self.l3 * a1.cos() - self.c2 * a2.cos();
        let pe = self.g * (self.mb * y[1] + self.m1 * h1 + self.m2 * h2);
        let stretch = self.spring_length(y[3]) - self.d_rest;
        let spring = if self.tension_only && stretch < 0.0 { 0.0 } else { 0.5 * self.k * stretch * stretch };
        pe + ke + spring
    }

    /// Evaluates the dynamics at time `t` (s) and state `y` in contact state `contact` with the
    /// force-law branches of `regime`; `ground` is the height of the ground under the foot, m.
    #[inline]
    pub fn eval(&self, t: f64, y: &[f64; DIM], contact: Contact, regime: &Regime, drive: &Drive, ground: f64) -> Eval {
        self.eval_impl::<true>(t, y, contact, regime, drive, ground)
    }

    /// Like [`Model::eval`] but without the accelerations (`qdd` is left at zero) unless the
    /// foot sticks, where the friction force needs them: what the event guards read.
    #[inline]
    pub fn eval_guards(
        &self,
        t: f64,
        y: &[f64; DIM],
        contact: Contact,
        regime: &Regime,
        drive: &Drive,
        ground: f64,
    ) -> Eval {
        if contact == Contact::Stick {
            self.eval_impl::<true>(t, y, contact, regime, drive, ground)
        } else {
            self.eval_impl::<false>(t, y, contact, regime, drive, ground)
        }
    }

    /// The right-hand side of eq. 1–5 in one body, over 100 lines on purpose: it is the hot path,
    /// and the trigonometry computed once at the top is read by every force below.
    #[inline(always)]
    fn eval_impl<const SOLVE: bool>(
        &self,
        t: f64,
        y: &[f64; DIM],
        contact: Contact,
        regime: &Regime,
        drive: &Drive,
        ground: f64,
    ) -> Eval {
        let (th1, th2) = (y[2], y[3]);
        let (xd, yd, th1d, th2d) = (y[4], y[5], y[6], y[7]);
        let a1 = self.s1 * th1;
        let a2 = a1 - self.s2 * (PI - th2);
        let a1d = self.s1 * th1d;
        let a2d = a1d + self.s2 * th2d;
        let (sa1, ca1) = a1.sin_cos();
        let (sa2, ca2) = a2.sin_cos();
        let s12 = sa1 * ca2 - ca1 * sa2; // sin(a1 − a2)
        let c12 = ca1 * ca2 + sa1 * sa2;
        let mm = self.mass_matrix_trig(sa1, ca1, sa2, ca2);

        // Generalised forces f = V + E + G + T, less the velocity-product terms of M q̈.
        let (a1d2, a2d2) = (a1d * a1d, a2d * a2d);
        let mut f = [
            self.p * a1d2 * sa1 + self.q * a2d2 * sa2,
            -self.p * a1d2 * ca1 - self.q * a2d2 * ca2 - self.mt * self.g,
            -self.s1 * self.m2l3c2 * s12 * (a2d2 - a1d2) - self.g * self.s1 * (self.p * sa1 + self.q * sa2),
            self.s2 * self.m2l3c2 * s12 * a1d2 - self.g * self.s2 * self.q * sa2,
        ];

        // Hip servo, eq. 5: PD on the sinusoid, clipped at the torque limit.
        // The guards read the servo torque only to watch a torque limit: skip its trig otherwise.
        let tau_raw = if SOLVE || self.torque_limit.is_finite() {
            let (thd, thd_dot) = drive.target(self, t);
            self.kp * (thd - th1) + self.kd * (thd_dot - th1d)
        } else {
            0.0
        };
        f[2] += match regime.hip_saturated {
            0 => tau_raw,
            s => f64::from(s) * self.torque_limit,
        };

        // Knee spring, eq. 2: cos θ2 = −cos(a1 − a2)·…, derived from the segment angles.
        let (s_th2, c_th2) = (self.s2 * s12, -c12);
        let dlen = (self.l1 * self.l1 + self.l2 * self.l2 - 2.0 * self.sigma * self.l1 * self.l2 * c_th2).sqrt();
        let ddlen = self.sigma * self.l1 * self.l2 * s_th2 / dlen; // ∂d/∂θ2
        let tension = self.k * (dlen - self.d_rest) + self.d * ddlen * th2d;
        if regime.taut {
            f[3] -= tension * ddlen;
        }

        // Knee stops: one-sided spring-dampers.
        let tau_flex = -self.k_stop * (th2 - self.flex_stop) - self.c_stop * th2d;
        let tau_ext = -self.k_stop * (th2 - self.ext_stop) - self.c_stop * th2d;
        if regime.flex_stop {
            f[3] += tau_flex;
        }
        if regime.ext_stop {
            f[3] += tau_ext;
        }

        // Foot kinematics and Jacobian rows (columns θ1, θ2; x and y columns are 1 and 0).
        let knee = [y[0] + self.l3 * sa1, y[1] - self.l3 * ca1];
        let foot = [knee[0] + self.l0 * sa2, knee[1] - self.l0 * ca2];
        let jx = [self.s1 * (self.l3 * ca1 + self.l0 * ca2), self.s2 * self.l0 * ca2];
        let jy = [self.s1 * (self.l3 * sa1 + self.l0 * sa2), self.s2 * self.l0 * sa2];
        let foot_vel = [xd + jx[0] * th1d + jx[1] * th2d, yd + jy[0] * th1d + jy[1] * th2d];

        // Ground normal force, eq. 3 (never adhesive).
        let sw_ground = 1.0 - self.b * foot_vel[1];
        let mut gy = 0.0;
        if contact != Contact::Flight && regime.ground_damped {
            let pen = (ground - foot[1]).max(0.0);
            gy = self.a * pen * pen * pen * sw_ground;
        }
        let mut gx = 0.0;
        if let Contact::Slide(dir) = contact {
            gx = -dir.sign() * self.mu_slide * gy;
        }
        let add_force = |f: &mut [f64; 4], fx: f64, fy: f64| {
            f[0] += fx;
            f[1] += fy;
            f[2] += jx[0] * fx + jy[0] * fy;
            f[3] += jx[1] * fx + jy[1] * fy;
        };
        add_force(&mut f, gx, gy);

        let mut out = Eval {
            qdd: [0.0; 4],
            knee,
            foot,
            foot_vel,
            gx,
            gy,
            sw_flex: (self.flex_stop - th2).min(tau_flex),
            sw_ext: (th2 - self.ext_stop).min(-tau_ext),
            sw_spring: tension,
            sw_ground,
            hip_torque_raw: tau_raw,
        };
        if !SOLVE {
            return out;
        }
        // Positive masses and centres of mass make M positive definite; only a non-finite state
        // breaks that, and NaN accelerations then tell the integrator to reject the step.
        let Some(solver) = MassSolver::new(&mm) else {
            out.qdd = [f64::NAN; 4];
            return out;
        };
        let mut qdd = solver.solve(&f);
        if contact == Contact::Stick {
            // λ keeps the foot's horizontal acceleration at zero: Jx q̈ + J̇x q̇ = 0 (eq. 4, F_xc).
            let jdx = -self.l3 * a1d2 * sa1 - self.l0 * a2d2 * sa2;
            let minv_j = solver.solve(&[1.0, 0.0, jx[0], jx[1]]);
            let acc_free = qdd[0] + jx[0] * qdd[2] + jx[1] * qdd[3] + jdx;
            let gain = minv_j[0] + jx[0] * minv_j[2] + jx[1] * minv_j[3];
            out.gx = -acc_free / gain;
            for i in 0..4 {
                qdd[i] += minv_j[i] * out.gx;
            }
        }
        out.qdd = qdd;
        out
    }
}

#[cfg(test)]
mod tests;
