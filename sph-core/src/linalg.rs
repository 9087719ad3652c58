//! Small fixed-size linear algebra that nalgebra does not offer generically over a const
//! dimension `D` without heavy trait bounds: determinant, inverse, symmetric eigen-decomposition.

use nalgebra::{SMatrix, SVector};

/// A `D`-vector of `f64`.
pub type Vect<const D: usize> = SVector<f64, D>;
/// A `D x D` matrix of `f64`.
pub type Mat<const D: usize> = SMatrix<f64, D, D>;

/// Determinant of a `D x D` matrix, `D <= 3`, by cofactors.
#[inline]
pub fn det<const D: usize>(a: &Mat<D>) -> f64 {
    match D {
        1 => a[(0, 0)],
        2 => a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)],
        3 => {
            a[(0, 0)] * (a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)])
                - a[(0, 1)] * (a[(1, 0)] * a[(2, 2)] - a[(1, 2)] * a[(2, 0)])
                + a[(0, 2)] * (a[(1, 0)] * a[(2, 1)] - a[(1, 1)] * a[(2, 0)])
        }
        _ => unreachable!("dimension {D} is not supported"),
    }
}

/// Inverse of a `D x D` matrix by the adjugate; `None` if the determinant is zero or not
/// finite. Callers that need a conditioning test do it themselves (see `operator`).
#[inline]
pub fn inverse<const D: usize>(a: &Mat<D>) -> Option<Mat<D>> {
    let d = det(a);
    if d == 0.0 || !d.is_finite() {
        return None;
    }
    let r = 1.0 / d;
    let mut b = Mat::<D>::zeros();
    match D {
        1 => b[(0, 0)] = r,
        2 => {
            b[(0, 0)] = a[(1, 1)] * r;
            b[(0, 1)] = -a[(0, 1)] * r;
            b[(1, 0)] = -a[(1, 0)] * r;
            b[(1, 1)] = a[(0, 0)] * r;
        }
        3 => {
            b[(0, 0)] = (a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)]) * r;
            b[(0, 1)] = (a[(0, 2)] * a[(2, 1)] - a[(0, 1)] * a[(2, 2)]) * r;
            b[(0, 2)] = (a[(0, 1)] * a[(1, 2)] - a[(0, 2)] * a[(1, 1)]) * r;
            b[(1, 0)] = (a[(1, 2)] * a[(2, 0)] - a[(1, 0)] * a[(2, 2)]) * r;
            b[(1, 1)] = (a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)]) * r;
            b[(1, 2)] = (a[(0, 2)] * a[(1, 0)] - a[(0, 0)] * a[(1, 2)]) * r;
            b[(2, 0)] = (a[(1, 0)] * a[(2, 1)] - a[(1, 1)] * a[(2, 0)]) * r;
            b[(2, 1)] = (a[(0, 1)] * a[(2, 0)] - a[(0, 0)] * a[(2, 1)]) * r;
            b[(2, 2)] = (a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)]) * r;
        }
        _ => unreachable!("dimension {D} is not supported"),
    }
    Some(b)
}

/// Eigen-decomposition of a symmetric `D x D` matrix by cyclic Jacobi rotations.
/// Returns `(eigenvalues, eigenvectors as columns)`, eigenvalues ascending. Deterministic and
/// accurate to round-off for the tiny matrices used here (metrics `G^T G`, stresses).
pub fn sym_eigen<const D: usize>(a: &Mat<D>) -> (Vect<D>, Mat<D>) {
    let mut m = (a + a.transpose()) * 0.5;
    let mut v = Mat::<D>::identity();
    for _sweep in 0..32 {
        let mut off = 0.0;
        for p in 0..D {
            for q in (p + 1)..D {
                off += m[(p, q)] * m[(p, q)];
            }
        }
        let scale: f64 = (0..D).map(|k| m[(k, k)] * m[(k, k)]).sum::<f64>();
        if off <= 1e-32 * scale || off == 0.0 {
            break;
        }
        for p in 0..D {
            for q in (p + 1)..D {
                let apq = m[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let theta = (m[(q, q)] - m[(p, p)]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..D {
                    let mkp = m[(k, p)];
                    let mkq = m[(k, q)];
                    m[(k, p)] = c * mkp - s * mkq;
                    m[(k, q)] = s * mkp + c * mkq;
                }
                for k in 0..D {
                    let mpk = m[(p, k)];
                    let mqk = m[(q, k)];
                    m[(p, k)] = c * mpk - s * mqk;
                    m[(q, k)] = s * mpk + c * mqk;
                }
                for k in 0..D {
                    let vkp = v[(k, p)];
                    let vkq = v[(k, q)];
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    // Sort ascending (selection sort: D <= 3).
    let mut vals = Vect::<D>::from_fn(|k, _| m[(k, k)]);
    for a in 0..D {
        let mut best = a;
        for b in (a + 1)..D {
            if vals[b] < vals[best] {
                best = b;
            }
        }
        if best != a {
            vals.swap_rows(a, best);
            v.swap_columns(a, best);
        }
    }
    (vals, v)
}

/// Singular values of `a`, ascending (square roots of the eigenvalues of `a^T a`).
pub fn singular_values<const D: usize>(a: &Mat<D>) -> Vect<D> {
    let (vals, _) = sym_eigen(&(a.transpose() * a));
    vals.map(|x| x.max(0.0).sqrt())
}

/// Smallest singular value of `a`.
pub fn sigma_min<const D: usize>(a: &Mat<D>) -> f64 {
    singular_values(a)[0]
}

/// Largest singular value of `a`.
pub fn sigma_max<const D: usize>(a: &Mat<D>) -> f64 {
    singular_values(a)[D - 1]
}

/// Embed a `D x D` matrix into the top-left block of a 3x3 matrix (zeros elsewhere): the
/// out-of-plane rows of plane strain (2D) and uniaxial strain (1D).
#[inline]
pub fn embed3<const D: usize>(a: &Mat<D>) -> nalgebra::Matrix3<f64> {
    let mut m = nalgebra::Matrix3::zeros();
    for r in 0..D {
        for c in 0..D {
            m[(r, c)] = a[(r, c)];
        }
    }
    m
}

/// The top-left `D x D` block of a 3x3 matrix.
#[inline]
pub fn block<const D: usize>(m: &nalgebra::Matrix3<f64>) -> Mat<D> {
    Mat::<D>::from_fn(|r, c| m[(r, c)])
}

/// Eigenvalues of a symmetric positive semi-definite `m`, ascending, in closed form (Smith's
/// trigonometric solution in 3D), clamped at 0; entries `D..3` are 0.
#[inline]
pub fn sym_eigenvalues<const D: usize>(m: &Mat<D>) -> [f64; 3] {
    match D {
        1 => [m[(0, 0)], 0.0, 0.0],
        2 => {
            let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(1, 1)]);
            let mean = 0.5 * (a + c);
            let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
            [(mean - r).max(0.0), mean + r, 0.0]
        }
        _ => {
            let p1 = m[(0, 1)].powi(2) + m[(0, 2)].powi(2) + m[(1, 2)].powi(2);
            let q = (m[(0, 0)] + m[(1, 1)] + m[(2, 2)]) / 3.0;
            let p2 = (m[(0, 0)] - q).powi(2) + (m[(1, 1)] - q).powi(2) + (m[(2, 2)] - q).powi(2) + 2.0 * p1;
            let p = (p2 / 6.0).sqrt();
            if p <= 1e-14 * q.abs() {
                return [q, q, q];
            }
            let b = (m - Mat::<D>::identity() * q) / p;
            let r = (det(&b) / 2.0).clamp(-1.0, 1.0);
            let phi = r.acos() / 3.0;
            let e1 = q + 2.0 * p * phi.cos();
            let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
            let e2 = 3.0 * q - e1 - e3;
            [e3.max(0.0), e2.max(0.0), e1]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn inverse_matches_identity_in_every_dimension() {
        let a1 = Mat::<1>::new(3.0);
        assert_relative_eq!(a1 * inverse(&a1).unwrap(), Mat::<1>::identity(), epsilon = 1e-15);
        let a2 = Mat::<2>::new(2.0, 1.0, -0.5, 3.0);
        assert_relative_eq!(a2 * inverse(&a2).unwrap(), Mat::<2>::identity(), epsilon = 1e-15);
        let a3 = Mat::<3>::new(2.0, 1.0, 0.3, -0.5, 3.0, 0.1, 0.2, -0.7, 1.5);
        assert_relative_eq!(a3 * inverse(&a3).unwrap(), Mat::<3>::identity(), epsilon = 1e-14);
        assert!(inverse(&Mat::<2>::new(1.0, 2.0, 2.0, 4.0)).is_none());
    }

    #[test]
    fn sym_eigen_reconstructs_the_matrix() {
        let a = Mat::<3>::new(4.0, 1.0, 0.5, 1.0, 3.0, -0.2, 0.5, -0.2, 1.0);
        let (vals, vecs) = sym_eigen(&a);
        let rec = vecs * Mat::<3>::from_diagonal(&vals) * vecs.transpose();
        assert_relative_eq!(rec, a, epsilon = 1e-13);
        assert!(vals[0] <= vals[1] && vals[1] <= vals[2]);
        let s = singular_values(&Mat::<2>::new(0.0, 2.0, -3.0, 0.0));
        assert_relative_eq!(s[0], 2.0, epsilon = 1e-14);
        assert_relative_eq!(s[1], 3.0, epsilon = 1e-14);
    }
}
