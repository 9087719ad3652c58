//! Canonical particle sets for consistency tests and studies: a box `[0, 1]^D` filled with a
//! lattice (regular, jittered, or with random anisotropic smoothing tensors), each particle
//! classified as interior, surface or corner by its distance to the box faces.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::linalg::{Mat, Vect};

/// How the lattice is perturbed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Distribution {
    /// A regular cubic lattice.
    Lattice,
    /// Each coordinate jittered uniformly by `±amp dx`.
    Jittered(f64),
    /// A regular lattice with random rotated anisotropic smoothing tensors (aspect up to
    /// about 1.8, volume-preserving so the neighbour count stays similar).
    Anisotropic,
}

impl Distribution {
    /// Name for reports.
    pub fn name(&self) -> String {
        match self {
            Self::Lattice => "lattice".into(),
            Self::Jittered(a) => format!("jittered{a}"),
            Self::Anisotropic => "anisotropic".into(),
        }
    }
}

/// Where a particle sits relative to the box faces (distance measured in support radii).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointClass {
    /// No face within the support.
    Interior,
    /// Exactly one face within the support (in 1D: an end).
    Surface,
    /// Two or more faces within the support.
    Corner,
}

/// A set of particles with volumes and smoothing tensors.
#[derive(Clone, Debug)]
pub struct ParticleSet<const D: usize> {
    /// Positions.
    pub x: Vec<Vect<D>>,
    /// Volumes.
    pub vol: Vec<f64>,
    /// Smoothing tensors.
    pub g: Vec<Mat<D>>,
    /// Classification.
    pub class: Vec<PointClass>,
    /// Lattice spacing.
    pub dx: f64,
    /// Smoothing length `h = eta dx`.
    pub h: f64,
}

/// `n^D` particles on `[0, 1]^D` at cell centres, `h = eta dx`, deterministic in `seed`.
pub fn box_set<const D: usize>(n: usize, eta: f64, dist: Distribution, seed: u64) -> ParticleSet<D> {
    let dx = 1.0 / n as f64;
    let h = eta * dx;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let total = n.pow(D as u32);
    let mut x = Vec::with_capacity(total);
    let mut g = Vec::with_capacity(total);
    let mut class = Vec::with_capacity(total);
    for flat in 0..total {
        let mut p = Vect::<D>::zeros();
        let mut rem = flat;
        for k in 0..D {
            p[k] = ((rem % n) as f64 + 0.5) * dx;
            rem /= n;
        }
        let base = p;
        if let Distribution::Jittered(a) = dist {
            for k in 0..D {
                p[k] += rng.random_range(-a..a) * dx;
            }
        }
        let gi = if dist == Distribution::Anisotropic {
            let s = Mat::<D>::from_fn(|_, _| rng.random_range(-0.3..0.3));
            let sym = (s + s.transpose()) * 0.5;
            // exp-like, volume preserving: remove the trace.
            let tr = sym.trace() / D as f64;
            let a = Mat::<D>::identity() + sym - Mat::<D>::identity() * tr;
            // A random rotation part does not change the metric but exercises G != G^T.
            a / h
        } else {
            Mat::<D>::identity() / h
        };
        // Support radius of this particle, for the classification.
        let r = crate::smoothing::search_radius(&gi);
        let near = (0..D).filter(|&k| base[k] < r || 1.0 - base[k] < r).count();
        class.push(match near {
            0 => PointClass::Interior,
            1 => PointClass::Surface,
            _ if D == 1 => PointClass::Surface,
            _ => PointClass::Corner,
        });
        x.push(p);
        g.push(gi);
    }
    ParticleSet {
        vol: vec![dx.powi(D as i32); total],
        x,
        g,
        class,
        dx,
        h,
    }
}
