//! The single analyses of the study: one eigen-analysis of a lattice ([`run_case`]) and one
//! Bloch (dispersion) analysis of the infinite lattice ([`run_bloch`]).

use std::time::Instant;

use rayon::prelude::*;
use sph_core::linalg::sym_eigen;
use sph_core::linear_stability::*;
use sph_core::{Mat, Vect};

/// One eigen-analysis of the study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaseSpec {
    /// Dimension.
    pub dim: usize,
    /// The lattice.
    pub lattice: LatticeSpec,
    /// Operator variant.
    pub variant: Variant,
    /// Pre-stress.
    pub prestress: Prestress,
    /// Volume model.
    pub volume: VolumeModel,
    /// Hourglass coefficient (stabilised variant only).
    pub alpha: f64,
    /// Compute eigenvectors and project them on plane waves (symmetric `K` only).
    pub modes: bool,
}

impl CaseSpec {
    /// A case with the default volume model and hourglass coefficient; eigenvectors for the
    /// unstressed cases.
    pub fn new(dim: usize, lattice: LatticeSpec, variant: Variant, prestress: Prestress) -> Self {
        CaseSpec {
            dim,
            lattice,
            variant,
            prestress,
            volume: VolumeModel::Continuity,
            alpha: HOURGLASS_ALPHA,
            modes: prestress == Prestress::Zero,
        }
    }

    /// `2D 8^2 h=1.2dx lattice fpm zero`.
    pub fn label(&self) -> String {
        format!(
            "{}D {}^{} h={}dx {} {} {}",
            self.dim,
            self.lattice.n,
            self.dim,
            self.lattice.eta,
            self.lattice.set_name(),
            self.variant.name(),
            self.prestress.name()
        )
    }
}

/// The result of one eigen-analysis.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// What was analysed.
    pub spec: CaseSpec,
    /// Particles.
    pub particles: usize,
    /// Degrees of freedom.
    pub dof: usize,
    /// Mean neighbour count (self included).
    pub mean_neighbours: f64,
    /// Particles whose correction fell back.
    pub fallbacks: usize,
    /// `max |Kt - Kt^T| / max |Kt|`.
    pub asymmetry: f64,
    /// Whether `K` was symmetric to round-off.
    pub symmetric: bool,
    /// Largest `|lambda|` (`omega^2`, nondimensional).
    pub lambda_max: f64,
    /// Smallest eigenvalue over the largest.
    pub min_ratio: f64,
    /// Largest `|Im lambda| / lambda_max`.
    pub imag_max_ratio: f64,
    /// Eigenvalues below `-NEGATIVE_TOL lambda_max`.
    pub negative: usize,
    /// Eigenvalues with `|Im| > NEGATIVE_TOL lambda_max`.
    pub complex: usize,
    /// Eigenvalues with `|lambda| < ZERO_TOL lambda_max`.
    pub zero: usize,
    /// Zero modes beyond the `D` translations.
    pub spurious: usize,
    /// All eigenvalues (real parts) over `lambda_max`, ascending.
    pub ratios: Vec<f64>,
    /// Smallest positive eigenvalue that is not zero, over `lambda_max`.
    pub softest_nonzero_ratio: f64,
    /// The `nyquist_spurious(D)` eigenvalues after the `D` lowest (translations), over
    /// `lambda_max`: (smallest, largest). On a regular lattice the spurious modes.
    pub cluster: (f64, f64),
    /// The eigenvalue after that cluster, over `lambda_max`.
    pub after_cluster: f64,
    /// Power of the `D + nyquist_spurious(D)` lowest modes on the Nyquist wave vectors,
    /// divided by `nyquist_spurious(D)` (if projected): 1 when the spurious modes are the
    /// Nyquist patterns. Summed with the translations because on a regular lattice the null
    /// space is degenerate and the eigen-solver returns any basis of it.
    pub cluster_nyquist_share: Option<f64>,
    /// The same on the zone-edge wave vectors (some component `pi/dx`).
    pub cluster_edge_share: Option<f64>,
    /// Softest positive non-zero mode whose dominant wave vector is not a Nyquist vector:
    /// (ratio, `|k*| dx`) (if projected).
    pub softest_non_nyquist: Option<(f64, f64)>,
    /// Lowest eigenvalue over `lambda_max` among the modes dominated by the longest waves
    /// (`|k*| = 2 pi / (n dx)`) (if projected).
    pub acoustic_ratio: Option<f64>,
    /// See [`Model::equilibrium_residual`].
    pub residual: f64,
    /// `max |K_fd - K_analytic| / max |K|` (unstressed, unstabilised).
    pub fd_vs_analytic: Option<f64>,
    /// `max |Bloch spectrum - full spectrum| / lambda_max` (regular lattice, symmetric `K`).
    pub bloch_vs_full: Option<f64>,
    /// `max over zero modes |L(phi)|_F / |L(phi_max)|_F` of the reference operator (if
    /// projected): the velocity gradient, hence strain rate and bulk viscosity, of the
    /// zero modes.
    pub zero_mode_gradient_ratio: Option<f64>,
    /// Plane-wave projection of every mode (if asked).
    pub modes: Vec<ModeInfo>,
    /// Wall seconds of the assembly of `K`.
    pub assembly_s: f64,
    /// Wall seconds of the eigen-solution.
    pub eigen_s: f64,
}

/// Run one eigen-analysis.
pub fn run_case(spec: &CaseSpec) -> Result<CaseResult, String> {
    match spec.dim {
        1 => run_case_d::<1>(spec),
        2 => run_case_d::<2>(spec),
        3 => run_case_d::<3>(spec),
        d => Err(format!("dimension {d} is not supported")),
    }
}

fn run_case_d<const D: usize>(spec: &CaseSpec) -> Result<CaseResult, String> {
    let lat = periodic_lattice::<D>(spec.lattice);
    let t0 = Instant::now();
    let model = Model::with_alpha(lat, spec.variant, spec.prestress.sigma(), spec.volume, spec.alpha);
    let k = model.stiffness();
    let assembly_s = t0.elapsed().as_secs_f64();
    let fd_vs_analytic = (spec.prestress == Prestress::Zero && !spec.variant.stabilised())
        .then(|| relative_difference(&k, &model.analytic_material_stiffness()));
    let t1 = Instant::now();
    let sp = spectrum(&k, &model.mass, D, spec.modes)?;
    let eigen_s = t1.elapsed().as_secs_f64();
    let modes = if spec.modes {
        project_modes(&model.lattice, &sp)
    } else {
        Vec::new()
    };
    let ratios: Vec<f64> = sp.eigenvalues.iter().map(|l| l / sp.lambda_max).collect();
    let nq = nyquist_spurious(D);
    let at = |i: usize| ratios.get(i).copied().unwrap_or(f64::NAN);
    let cluster = (at(D), at(D + nq - 1));
    let after_cluster = at(D + nq);
    let zero = sp.zero();
    let softest_nonzero_ratio = ratios
        .iter()
        .copied()
        .filter(|&r| r >= ZERO_TOL)
        .fold(f64::NAN, f64::min);
    let (cluster_nyquist_share, cluster_edge_share, softest_non_nyquist, acoustic_ratio) = if modes.is_empty()
    {
        (None, None, None, None)
    } else {
        let low = &modes[..(D + nq).min(modes.len())];
        let share = low.iter().map(|m| m.nyquist_share).sum::<f64>() / nq as f64;
        let edge = low.iter().map(|m| m.edge_share).sum::<f64>() / nq as f64;
        let soft = modes
            .iter()
            .filter(|m| !m.nyquist && m.k > 0.0 && m.ratio >= ZERO_TOL)
            .map(|m| (m.ratio, m.k))
            .fold(None, |acc: Option<(f64, f64)>, x| match acc {
                Some(a) if a.0 <= x.0 => Some(a),
                _ => Some(x),
            });
        let k1 = 2.0 * std::f64::consts::PI / spec.lattice.n as f64;
        let ac = modes
            .iter()
            .filter(|m| (m.k - k1).abs() < 1e-9)
            .map(|m| m.ratio)
            .fold(None, |acc: Option<f64>, x| Some(acc.map_or(x, |a| a.min(x))));
        (Some(share), Some(edge), soft, ac)
    };
    let bloch_vs_full = (spec.lattice.jitter == 0.0 && sp.symmetric).then(|| {
        let col: Vec<Mat<D>> = (0..model.len())
            .map(|m| Mat::<D>::from_fn(|a, b| k[(m * D + a, b)]))
            .collect();
        let sym = BlochSymbol::from_blocks(&model, 0, &col);
        let bs = bloch_lattice_spectrum(&sym, spec.lattice.n);
        bs.iter()
            .zip(&sp.eigenvalues)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / sp.lambda_max
    });
    let zero_mode_gradient_ratio = match &sp.vectors {
        Some(u) if zero > 0 => {
            let grad_norm = |col: usize| -> f64 {
                let phi: Vec<Vect<D>> = (0..model.len())
                    .map(|p| Vect::<D>::from_fn(|a, _| u[(p * D + a, col)]))
                    .collect();
                let mut l = vec![Mat::<D>::zeros(); model.len()];
                model.reference_operator().velocity_gradient(&phi, &mut l);
                l.iter().map(|m| m.norm_squared()).sum::<f64>().sqrt()
            };
            let top = grad_norm(u.ncols() - 1);
            Some((0..zero).map(grad_norm).fold(0.0, f64::max) / top)
        }
        _ => None,
    };
    Ok(CaseResult {
        spec: *spec,
        particles: model.len(),
        dof: model.dof(),
        mean_neighbours: model.mean_neighbours(),
        fallbacks: model.fallbacks(),
        asymmetry: sp.asymmetry,
        symmetric: sp.symmetric,
        lambda_max: sp.lambda_max,
        min_ratio: sp.min_ratio(),
        imag_max_ratio: sp.imag_max_ratio(),
        negative: sp.negative(),
        complex: sp.complex(),
        zero,
        spurious: zero.saturating_sub(D),
        ratios,
        softest_nonzero_ratio,
        cluster,
        after_cluster,
        cluster_nyquist_share,
        cluster_edge_share,
        softest_non_nyquist,
        acoustic_ratio,
        residual: model.equilibrium_residual(),
        fd_vs_analytic,
        bloch_vs_full,
        zero_mode_gradient_ratio,
        modes,
        assembly_s,
        eigen_s,
    })
}

/// One Bloch analysis (regular lattice, infinite-lattice symbol).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlochSpec {
    /// Dimension.
    pub dim: usize,
    /// `h / dx`.
    pub eta: f64,
    /// Operator variant.
    pub variant: Variant,
    /// Pre-stress.
    pub prestress: Prestress,
    /// Hourglass coefficient (stabilised variant only).
    pub alpha: f64,
    /// Volume model.
    pub volume: VolumeModel,
}

impl BlochSpec {
    /// A Bloch analysis with continuity volumes and the default hourglass coefficient.
    pub fn new(dim: usize, eta: f64, variant: Variant, prestress: Prestress) -> Self {
        BlochSpec {
            dim,
            eta,
            variant,
            prestress,
            alpha: HOURGLASS_ALPHA,
            volume: VolumeModel::Continuity,
        }
    }
}

/// A dispersion point `(|k| dx, omega_L / (c_L k), omega_S / (c_S k))` (shear `None` in 1D).
pub type CurvePoint = (f64, f64, Option<f64>);

/// The result of a Bloch analysis.
#[derive(Clone, Debug)]
pub struct BlochResult {
    /// What was analysed.
    pub spec: BlochSpec,
    /// Particles per side of the periodic box the block column was computed on.
    pub box_n: usize,
    /// Stencil radius of `K` (largest offset with a non-zero block), in `dx`.
    pub extent: f64,
    /// Per direction (name, points `(|k| dx, omega_L / (c_L k), omega_S / (c_S k))`; the
    /// shear ratio is `None` in 1D). A negative `omega^2` gives a negative ratio
    /// `-sqrt(-omega^2) / (c k)`.
    pub curves: Vec<(String, Vec<CurvePoint>)>,
    /// `omega_L / (c_L k) - 1` and `omega_S / (c_S k) - 1` at `k dx = LONG_WAVE_KDX` along
    /// `x` (shear `None` in 1D).
    pub long_wave: (f64, Option<f64>),
    /// Smallest `omega^2` over the Brillouin zone (grid over `[0, pi/dx]^D`, `k = 0` left out).
    pub bz_min: f64,
    /// Where (`k dx` components).
    pub bz_min_k: Vec<f64>,
    /// Largest `omega^2` over the zone.
    pub bz_max: f64,
    /// Share of the grid points with `omega^2 < -NEGATIVE_TOL bz_max`.
    pub bz_negative_fraction: f64,
    /// Smallest `omega^2 / (c_S k)^2` over the zone (negative: unstable; near zero: a
    /// near-zero-energy wave), and where (`k dx`).
    pub bz_softening: (f64, Vec<f64>),
    /// Largest `omega^2` on the zone-edge line `k = (pi/dx, t, 0..)`, `t` in `[0, pi/dx]`,
    /// over `bz_max` (D >= 2; the line is soft when the alternating moments of the gradient
    /// weights nearly vanish).
    pub edge_band: Option<f64>,
    /// Largest `|Im D(k)|` over the scan, over `bz_max` (zero on a centrosymmetric lattice).
    pub imag_rel: f64,
    /// 2D: `((kx dx, ky dx), omega^2_min / bz_max)` over the scanned quarter zone.
    pub map: Vec<((f64, f64), f64)>,
    /// Wall seconds.
    pub seconds: f64,
}

/// Side of the periodic box of the Bloch analyses: larger than twice the `6 h` stencil.
pub fn bloch_box(eta: f64) -> usize {
    2 * (6.0 * eta).ceil() as usize + 2
}

/// Run one Bloch analysis.
pub fn run_bloch(spec: &BlochSpec) -> Result<BlochResult, String> {
    match spec.dim {
        1 => run_bloch_d::<1>(spec),
        2 => run_bloch_d::<2>(spec),
        3 => run_bloch_d::<3>(spec),
        d => Err(format!("dimension {d} is not supported")),
    }
}

fn run_bloch_d<const D: usize>(spec: &BlochSpec) -> Result<BlochResult, String> {
    let t0 = Instant::now();
    let pi = std::f64::consts::PI;
    let nb = bloch_box(spec.eta);
    let lat = periodic_lattice::<D>(LatticeSpec::regular(nb, spec.eta));
    let model = Model::with_alpha(lat, spec.variant, spec.prestress.sigma(), spec.volume, spec.alpha);
    let sym = BlochSymbol::from_model(&model, 0);
    if sym.extent >= 0.5 * sym.box_len - 1e-9 {
        return Err(format!(
            "Bloch box of {nb} dx too small for a stencil of {} dx",
            sym.extent
        ));
    }
    let ratio = |w2: f64, c: f64, k: f64| -> f64 {
        if w2 >= 0.0 {
            w2.sqrt() / (c * k)
        } else {
            -(-w2).sqrt() / (c * k)
        }
    };
    let mut directions: Vec<(String, Vect<D>, f64)> = vec![("x".into(), unit::<D>(1), pi)];
    if D >= 2 {
        let name = if D == 2 { "diagonal [11]" } else { "diagonal [111]" };
        directions.push((name.into(), unit::<D>(D), pi * (D as f64).sqrt()));
    }
    let npts = 32;
    let curves = directions
        .iter()
        .map(|(name, dir, kmax)| {
            let pts = (1..=npts)
                .map(|j| {
                    let kk = kmax * j as f64 / npts as f64;
                    let b = sym.at(&(dir * kk));
                    let rl = ratio(b.omega2_l, c_l(), kk);
                    let rs = (D >= 2).then(|| ratio(b.omega2_s[0], c_s(), kk));
                    (kk * DX, rl, rs)
                })
                .collect();
            (name.clone(), pts)
        })
        .collect();
    let kl = LONG_WAVE_KDX / DX;
    let b = sym.at(&(unit::<D>(1) * kl));
    let long_wave = (
        ratio(b.omega2_l, c_l(), kl) - 1.0,
        (D >= 2).then(|| ratio(b.omega2_s[0], c_s(), kl) - 1.0),
    );
    // Brillouin-zone scan over [0, pi]^D (the lattice and the pre-stress are symmetric under
    // reflections, so this quarter/octant holds every value).
    let ng: usize = match D {
        1 => 256,
        2 => 64,
        _ => 16,
    };
    let total = (ng + 1).pow(D as u32);
    let pts: Vec<(Vect<D>, BlochPoint)> = (1..total)
        .into_par_iter()
        .map(|flat| {
            let mut k = Vect::<D>::zeros();
            let mut rem = flat;
            for a in 0..D {
                k[a] = pi / DX * (rem % (ng + 1)) as f64 / ng as f64;
                rem /= ng + 1;
            }
            (k, sym.at(&k))
        })
        .collect();
    let bz_max = pts
        .iter()
        .map(|(_, b)| b.omega2_l.max(b.omega2_s[0]).max(b.omega2_s[1].max(f64::MIN)))
        .fold(0.0, f64::max);
    let (mut bz_min, mut bz_min_k) = (f64::INFINITY, Vect::<D>::zeros());
    let mut neg = 0usize;
    let mut imag = 0.0f64;
    let (mut soft, mut soft_k) = (f64::INFINITY, Vect::<D>::zeros());
    for (k, b) in &pts {
        if b.omega2_min < bz_min {
            bz_min = b.omega2_min;
            bz_min_k = *k;
        }
        let r = b.omega2_min / (c_s() * c_s() * k.norm_squared());
        if r < soft {
            soft = r;
            soft_k = *k;
        }
        if b.omega2_min < -NEGATIVE_TOL * bz_max {
            neg += 1;
        }
        imag = imag.max(b.imag);
    }
    let edge_band = (D >= 2).then(|| {
        (0..=ng)
            .map(|j| {
                let mut k = Vect::<D>::zeros();
                k[0] = pi / DX;
                k[1] = pi / DX * j as f64 / ng as f64;
                let (re, _) = sym.matrix(&k);
                let (vals, _) = sym_eigen(&((re + re.transpose()) * 0.5));
                vals[D - 1]
            })
            .fold(0.0, f64::max)
            / bz_max
    });
    let map = if D == 2 {
        pts.iter()
            .map(|(k, b)| ((k[0] * DX, k[1] * DX), b.omega2_min / bz_max))
            .collect()
    } else {
        Vec::new()
    };
    Ok(BlochResult {
        spec: *spec,
        box_n: nb,
        extent: sym.extent / DX,
        curves,
        long_wave,
        bz_min,
        bz_min_k: (0..D).map(|a| bz_min_k[a] * DX).collect(),
        bz_max,
        bz_negative_fraction: neg as f64 / pts.len() as f64,
        bz_softening: (soft, (0..D).map(|a| soft_k[a] * DX).collect()),
        edge_band,
        imag_rel: imag / bz_max,
        map,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// `(1, 1, .., 1, 0, ..) / sqrt(m)` with `m` ones.
fn unit<const D: usize>(m: usize) -> Vect<D> {
    let m = m.clamp(1, D);
    Vect::<D>::from_fn(|a, _| if a < m { 1.0 / (m as f64).sqrt() } else { 0.0 })
}
