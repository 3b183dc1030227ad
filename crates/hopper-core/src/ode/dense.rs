//! Dense output: the Dormand–Prince pair's own fourth-order continuous extension.
//!
//! A step keeps its stages, not the interpolant's coefficients: most steps are never
//! interpolated (no event crossed, no sample due), so the coefficients are formed only when
//! [`DenseStep::eval`] is called, with the same operations as forming them up front.

use super::tableau::*;

/// The solution over one accepted step `[t0, t0 + h]` as a polynomial in time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DenseStep<const N: usize> {
    pub(crate) t0: f64,
    pub(crate) h: f64,
    pub(crate) y0: [f64; N],
    pub(crate) y1: [f64; N],
    // The stages the extension reads (the second has weight zero).
    pub(crate) k1: [f64; N],
    pub(crate) k3: [f64; N],
    pub(crate) k4: [f64; N],
    pub(crate) k5: [f64; N],
    pub(crate) k6: [f64; N],
    pub(crate) k7: [f64; N],
}

impl<const N: usize> DenseStep<N> {
    /// A zero-length step that evaluates to `y` everywhere (before the first step).
    pub(crate) fn constant(t0: f64, y: [f64; N]) -> Self {
        let z = [0.0; N];
        DenseStep { t0, h: 0.0, y0: y, y1: y, k1: z, k3: z, k4: z, k5: z, k6: z, k7: z }
    }

    /// Start of the step, s.
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// End of the step, s.
    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }

    /// The interpolated state at `t` (s), meant for `t` within the step.
    pub fn eval(&self, t: f64) -> [f64; N] {
        let mut y = [0.0; N];
        if self.h == 0.0 {
            return self.y0;
        }
        let h = self.h;
        let s = (t - self.t0) / h;
        let s1 = 1.0 - s;
        for (i, yi) in y.iter_mut().enumerate() {
            // Hairer's five coefficients (`rcont1..5` in DOPRI5); the first is y0.
            let dy = self.y1[i] - self.y0[i];
            let bspl = h * self.k1[i] - dy;
            let r3 = dy - h * self.k7[i] - bspl;
            let r4 = h
                * (D1 * self.k1[i]
                    + D3 * self.k3[i]
                    + D4 * self.k4[i]
                    + D5 * self.k5[i]
                    + D6 * self.k6[i]
                    + D7 * self.k7[i]);
            *yi = self.y0[i] + s * (dy + s1 * (bspl + s * (r3 + s1 * r4)));
        }
        y
    }
}
