//! Smoothing kernels (paper eq. 2-4, 17, 19-20, corrected per METHOD.md §13).
//!
//! A kernel *shape* `phi(q)` with support `q < 2` is combined with either a scalar smoothing
//! length `h` (`W = sigma_D / h^D phi(|r|/h)`) or a smoothing tensor `G = h^{-T}`
//! (`W = sigma_D det(G) phi(|G r|)`). Only the metric `G^T G` and `det G` enter the tensor
//! kernel, so callers pass those precomputed per particle.

use crate::linalg::{Mat, Vect};

/// The radial shape of a kernel with compact support `q < support()`.
pub trait KernelShape: Copy + Send + Sync + 'static {
    /// Support radius in units of `h` (2 for the M4 spline).
    fn support(&self) -> f64 {
        2.0
    }
    /// `phi(q)`.
    fn phi(&self, q: f64) -> f64;
    /// `phi'(q)`.
    fn dphi(&self, q: f64) -> f64;
    /// `(phi(q), phi'(q))` in one evaluation.
    #[inline]
    fn phi_dphi(&self, q: f64) -> (f64, f64) {
        (self.phi(q), self.dphi(q))
    }
    /// Normalisation `sigma_D` so that `sigma_D / h^D phi(|r|/h)` integrates to one.
    fn sigma(&self, dim: usize) -> f64;
}

/// The M4 cubic B-spline (Monaghan & Lattanzio 1985), the paper's kernel with its eq. 4
/// corrected (METHOD.md §2.1, §13): `phi(q) = 1 - 1.5 q^2 + 0.75 q^3` on `[0, 1)`,
/// `0.25 (2 - q)^3` on `[1, 2)`, zero beyond. `sigma_D = 2/3, 10/(7 pi), 1/pi` (the paper's
/// eq. 3 gives the integral; the normalisation is its reciprocal).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CubicSpline;

impl KernelShape for CubicSpline {
    // Both pieces are evaluated and one selected (no unpredictable branch in neighbour loops).
    #[inline(always)]
    fn phi(&self, q: f64) -> f64 {
        let inner = 1.0 - 1.5 * q * q + 0.75 * q * q * q;
        let t = 2.0 - q;
        let outer = 0.25 * t * t * t;
        select_piece(q, inner, outer)
    }
    #[inline(always)]
    fn dphi(&self, q: f64) -> f64 {
        let inner = -3.0 * q + 2.25 * q * q;
        let t = 2.0 - q;
        let outer = -0.75 * t * t;
        select_piece(q, inner, outer)
    }
    /// The same values as `phi` and `dphi`, in one evaluation without branches (loops over
    /// many pairs vectorise).
    #[inline(always)]
    fn phi_dphi(&self, q: f64) -> (f64, f64) {
        let inner = (1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q);
        let t = 2.0 - q;
        let outer = (0.25 * t * t * t, -0.75 * t * t);
        (
            select_piece(q, inner.0, outer.0),
            select_piece(q, inner.1, outer.1),
        )
    }
    fn sigma(&self, dim: usize) -> f64 {
        match dim {
            1 => 2.0 / 3.0,
            2 => 10.0 / (7.0 * std::f64::consts::PI),
            3 => 1.0 / std::f64::consts::PI,
            _ => panic!("dimension {dim} is not supported"),
        }
    }
}

/// The M4 spline's piece at `q`: `inner` on `[0, 1)`, `outer` on `[1, 2)`, zero beyond (and
/// for NaN), as a select rather than a branch.
#[inline(always)]
fn select_piece(q: f64, inner: f64, outer: f64) -> f64 {
    let far = if q < 2.0 { outer } else { 0.0 };
    if q < 1.0 {
        inner
    } else {
        far
    }
}

/// Scalar kernel `W(r, h) = sigma_D / h^D phi(|r|/h)` (eq. 2).
#[inline]
pub fn w_scalar<K: KernelShape, const D: usize>(k: &K, r: &Vect<D>, h: f64) -> f64 {
    k.sigma(D) / h.powi(D as i32) * k.phi(r.norm() / h)
}

/// Gradient of the scalar kernel with respect to `r`:
/// `grad W = sigma_D / h^D phi'(q) r / (q h^2)`, `q = |r|/h` (eq. 19 with the chain rule).
#[inline]
pub fn grad_w_scalar<K: KernelShape, const D: usize>(k: &K, r: &Vect<D>, h: f64) -> Vect<D> {
    let rn = r.norm();
    if rn == 0.0 {
        return Vect::<D>::zeros();
    }
    let q = rn / h;
    r * (k.sigma(D) / h.powi(D as i32) * k.dphi(q) / (rn * h))
}

/// Per-particle data of a tensor kernel: the smoothing tensor `G = h^{-T}`, its metric
/// `G^T G` and `sigma_D det(G)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TensorKernel<const D: usize> {
    /// `G^T G`.
    pub metric: Mat<D>,
    /// `sigma_D det(G)`.
    pub norm: f64,
}

impl<const D: usize> TensorKernel<D> {
    /// Precompute the kernel data of smoothing tensor `g`.
    #[inline]
    pub fn new<K: KernelShape>(k: &K, g: &Mat<D>) -> Self {
        Self {
            metric: g.transpose() * g,
            norm: k.sigma(D) * crate::linalg::det(g).abs(),
        }
    }

    /// `q^2 = |G r|^2 = r^T G^T G r`.
    #[inline(always)]
    pub fn q2(&self, r: &Vect<D>) -> f64 {
        r.dot(&(self.metric * r))
    }

    /// `(W, grad W)` of the tensor kernel (eq. 17 and its gradient, METHOD.md §2.3):
    /// `W = sigma_D det(G) phi(q)`, `grad W = sigma_D det(G) phi'(q) G^T G r / q`.
    #[inline(always)]
    pub fn w_grad<K: KernelShape>(&self, k: &K, r: &Vect<D>) -> (f64, Vect<D>) {
        let mr = self.metric * r;
        let q2 = r.dot(&mr);
        let q = q2.sqrt();
        let (p, dp) = k.phi_dphi(q);
        let grad = if q > 0.0 {
            mr * (self.norm * dp / q)
        } else {
            Vect::<D>::zeros()
        };
        (self.norm * p, grad)
    }

    /// `W` of the tensor kernel (eq. 17).
    #[inline]
    pub fn w<K: KernelShape>(&self, k: &K, r: &Vect<D>) -> f64 {
        self.norm * k.phi(self.q2(r).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Gauss-Legendre nodes and weights on [-1, 1] (n = 16), built by Newton iteration.
    fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
        }
        out
    }

    /// Integral of a radial function over `q in [0, 2]`, split at the spline's knot so that
    /// Gauss-Legendre is exact for the piecewise polynomial.
    fn radial_integral(f: impl Fn(f64) -> f64) -> f64 {
        let gl = gauss_legendre(16);
        let mut s = 0.0;
        for (a, b) in [(0.0, 1.0), (1.0, 2.0)] {
            for &(x, w) in &gl {
                let q = 0.5 * (b - a) * x + 0.5 * (a + b);
                s += 0.5 * (b - a) * w * f(q);
            }
        }
        s
    }

    #[test]
    fn cubic_spline_integrates_to_one_in_1d_2d_3d() {
        let k = CubicSpline;
        // 1D: 2 * int phi; 2D: 2 pi int phi q; 3D: 4 pi int phi q^2.
        let i1 = k.sigma(1) * 2.0 * radial_integral(|q| k.phi(q));
        let i2 = k.sigma(2) * 2.0 * std::f64::consts::PI * radial_integral(|q| k.phi(q) * q);
        let i3 = k.sigma(3) * 4.0 * std::f64::consts::PI * radial_integral(|q| k.phi(q) * q * q);
        for i in [i1, i2, i3] {
            assert!((i - 1.0).abs() <= 1e-10, "integral {i}");
        }
    }

    #[test]
    fn cubic_spline_phi_and_dphi_are_continuous_at_the_knots() {
        let k = CubicSpline;
        let e = 1e-12;
        for q in [1.0, 2.0] {
            assert!((k.phi(q - e) - k.phi(q + e)).abs() < 1e-11, "phi at {q}");
            assert!((k.dphi(q - e) - k.dphi(q + e)).abs() < 1e-11, "phi' at {q}");
        }
        assert_eq!(k.phi(2.0), 0.0);
        assert_eq!(k.dphi(0.0), 0.0);
        // dphi is the derivative of phi.
        for i in 1..200 {
            let q = i as f64 * 0.01 + 0.003;
            let fd = (k.phi(q + 1e-6) - k.phi(q - 1e-6)) / 2e-6;
            assert!((fd - k.dphi(q)).abs() < 1e-8, "q = {q}");
        }
    }

    fn fd_check<const D: usize>(rng: &mut ChaCha8Rng) {
        let k = CubicSpline;
        // A random rotated anisotropic G.
        let a = Mat::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let g = a + Mat::<D>::identity() * 2.0;
        let tk = TensorKernel::new(&k, &g);
        let mut checked = 0;
        while checked < 200 {
            let r = Vect::<D>::from_fn(|_, _| rng.random_range(-1.5..1.5));
            let q = tk.q2(&r).sqrt();
            // Stay away from the knots, where phi'' jumps, and from the origin.
            if q < 0.05 || (q - 1.0).abs() < 0.02 || q > 1.98 {
                continue;
            }
            checked += 1;
            let (_, grad) = tk.w_grad(&k, &r);
            let eps = 1e-6;
            for c in 0..D {
                let mut rp = r;
                let mut rm = r;
                rp[c] += eps;
                rm[c] -= eps;
                let fd = (tk.w(&k, &rp) - tk.w(&k, &rm)) / (2.0 * eps);
                let scale = grad.norm().max(1e-3 * tk.norm);
                assert!(
                    (fd - grad[c]).abs() <= 1e-6 * scale,
                    "D={D} component {c}: fd {fd} analytic {}",
                    grad[c]
                );
            }
            // The scalar kernel is the special case G = I / h.
            let h = 0.7;
            let ts = TensorKernel::new(&k, &(Mat::<D>::identity() / h));
            let (w1, g1) = ts.w_grad(&k, &r);
            assert_relative_eq!(w1, w_scalar(&k, &r, h), max_relative = 1e-13);
            assert_relative_eq!(
                g1,
                grad_w_scalar(&k, &r, h),
                max_relative = 1e-12,
                epsilon = 1e-14
            );
        }
    }

    #[test]
    fn kernel_gradient_matches_central_differences_for_anisotropic_rotated_g() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        fd_check::<1>(&mut rng);
        fd_check::<2>(&mut rng);
        fd_check::<3>(&mut rng);
    }
}
