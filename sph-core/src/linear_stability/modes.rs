//! Projection of the eigenvectors on the plane waves of the lattice: the dominant wave vector
//! and polarisation of each mode.

use rayon::prelude::*;

use super::{lattice_wave_vectors, Lattice, Spectrum, DX};
use crate::Vect;

/// What an eigenvector looks like in the lattice's plane waves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeInfo {
    /// Index in the ascending spectrum.
    pub index: usize,
    /// `lambda / lambda_max`.
    pub ratio: f64,
    /// `omega = sqrt(max(lambda, 0))`.
    pub omega: f64,
    /// `|k*| dx` of the dominant plane wave.
    pub k: f64,
    /// Whether `k*` has every component in `{0, pi/dx}` (and is not 0).
    pub nyquist: bool,
    /// Share of the mode's power in `±k*`.
    pub weight: f64,
    /// Share of the mode's power on the non-zero Nyquist wave vectors (components in
    /// `{0, pi/dx}`).
    pub nyquist_share: f64,
    /// Share of the mode's power on the zone-edge wave vectors (some component `= pi/dx`),
    /// Nyquist vectors included.
    pub edge_share: f64,
    /// `|k* . A|^2 / |A|^2` of the dominant amplitude `A` (1: longitudinal, 0: shear).
    pub longitudinal: f64,
}

/// Whether `k` is a non-zero wave vector with every component in `{0, ±pi/dx}`.
pub fn is_nyquist<const D: usize>(k: &Vect<D>) -> bool {
    let pi = std::f64::consts::PI / DX;
    k.norm() > 0.0 && (0..D).all(|a| k[a].abs() < 1e-9 || (k[a].abs() - pi).abs() < 1e-9)
}

/// Project the eigenvectors of `spec` (must hold vectors) on the plane waves of the lattice
/// (evaluated at the unjittered sites).
pub fn project_modes<const D: usize>(lattice: &Lattice<D>, spec: &Spectrum) -> Vec<ModeInfo> {
    let Some(u) = &spec.vectors else {
        return Vec::new();
    };
    let n = lattice.spec.n;
    let ks = lattice_wave_vectors::<D>(n);
    let np = lattice.sites.len();
    let pi = std::f64::consts::PI;
    // Phase table cos/sin(k . X_p).
    let phases: Vec<(Vec<f64>, Vec<f64>)> = ks
        .iter()
        .map(|k| {
            let (c, s): (Vec<f64>, Vec<f64>) = lattice
                .sites
                .iter()
                .map(|x| {
                    let ph = k.dot(x);
                    (ph.cos(), ph.sin())
                })
                .unzip();
            (c, s)
        })
        .collect();
    let neg_index = |k: &Vect<D>| -> usize {
        // index of -k folded
        let mut flat = 0usize;
        let mut mult = 1usize;
        for a in 0..D {
            let m = (k[a] * n as f64 * DX / (2.0 * pi)).round() as i64;
            let mm = (-m).rem_euclid(n as i64) as usize;
            flat += mm * mult;
            mult *= n;
        }
        flat
    };
    (0..u.ncols())
        .into_par_iter()
        .map(|col| {
            let mut power = vec![0.0; ks.len()];
            let mut amps = vec![[(0.0, 0.0); 3]; ks.len()];
            for (ik, (c, s)) in phases.iter().enumerate() {
                let mut pw = 0.0;
                for a in 0..D {
                    let (mut re, mut im) = (0.0, 0.0);
                    for p in 0..np {
                        let y = u[(p * D + a, col)];
                        re += y * c[p];
                        im -= y * s[p];
                    }
                    amps[ik][a] = (re, im);
                    pw += re * re + im * im;
                }
                power[ik] = pw;
            }
            let total: f64 = power.iter().sum();
            let (ibest, _) = power.iter().enumerate().fold(
                (0, -1.0),
                |(bi, bp), (i, &p)| if p > bp { (i, p) } else { (bi, bp) },
            );
            let kstar = ks[ibest];
            let ineg = neg_index(&kstar);
            let wpow = if ineg == ibest {
                power[ibest]
            } else {
                power[ibest] + power[ineg]
            };
            let knorm = kstar.norm();
            let longitudinal = if knorm > 0.0 {
                let (mut re, mut im) = (0.0, 0.0);
                for a in 0..D {
                    re += amps[ibest][a].0 * kstar[a] / knorm;
                    im += amps[ibest][a].1 * kstar[a] / knorm;
                }
                (re * re + im * im) / power[ibest].max(f64::MIN_POSITIVE)
            } else {
                0.0
            };
            let nyquist = is_nyquist(&kstar);
            let nyq_power: f64 = ks
                .iter()
                .zip(&power)
                .filter(|(k, _)| is_nyquist(k))
                .map(|(_, p)| p)
                .sum();
            let edge_power: f64 = ks
                .iter()
                .zip(&power)
                .filter(|(k, _)| (0..D).any(|a| (k[a].abs() - pi / DX).abs() < 1e-9))
                .map(|(_, p)| p)
                .sum();
            let lam = spec.eigenvalues[col];
            ModeInfo {
                index: col,
                ratio: lam / spec.lambda_max,
                omega: lam.max(0.0).sqrt(),
                k: knorm * DX,
                nyquist,
                weight: wpow / total.max(f64::MIN_POSITIVE),
                nyquist_share: nyq_power / total.max(f64::MIN_POSITIVE),
                edge_share: edge_power / total.max(f64::MIN_POSITIVE),
                longitudinal,
            }
        })
        .collect()
}
