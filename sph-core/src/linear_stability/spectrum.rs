//! Eigenvalues of the mass-scaled stiffness with faer, and their classification (zero,
//! negative, complex).

use faer::Side;

use super::{Dense, NEGATIVE_TOL, SYMMETRY_TOL, ZERO_TOL};

/// Eigenvalues of `M^{-1/2} K M^{-1/2}`.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// `max |Kt - Kt^T| / max |Kt|`, `Kt = M^{-1/2} K M^{-1/2}`.
    pub asymmetry: f64,
    /// Whether `Kt` was treated as symmetric (`asymmetry <= SYMMETRY_TOL`).
    pub symmetric: bool,
    /// Real parts, ascending.
    pub eigenvalues: Vec<f64>,
    /// Imaginary parts, in the same order (zero if symmetric).
    pub imag: Vec<f64>,
    /// `max |lambda|`.
    pub lambda_max: f64,
    /// Eigenvectors of the symmetrised `Kt` (columns; ascending), if asked and symmetric.
    pub vectors: Option<Dense>,
}

impl Spectrum {
    /// Eigenvalues with `Re lambda < -NEGATIVE_TOL lambda_max`.
    pub fn negative(&self) -> usize {
        self.eigenvalues
            .iter()
            .filter(|&&l| l < -NEGATIVE_TOL * self.lambda_max)
            .count()
    }

    /// Eigenvalues with `|Im lambda| > NEGATIVE_TOL lambda_max`.
    pub fn complex(&self) -> usize {
        self.imag
            .iter()
            .filter(|&&l| l.abs() > NEGATIVE_TOL * self.lambda_max)
            .count()
    }

    /// Eigenvalues with `|lambda| < ZERO_TOL lambda_max`.
    pub fn zero(&self) -> usize {
        self.eigenvalues
            .iter()
            .zip(&self.imag)
            .filter(|(&r, &i)| r.hypot(i) < ZERO_TOL * self.lambda_max)
            .count()
    }

    /// `lambda_k / lambda_max` (ascending order).
    pub fn ratio(&self, k: usize) -> f64 {
        self.eigenvalues.get(k).copied().unwrap_or(f64::NAN) / self.lambda_max
    }

    /// Smallest eigenvalue over the largest.
    pub fn min_ratio(&self) -> f64 {
        self.ratio(0)
    }

    /// Largest `|Im lambda| / lambda_max`.
    pub fn imag_max_ratio(&self) -> f64 {
        self.imag.iter().fold(0.0f64, |m, x| m.max(x.abs())) / self.lambda_max
    }
}

/// The spectrum of `M^{-1/2} K M^{-1/2}` with `mass` per particle and `dim` components per
/// particle; `vectors`: also the eigenvectors (symmetric case only).
pub fn spectrum(k: &Dense, mass: &[f64], dim: usize, vectors: bool) -> Result<Spectrum, String> {
    let n = k.nrows();
    if k.ncols() != n || mass.len() * dim != n {
        return Err(format!(
            "stiffness is {}x{}, masses give {} degrees of freedom",
            n,
            k.ncols(),
            mass.len() * dim
        ));
    }
    let s: Vec<f64> = (0..n).map(|i| 1.0 / mass[i / dim].sqrt()).collect();
    let kt = Dense::from_fn(n, n, |i, j| k[(i, j)] * s[i] * s[j]);
    let mut maxabs = 0.0f64;
    let mut asym = 0.0f64;
    for j in 0..n {
        for i in 0..n {
            maxabs = maxabs.max(kt[(i, j)].abs());
            asym = asym.max((kt[(i, j)] - kt[(j, i)]).abs());
        }
    }
    if maxabs.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !maxabs.is_finite() {
        return Err(format!("stiffness is zero or not finite (max |K| = {maxabs})"));
    }
    let asymmetry = asym / maxabs;
    let symmetric = asymmetry <= SYMMETRY_TOL;
    let (eigenvalues, imag, vecs) = if symmetric {
        let sym = Dense::from_fn(n, n, |i, j| 0.5 * (kt[(i, j)] + kt[(j, i)]));
        if vectors {
            let evd = sym
                .self_adjoint_eigen(Side::Lower)
                .map_err(|e| format!("self-adjoint eigen-decomposition failed: {e:?}"))?;
            let vals: Vec<f64> = evd.S().column_vector().iter().copied().collect();
            let u = evd.U().to_owned();
            (vals, vec![0.0; n], Some(u))
        } else {
            let vals = sym
                .self_adjoint_eigenvalues(Side::Lower)
                .map_err(|e| format!("self-adjoint eigenvalues failed: {e:?}"))?;
            (vals, vec![0.0; n], None)
        }
    } else {
        let mut vals = kt
            .eigenvalues()
            .map_err(|e| format!("general eigenvalues failed: {e:?}"))?;
        vals.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        (
            vals.iter().map(|c| c.re).collect(),
            vals.iter().map(|c| c.im).collect(),
            None,
        )
    };
    if eigenvalues.iter().chain(&imag).any(|x| !x.is_finite()) {
        return Err("eigenvalues are not finite".into());
    }
    let lambda_max = eigenvalues
        .iter()
        .zip(&imag)
        .map(|(r, i)| r.hypot(*i))
        .fold(0.0, f64::max);
    Ok(Spectrum {
        asymmetry,
        symmetric,
        eigenvalues,
        imag,
        lambda_max,
        vectors: vecs,
    })
}

/// `max |A - B| / max |B|`.
pub fn relative_difference(a: &Dense, b: &Dense) -> f64 {
    let mut d = 0.0f64;
    let mut s = 0.0f64;
    for j in 0..b.ncols() {
        for i in 0..b.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
            s = s.max(b[(i, j)].abs());
        }
    }
    d / s
}

/// Number of spurious zero modes of a regular periodic lattice with an even number of
/// particles per side: the `2^D` wave vectors with components in `{0, pi/dx}` times `D`
/// polarisations, minus the `D` translations.
pub fn nyquist_spurious(dim: usize) -> usize {
    ((1usize << dim) - 1) * dim
}
