//! Setup helpers for the `sph-bench` criterion benchmarks: jittered lattices with mildly
//! anisotropic tensor smoothing, sized to a target neighbour count, plus the derived kernel
//! data and random fields the operator benchmarks apply.
//!
//! The sets are deterministic in their seed and Morton-ordered (as the solver orders its
//! particles), so every run benchmarks the same memory layout.
//!
//! The whole-step benchmarks (`benches/step.rs`) take their steel blocks from
//! [`impact_block`]: the same positions, scaled to a physical spacing, with a velocity field
//! that makes the block yield.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sph_core::kernel::{CubicSpline, TensorKernel};
use sph_core::linalg::{Mat, Vect};
use sph_core::neighbours::NeighbourList;
use sph_core::smoothing::search_radius;
use sph_core::{sfc, Domain, Particles};

/// `h / dx` in 2D: the M4 support `2h` then holds about 13 particles (`pi (2 eta)^2`).
pub const ETA_2D: f64 = 1.035;
/// `h / dx` in 3D: the M4 support `2h` then holds about 30 particles (`4/3 pi (2 eta)^3`).
pub const ETA_3D: f64 = 0.975;
/// Lattice jitter: each coordinate moves uniformly by up to `±JITTER dx`.
pub const JITTER: f64 = 0.25;
/// Amplitude of the random symmetric, trace-free perturbation of `G h` (aspect ratio of the
/// kernel ellipsoid up to about 1.3).
pub const ANISOTROPY: f64 = 0.08;

/// The smoothing ratio `h / dx` used for dimension `d`.
pub fn eta(d: usize) -> f64 {
    if d == 2 {
        ETA_2D
    } else {
        ETA_3D
    }
}

/// A benchmark particle set with everything the neighbour search and operator need.
#[derive(Clone, Debug)]
pub struct BenchSet<const D: usize> {
    /// Positions (Morton order).
    pub x: Vec<Vect<D>>,
    /// Volumes `dx^D`.
    pub vol: Vec<f64>,
    /// Smoothing tensors `G`.
    pub g: Vec<Mat<D>>,
    /// Precomputed tensor kernels of `g`.
    pub kernels: Vec<TensorKernel<D>>,
    /// Metrics `G^T G` (what the neighbour search takes).
    pub metric: Vec<Mat<D>>,
    /// Search radii `2 / sigma_min(G)`.
    pub radius: Vec<f64>,
    /// A random velocity field (for `velocity_gradient`).
    pub v: Vec<Vect<D>>,
    /// A random matrix field (for `apply_transpose`, e.g. `V sigma`).
    pub s: Vec<Mat<D>>,
    /// Lattice spacing.
    pub dx: f64,
    /// Isotropic smoothing length `h = eta dx`.
    pub h: f64,
    /// Lattice points per axis.
    pub side: usize,
}

/// Lattice points per axis for about `n` particles in `D` dimensions.
pub fn side_for<const D: usize>(n: usize) -> usize {
    ((n as f64).powf(1.0 / D as f64).round() as usize).max(2)
}

/// About `n` particles on a jittered lattice of the unit box (`side^D` of them), `h = eta dx`,
/// `G = (I + S) / h` with `S` symmetric, trace-free, entries uniform in `±aniso`.
pub fn jittered_lattice<const D: usize>(
    n: usize,
    eta: f64,
    jitter: f64,
    aniso: f64,
    seed: u64,
) -> BenchSet<D> {
    let side = side_for::<D>(n);
    let dx = 1.0 / side as f64;
    let h = eta * dx;
    let total = side.pow(D as u32);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::with_capacity(total);
    let mut g = Vec::with_capacity(total);
    for flat in 0..total {
        let mut rem = flat;
        let mut p = Vect::<D>::zeros();
        for k in 0..D {
            p[k] = ((rem % side) as f64 + 0.5 + rng.random_range(-jitter..jitter)) * dx;
            rem /= side;
        }
        let s = Mat::<D>::from_fn(|_, _| rng.random_range(-aniso..aniso));
        let sym = (s + s.transpose()) * 0.5;
        let tr = sym.trace() / D as f64;
        g.push((Mat::<D>::identity() + sym - Mat::<D>::identity() * tr) / h);
        x.push(p);
    }
    let perm = sfc::morton_order(&x);
    sfc::apply_permutation(&mut x, &perm);
    sfc::apply_permutation(&mut g, &perm);
    let k = CubicSpline;
    let kernels: Vec<TensorKernel<D>> = g.iter().map(|g| TensorKernel::new(&k, g)).collect();
    let metric = kernels.iter().map(|t| t.metric).collect();
    let radius = g.iter().map(search_radius).collect();
    let v = (0..total)
        .map(|_| Vect::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0)))
        .collect();
    let s = (0..total)
        .map(|_| Mat::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0)))
        .collect();
    BenchSet {
        x,
        vol: vec![dx.powi(D as i32); total],
        g,
        kernels,
        metric,
        radius,
        v,
        s,
        dx,
        h,
        side,
    }
}

/// The standard benchmark set of dimension `D` with about `n` particles.
pub fn standard_set<const D: usize>(n: usize) -> BenchSet<D> {
    jittered_lattice::<D>(n, eta(D), JITTER, ANISOTROPY, 2024 + D as u64)
}

impl<const D: usize> BenchSet<D> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The neighbour lists of the set (open domain).
    pub fn neighbours(&self) -> NeighbourList {
        NeighbourList::build(&self.x, &self.metric, &self.radius, &Domain::open())
    }
}

/// Neighbour statistics of a set: mean count over all particles and over the interior
/// (particles farther than the support radius from every face), self included.
#[derive(Clone, Copy, Debug)]
pub struct NeighbourStats {
    /// Particles.
    pub n: usize,
    /// Pairs (self pairs included).
    pub pairs: usize,
    /// Mean neighbours per particle, self included.
    pub mean: f64,
    /// Mean over interior particles.
    pub mean_interior: f64,
    /// Smallest and largest count.
    pub min: usize,
    /// Largest count.
    pub max: usize,
}

/// Statistics of `nl` on `set`.
pub fn neighbour_stats<const D: usize>(set: &BenchSet<D>, nl: &NeighbourList) -> NeighbourStats {
    let n = set.len();
    let (mut sum_in, mut n_in) = (0usize, 0usize);
    let (mut min, mut max) = (usize::MAX, 0);
    for i in 0..n {
        let c = nl.count(i);
        min = min.min(c);
        max = max.max(c);
        let r = set.radius[i];
        if (0..D).all(|k| set.x[i][k] > r && 1.0 - set.x[i][k] > r) {
            sum_in += c;
            n_in += 1;
        }
    }
    NeighbourStats {
        n,
        pairs: nl.pairs(),
        mean: nl.pairs() as f64 / n as f64,
        mean_interior: sum_in as f64 / n_in.max(1) as f64,
        min,
        max,
    }
}

/// `n` random separations with `|G r| < 2.2` for the per-evaluation kernel benchmarks (a few
/// fall outside the support, as in a neighbour loop), for a kernel of length scale `h`.
pub fn kernel_samples<const D: usize>(n: usize, h: f64, seed: u64) -> Vec<Vect<D>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| loop {
            let r = Vect::<D>::from_fn(|_, _| rng.random_range(-2.2..2.2));
            if r.norm() < 2.2 {
                break r * h;
            }
        })
        .collect()
}

/// A rayon pool of `threads` threads.
pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool")
}

/// Lattice spacing of the whole-step blocks (m).
pub const STEP_DX: f64 = 1e-3;
/// Speed (m/s) at which each half of a whole-step block moves towards the mid-plane: a
/// closing speed of 300 m/s. The paper steel's Hugoniot elastic limit is reached at a particle
/// velocity change of `Y / (2 G) c_L ~ 72 m/s` (`Y = 1.2 GPa`, `G = 70 GPa`, `c_L ~ 8.4 km/s`),
/// so the 150 m/s change at the mid-plane makes the elastic-plastic material yield.
pub const STEP_V0: f64 = 150.0;
/// Width of the smoothed velocity jump at the mid-plane, in lattice spacings. Two spacings
/// keep the field smooth on the kernel scale and put a compressive strain of about `2.6e-3`
/// per step at the mid-plane (CFL 0.3), so plastic flow starts within a few steps.
pub const STEP_WIDTH: f64 = 2.0;

/// The velocity of a whole-step block at `x`: `v_0 = -V0 tanh((x_0 - c) / (w dx))`, zero in
/// the other components. Two halves colliding at the mid-plane `x_0 = c`, the jump smoothed
/// over `w` spacings.
pub fn impact_velocity<const D: usize>(x: &Vect<D>, centre: f64) -> Vect<D> {
    let mut v = Vect::<D>::zeros();
    v[0] = -STEP_V0 * ((x[0] - centre) / (STEP_WIDTH * STEP_DX)).tanh();
    v
}

/// A steel block of density `rho0` for the whole-step benchmarks: the positions of
/// [`standard_set`]`::<D>(n)` (the core benchmarks' jittered lattice, so the neighbour counts
/// match theirs) scaled to spacing [`STEP_DX`], masses `rho0 dx^D`, density `rho0`, isotropic
/// smoothing `h = eta(D) dx` (the tensor model starts from it and evolves it), and the
/// colliding-halves velocity field of [`impact_velocity`].
pub fn impact_block<const D: usize>(n: usize, rho0: f64) -> Particles<D> {
    let set = standard_set::<D>(n);
    let scale = STEP_DX / set.dx;
    let centre = 0.5 * set.side as f64 * STEP_DX;
    let h = eta(D) * STEP_DX;
    let m = rho0 * STEP_DX.powi(D as i32);
    let mut p = Particles::<D>::new();
    for x in &set.x {
        let x = x * scale;
        p.push(x, impact_velocity(&x, centre), m, rho0, h, 0, 0);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbour_counts_are_near_the_targets() {
        let s2 = standard_set::<2>(10_000);
        let st = neighbour_stats(&s2, &s2.neighbours());
        assert!((st.mean_interior - 13.0).abs() < 1.5, "{st:?}");
        let s3 = standard_set::<3>(10_000);
        let st = neighbour_stats(&s3, &s3.neighbours());
        assert!((st.mean_interior - 30.0).abs() < 3.0, "{st:?}");
    }

    #[test]
    fn impact_block_is_the_scaled_standard_set() {
        let p = impact_block::<2>(400, 7870.0);
        let s = standard_set::<2>(400);
        assert_eq!(p.len(), s.len());
        let l = s.side as f64 * STEP_DX;
        for (xp, xs) in p.x.iter().zip(&s.x) {
            assert!((xp - xs * l).norm() < 1e-15);
        }
        // The halves move towards each other at up to V0.
        let (vmin, vmax) =
            p.v.iter()
                .fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v[0]), b.max(v[0])));
        assert!(vmin > -STEP_V0 && vmin < -0.99 * STEP_V0, "{vmin}");
        assert!(vmax < STEP_V0 && vmax > 0.99 * STEP_V0, "{vmax}");
        assert!((p.m[0] - 7870.0 * STEP_DX * STEP_DX).abs() < 1e-15);
    }
}
