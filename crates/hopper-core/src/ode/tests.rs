//! Tests against analytic solutions and published test problems.

use super::*;

struct Decay;
impl OdeSystem<1> for Decay {
    fn rhs(&self, _t: f64, y: &[f64; 1], d: &mut [f64; 1]) {
        d[0] = -y[0];
    }
}

struct Oscillator;
impl OdeSystem<2> for Oscillator {
    fn rhs(&self, _t: f64, y: &[f64; 2], d: &mut [f64; 2]) {
        d[0] = y[1];
        d[1] = -y[0];
    }
}

/// Most steps one test integration may take: these problems need at most a few thousand, so
/// a broken error estimate fails at once instead of crawling through 10⁷ tiny steps.
const STEP_BUDGET: u64 = 100_000;

fn run<const N: usize, S: OdeSystem<N>>(sys: &S, mut opts: Options<N>, y0: [f64; N], t_end: f64) -> ([f64; N], Stats) {
    opts.max_steps = STEP_BUDGET;
    let mut s = Dopri5::new(opts).unwrap();
    s.start(sys, 0.0, y0).unwrap();
    assert_eq!(s.solve(sys, &NoEvents, t_end, &mut ()).unwrap(), Stop::Reached);
    assert_eq!(s.t(), t_end);
    (*s.y(), s.stats())
}

/// Least-squares slope of log(e) against log(x).
fn slope(x: &[f64], e: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let le: Vec<f64> = e.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, me) = (lx.iter().sum::<f64>() / n, le.iter().sum::<f64>() / n);
    let cov: f64 = lx.iter().zip(&le).map(|(a, b)| (a - mx) * (b - me)).sum();
    let var: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    cov / var
}

#[test]
fn fixed_steps_converge_at_fifth_order() {
    // Huge tolerances accept every step, so h = h_max throughout and the global error of a
    // fifth-order method falls as h^5.
    let hs = [0.4, 0.2, 0.1, 0.05];
    let mut errs_decay = vec![];
    let mut errs_osc = vec![];
    for &h in &hs {
        let mut o = Options::uniform(1e6, 1e6, h);
        o.h_init = Some(h);
        let (y, _) = run(&Decay, o.clone(), [1.0], 4.0);
        errs_decay.push((y[0] - (-4.0f64).exp()).abs());
        let mut o2 = Options::uniform(1e6, 1e6, h);
        o2.h_init = Some(h);
        let (y, _) = run(&Oscillator, o2, [1.0, 0.0], 4.0);
        errs_osc.push(((y[0] - 4.0f64.cos()).powi(2) + (y[1] + 4.0f64.sin()).powi(2)).sqrt());
    }
    let (p1, p2) = (slope(&hs, &errs_decay), slope(&hs, &errs_osc));
    assert!((4.7..5.5).contains(&p1), "decay order {p1}, errors {errs_decay:?}");
    assert!((4.7..5.5).contains(&p2), "oscillator order {p2}, errors {errs_osc:?}");
}

#[test]
fn adaptive_error_follows_tolerance() {
    // With local extrapolation the global error is proportional to the tolerance and the
    // number of steps grows as tol^(-1/5): error against steps has slope -5.
    let tols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let (mut errs, mut steps) = (vec![], vec![]);
    for &tol in &tols {
        let (y, st) = run(&Oscillator, Options::uniform(tol, tol, 10.0), [1.0, 0.0], 20.0);
        errs.push(((y[0] - 20.0f64.cos()).powi(2) + (y[1] + 20.0f64.sin()).powi(2)).sqrt());
        steps.push(st.accepted as f64);
    }
    let p_tol = slope(&tols, &errs);
    let p_steps = slope(&steps, &errs);
    assert!((0.75..1.25).contains(&p_tol), "error ∝ tol^{p_tol}: {errs:?}");
    assert!((-6.0..-4.2).contains(&p_steps), "error ∝ steps^{p_steps}: {errs:?} {steps:?}");
    assert!(errs.iter().all(|&e| e < 1e3 * 1e-5));
}

struct Arenstorf;
impl OdeSystem<4> for Arenstorf {
    fn rhs(&self, _t: f64, y: &[f64; 4], d: &mut [f64; 4]) {
        const MU: f64 = 0.012277471;
        const MUP: f64 = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1].powi(2)).powf(1.5);
        let d2 = ((y[0] - MUP).powi(2) + y[1].powi(2)).powf(1.5);
        d[0] = y[2];
        d[1] = y[3];
        d[2] = y[0] + 2.0 * y[3] - MUP * (y[0] + MU) / d1 - MU * (y[0] - MUP) / d2;
        d[3] = y[1] - 2.0 * y[2] - MUP * y[1] / d1 - MU * y[1] / d2;
    }
}

#[test]
fn arenstorf_orbit_closes_after_one_period() {
    // Hairer, Nørsett & Wanner, Solving ODEs I, §II.0, eq. (0.1): the restricted three-body
    // orbit with period T below returns to its start.
    // T = 17.0652165601579625588917206249 and ẏ2(0) = −2.00158510637908252240537862224,
    // rounded to f64.
    const T: f64 = 17.065_216_560_157_96;
    let y0 = [0.994, 0.0, 0.0, -2.001_585_106_379_082_5];
    let (y, st) = run(&Arenstorf, Options::uniform(1e-10, 1e-12, 1.0), y0, T);
    let err = y.iter().zip(&y0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(err < 1e-6, "orbit misses its start by {err} after {} steps", st.accepted);
    // A loose tolerance must not pass the same check: the test can tell the difference.
    let (y, _) = run(&Arenstorf, Options::uniform(1e-4, 1e-4, 1.0), y0, T);
    let err_loose = y.iter().zip(&y0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(err_loose > 1e-6);
}

#[test]
fn dense_output_is_fourth_order_accurate_inside_steps() {
    struct Sampler {
        worst: f64,
    }
    impl Observer<2> for Sampler {
        fn step(&mut self, dense: &DenseStep<2>, a: f64, b: f64) {
            for k in 1..10 {
                let t = a + (b - a) * k as f64 / 10.0;
                let y = dense.eval(t);
                self.worst = self.worst.max((y[0] - t.cos()).abs()).max((y[1] + t.sin()).abs());
            }
        }
    }
    let mut s = Dopri5::new(Options::uniform(1e-9, 1e-9, 10.0)).unwrap();
    s.start(&Oscillator, 0.0, [1.0, 0.0]).unwrap();
    let mut obs = Sampler { worst: 0.0 };
    s.solve(&Oscillator, &NoEvents, 10.0, &mut obs).unwrap();
    assert!(obs.worst < 1e-7, "dense output error {}", obs.worst);
    // Linear interpolation between the same step ends would be far worse.
    assert!(s.stats().accepted < 200);
}

/// A ball falling under gravity: y = [height, velocity].
struct Ball;
const G: f64 = 9.81;
impl OdeSystem<2> for Ball {
    fn rhs(&self, _t: f64, y: &[f64; 2], d: &mut [f64; 2]) {
        d[0] = y[1];
        d[1] = -G;
    }
}
/// Event 0: the ball reaches the floor (terminal); event 1: the apex (non-terminal).
impl EventSet<2> for Ball {
    fn len(&self) -> usize {
        2
    }
    fn spec(&self, i: usize) -> EventSpec {
        match i {
            0 => EventSpec { direction: Direction::Falling, terminal: true },
            _ => EventSpec { direction: Direction::Falling, terminal: false },
        }
    }
    fn eval(&self, _t: f64, y: &[f64; 2], out: &mut [f64]) {
        out[0] = y[0];
        out[1] = y[1];
    }
}

/// The ball as its own event set, evaluated at a step's end in one call.
impl HybridSystem<2> for Ball {
    fn rhs_and_events(&self, t: f64, y: &[f64; 2], dydt: &mut [f64; 2], events: &mut [f64]) {
        self.rhs(t, y, dydt);
        EventSet::eval(self, t, y, events);
    }
}

/// Five bounces with restitution 0.8 from 1 m, through [`Dopri5::solve`] or
/// [`Dopri5::solve_hybrid`]: the impact times, the apex times and the work done.
fn bounce(hybrid: bool) -> (Vec<f64>, Vec<f64>, Stats) {
    struct Apexes(Vec<f64>);
    impl Observer<2> for Apexes {
        fn event(&mut self, _i: usize, t: f64, _y: &[f64; 2]) {
            self.0.push(t);
        }
    }
    let mut s = Dopri5::new(Options::uniform(1e-8, 1e-10, 0.05)).unwrap();
    let (mut t, mut y) = (0.0, [1.0, 0.0]);
    let (mut impacts, mut apexes) = (vec![], Apexes(vec![]));
    for _ in 0..5 {
        s.start(&Ball, t, y).unwrap();
        let stop =
            if hybrid { s.solve_hybrid(&Ball, 10.0, &mut apexes) } else { s.solve(&Ball, &Ball, 10.0, &mut apexes) };
        match stop.unwrap() {
            Stop::Event { index: 0, t: te, y: ye } => {
                impacts.push(te);
                t = te;
                y = [0.0, -0.8 * ye[1]];
            }
            other => panic!("expected an impact, got {other:?}"),
        }
    }
    (impacts, apexes.0, s.stats())
}

#[test]
fn bouncing_ball_events_match_analytic_times() {
    let (h0, e) = (1.0, 0.8);
    let (impacts, apexes, _) = bounce(false);
    // Analytic: first impact at sqrt(2 h0 / g), then flights of 2 e^k v1 / g.
    let v1 = (2.0 * G * h0).sqrt();
    let mut t_impact = v1 / G;
    let mut v = v1;
    for (bounce, &te) in impacts.iter().enumerate() {
        assert!((te - t_impact).abs() < 1e-9, "bounce {bounce}: {te} vs {t_impact}");
        v *= e;
        t_impact += 2.0 * v / G;
    }
    // Apexes lie halfway between impacts.
    assert_eq!(apexes.len(), 4);
    let mut ti = v1 / G;
    let mut v = v1 * e;
    for &ta in &apexes {
        assert!((ta - (ti + v / G)).abs() < 1e-9, "apex {ta} vs {}", ti + v / G);
        ti += 2.0 * v / G;
        v *= e;
    }
}

#[test]
fn a_hybrid_system_reading_its_events_from_the_last_stage_takes_the_same_steps() {
    let (impacts, apexes, stats) = bounce(false);
    let (impacts_h, apexes_h, stats_h) = bounce(true);
    // The same bits, not just close: the events at a step's end come from the same values.
    assert_eq!(
        impacts.iter().map(|t| t.to_bits()).collect::<Vec<_>>(),
        impacts_h.iter().map(|t| t.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(
        apexes.iter().map(|t| t.to_bits()).collect::<Vec<_>>(),
        apexes_h.iter().map(|t| t.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(stats, stats_h);
    assert_eq!((impacts.len(), apexes.len()), (5, 4));
}

struct BlowUp;
impl OdeSystem<1> for BlowUp {
    fn rhs(&self, _t: f64, y: &[f64; 1], d: &mut [f64; 1]) {
        d[0] = y[0] * y[0];
    }
}

#[test]
fn guards_return_errors_instead_of_looping() {
    // y' = y², y(0) = 1 blows up at t = 1.
    let mut s = Dopri5::new(Options::uniform(1e-8, 1e-8, 0.1)).unwrap();
    s.start(&BlowUp, 0.0, [1.0]).unwrap();
    let err = s.solve(&BlowUp, &NoEvents, 2.0, &mut ()).unwrap_err();
    assert!(
        matches!(err, OdeError::StepSizeUnderflow { t, .. } | OdeError::NonFinite { t } | OdeError::TooManySteps { t, .. } if t > 0.99 && t <= 1.0 + 1e-6),
        "{err:?}"
    );
    let mut o = Options::uniform(1e-12, 1e-12, 1.0);
    o.max_steps = 10;
    let mut s = Dopri5::new(o).unwrap();
    s.start(&Oscillator, 0.0, [1.0, 0.0]).unwrap();
    assert!(matches!(s.solve(&Oscillator, &NoEvents, 100.0, &mut ()), Err(OdeError::TooManySteps { max: 10, .. })));
    assert!(
        matches!(Dopri5::<1>::new(Options::uniform(-1.0, 1e-9, 1.0)), Err(OdeError::InvalidOption(m)) if m.contains("rtol"))
    );
    let mut s = Dopri5::new(Options::uniform(1e-6, 1e-9, 1.0)).unwrap();
    assert!(s.start(&Decay, 0.0, [f64::NAN]).is_err());
}

/// y' = y·cos t, whose solution y = exp(sin t) depends on t explicitly: the stage times c_i
/// matter, which no autonomous problem can show.
struct ExpSin;
impl OdeSystem<1> for ExpSin {
    fn rhs(&self, t: f64, y: &[f64; 1], d: &mut [f64; 1]) {
        d[0] = y[0] * t.cos();
    }
}

/// y' = 5t⁴: y(t) = t⁵, the highest power a fifth-order quadrature integrates exactly.
struct Quartic;
impl OdeSystem<1> for Quartic {
    fn rhs(&self, t: f64, _y: &[f64; 1], d: &mut [f64; 1]) {
        d[0] = 5.0 * t.powi(4);
    }
}

/// Options that accept every step, so the step is `h` throughout.
fn fixed(h: f64) -> Options<1> {
    let mut o = Options::uniform(1e6, 1e6, h);
    o.h_init = Some(h);
    o
}

#[test]
fn one_step_integrates_a_quartic_in_t_exactly() {
    // The fifth-order weights satisfy Σ bᵢ cᵢ^(k−1) = 1/k for k ≤ 5, so one step of any length
    // reproduces t⁵ to rounding. A stage time off by 1e-3 misses by ~1e-3 of the step's gain.
    for (t0, h) in [(0.0, 1.0), (0.5, 0.75), (-1.0, 2.0)] {
        let mut s = Dopri5::new(fixed(h)).unwrap();
        s.start(&Quartic, t0, [t0.powi(5)]).unwrap();
        assert_eq!(s.solve(&Quartic, &NoEvents, t0 + h, &mut ()).unwrap(), Stop::Reached);
        assert_eq!(s.stats().accepted, 1);
        assert_eq!((s.dense().t0(), s.dense().t1()), (t0, t0 + h));
        let exact = (t0 + h).powi(5);
        assert!((s.y()[0] - exact).abs() < 1e-14 * (1.0 + exact.abs()), "from {t0}: {} vs {exact}", s.y()[0]);
    }
}

#[test]
fn a_non_autonomous_problem_converges_at_fifth_order() {
    let hs = [0.4, 0.2, 0.1, 0.05];
    let errs: Vec<f64> = hs
        .iter()
        .map(|&h| {
            let (y, _) = run(&ExpSin, fixed(h), [1.0], 8.0);
            (y[0] - 8.0f64.sin().exp()).abs()
        })
        .collect();
    let p = slope(&hs, &errs);
    assert!((4.7..5.5).contains(&p), "order {p}, errors {errs:?}");
    // And adaptively, to a tight tolerance.
    let (y, _) = run(&ExpSin, Options::uniform(1e-10, 1e-12, 1.0), [1.0], 20.0);
    assert!((y[0] - 20.0f64.sin().exp()).abs() < 1e-8, "{} vs {}", y[0], 20.0f64.sin().exp());
}

#[test]
fn the_controller_proposes_hairers_next_step() {
    // One accepted step of y' = 5t⁴ from 0 to h: the fifth-order solution is exact, so the
    // error estimate is the embedded fourth-order solution's quadrature error,
    // h·Σ (bᵢ − b̂ᵢ)·5(cᵢh)⁴, from Dormand & Prince's published weights (not the code's
    // difference constants). With rtol negligible, err = |e|/atol.
    let c: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
    let b5 = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
    let b4 = [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];
    let h: f64 = 0.5;
    let e: f64 = (0..7).map(|i| h * (b5[i] - b4[i]) * 5.0 * (c[i] * h).powi(4)).sum();
    for target_err in [1e-3, 0.05, 0.6] {
        let atol = e.abs() / target_err;
        let mut o = Options::uniform(1e-300, atol, 100.0);
        o.h_init = Some(h);
        let mut s = Dopri5::new(o).unwrap();
        s.start(&Quartic, 0.0, [0.0]).unwrap();
        s.solve(&Quartic, &NoEvents, h, &mut ()).unwrap();
        assert_eq!((s.stats().accepted, s.stats().rejected), (1, 0));
        // DOPRI5's PI controller (Hairer, Solving ODEs II, §IV.2, and the DOPRI5 code):
        // fac = err^(1/5 − 0.75β) / err_old^β / safety, clamped to [1/10, 5]; the previous error
        // starts at 1e-4, β = 0.04, safety 0.9. A step that lands on t_end never shrinks h.
        let fac = (target_err.powf(0.2 - 0.75 * 0.04) / 1e-4f64.powf(0.04) / 0.9).clamp(0.1, 5.0);
        let expected = (h / fac).max(h);
        let got = s.step_size();
        assert!((got - expected).abs() < 1e-9 * expected, "err {target_err}: next step {got}, by hand {expected}");
    }
}

/// y' = 1 from t = 0, so y = t, with event functions of known sign changes.
struct Clock;
impl OdeSystem<1> for Clock {
    fn rhs(&self, _t: f64, _y: &[f64; 1], d: &mut [f64; 1]) {
        d[0] = 1.0;
    }
}

/// Each event function crosses zero at known times, rising or falling; each is watched in one
/// direction and is terminal or not.
/// An event function of y.
type Guard = fn(f64) -> f64;

struct Crossings(Vec<(Direction, bool, Guard)>);
impl EventSet<1> for Crossings {
    fn len(&self) -> usize {
        self.0.len()
    }
    fn spec(&self, i: usize) -> EventSpec {
        EventSpec { direction: self.0[i].0, terminal: self.0[i].1 }
    }
    fn eval(&self, _t: f64, y: &[f64; 1], out: &mut [f64]) {
        for (o, (_, _, g)) in out.iter_mut().zip(&self.0) {
            *o = g(y[0]);
        }
    }
}

#[derive(Default)]
struct Seen(Vec<(usize, f64)>);
impl Observer<1> for Seen {
    fn event(&mut self, i: usize, t: f64, _y: &[f64; 1]) {
        self.0.push((i, t));
    }
}

#[test]
fn each_direction_sees_only_its_own_crossings() {
    use Direction::*;
    let set = Crossings(vec![
        (Rising, false, |y| y - 1.0),                // rises at 1
        (Rising, false, |y| 1.5 - y),                // falls at 1.5: not seen
        (Falling, false, |y| 2.0 - y),               // falls at 2
        (Falling, false, |y| y - 2.5),               // rises at 2.5: not seen
        (Either, false, |y| (y - 0.5) * (3.0 - y)),  // rises at 0.5, falls at 3
        (Either, false, |y| (y - 3.25) * (y - 3.5)), // falls at 3.25, rises at 3.5
    ]);
    assert!(!set.is_empty() && EventSet::<1>::is_empty(&NoEvents));
    let mut s = Dopri5::new(Options::uniform(1e-9, 1e-9, 0.3)).unwrap();
    s.start(&Clock, 0.0, [0.0]).unwrap();
    let mut seen = Seen::default();
    assert_eq!(s.solve(&Clock, &set, 4.0, &mut seen).unwrap(), Stop::Reached);
    let expected = [(4, 0.5), (0, 1.0), (2, 2.0), (4, 3.0), (5, 3.25), (5, 3.5)];
    assert_eq!(seen.0.len(), expected.len(), "{:?}", seen.0);
    for (&(i, t), &(ie, te)) in seen.0.iter().zip(&expected) {
        assert!(i == ie && (t - te).abs() < 1e-9, "saw {:?}, expected {expected:?}", seen.0);
    }
    // Terminal events stop at their first crossing in their own direction only.
    let cases: [(Direction, Guard, f64); 4] = [
        (Rising, |y| (1.0 - y) * (2.0 - y), 2.0),  // falls at 1, rises at 2
        (Falling, |y| (1.0 - y) * (y - 2.0), 2.0), // rises at 1, falls at 2
        (Either, |y| (1.0 - y) * (2.0 - y), 1.0),
        (Rising, |y| y - 1.5, 1.5),
    ];
    for (dir, g, t_stop) in cases {
        let set = Crossings(vec![(dir, true, g)]);
        let mut s = Dopri5::new(Options::uniform(1e-9, 1e-9, 0.3)).unwrap();
        s.start(&Clock, 0.0, [0.0]).unwrap();
        match s.solve(&Clock, &set, 4.0, &mut ()).unwrap() {
            Stop::Event { index: 0, t, .. } => {
                assert!((t - t_stop).abs() < 1e-9, "{dir:?}: stopped at {t}, not {t_stop}")
            }
            other => panic!("{dir:?}: {other:?}"),
        }
    }
}

/// y = [u, v] with u' = cos t, v' = u: non-autonomous, two components of different sizes.
struct Drift;
impl OdeSystem<2> for Drift {
    fn rhs(&self, t: f64, y: &[f64; 2], d: &mut [f64; 2]) {
        d[0] = t.cos();
        d[1] = y[0];
    }
}

#[test]
fn the_first_step_follows_hairers_starting_heuristic() {
    // Hairer, Nørsett & Wanner, Solving ODEs I, §II.4: with sc = atol + rtol·|y0| and RMS norms,
    // d0 = ‖y0‖, d1 = ‖f0‖, h0 = 0.01·d0/d1 (1e-6 if either is below 1e-5), one Euler step to
    // f1 = f(t0 + h0, y0 + h0·f0), d2 = ‖f1 − f0‖/h0, h1 = (0.01/max(d1, d2))^(1/5) and
    // h = min(100·h0, h1, h_max). Worked through by hand for three problems:
    let first_step = |s: &mut Dopri5<1>, sys: &dyn OdeSystem<1>, y0: f64| {
        struct By<'a>(&'a dyn OdeSystem<1>);
        impl OdeSystem<1> for By<'_> {
            fn rhs(&self, t: f64, y: &[f64; 1], d: &mut [f64; 1]) {
                self.0.rhs(t, y, d)
            }
        }
        s.start(&By(sys), 0.0, [y0]).unwrap();
        s.step_size()
    };
    // y' = −y, y0 = 1, tolerances 1e-6: sc = 2e-6, d0 = d1 = 5e5, h0 = 0.01, f1 = −0.99,
    // d2 = 5e5, h1 = (2e-8)^(1/5).
    let mut s = Dopri5::new(Options::uniform(1e-6, 1e-6, 10.0)).unwrap();
    let h = first_step(&mut s, &Decay, 1.0);
    assert!((h - 2e-8f64.powf(0.2)).abs() < 1e-12, "{h}");
    // y' = 1, y0 = 0: d0 = 0, so h0 = 1e-6; d1 = 1e6, d2 = 0, h1 = (1e-8)^(1/5) ≈ 0.025, and
    // 100·h0 = 1e-4 is the smaller.
    let mut s = Dopri5::new(Options::uniform(1e-6, 1e-6, 10.0)).unwrap();
    let h = first_step(&mut s, &Clock, 0.0);
    assert!((h - 1e-4).abs() < 1e-16, "{h}");
    // y' = exp(1000·t), y0 = 1: sc = 2e-6, d0 = d1 = 5e5, h0 = 0.01, and the Euler probe at
    // t0 + h0 sees f1 = e^10, so d2 = (e^10 − 1)/(sc·h0) sets h1.
    struct Surge;
    impl OdeSystem<1> for Surge {
        fn rhs(&self, t: f64, _y: &[f64; 1], d: &mut [f64; 1]) {
            d[0] = (1000.0 * t).exp();
        }
    }
    let mut s = Dopri5::new(Options::uniform(1e-6, 1e-6, 10.0)).unwrap();
    let h = first_step(&mut s, &Surge, 1.0);
    let d2 = (10f64.exp() - 1.0) / 2e-6 / 0.01;
    assert!((h - (0.01 / d2).powf(0.2)).abs() < 1e-12, "{h}");
    // y' = exp(10⁶·t): the probe overflows (d2 = ∞, h1 = 0); a zero step is no answer, the
    // fallback 1e-6 s is.
    struct Blast;
    impl OdeSystem<1> for Blast {
        fn rhs(&self, t: f64, _y: &[f64; 1], d: &mut [f64; 1]) {
            d[0] = (1e6 * t).exp();
        }
    }
    let mut s = Dopri5::new(Options::uniform(1e-6, 1e-6, 10.0)).unwrap();
    assert_eq!(first_step(&mut s, &Blast, 1.0), 1e-6);
    // Two components, starting at t0 = 1 where the right-hand side depends on t.
    let (rtol, atol) = (1e-3, 1e-6);
    let (t0, y0) = (1.0f64, [2.0, 0.5]);
    let sc = [atol + rtol * 2.0, atol + rtol * 0.5];
    let rms = |a: f64, b: f64| ((a * a + b * b) / 2.0).sqrt();
    let f0 = [t0.cos(), 2.0];
    let (d0, d1) = (rms(2.0 / sc[0], 0.5 / sc[1]), rms(f0[0] / sc[0], f0[1] / sc[1]));
    let h0 = 0.01 * d0 / d1;
    let f1 = [(t0 + h0).cos(), 2.0 + h0 * f0[0]];
    let d2 = rms((f1[0] - f0[0]) / sc[0], (f1[1] - f0[1]) / sc[1]) / h0;
    let expected = (100.0 * h0).min((0.01 / d1.max(d2)).powf(0.2));
    let mut s = Dopri5::new(Options::uniform(rtol, atol, 10.0)).unwrap();
    s.start(&Drift, t0, y0).unwrap();
    assert!((s.step_size() - expected).abs() < 1e-12 * expected, "{} vs {expected}", s.step_size());
    // h_max caps it.
    let mut s = Dopri5::new(Options::uniform(rtol, atol, 1e-3)).unwrap();
    s.start(&Drift, t0, y0).unwrap();
    assert_eq!(s.step_size(), 1e-3);
}

#[test]
fn options_out_of_range_are_refused_by_name() {
    let refused = |edit: fn(&mut Options<1>), name: &str| {
        let mut o = Options::uniform(1e-6, 1e-9, 1.0);
        edit(&mut o);
        match Dopri5::new(o) {
            Err(OdeError::InvalidOption(m)) => assert!(m.starts_with(name), "{m} should name {name}"),
            other => panic!("{name}: {other:?}"),
        }
    };
    refused(|o| o.rtol[0] = 0.0, "rtol");
    refused(|o| o.rtol[0] = f64::INFINITY, "rtol");
    refused(|o| o.atol[0] = -1e-9, "atol");
    refused(|o| o.atol[0] = f64::INFINITY, "atol");
    refused(|o| o.h_max = 0.0, "h_max");
    refused(|o| o.h_max = f64::NAN, "h_max");
    refused(|o| o.h_init = Some(0.0), "h_init");
    refused(|o| o.h_init = Some(f64::INFINITY), "h_init");
    refused(|o| o.max_steps = 0, "max_steps");
    refused(|o| o.event_tol = 0.0, "event_tol");
    refused(|o| o.event_tol = f64::INFINITY, "event_tol");
    // The closed ends are allowed: a zero absolute tolerance.
    let mut o: Options<1> = Options::uniform(1e-6, 0.0, 1.0);
    o.h_init = Some(1e-3);
    assert!(Dopri5::new(o).is_ok());
}

/// Two copies of y' = 5t⁴.
struct QuarticPair;
impl OdeSystem<2> for QuarticPair {
    fn rhs(&self, t: f64, _y: &[f64; 2], d: &mut [f64; 2]) {
        d[0] = 5.0 * t.powi(4);
        d[1] = d[0];
    }
}

#[test]
fn the_error_norm_is_a_root_mean_square_over_components() {
    // Copying a component leaves the RMS error, and so the next step, as for one component.
    let h = 0.5;
    let mut one = Options::uniform(1e-300, 1e-3, 100.0);
    one.h_init = Some(h);
    let mut s1 = Dopri5::new(one).unwrap();
    s1.start(&Quartic, 0.0, [0.0]).unwrap();
    s1.solve(&Quartic, &NoEvents, h, &mut ()).unwrap();
    let mut two = Options::uniform(1e-300, 1e-3, 100.0);
    two.h_init = Some(h);
    let mut s2 = Dopri5::new(two).unwrap();
    s2.start(&QuarticPair, 0.0, [0.0, 0.0]).unwrap();
    s2.solve(&QuarticPair, &NoEvents, h, &mut ()).unwrap();
    assert!(s1.step_size() > h, "the test needs an error that lets the step grow");
    assert_eq!(s1.step_size(), s2.step_size());
}

/// y' = 1, defined only up to t = 0.5 (NaN beyond).
struct Cliff;
impl OdeSystem<1> for Cliff {
    fn rhs(&self, t: f64, _y: &[f64; 1], d: &mut [f64; 1]) {
        d[0] = if t <= 0.5 { 1.0 } else { f64::NAN };
    }
}

#[test]
fn stages_beyond_the_domain_shrink_the_step_until_it_underflows_there() {
    let mut o = Options::uniform(1e-6, 1e-9, 0.1);
    o.max_steps = STEP_BUDGET;
    let mut s = Dopri5::new(o).unwrap();
    s.start(&Cliff, 0.0, [0.0]).unwrap();
    match s.solve(&Cliff, &NoEvents, 1.0, &mut ()) {
        Err(OdeError::StepSizeUnderflow { t, .. }) => assert!(t <= 0.5 && t > 0.5 - 1e-9, "stopped at {t}"),
        other => panic!("{other:?}"),
    }
    // Each retreat divides the step by 5: from 0.1 s to below 4 ε·t takes about 20, not thousands.
    assert!(s.stats().rejected < 1000, "{:?}", s.stats());
}

#[test]
fn the_step_budget_counts_attempts_exactly() {
    // y' = 1 to t = 1 in fixed steps of 0.1 s takes exactly 10 attempts.
    for (budget, ok) in [(10, true), (9, false)] {
        let mut o = fixed(0.1);
        o.max_steps = budget;
        let mut s = Dopri5::new(o).unwrap();
        s.start(&Clock, 0.0, [0.0]).unwrap();
        let r = s.solve(&Clock, &NoEvents, 1.0, &mut ());
        assert_eq!(r.is_ok(), ok, "budget {budget}: {r:?} after {:?}", s.stats());
    }
}

/// g = y − 1 on y' = 1, counting its evaluations.
struct CountedCrossing(std::cell::Cell<u32>);
impl EventSet<1> for CountedCrossing {
    fn len(&self) -> usize {
        1
    }
    fn spec(&self, _i: usize) -> EventSpec {
        EventSpec { direction: Direction::Rising, terminal: true }
    }
    fn eval(&self, _t: f64, y: &[f64; 1], out: &mut [f64]) {
        self.0.set(self.0.get() + 1);
        out[0] = y[0] - 1.0;
    }
}

#[test]
fn a_linear_crossing_is_located_by_the_secant_not_by_bisection() {
    // On a linear function the secant lands on the root at once; bisecting a 0.3 s bracket to
    // 1e-12 s would take about 38 evaluations.
    let events = CountedCrossing(std::cell::Cell::new(0));
    let mut s = Dopri5::new(fixed(0.3)).unwrap();
    s.start(&Clock, 0.0, [0.0]).unwrap();
    let before_steps = events.0.get();
    match s.solve(&Clock, &events, 4.0, &mut ()).unwrap() {
        Stop::Event { t, .. } => assert!((t - 1.0).abs() < 1e-12, "{t}"),
        other => panic!("{other:?}"),
    }
    // One evaluation at the start and one per step (4 steps to pass t = 1), then the search.
    let search = events.0.get() - before_steps - 5;
    assert!(search <= 6, "{search} evaluations to locate a linear crossing");
}
