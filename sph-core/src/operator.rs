//! The corrected gradient operator and its adjoint (paper eq. 7-11 and 15-16, METHOD.md §5).
//!
//! For particle `i` (gather: the kernel is `i`'s own) with `d = x_j - x_i`, `W_ij = W_i(d)` and
//! sums over every `j` in `i`'s support, `j = i` included:
//!
//! ```text
//! A_i = sum_j V_j [ W_ij        d^T W_ij      ]      (eq. 9, with the index typo fixed)
//!                 [ grad W_ij   grad W_ij d^T ]
//! [w_ij ; g_ij] = A_i^{-1} [W_ij ; grad W_ij]         (eq. 10-11, applying B = A^{-1})
//! ```
//!
//! so that `f_i ~ sum_j V_j f_j w_ij` and `grad f_i ~ sum_j V_j f_j g_ij`, exactly for linear
//! `f`. The operator stores, per pair, the volume-weighted weights `V_j w_ij` and `V_j g_ij`,
//! so that
//!
//! * `gradient(f)_i = sum_j f_j (V_j g_ij)`,
//! * `velocity_gradient(v)_i = L_i = sum_j v_j (V_j g_ij)^T` (eq. 15),
//! * `apply_transpose(S)_n = sum_{i : n in N(i)} S_i (V_n g_in)`, the exact adjoint:
//!   `sum_i S_i : L_i(v) = sum_n v_n . apply_transpose(S)_n`. The variational force (eq. 16)
//!   is `F_n = -apply_transpose(V sigma)_n`.
//!
//! `A_i` is inverted by its Schur complement on the `D x D` block `M = sum V grad W d^T`, which
//! keeps everything in fixed-size `D x D` algebra.
//!
//! Conditioning: `A_i` is made dimensionless (`d` scaled by `l_i = det(G_i)^{-1/D}`), and its
//! reciprocal 1-norm condition number `rcond_i = 1 / (|A| |A^{-1}|)` is computed exactly (a
//! closed-form block inverse). Below `OperatorConfig::rcond_threshold` the particle falls back:
//! `fpm` to `gradient-only` if `M` alone is well conditioned, else to `none`;
//! `gradient-only` to `none`. Every fallback is counted (`Fallbacks`). All three variants
//! satisfy `sum_j V_j g_ij = 0` exactly (the self pair closes the sum), so linear momentum is
//! conserved whatever the fallback.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::domain::Domain;
use crate::kernel::{KernelShape, TensorKernel};
use crate::linalg::{self, Mat, Vect};
use crate::neighbours::NeighbourList;

/// The gradient correction (METHOD.md §5.1-5.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Correction {
    /// The paper's `(D+1) x (D+1)` consistency-restoring correction (Liu & Liu 2006):
    /// exact values and gradients of linear fields.
    Fpm,
    /// The `D x D` Randles-Libersky / Bonet-Lok matrix applied to differences: exact
    /// gradients of linear fields; values by Shepard normalisation.
    GradientOnly,
    /// Plain SPH: gradient of differences `sum_j V_j (f_j - f_i) grad_i W_ij`, values
    /// `sum_j V_j f_j W_ij`.
    None,
}

impl Correction {
    /// All variants, for studies.
    pub const ALL: [Correction; 3] = [Correction::Fpm, Correction::GradientOnly, Correction::None];

    /// The name used in case files and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Fpm => "fpm",
            Self::GradientOnly => "gradient-only",
            Self::None => "none",
        }
    }
}

/// Settings of the operator build.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorConfig {
    /// Which correction.
    pub correction: Correction,
    /// Reciprocal condition number below which a particle's correction falls back
    /// (default `1e-4`: a well-posed neighbourhood has `rcond ~ 0.1`, a collinear or lone
    /// one has `rcond < 1e-15`).
    #[serde(default = "default_rcond")]
    pub rcond_threshold: f64,
}

fn default_rcond() -> f64 {
    1e-4
}

impl Default for OperatorConfig {
    fn default() -> Self {
        Self {
            correction: Correction::Fpm,
            rcond_threshold: default_rcond(),
        }
    }
}

/// What each particle's weights were actually built with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Applied {
    /// The requested variant.
    #[default]
    Requested = 0,
    /// Fell back to `gradient-only`.
    GradientOnly = 1,
    /// Fell back to `none`.
    Plain = 2,
}

/// Fallback counts of one build.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fallbacks {
    /// Particles that fell back to `gradient-only`.
    pub to_gradient_only: usize,
    /// Particles that fell back to plain SPH.
    pub to_none: usize,
}

impl Fallbacks {
    /// Total number of particles that fell back.
    pub fn total(&self) -> usize {
        self.to_gradient_only + self.to_none
    }
}

/// The corrected operator over the gather lists of a particle set.
#[derive(Clone, Debug, Default)]
pub struct CorrectedOperator<const D: usize> {
    /// The neighbour lists the pair arrays follow.
    pub nl: NeighbourList,
    /// Requested variant.
    pub config: OperatorConfig,
    /// `V_j w_ij` per pair (value weights).
    pub wv: Vec<f64>,
    /// `V_j g_ij` per pair (gradient weights).
    pub gv: Vec<Vect<D>>,
    /// `G_i = sum_j |V_j g_ij|` per particle, the norm of its gradient weights, summed in pair
    /// order while they are in cache (the time step's operator length, METHOD.md §7.5).
    pub gnorm: Vec<f64>,
    /// Reciprocal condition number of each particle's (scaled) correction matrix.
    pub rcond: Vec<f64>,
    /// What each particle's weights were built with.
    pub applied: Vec<Applied>,
    /// Fallback counts.
    pub fallbacks: Fallbacks,
}

/// Per-pair moment sums of one particle (the blocks of `A_i`).
struct Moments<const D: usize> {
    a: f64,
    b: Vect<D>,
    c: Vect<D>,
    m: Mat<D>,
}

impl<const D: usize> CorrectedOperator<D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.nl.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.nl.is_empty()
    }

    /// Build the operator on neighbour lists `nl` (taken over; see `CorrectedOperator::nl`),
    /// positions `x`, volumes `vol` and per-particle tensor kernels.
    pub fn build<K: KernelShape>(
        nl: NeighbourList,
        x: &[Vect<D>],
        vol: &[f64],
        kernels: &[TensorKernel<D>],
        kernel: &K,
        domain: &Domain<D>,
        config: OperatorConfig,
    ) -> Self {
        let mut op = Self {
            nl,
            config,
            ..Default::default()
        };
        op.rebuild(x, vol, kernels, kernel, domain);
        op
    }

    /// Recompute the weights on the current `self.nl`, reusing allocations.
    pub fn rebuild<K: KernelShape>(
        &mut self,
        x: &[Vect<D>],
        vol: &[f64],
        kernels: &[TensorKernel<D>],
        kernel: &K,
        domain: &Domain<D>,
    ) {
        let n = self.nl.len();
        let np = self.nl.pairs();
        self.wv.resize(np, 0.0);
        self.gv.resize(np, Vect::<D>::zeros());
        self.rcond.resize(n, 0.0);
        self.gnorm.resize(n, 0.0);
        self.applied.resize(n, Applied::Requested);
        let config = self.config;
        // Split the pair arrays at particle-chunk boundaries so chunks write disjoint slices.
        const CHUNK: usize = 256;
        let offsets = &self.nl.offsets;
        let js = &self.nl.j;
        let mut work = Vec::with_capacity(n.div_ceil(CHUNK));
        {
            let mut wv_rest: &mut [f64] = &mut self.wv;
            let mut gv_rest: &mut [Vect<D>] = &mut self.gv;
            let mut rc_rest: &mut [f64] = &mut self.rcond;
            let mut gn_rest: &mut [f64] = &mut self.gnorm;
            let mut ap_rest: &mut [Applied] = &mut self.applied;
            let mut lo = 0;
            while lo < n {
                let hi = (lo + CHUNK).min(n);
                let len = offsets[hi] - offsets[lo];
                let (w, wr) = std::mem::take(&mut wv_rest).split_at_mut(len);
                let (g, gr) = std::mem::take(&mut gv_rest).split_at_mut(len);
                let (r, rr) = std::mem::take(&mut rc_rest).split_at_mut(hi - lo);
                let (gn, gnr) = std::mem::take(&mut gn_rest).split_at_mut(hi - lo);
                let (a, ar) = std::mem::take(&mut ap_rest).split_at_mut(hi - lo);
                wv_rest = wr;
                gv_rest = gr;
                rc_rest = rr;
                gn_rest = gnr;
                ap_rest = ar;
                work.push((lo, hi, w, g, r, gn, a));
                lo = hi;
            }
        }
        work.into_par_iter().for_each(|(lo, hi, w, g, r, gn, a)| {
            let chunk = Chunk {
                lo,
                hi,
                w,
                g,
                r,
                gn,
                a,
            };
            let ctx = BuildContext {
                offsets,
                js,
                x,
                vol,
                kernels,
                kernel,
                domain,
                config: &config,
            };
            build_chunk_dispatch(&ctx, chunk);
        });
        let mut fb = Fallbacks::default();
        for a in &self.applied {
            match a {
                Applied::Requested => {}
                Applied::GradientOnly => fb.to_gradient_only += 1,
                Applied::Plain => fb.to_none += 1,
            }
        }
        self.fallbacks = fb;
    }

    /// Corrected interpolation of a scalar field: `f_i ~ sum_j (V_j w_ij) f_j`.
    pub fn interpolate(&self, f: &[f64], out: &mut [f64]) {
        let nl = &self.nl;
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let mut s = 0.0;
            for p in nl.offsets[i]..nl.offsets[i + 1] {
                s += self.wv[p] * f[nl.j[p] as usize];
            }
            *o = s;
        });
    }

    /// Corrected gradient of a scalar field: `grad f_i ~ sum_j f_j (V_j g_ij)` (eq. 11).
    pub fn gradient(&self, f: &[f64], out: &mut [Vect<D>]) {
        let nl = &self.nl;
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let mut s = Vect::<D>::zeros();
            for p in nl.offsets[i]..nl.offsets[i + 1] {
                s += self.gv[p] * f[nl.j[p] as usize];
            }
            *o = s;
        });
    }

    /// Velocity gradient `L_i = sum_j v_j (V_j g_ij)^T`, `L_ab = dv_a/dx_b` (eq. 15).
    pub fn velocity_gradient(&self, v: &[Vect<D>], out: &mut [Mat<D>]) {
        let nl = &self.nl;
        assert_eq!(out.len(), nl.len());
        out.par_iter_mut().enumerate().for_each(|(i, o)| {
            let range = nl.offsets[i]..nl.offsets[i + 1];
            let mut s = Mat::<D>::zeros();
            for (&j, g) in nl.j[range.clone()].iter().zip(&self.gv[range]) {
                let vj = &v[j as usize];
                // `s += v_j g^T`, element by element (nalgebra's `ger` arithmetic).
                for b in 0..D {
                    for a in 0..D {
                        s[(a, b)] += vj[a] * g[b];
                    }
                }
            }
            *o = s;
        });
    }

    /// `velocity_gradient` of two velocity fields in one pass over the pairs (each output
    /// bit-identical to its own `velocity_gradient`; the pair data are read once).
    pub fn velocity_gradient2(
        &self,
        va: &[Vect<D>],
        vb: &[Vect<D>],
        out_a: &mut [Mat<D>],
        out_b: &mut [Mat<D>],
    ) {
        let nl = &self.nl;
        assert_eq!(out_a.len(), nl.len());
        assert_eq!(out_b.len(), nl.len());
        out_a
            .par_iter_mut()
            .zip(out_b.par_iter_mut())
            .enumerate()
            .for_each(|(i, (oa, ob))| {
                let range = nl.offsets[i]..nl.offsets[i + 1];
                let mut sa = Mat::<D>::zeros();
                let mut sb = Mat::<D>::zeros();
                for (&j, g) in nl.j[range.clone()].iter().zip(&self.gv[range]) {
                    let (xa, xb) = (&va[j as usize], &vb[j as usize]);
                    for b in 0..D {
                        for a in 0..D {
                            sa[(a, b)] += xa[a] * g[b];
                            sb[(a, b)] += xb[a] * g[b];
                        }
                    }
                }
                *oa = sa;
                *ob = sb;
            });
    }

    /// The adjoint of `velocity_gradient`: `out_n = sum_{i : n in N(i)} S_i (V_n g_in)`.
    /// With `S_i = V_i sigma_i` the variational force is `F_n = -out_n` (eq. 16).
    ///
    /// Every `out_n` is the sum of its terms `S_i (V_n g_in)` taken in increasing order of the
    /// owner `i`, whatever the number of threads. The particles are split into one contiguous
    /// band per thread. A band scatters the terms of its own owners onto its own particles,
    /// streaming through `gv` in pair order; a particle with owners in earlier (later) bands
    /// first (then) gathers those terms along its transposed list, so each sum still runs
    /// through its owners in increasing order and the result does not depend on the split.
    pub fn apply_transpose(&self, s: &[Mat<D>], out: &mut [Vect<D>]) {
        let nl = &self.nl;
        let n = nl.len();
        assert_eq!(out.len(), n);
        assert_eq!(s.len(), n);
        let term = |t: usize| s[nl.t_owner[t] as usize] * self.gv[nl.t_pair[t] as usize];
        let bands = rayon::current_num_threads().clamp(1, n.div_ceil(1024).max(1));
        if bands == 1 {
            out.fill(Vect::<D>::zeros());
            for (i, si) in s.iter().enumerate() {
                let range = nl.offsets[i]..nl.offsets[i + 1];
                for (&j, g) in nl.j[range.clone()].iter().zip(&self.gv[range]) {
                    out[j as usize] += si * g;
                }
            }
            return;
        }
        let mut slices = Vec::with_capacity(bands);
        let mut rest: &mut [Vect<D>] = out;
        for b in 0..bands {
            let (lo, hi) = (b * n / bands, (b + 1) * n / bands);
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(hi - lo);
            slices.push((lo, hi, head));
            rest = tail;
        }
        slices.into_par_iter().for_each(|(lo, hi, out)| {
            let len = hi - lo;
            // Terms of owners in earlier bands (they come first in each sum).
            out.fill(Vect::<D>::zeros());
            for (m, o) in (lo..hi).zip(out.iter_mut()) {
                for t in nl.t_offsets[m]..nl.t_offsets[m + 1] {
                    if nl.t_owner[t] as usize >= lo {
                        break;
                    }
                    *o += term(t);
                }
            }
            // The band's own owners, scattered in pair order; targets outside the band go to
            // a sink slot (a select, not a branch).
            let mut sink = Vect::<D>::zeros();
            for i in lo..hi {
                let si = &s[i];
                let range = nl.offsets[i]..nl.offsets[i + 1];
                for (&j, g) in nl.j[range.clone()].iter().zip(&self.gv[range]) {
                    let k = (j as usize).wrapping_sub(lo);
                    let target = if k < len { &mut out[k] } else { &mut sink };
                    *target += si * g;
                }
            }
            // Terms of owners in later bands.
            for (m, o) in (lo..hi).zip(out.iter_mut()) {
                let (a, b) = (nl.t_offsets[m], nl.t_offsets[m + 1]);
                if a < b && nl.t_owner[b - 1] as usize >= hi {
                    let first = a + nl.t_owner[a..b].partition_point(|&i| (i as usize) < hi);
                    for t in first..b {
                        *o += term(t);
                    }
                }
            }
        });
    }
}

/// Shared inputs of the per-particle builds.
struct BuildContext<'a, K: KernelShape, const D: usize> {
    offsets: &'a [usize],
    js: &'a [u32],
    x: &'a [Vect<D>],
    vol: &'a [f64],
    kernels: &'a [TensorKernel<D>],
    kernel: &'a K,
    domain: &'a Domain<D>,
    config: &'a OperatorConfig,
}

/// One chunk of particles `lo..hi` and its output slices.
struct Chunk<'a, const D: usize> {
    lo: usize,
    hi: usize,
    w: &'a mut [f64],
    g: &'a mut [Vect<D>],
    r: &'a mut [f64],
    gn: &'a mut [f64],
    a: &'a mut [Applied],
}

/// Build one chunk, with the AVX2 code path where the CPU has it (the same IEEE operations,
/// so the same bits, on four lanes instead of two).
fn build_chunk_dispatch<K: KernelShape, const D: usize>(ctx: &BuildContext<'_, K, D>, chunk: Chunk<'_, D>) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            unsafe { build_chunk_avx2(ctx, chunk) };
            return;
        }
    }
    build_chunk(ctx, chunk);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn build_chunk_avx2<K: KernelShape, const D: usize>(
    ctx: &BuildContext<'_, K, D>,
    chunk: Chunk<'_, D>,
) {
    build_chunk(ctx, chunk);
}

#[inline(always)]
fn build_chunk<K: KernelShape, const D: usize>(ctx: &BuildContext<'_, K, D>, chunk: Chunk<'_, D>) {
    let Chunk {
        lo,
        hi,
        w,
        g,
        r,
        gn,
        a,
    } = chunk;
    let offsets = ctx.offsets;
    let base = offsets[lo];
    let mut blocks = Vec::new();
    for i in lo..hi {
        let s = offsets[i] - base;
        let e = offsets[i + 1] - base;
        let (rc, ap) = build_particle(
            i,
            &ctx.js[offsets[i]..offsets[i + 1]],
            ctx.x,
            ctx.vol,
            &ctx.kernels[i],
            ctx.kernel,
            ctx.domain,
            ctx.config,
            &mut w[s..e],
            &mut g[s..e],
            &mut blocks,
        );
        r[i - lo] = rc;
        a[i - lo] = ap;
        gn[i - lo] = g[s..e].iter().map(|v| v.norm()).sum();
    }
}

/// Pairs per block of the per-particle scratch (structure of arrays inside a block, so the
/// kernel and correction loops vectorise).
const LANES: usize = 4;

/// `LANES` pairs of one particle: separations, neighbour volumes, kernel values, gradients.
#[derive(Clone, Copy)]
struct PairBlock<const D: usize> {
    d: [[f64; LANES]; D],
    v: [f64; LANES],
    w: [f64; LANES],
    g: [[f64; LANES]; D],
}

impl<const D: usize> PairBlock<D> {
    const ZERO: Self = Self {
        d: [[0.0; LANES]; D],
        v: [0.0; LANES],
        w: [0.0; LANES],
        g: [[0.0; LANES]; D],
    };
}

/// `(M d)_a` with nalgebra's association (`(M_a0 d_0 + M_a1 d_1) + ...`).
#[inline(always)]
fn mat_vec_row<const D: usize>(m: &Mat<D>, a: usize, d: &[f64; D]) -> f64 {
    let mut s = m[(a, 0)] * d[0];
    for b in 1..D {
        s += m[(a, b)] * d[b];
    }
    s
}

/// `u . d` with nalgebra's association.
#[inline(always)]
fn dot_arr<const D: usize>(u: &[f64; D], d: &[f64; D]) -> f64 {
    let mut s = u[0] * d[0];
    for b in 1..D {
        s += u[b] * d[b];
    }
    s
}

/// Build the weights of particle `i` into `w`, `g` (its pair slices). Returns its rcond and
/// what was applied. `blocks` is scratch space.
///
/// The kernel evaluations and the `fpm` correction run over blocks of `LANES` pairs in
/// structure-of-arrays form (vectorised square roots and divisions); the moment sums run in
/// pair order. The arithmetic of every value is that of `TensorKernel::w_grad` and of the
/// nalgebra expressions it replaces, so the weights are unchanged to the bit.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn build_particle<K: KernelShape, const D: usize>(
    i: usize,
    js: &[u32],
    x: &[Vect<D>],
    vol: &[f64],
    tk: &TensorKernel<D>,
    kernel: &K,
    domain: &Domain<D>,
    config: &OperatorConfig,
    w: &mut [f64],
    g: &mut [Vect<D>],
    blocks: &mut Vec<PairBlock<D>>,
) -> (f64, Applied) {
    let nk = js.len();
    let xi = x[i];
    // Gather the separations and volumes (padding lanes: d = 0, V = 0, never read back).
    let nb = nk.div_ceil(LANES);
    if blocks.len() < nb {
        blocks.resize(nb, PairBlock::ZERO);
    }
    let blocks = &mut blocks[..nb];
    if let Some(last) = blocks.last_mut() {
        *last = PairBlock::ZERO;
    }
    let open = domain.is_open();
    let mut self_slot = usize::MAX;
    for (k, &j) in js.iter().enumerate() {
        let j = j as usize;
        if j == i {
            self_slot = k;
        }
        let d = if open { x[j] - xi } else { domain.delta(&xi, &x[j]) };
        let blk = &mut blocks[k / LANES];
        let l = k % LANES;
        for a in 0..D {
            blk.d[a][l] = d[a];
        }
        blk.v[l] = vol[j];
    }
    // Kernel values and gradients (`TensorKernel::w_grad`, lane by lane).
    let metric = &tk.metric;
    let norm = tk.norm;
    for blk in blocks.iter_mut() {
        for l in 0..LANES {
            let d: [f64; D] = std::array::from_fn(|a| blk.d[a][l]);
            let mr: [f64; D] = std::array::from_fn(|a| mat_vec_row(metric, a, &d));
            let q = dot_arr(&d, &mr).sqrt();
            let (p, dp) = kernel.phi_dphi(q);
            let pos = q > 0.0;
            let f = norm * dp / q;
            for a in 0..D {
                blk.g[a][l] = if pos { mr[a] * f } else { 0.0 };
            }
            blk.w[l] = norm * p;
        }
    }
    // The moments of A_i, in pair order.
    let mut mo = Moments {
        a: 0.0,
        b: Vect::<D>::zeros(),
        c: Vect::<D>::zeros(),
        m: Mat::<D>::zeros(),
    };
    for (k, blk) in blocks.iter().enumerate() {
        for l in 0..LANES.min(nk - k * LANES) {
            let (vj, wk) = (blk.v[l], blk.w[l]);
            mo.a += vj * wk;
            let vw = vj * wk;
            for a in 0..D {
                mo.b[a] += blk.d[a][l] * vw;
                mo.c[a] += blk.g[a][l] * vj;
            }
            for b in 0..D {
                let vd = vj * blk.d[b][l];
                for a in 0..D {
                    mo.m[(a, b)] += vd * blk.g[a][l];
                }
            }
        }
    }
    // Characteristic length for the dimensionless condition number.
    let l = 1.0 / (tk.norm.abs()).powf(1.0 / D as f64);
    let minv = linalg::inverse(&mo.m);
    let rc_m = minv.as_ref().map_or(0.0, |mi| rcond_dd(&mo.m, mi));
    let mut applied = Applied::Requested;
    let mut rcond = rc_m;
    let mut variant = config.correction;
    if variant == Correction::Fpm {
        rcond = match &minv {
            Some(mi) => rcond_full(&mo, mi, l),
            None => 0.0,
        };
        if rcond < config.rcond_threshold {
            if rc_m >= config.rcond_threshold {
                variant = Correction::GradientOnly;
                applied = Applied::GradientOnly;
            } else {
                variant = Correction::None;
                applied = Applied::Plain;
            }
        }
    } else if variant == Correction::GradientOnly && rc_m < config.rcond_threshold {
        variant = Correction::None;
        applied = Applied::Plain;
    }
    // Second pass: corrected, volume-weighted weights.
    match variant {
        Correction::Fpm => {
            let mi = minv.expect("checked by rcond");
            // Schur complement of M in A: s = a - b^T M^{-1} c.
            let u = mi.transpose() * mo.b; // (b^T M^{-1})^T
            let z = mi * mo.c; // M^{-1} c
            let schur = mo.a - mo.b.dot(&z);
            let inv_s = 1.0 / schur;
            let u: [f64; D] = std::array::from_fn(|a| u[a]);
            for blk in blocks.iter_mut() {
                for l in 0..LANES {
                    let gk: [f64; D] = std::array::from_fn(|a| blk.g[a][l]);
                    let wk = (blk.w[l] - dot_arr(&u, &gk)) * inv_s;
                    let vj = blk.v[l];
                    for a in 0..D {
                        blk.g[a][l] = (mat_vec_row(&mi, a, &gk) - z[a] * wk) * vj;
                    }
                    blk.w[l] = vj * wk;
                }
            }
            for (k, (w, g)) in w.iter_mut().zip(g.iter_mut()).enumerate() {
                let blk = &blocks[k / LANES];
                let l = k % LANES;
                *w = blk.w[l];
                *g = Vect::<D>::from_fn(|a, _| blk.g[a][l]);
            }
        }
        Correction::GradientOnly | Correction::None => {
            for (k, (w, g)) in w.iter_mut().zip(g.iter_mut()).enumerate() {
                let blk = &blocks[k / LANES];
                let l = k % LANES;
                *w = blk.w[l];
                *g = Vect::<D>::from_fn(|a, _| blk.g[a][l]);
            }
            let mi = if variant == Correction::GradientOnly {
                minv.expect("checked by rcond")
            } else {
                // Plain SPH: g_ij = grad_i W(x_i - x_j) = -grad W(d).
                -Mat::<D>::identity()
            };
            let shepard = if variant == Correction::GradientOnly && mo.a > 0.0 {
                1.0 / mo.a
            } else {
                1.0
            };
            let mut sum = Vect::<D>::zeros();
            for (k, &j) in js.iter().enumerate() {
                let vj = vol[j as usize];
                w[k] *= vj * shepard;
                g[k] = (mi * g[k]) * vj;
                sum += g[k];
            }
            // Difference form: the self pair closes sum_j V_j g_ij = 0.
            if self_slot != usize::MAX {
                g[self_slot] -= sum;
            }
        }
    }
    (rcond, applied)
}

/// Column-sum (1-) norm of a `D x D` matrix.
#[inline]
fn norm1<const D: usize>(m: &Mat<D>) -> f64 {
    (0..D)
        .map(|c| (0..D).map(|r| m[(r, c)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Reciprocal 1-norm condition number of `M` given its inverse.
#[inline]
fn rcond_dd<const D: usize>(m: &Mat<D>, mi: &Mat<D>) -> f64 {
    let r = 1.0 / (norm1(m) * norm1(mi));
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

/// Reciprocal 1-norm condition number of the dimensionless `(D+1) x (D+1)` matrix
/// `[[a, b^T/l], [l c, M]]`, with its inverse written by blocks
/// `[[1/s, -u^T/(l s)], [-l z/s, M^{-1} + z u^T/s]]`, `u = M^{-T} b`, `z = M^{-1} c`.
fn rcond_full<const D: usize>(mo: &Moments<D>, mi: &Mat<D>, l: f64) -> f64 {
    let z = mi * mo.c;
    let u = mi.transpose() * mo.b;
    let s = mo.a - mo.b.dot(&z);
    if s == 0.0 || !s.is_finite() {
        return 0.0;
    }
    // |A|_1: column 0 = |a| + l |c|_1; column k = |b_k|/l + |M col k|_1.
    let mut na = mo.a.abs() + l * mo.c.iter().map(|v| v.abs()).sum::<f64>();
    for k in 0..D {
        let col: f64 = (0..D).map(|r| mo.m[(r, k)].abs()).sum();
        na = na.max(mo.b[k].abs() / l + col);
    }
    // |A^{-1}|_1.
    let mut ni = (1.0 / s).abs() + (l / s.abs()) * z.iter().map(|v| v.abs()).sum::<f64>();
    for k in 0..D {
        let top = (u[k] / (l * s)).abs();
        let col: f64 = (0..D).map(|r| (mi[(r, k)] + z[r] * u[k] / s).abs()).sum();
        ni = ni.max(top + col);
    }
    let r = 1.0 / (na * ni);
    if r.is_finite() {
        r
    } else {
        0.0
    }
}

/// Convenience: neighbour search plus operator build for positions `x`, volumes `vol` and
/// smoothing tensors `g`, with the cubic spline.
pub fn build_from_tensors<const D: usize>(
    x: &[Vect<D>],
    vol: &[f64],
    g: &[Mat<D>],
    domain: &Domain<D>,
    config: OperatorConfig,
) -> CorrectedOperator<D> {
    let k = crate::kernel::CubicSpline;
    let kernels: Vec<TensorKernel<D>> = g.iter().map(|g| TensorKernel::new(&k, g)).collect();
    let metric: Vec<Mat<D>> = kernels.iter().map(|t| t.metric).collect();
    let radius: Vec<f64> = g.iter().map(crate::smoothing::search_radius).collect();
    let nl = NeighbourList::build(x, &metric, &radius, domain);
    CorrectedOperator::build(nl, x, vol, &kernels, &k, domain, config)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testsets::{box_set, Distribution, ParticleSet, PointClass};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn op_for<const D: usize>(set: &ParticleSet<D>, c: Correction) -> CorrectedOperator<D> {
        build_from_tensors(
            &set.x,
            &set.vol,
            &set.g,
            &Domain::open(),
            OperatorConfig {
                correction: c,
                ..Default::default()
            },
        )
    }

    const DISTS: [Distribution; 3] = [
        Distribution::Lattice,
        Distribution::Jittered(0.3),
        Distribution::Anisotropic,
    ];

    /// `sum_j V_j g_ij = 0` and `sum_j V_j d g_ij^T = I` (and for values `sum V w = 1`,
    /// `sum V w d = 0`) on every particle, relative to the natural scales `1/h` and 1.
    fn fpm_identities<const D: usize>(n: usize) {
        for (s, dist) in DISTS.iter().enumerate() {
            let set = box_set::<D>(n, 1.3, *dist, s as u64 + 1);
            let op = op_for(&set, Correction::Fpm);
            assert_eq!(op.fallbacks.total(), 0, "{dist:?} D={D}");
            for i in 0..set.x.len() {
                let mut s0 = Vect::<D>::zeros();
                let mut s1 = Mat::<D>::zeros();
                let mut w0 = 0.0;
                let mut w1 = Vect::<D>::zeros();
                for p in op.nl.offsets[i]..op.nl.offsets[i + 1] {
                    let j = op.nl.j[p] as usize;
                    let d = set.x[j] - set.x[i];
                    s0 += op.gv[p];
                    s1 += op.gv[p] * d.transpose();
                    w0 += op.wv[p];
                    w1 += d * op.wv[p];
                }
                // d g^T summed: (sum V g d^T)^T; identity either way.
                assert!(
                    s0.norm() * set.h <= 1e-12,
                    "{dist:?} D={D} i={i}: sum V g = {}",
                    s0.norm()
                );
                assert!(
                    (s1 - Mat::<D>::identity()).norm() <= 1e-12,
                    "{dist:?} D={D} i={i}"
                );
                assert!((w0 - 1.0).abs() <= 1e-12);
                assert!(w1.norm() / set.h <= 1e-12);
            }
        }
    }

    #[test]
    fn fpm_zeroth_and_first_moment_identities_1d_2d_3d() {
        fpm_identities::<1>(40);
        fpm_identities::<2>(16);
        fpm_identities::<3>(8);
    }

    fn linear_reproduction<const D: usize>(n: usize, c: Correction) -> (f64, f64) {
        let mut worst = (0.0f64, 0.0f64);
        for (s, dist) in DISTS.iter().enumerate() {
            let set = box_set::<D>(n, 1.3, *dist, 10 + s as u64);
            let op = op_for(&set, c);
            let a = Vect::<D>::from_fn(|k, _| 0.7 - 0.4 * k as f64);
            let f: Vec<f64> = set.x.iter().map(|x| 1.5 + a.dot(x)).collect();
            let mut val = vec![0.0; f.len()];
            let mut grad = vec![Vect::<D>::zeros(); f.len()];
            op.interpolate(&f, &mut val);
            op.gradient(&f, &mut grad);
            for i in 0..f.len() {
                worst.0 = worst.0.max((val[i] - f[i]).abs() / f[i].abs());
                worst.1 = worst.1.max((grad[i] - a).norm() / a.norm());
            }
        }
        worst
    }

    #[test]
    fn fpm_reproduces_linear_fields_to_round_off() {
        for (v, g) in [
            linear_reproduction::<1>(40, Correction::Fpm),
            linear_reproduction::<2>(16, Correction::Fpm),
            linear_reproduction::<3>(8, Correction::Fpm),
        ] {
            assert!(v <= 1e-12 && g <= 1e-12, "value {v} gradient {g}");
        }
    }

    #[test]
    fn gradient_only_reproduces_linear_gradients() {
        let (_, g) = linear_reproduction::<2>(16, Correction::GradientOnly);
        assert!(g <= 1e-12, "gradient {g}");
        let (_, g) = linear_reproduction::<3>(8, Correction::GradientOnly);
        assert!(g <= 1e-12, "gradient {g}");
    }

    #[test]
    fn uncorrected_gradient_fails_near_free_surfaces() {
        // The size of the error of plain SPH on a linear field, by class (not hidden).
        let set = box_set::<2>(20, 1.3, Distribution::Lattice, 0);
        let op = op_for(&set, Correction::None);
        let a = Vect::<2>::new(1.0, -0.5);
        let f: Vec<f64> = set.x.iter().map(|x| a.dot(x)).collect();
        let mut grad = vec![Vect::<2>::zeros(); f.len()];
        op.gradient(&f, &mut grad);
        let (mut surf, mut inter) = (0.0f64, 0.0f64);
        for i in 0..f.len() {
            let e = (grad[i] - a).norm() / a.norm();
            match set.class[i] {
                PointClass::Interior => inter = inter.max(e),
                _ => surf = surf.max(e),
            }
        }
        eprintln!("none: linear gradient error interior {inter:.3e}, surface/corner {surf:.3e}");
        assert!(
            surf > 0.1,
            "plain SPH should be O(1) wrong at a free surface, got {surf}"
        );
        assert!(inter < surf);
    }

    fn adjoint_identity<const D: usize>(n: usize, c: Correction) {
        let mut rng = ChaCha8Rng::seed_from_u64(99);
        let set = box_set::<D>(n, 1.4, Distribution::Jittered(0.3), 5);
        let op = op_for(&set, c);
        let np = set.x.len();
        let v: Vec<Vect<D>> = (0..np)
            .map(|_| Vect::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0)))
            .collect();
        let s: Vec<Mat<D>> = (0..np)
            .map(|_| Mat::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0)))
            .collect();
        let mut l = vec![Mat::<D>::zeros(); np];
        let mut t = vec![Vect::<D>::zeros(); np];
        op.velocity_gradient(&v, &mut l);
        op.apply_transpose(&s, &mut t);
        let lhs: f64 = l.iter().zip(&s).map(|(a, b)| a.dot(b)).sum();
        let rhs: f64 = v.iter().zip(&t).map(|(a, b)| a.dot(b)).sum();
        let scale: f64 = l.iter().zip(&s).map(|(a, b)| a.norm() * b.norm()).sum();
        assert!((lhs - rhs).abs() <= 1e-13 * scale, "{c:?} D={D}: {lhs} vs {rhs}");
    }

    #[test]
    fn transpose_is_the_exact_adjoint_of_the_velocity_gradient() {
        for c in Correction::ALL {
            adjoint_identity::<1>(50, c);
            adjoint_identity::<2>(14, c);
            adjoint_identity::<3>(7, c);
        }
    }

    #[test]
    fn degenerate_neighbourhoods_fall_back_and_are_counted() {
        // A lone particle far from a collinear row in 2D.
        let mut x = vec![Vect::<2>::new(100.0, 100.0)];
        for k in 0..6 {
            x.push(Vect::<2>::new(k as f64 * 0.1, 0.0));
        }
        let vol = vec![0.01; x.len()];
        let g = vec![Mat::<2>::identity() / 0.13; x.len()];
        let op = build_from_tensors(&x, &vol, &g, &Domain::open(), OperatorConfig::default());
        assert_eq!(op.applied[0], Applied::Plain, "lone particle");
        assert_eq!(
            op.fallbacks.to_none,
            x.len(),
            "collinear row cannot be corrected in 2D"
        );
        // sum V g = 0 still holds, so momentum is conserved.
        for i in 0..x.len() {
            let s: Vect<2> = (op.nl.offsets[i]..op.nl.offsets[i + 1]).map(|p| op.gv[p]).sum();
            assert!(s.norm() < 1e-12);
        }
        let (x3, vol3, g3) = (x.clone(), vol.clone(), g.clone());
        let op = build_from_tensors(
            &x3,
            &vol3,
            &g3,
            &Domain::open(),
            OperatorConfig {
                correction: Correction::GradientOnly,
                ..Default::default()
            },
        );
        assert_eq!(op.fallbacks.to_none, x.len());
    }

    #[test]
    fn fused_velocity_gradient_equals_two_separate_ones() {
        let set = box_set::<3>(7, 1.3, Distribution::Jittered(0.3), 5);
        let op = op_for(&set, Correction::Fpm);
        let n = set.x.len();
        let va: Vec<Vect<3>> = set
            .x
            .iter()
            .map(|x| Vect::<3>::new(x[1].sin(), x[2] * x[0], -x[1]))
            .collect();
        let vb: Vec<Vect<3>> = set
            .x
            .iter()
            .map(|x| Vect::<3>::new(x[2], x[0].cos(), x[0] * x[1]))
            .collect();
        let (mut a1, mut b1) = (vec![Mat::<3>::zeros(); n], vec![Mat::<3>::zeros(); n]);
        let (mut a2, mut b2) = (vec![Mat::<3>::zeros(); n], vec![Mat::<3>::zeros(); n]);
        op.velocity_gradient(&va, &mut a1);
        op.velocity_gradient(&vb, &mut b1);
        op.velocity_gradient2(&va, &vb, &mut a2, &mut b2);
        assert_eq!(a1, a2);
        assert_eq!(b1, b2);
    }

    #[test]
    fn operator_is_independent_of_thread_count() {
        let set = box_set::<3>(12, 1.3, Distribution::Anisotropic, 4);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| op_for(&set, Correction::Fpm));
        let b = two.install(|| op_for(&set, Correction::Fpm));
        assert_eq!(a.wv, b.wv);
        assert_eq!(a.gv, b.gv);
        assert_eq!(a.gnorm, b.gnorm);
    }

    #[test]
    fn gradient_norm_is_the_pair_order_sum_of_the_weights_norms() {
        let set = box_set::<3>(10, 1.3, Distribution::Anisotropic, 7);
        for c in [Correction::Fpm, Correction::GradientOnly, Correction::None] {
            let op = op_for(&set, c);
            for i in 0..op.len() {
                let g: f64 = op.gv[op.nl.offsets[i]..op.nl.offsets[i + 1]]
                    .iter()
                    .map(|w| w.norm())
                    .sum();
                assert_eq!(op.gnorm[i].to_bits(), g.to_bits(), "particle {i}, {c:?}");
            }
        }
    }
}
