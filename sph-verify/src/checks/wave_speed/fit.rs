//! The frequency fit of `wave_speed`: the least-squares sinusoid through the mode amplitude.

use crate::report::fmt_num;

/// Sum of squared residuals of the least-squares fit `a_n ≈ alpha cos(w n dt) + beta sin(w n
/// dt)`.
fn sinusoid_residual(dt: f64, a: &[f64], w: f64) -> f64 {
    let (mut cc, mut cs, mut ss, mut ac, mut as_) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (n, &y) in a.iter().enumerate() {
        let (s, c) = (w * dt * n as f64).sin_cos();
        cc += c * c;
        cs += c * s;
        ss += s * s;
        ac += y * c;
        as_ += y * s;
    }
    let det = cc * ss - cs * cs;
    if det.is_nan() || det <= 0.0 {
        return f64::INFINITY;
    }
    let alpha = (ac * ss - as_ * cs) / det;
    let beta = (as_ * cc - ac * cs) / det;
    a.iter()
        .enumerate()
        .map(|(n, &y)| {
            let (s, c) = (w * dt * n as f64).sin_cos();
            let e = y - alpha * c - beta * s;
            e * e
        })
        .sum()
}

/// The angular frequency of the sinusoid that best fits the samples `a_n = a(n dt)`, searched
/// within ±50 % of `w0`, and the rms residual relative to the rms signal. An error if the
/// best fit is at the edge of the search range.
pub(super) fn fit_frequency(dt: f64, a: &[f64], w0: f64) -> Result<(f64, f64), String> {
    const N: usize = 1001;
    let (lo, hi) = (0.5 * w0, 1.5 * w0);
    let grid = |i: usize| lo + (hi - lo) * i as f64 / (N - 1) as f64;
    let mut best = (0, f64::INFINITY);
    for i in 0..N {
        let r = sinusoid_residual(dt, a, grid(i));
        if r < best.1 {
            best = (i, r);
        }
    }
    if best.0 == 0 || best.0 == N - 1 {
        return Err(format!(
            "the best-fitting frequency is outside ±50 % of the exact one ({} rad/s)",
            fmt_num(w0)
        ));
    }
    // Golden-section search on the bracket around the best grid point.
    let (mut a0, mut b0) = (grid(best.0 - 1), grid(best.0 + 1));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = b0 - g * (b0 - a0);
    let mut x2 = a0 + g * (b0 - a0);
    let mut f1 = sinusoid_residual(dt, a, x1);
    let mut f2 = sinusoid_residual(dt, a, x2);
    for _ in 0..200 {
        if b0 - a0 <= 1e-14 * w0 {
            break;
        }
        if f1 < f2 {
            b0 = x2;
            x2 = x1;
            f2 = f1;
            x1 = b0 - g * (b0 - a0);
            f1 = sinusoid_residual(dt, a, x1);
        } else {
            a0 = x1;
            x1 = x2;
            f1 = f2;
            x2 = a0 + g * (b0 - a0);
            f2 = sinusoid_residual(dt, a, x2);
        }
    }
    let w = 0.5 * (a0 + b0);
    let r = sinusoid_residual(dt, a, w);
    let s2: f64 = a.iter().map(|y| y * y).sum();
    if s2.is_nan() || s2 <= 0.0 || !w.is_finite() {
        return Err("the mode amplitude is zero or not finite".to_owned());
    }
    Ok((w, (r / s2).sqrt()))
}
