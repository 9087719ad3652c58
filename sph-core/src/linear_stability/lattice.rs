//! The periodic lattices of the linear-stability analysis: regular or jittered particle sets.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{DX, JITTER, JITTER_SEED};
use crate::{Domain, Mat, Vect};

/// A periodic lattice: `n^D` particles at the cell centres of `[0, n dx)^D`, smoothing
/// length `h = eta dx`, optionally jittered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeSpec {
    /// Particles per side.
    pub n: usize,
    /// `h / dx`.
    pub eta: f64,
    /// Jitter amplitude in `dx` (each coordinate uniformly in `±jitter dx`); 0 for a regular
    /// lattice.
    pub jitter: f64,
    /// Seed of the jitter.
    pub seed: u64,
}

impl LatticeSpec {
    /// A regular lattice.
    pub fn regular(n: usize, eta: f64) -> Self {
        LatticeSpec {
            n,
            eta,
            jitter: 0.0,
            seed: 0,
        }
    }

    /// A lattice jittered by `±JITTER dx`.
    pub fn jittered(n: usize, eta: f64) -> Self {
        LatticeSpec {
            n,
            eta,
            jitter: JITTER,
            seed: JITTER_SEED + n as u64,
        }
    }

    /// `lattice` or `jittered0.2`.
    pub fn set_name(&self) -> String {
        if self.jitter > 0.0 {
            format!("jittered{}", self.jitter)
        } else {
            "lattice".to_owned()
        }
    }
}

/// The particles of a [`LatticeSpec`].
#[derive(Clone, Debug)]
pub struct Lattice<const D: usize> {
    /// What it is.
    pub spec: LatticeSpec,
    /// Positions (jittered if asked).
    pub x0: Vec<Vect<D>>,
    /// The unjittered lattice sites.
    pub sites: Vec<Vect<D>>,
    /// Volumes `dx^D`.
    pub vol: Vec<f64>,
    /// Smoothing tensors `I / h`.
    pub g: Vec<Mat<D>>,
    /// Periodic on `[0, n dx)` along every axis.
    pub domain: Domain<D>,
}

/// Build the lattice of `spec`.
pub fn periodic_lattice<const D: usize>(spec: LatticeSpec) -> Lattice<D> {
    let n = spec.n;
    let total = n.pow(D as u32);
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut x0 = Vec::with_capacity(total);
    let mut sites = Vec::with_capacity(total);
    for flat in 0..total {
        let mut s = Vect::<D>::zeros();
        let mut rem = flat;
        for k in 0..D {
            s[k] = ((rem % n) as f64 + 0.5) * DX;
            rem /= n;
        }
        let mut p = s;
        if spec.jitter > 0.0 {
            for k in 0..D {
                p[k] += rng.random_range(-spec.jitter..spec.jitter) * DX;
            }
        }
        sites.push(s);
        x0.push(p);
    }
    let len = n as f64 * DX;
    Lattice {
        spec,
        x0,
        sites,
        vol: vec![DX.powi(D as i32); total],
        g: vec![Mat::<D>::identity() / (spec.eta * DX); total],
        domain: Domain {
            periodic: [Some((0.0, len)); D],
        },
    }
}
