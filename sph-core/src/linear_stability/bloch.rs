//! The Bloch symbol of a regular lattice: the dispersion relation `omega^2(k)` of the
//! infinite lattice from one block column of the stiffness.

use super::{Dense, Model, DX};
use crate::linalg::sym_eigen;
use crate::{Mat, Vect};

/// The Bloch symbol `D(k) = sum_n K_{n0} exp(-i k . d_n) / m` of a regular lattice.
#[derive(Clone, Debug)]
pub struct BlochSymbol<const D: usize> {
    /// `d_n = x_n - x_0` (nearest image) of the non-zero blocks.
    pub offsets: Vec<Vect<D>>,
    /// `K_{n0} / sqrt(m_n m_0)`.
    pub blocks: Vec<Mat<D>>,
    /// Largest `|d_n|` with a non-zero block (the stencil radius of `K`).
    pub extent: f64,
    /// Side of the periodic box the block column was computed on.
    pub box_len: f64,
}

/// Eigen-solution of the Bloch matrix at one wave vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlochPoint {
    /// `omega^2` of the longitudinal branch (the eigenvector most parallel to `k`).
    pub omega2_l: f64,
    /// `omega^2` of the shear branches (smallest first; only `D - 1` are meaningful).
    pub omega2_s: [f64; 2],
    /// Smallest real part of the eigenvalues of `Re D(k)` (general eigenvalues if it is not
    /// symmetric).
    pub omega2_min: f64,
    /// `max |Im D(k)|` (zero on a centrosymmetric lattice).
    pub imag: f64,
}

impl<const D: usize> BlochSymbol<D> {
    /// From the block column of particle `p` of `model` (a regular lattice).
    pub fn from_model(model: &Model<D>, p: usize) -> Self {
        let col = model.block_column(p);
        Self::from_blocks(model, p, &col)
    }

    /// From a block column `col` (`K_{n p}` per `n`) of `model`.
    pub fn from_blocks(model: &Model<D>, p: usize, col: &[Mat<D>]) -> Self {
        let lat = &model.lattice;
        let scale = col.iter().map(|b| b.amax()).fold(0.0, f64::max);
        let mut offsets = Vec::new();
        let mut blocks = Vec::new();
        let mut extent = 0.0f64;
        for (n, b) in col.iter().enumerate() {
            if b.amax() > 1e-13 * scale {
                let d = lat.domain.delta(&lat.x0[p], &lat.x0[n]);
                extent = extent.max(d.norm());
                offsets.push(d);
                blocks.push(b / (model.mass[n] * model.mass[p]).sqrt());
            }
        }
        BlochSymbol {
            offsets,
            blocks,
            extent,
            box_len: lat.spec.n as f64 * DX,
        }
    }

    /// `(Re D(k), Im D(k))`.
    pub fn matrix(&self, k: &Vect<D>) -> (Mat<D>, Mat<D>) {
        let mut re = Mat::<D>::zeros();
        let mut im = Mat::<D>::zeros();
        for (d, b) in self.offsets.iter().zip(&self.blocks) {
            let ph = k.dot(d);
            re += b * ph.cos();
            im -= b * ph.sin();
        }
        (re, im)
    }

    /// Branches at `k` (`k != 0`).
    pub fn at(&self, k: &Vect<D>) -> BlochPoint {
        let (re, im) = self.matrix(k);
        let scale = re.amax().max(f64::MIN_POSITIVE);
        let sym = (re + re.transpose()) * 0.5;
        let asym = (re - re.transpose()).amax() / scale;
        let (vals, vecs) = sym_eigen(&sym);
        let omega2_min = if asym <= 1e-12 {
            vals[0]
        } else {
            small_eigen_min_real(&re)
        };
        let khat = k / k.norm();
        let mut il = 0;
        let mut best = -1.0;
        for c in 0..D {
            let p = vecs.column(c).dot(&khat).abs();
            if p > best {
                best = p;
                il = c;
            }
        }
        let mut shear = [f64::NAN; 2];
        let mut s = 0;
        for c in 0..D {
            if c != il && s < 2 {
                shear[s] = vals[c];
                s += 1;
            }
        }
        BlochPoint {
            omega2_l: vals[il],
            omega2_s: shear,
            omega2_min,
            imag: im.amax(),
        }
    }
}

/// Smallest real part of the eigenvalues of a small non-symmetric matrix.
fn small_eigen_min_real<const D: usize>(m: &Mat<D>) -> f64 {
    let a = Dense::from_fn(D, D, |i, j| m[(i, j)]);
    match a.eigenvalues() {
        Ok(v) => v.iter().map(|c| c.re).fold(f64::INFINITY, f64::min),
        Err(_) => f64::NAN,
    }
}

/// The wave vectors a periodic lattice of `n` per side supports, folded into `(-pi, pi]/dx`.
pub fn lattice_wave_vectors<const D: usize>(n: usize) -> Vec<Vect<D>> {
    let total = n.pow(D as u32);
    (0..total)
        .map(|flat| {
            let mut k = Vect::<D>::zeros();
            let mut rem = flat;
            for a in 0..D {
                let mut m = (rem % n) as i64;
                rem /= n;
                if 2 * m > n as i64 {
                    m -= n as i64;
                }
                k[a] = 2.0 * std::f64::consts::PI * m as f64 / (n as f64 * DX);
            }
            k
        })
        .collect()
}

/// The Bloch spectrum at the wave vectors of the periodic lattice the symbol was computed on
/// (all `D` eigenvalues of the symmetrised `Re D(k)` per `k`), ascending.
pub fn bloch_lattice_spectrum<const D: usize>(sym: &BlochSymbol<D>, n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(D * n.pow(D as u32));
    for k in lattice_wave_vectors::<D>(n) {
        let (re, _) = sym.matrix(&k);
        let (vals, _) = sym_eigen(&((re + re.transpose()) * 0.5));
        out.extend(vals.iter().copied());
    }
    out.sort_by(f64::total_cmp);
    out
}
