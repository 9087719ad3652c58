//! Structure-of-arrays particle storage. The solver's stages keep the fields they register
//! (stress, internal energy, plastic strain, ...) in their own arrays of the same length and
//! order (see `solver`); this struct holds what every stage needs.

use crate::linalg::{Mat, Vect};
use crate::sfc;

/// Particles in structure-of-arrays layout.
#[derive(Debug, Default)]
pub struct Particles<const D: usize> {
    /// Position.
    pub x: Vec<Vect<D>>,
    /// Velocity.
    pub v: Vec<Vect<D>>,
    /// Mass.
    pub m: Vec<f64>,
    /// Density.
    pub rho: Vec<f64>,
    /// Smoothing tensor `G = h^{-T}` (scalar smoothing: `I / h`).
    pub g: Vec<Mat<D>>,
    /// Body id (for contact and mixing metrics).
    pub body: Vec<u32>,
    /// Material id (index into the scene's material table).
    pub material: Vec<u32>,
    /// Original index at creation, kept through reorderings (output is by this id).
    pub id: Vec<u32>,
}

// By hand: a derived `clone_from` would allocate a fresh copy (the solver refreshes its
// last good state in place every few steps).
impl<const D: usize> Clone for Particles<D> {
    fn clone(&self) -> Self {
        Self {
            x: self.x.clone(),
            v: self.v.clone(),
            m: self.m.clone(),
            rho: self.rho.clone(),
            g: self.g.clone(),
            body: self.body.clone(),
            material: self.material.clone(),
            id: self.id.clone(),
        }
    }

    fn clone_from(&mut self, src: &Self) {
        self.x.clone_from(&src.x);
        self.v.clone_from(&src.v);
        self.m.clone_from(&src.m);
        self.rho.clone_from(&src.rho);
        self.g.clone_from(&src.g);
        self.body.clone_from(&src.body);
        self.material.clone_from(&src.material);
        self.id.clone_from(&src.id);
    }
}

impl<const D: usize> Particles<D> {
    /// An empty set.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append a particle with scalar smoothing length `h`.
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, x: Vect<D>, v: Vect<D>, m: f64, rho: f64, h: f64, body: u32, material: u32) {
        let id = self.x.len() as u32;
        self.x.push(x);
        self.v.push(v);
        self.m.push(m);
        self.rho.push(rho);
        self.g.push(Mat::<D>::identity() / h);
        self.body.push(body);
        self.material.push(material);
        self.id.push(id);
    }

    /// Volume `m / rho` of particle `i`.
    #[inline(always)]
    pub fn volume(&self, i: usize) -> f64 {
        self.m[i] / self.rho[i]
    }

    /// All volumes `m / rho`.
    pub fn volumes(&self) -> Vec<f64> {
        self.m.iter().zip(&self.rho).map(|(m, r)| m / r).collect()
    }

    /// Reorder every field by `perm` (`new[k] = old[perm[k]]`).
    pub fn permute(&mut self, perm: &[usize]) {
        sfc::apply_permutation(&mut self.x, perm);
        sfc::apply_permutation(&mut self.v, perm);
        sfc::apply_permutation(&mut self.m, perm);
        sfc::apply_permutation(&mut self.rho, perm);
        sfc::apply_permutation(&mut self.g, perm);
        sfc::apply_permutation(&mut self.body, perm);
        sfc::apply_permutation(&mut self.material, perm);
        sfc::apply_permutation(&mut self.id, perm);
    }

    /// Sort the particles along a Morton curve; returns the permutation applied so that
    /// callers can reorder their own fields the same way.
    pub fn sort_morton(&mut self) -> Vec<usize> {
        let perm = sfc::morton_order(&self.x);
        self.permute(&perm);
        perm
    }
}
