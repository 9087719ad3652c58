//! Smoothing-length models (paper eq. 17-20, METHOD.md §3): constant scalar, density-scaled
//! scalar, the tensor of eq. 18 (`dG/dt = -G L`, i.e. `G = G0 F^{-1}`), and the tensor with an
//! optional anisotropy limiter.

use serde::{Deserialize, Serialize};

use crate::linalg::{self, Mat};

/// Limits on the kernel ellipsoid applied after each tensor update. Every limit is optional;
/// all are off by default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnisotropyLimiter {
    /// Largest ratio of the longest to the shortest principal smoothing length.
    pub max_aspect_ratio: Option<f64>,
    /// Smallest principal smoothing length (m).
    pub min_length: Option<f64>,
    /// Largest principal smoothing length (m).
    pub max_length: Option<f64>,
}

impl AnisotropyLimiter {
    /// True if no limit is set.
    pub fn is_off(&self) -> bool {
        self.max_aspect_ratio.is_none() && self.min_length.is_none() && self.max_length.is_none()
    }
}

/// How each particle's smoothing tensor evolves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SmoothingModel {
    /// `G = I / h0` for all time.
    ConstantScalar,
    /// `h = eta (m / rho)^(1/D)`, `G = I / h`, with `eta = h0 / dx`.
    DensityScaled {
        /// `h / dx` (the ratio to the local particle spacing).
        eta: f64,
    },
    /// The paper's tensor, eq. 18: `dG/dt = -G L`.
    Tensor,
    /// Eq. 18 followed by the anisotropy limiter.
    TensorLimited(AnisotropyLimiter),
}

impl SmoothingModel {
    /// True for the two tensor models.
    pub fn is_tensor(&self) -> bool {
        matches!(self, Self::Tensor | Self::TensorLimited(_))
    }

    /// Advance one particle's smoothing tensor over `dt` with velocity gradient `l`; `m` and
    /// `rho` are the particle's mass and (new) density. Returns true if the limiter acted.
    #[inline]
    pub fn update<const D: usize>(&self, g: &mut Mat<D>, l: &Mat<D>, dt: f64, m: f64, rho: f64) -> bool {
        match self {
            Self::ConstantScalar => false,
            Self::DensityScaled { eta } => {
                let h = eta * (m / rho).powf(1.0 / D as f64);
                *g = Mat::<D>::identity() / h;
                false
            }
            Self::Tensor => {
                *g = evolve_tensor(g, l, dt);
                false
            }
            Self::TensorLimited(lim) => {
                *g = evolve_tensor(g, l, dt);
                limit_tensor(g, lim)
            }
        }
    }
}

/// One step of eq. 18, `dG/dt = -G L`, by the Cayley (implicit-midpoint) map
/// `G' = G (I - L dt/2) (I + L dt/2)^{-1}`.
///
/// Second-order accurate for a constant `L`; exact for simple shear (`L^2 = 0`); for a rigid
/// rotation it is an exact rotation (the Cayley transform of a skew matrix is orthogonal), so
/// principal lengths are preserved to round-off. Falls back to forward Euler if
/// `I + L dt/2` is singular (an absurd step that the time-step control prevents).
#[inline]
pub fn evolve_tensor<const D: usize>(g: &Mat<D>, l: &Mat<D>, dt: f64) -> Mat<D> {
    let half = l * (0.5 * dt);
    let id = Mat::<D>::identity();
    match linalg::inverse(&(id + half)) {
        Some(inv) => g * (id - half) * inv,
        None => g - g * l * dt,
    }
}

/// Eigenvalues of the metric `G^T G`, ascending, in closed form (fast path for the time
/// step and search radius; `linalg::sym_eigen` gives vectors too).
#[inline]
pub fn metric_eigenvalues<const D: usize>(g: &Mat<D>) -> [f64; 3] {
    linalg::sym_eigenvalues(&(g.transpose() * g))
}

/// Principal smoothing lengths of `G` (the singular values of `h = G^{-T}`), ascending.
pub fn principal_lengths<const D: usize>(g: &Mat<D>) -> [f64; 3] {
    let e = metric_eigenvalues(g);
    let mut out = [0.0; 3];
    for k in 0..D {
        // Largest metric eigenvalue <-> shortest length.
        out[k] = 1.0 / e[D - 1 - k].sqrt();
    }
    out
}

/// Smallest principal smoothing length `1 / sigma_max(G)` (time step, METHOD.md §3.4, §7.5).
#[inline]
pub fn h_min<const D: usize>(g: &Mat<D>) -> f64 {
    1.0 / metric_eigenvalues(g)[D - 1].sqrt()
}

/// Neighbour search radius `2 / sigma_min(G)`: the longest semi-axis of the support.
#[inline]
pub fn search_radius<const D: usize>(g: &Mat<D>) -> f64 {
    2.0 / metric_eigenvalues(g)[0].sqrt()
}

/// Aspect ratio `sigma_max(G) / sigma_min(G)` of the kernel ellipsoid.
#[inline]
pub fn aspect_ratio<const D: usize>(g: &Mat<D>) -> f64 {
    let e = metric_eigenvalues(g);
    (e[D - 1] / e[0]).sqrt()
}

/// Apply the anisotropy limiter to `g`; returns true if any limit acted. The principal
/// directions are kept; the principal lengths are clamped to `[min_length, max_length]` and
/// then the shortest ones raised until the aspect ratio is at most `max_aspect_ratio`.
/// The returned `G` is `diag(1/l) V^T` with `V` the principal directions, which has the same
/// metric `G^T G` as the limited ellipsoid (the rotation part of `G` does not enter the kernel).
pub fn limit_tensor<const D: usize>(g: &mut Mat<D>, lim: &AnisotropyLimiter) -> bool {
    if lim.is_off() {
        return false;
    }
    let (vals, vecs) = linalg::sym_eigen(&(g.transpose() * *g));
    // Principal lengths along the eigenvectors.
    let mut len = [0.0; 3];
    for k in 0..D {
        len[k] = 1.0 / vals[k].max(f64::MIN_POSITIVE).sqrt();
    }
    let orig = len;
    for l in len.iter_mut().take(D) {
        if let Some(lmin) = lim.min_length {
            *l = l.max(lmin);
        }
        if let Some(lmax) = lim.max_length {
            *l = l.min(lmax);
        }
    }
    if let Some(a) = lim.max_aspect_ratio {
        let longest = len[..D].iter().cloned().fold(0.0, f64::max);
        for l in len.iter_mut().take(D) {
            *l = l.max(longest / a);
        }
    }
    let changed = (0..D).any(|k| len[k] != orig[k]);
    if changed {
        let mut out = Mat::<D>::zeros();
        for k in 0..D {
            for c in 0..D {
                out[(k, c)] = vecs[(c, k)] / len[k];
            }
        }
        *g = out;
    }
    changed
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Integrate `dG/dt = -G L` for a constant `L` over `[0, t]` in `n` steps.
    fn integrate<const D: usize>(l: &Mat<D>, h0: f64, t: f64, n: usize) -> Mat<D> {
        let mut g = Mat::<D>::identity() / h0;
        for _ in 0..n {
            g = evolve_tensor(&g, l, t / n as f64);
        }
        g
    }

    /// `exp(A)` by scaling and squaring with a Taylor series (reference only).
    fn expm<const D: usize>(a: &Mat<D>) -> Mat<D> {
        let s = 10;
        let b = a / f64::from(1 << s);
        let mut term = Mat::<D>::identity();
        let mut sum = Mat::<D>::identity();
        for k in 1..20 {
            term = term * b / k as f64;
            sum += term;
        }
        for _ in 0..s {
            sum = sum * sum;
        }
        sum
    }

    #[test]
    fn tensor_follows_inverse_deformation_gradient_in_uniform_stretch() {
        // L = diag(a, b, c): F = diag(exp(a t), ...), G = F^{-1} / h0. Second order in dt.
        let l = Mat::<3>::from_diagonal(&nalgebra::Vector3::new(0.8, -0.3, 0.1));
        let f = expm(&(l * 1.0));
        let exact = f.try_inverse().unwrap() / 0.5;
        let e1 = (integrate(&l, 0.5, 1.0, 50) - exact).norm() / exact.norm();
        let e2 = (integrate(&l, 0.5, 1.0, 100) - exact).norm() / exact.norm();
        let order = (e1 / e2).log2();
        assert!(e2 < 1e-4, "error {e2}");
        assert!((order - 2.0).abs() < 0.05, "observed order {order}");
    }

    #[test]
    fn tensor_is_exact_for_simple_shear() {
        let mut l = Mat::<2>::zeros();
        l[(0, 1)] = 3.0;
        let g = integrate(&l, 1.0, 1.0, 7);
        let mut f = Mat::<2>::identity();
        f[(0, 1)] = 3.0;
        assert_relative_eq!(g, f.try_inverse().unwrap(), epsilon = 1e-13);
        // Support is the deformed initial circle: |G (F r0)| = |r0| / h0.
        let r0 = nalgebra::Vector2::new(0.3, -1.1);
        assert_relative_eq!((g * (f * r0)).norm(), r0.norm(), epsilon = 1e-13);
    }

    #[test]
    fn tensor_rotates_rigidly_without_changing_lengths() {
        // Rigid rotation at rate w: F = R(w t), G = R^T / h0.
        let w = 2.0;
        let l = Mat::<2>::new(0.0, -w, w, 0.0);
        let t = 1.0;
        let n = 200;
        let g = integrate(&l, 0.4, t, n);
        let pl = principal_lengths(&g);
        assert_relative_eq!(pl[0], 0.4, epsilon = 1e-13);
        assert_relative_eq!(pl[1], 0.4, epsilon = 1e-13);
        let (c, s) = ((w * t).cos(), (w * t).sin());
        let exact = Mat::<2>::new(c, s, -s, c) / 0.4;
        let err = (g - exact).norm() / exact.norm();
        let err2 = (integrate(&l, 0.4, t, 2 * n) - exact).norm() / exact.norm();
        assert!(err < 1e-4, "rotation error {err}");
        assert!(((err / err2).log2() - 2.0).abs() < 0.05);
    }

    #[test]
    fn search_radius_and_lengths_of_an_ellipse() {
        let g = Mat::<3>::from_diagonal(&nalgebra::Vector3::new(1.0 / 0.5, 1.0 / 2.0, 1.0));
        assert_relative_eq!(search_radius(&g), 4.0, epsilon = 1e-12);
        assert_relative_eq!(h_min(&g), 0.5, epsilon = 1e-12);
        assert_relative_eq!(aspect_ratio(&g), 4.0, epsilon = 1e-12);
        let pl = principal_lengths(&g);
        assert_relative_eq!(pl[0], 0.5, epsilon = 1e-12);
        assert_relative_eq!(pl[2], 2.0, epsilon = 1e-12);
        // Closed-form eigenvalues agree with Jacobi on a rotated anisotropic tensor.
        let a = Mat::<3>::new(1.0, 0.4, -0.2, 0.1, 2.0, 0.3, -0.5, 0.2, 0.7);
        let closed = metric_eigenvalues(&a);
        let (jac, _) = linalg::sym_eigen(&(a.transpose() * a));
        for k in 0..3 {
            assert_relative_eq!(closed[k], jac[k], max_relative = 1e-12);
        }
    }

    #[test]
    fn limiter_caps_aspect_ratio_and_counts() {
        let mut g = Mat::<2>::from_diagonal(&nalgebra::Vector2::new(10.0, 1.0));
        let lim = AnisotropyLimiter {
            max_aspect_ratio: Some(4.0),
            ..Default::default()
        };
        assert!(limit_tensor(&mut g, &lim));
        assert_relative_eq!(aspect_ratio(&g), 4.0, epsilon = 1e-12);
        // Longest length (1.0) is kept.
        assert_relative_eq!(principal_lengths(&g)[1], 1.0, epsilon = 1e-12);
        assert!(!limit_tensor(&mut g, &lim));
        assert!(!limit_tensor(&mut g, &AnisotropyLimiter::default()));
    }
}
