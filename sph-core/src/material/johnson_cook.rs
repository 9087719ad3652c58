//! The Johnson-Cook flow stress and its consistency solve (safeguarded Newton/bisection).

use super::Strength;

/// Relative tolerance of the Johnson-Cook consistency solve (on the plastic strain increment).
const JC_REL_TOL: f64 = 1e-12;
/// Iteration cap of the Johnson-Cook consistency solve (safeguarded Newton/bisection; the
/// bracket halves at least every other iteration, so this is never reached in practice).
const JC_MAX_ITER: usize = 200;

/// Johnson-Cook flow-stress parameters, unpacked from [`Strength::JohnsonCook`].
#[derive(Debug, Clone, Copy)]
pub(super) struct JohnsonCookFlow {
    a: f64,
    b: f64,
    n: f64,
    c: f64,
    eps_dot0: f64,
    m: f64,
    t_room: f64,
    t_melt: f64,
}

impl JohnsonCookFlow {
    #[inline]
    fn thermal_factor(&self, temperature: f64) -> f64 {
        let t_star = ((temperature - self.t_room) / (self.t_melt - self.t_room)).clamp(0.0, 1.0);
        1.0 - t_star.powf(self.m)
    }

    /// Flow stress at plastic strain `eps_p`, plastic strain rate `rate`, temperature `t`.
    #[inline]
    pub(super) fn flow(&self, eps_p: f64, rate: f64, temperature: f64) -> f64 {
        let hard = self.a + self.b * eps_p.max(0.0).powf(self.n);
        let ratio = rate / self.eps_dot0;
        let rate_factor = if ratio > 1.0 {
            1.0 + self.c * ratio.ln()
        } else {
            1.0
        };
        hard * rate_factor * self.thermal_factor(temperature)
    }

    /// Flow stress and its derivative with respect to the increment `d`, at plastic strain
    /// `eps_p + d` and rate `d / dt`.
    #[inline]
    fn flow_and_slope(&self, eps_p: f64, d: f64, dt: f64, thermal: f64) -> (f64, f64) {
        let ep = eps_p + d;
        let ep_n = ep.powf(self.n);
        let hard = self.a + self.b * ep_n;
        let dhard = if ep > 0.0 {
            self.b * self.n * ep_n / ep
        } else {
            f64::INFINITY
        };
        let (rate_factor, drate) = if dt > 0.0 {
            let ratio = d / (dt * self.eps_dot0);
            if ratio > 1.0 {
                (1.0 + self.c * ratio.ln(), self.c / d)
            } else {
                (1.0, 0.0)
            }
        } else {
            (1.0, 0.0)
        };
        (
            hard * rate_factor * thermal,
            thermal * (dhard * rate_factor + hard * drate),
        )
    }

    /// Solves `j2_trial - 3 G d = Y(eps_p + d, d / dt, T)` for `d > 0` by a Newton iteration
    /// safeguarded by a bracket (bisection whenever Newton leaves the bracket or does not
    /// halve the residual). Requires `j2_trial > y_static`, `y_static = Y(eps_p, 0, T)` (the
    /// caller's yield test has it already). Returns `(d, Y_final)`.
    pub(super) fn solve_consistency(
        &self,
        j2_trial: f64,
        three_g: f64,
        eps_p: f64,
        temperature: f64,
        dt: f64,
        y_static: f64,
    ) -> (f64, f64) {
        let thermal = self.thermal_factor(temperature);
        // f(d) = j2 - 3G d - Y(d) is strictly decreasing (Y is non-decreasing in d),
        // f(0) = j2 - y_static > 0 and f(d_perfect) = y_static - Y(d_perfect) <= 0.
        let mut lo = 0.0;
        let mut hi = (j2_trial - y_static) / three_g;
        let mut d = hi;
        let mut prev_abs_f = f64::INFINITY;
        for _ in 0..JC_MAX_ITER {
            let (y, dy) = self.flow_and_slope(eps_p, d, dt, thermal);
            let f = j2_trial - three_g * d - y;
            if f > 0.0 {
                lo = d;
            } else if f < 0.0 {
                hi = d;
            } else {
                return (d, y);
            }
            let fp = -three_g - dy;
            let newton = d - f / fp;
            let next = if fp.is_finite() && newton > lo && newton < hi && f.abs() <= 0.5 * prev_abs_f {
                newton
            } else {
                0.5 * (lo + hi)
            };
            prev_abs_f = f.abs();
            let converged = (next - d).abs() <= JC_REL_TOL * next || hi - lo <= JC_REL_TOL * hi;
            d = next;
            if converged {
                break;
            }
        }
        let (y, _) = self.flow_and_slope(eps_p, d, dt, thermal);
        (d, y)
    }
}

impl Strength {
    pub(super) fn johnson_cook_flow(&self) -> Option<JohnsonCookFlow> {
        match *self {
            Strength::JohnsonCook {
                a,
                b,
                n,
                c,
                eps_dot0,
                m,
                t_room,
                t_melt,
                ..
            } => Some(JohnsonCookFlow {
                a,
                b,
                n,
                c,
                eps_dot0,
                m,
                t_room,
                t_melt,
            }),
            _ => None,
        }
    }
}
