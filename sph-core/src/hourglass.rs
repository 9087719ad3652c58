//! Hourglass control: a conservative stabilisation of the spurious zero-energy modes of the
//! particle-collocated corrected gradient (METHOD.md §10), after Ganzenmüller (2015), in a form
//! that keeps the energy budget exact.
//!
//! Over the reference configuration `X` (the particles when the run starts) with fixed gather
//! lists and `fpm` weights `V_j g0_ij`, the deformation gradient is
//! `F_i = sum_j (x_j - x_i) (V_j g0_ij)^T` (exact for any affine motion), and the mismatch of
//! each reference pair is `e_ij = (x_j - x_i) - F_i (X_j - X_i)`: zero for every affine
//! (linear) deformation, rigid rotations included, non-zero for the odd-even patterns that the
//! corrected gradient does not see. The stabilisation is the energy
//!
//! ```text
//! E_hg = 1/2 sum_i sum_j kappa_ij |e_ij|^2,
//! kappa_ij = alpha M_i V_i (V_j W0_ij) / max(|X_ij|^2, (l_i / 2)^2)
//! ```
//!
//! (`alpha` the coefficient, `M_i` the shear modulus, or the bulk modulus for a fluid, `W0` the
//! uncorrected kernel at reference, `l_i` the particle spacing: [`pair_distance_floor_sq`]),
//! and its force is the exact gradient
//! `F_n = -dE_hg/dx_n = a_n - sum_{i : n in N0(i)} [kappa_in e_in - B_i (V_n g0_in)]` with
//! `a_i = sum_j kappa_ij e_ij`, `B_i = sum_j kappa_ij e_ij X_ij^T`. It conserves linear and
//! angular momentum (`E_hg` is invariant under translations and rotations) and vanishes on
//! linear fields. Its power `-v . F = sum_i P_i(v)`, `P_i = sum_j kappa_ij e_ij . e_dot_ij(v)`,
//! is booked per particle into the internal energy by the compatible update, so the stored
//! hourglass energy is part of `u` and kinetic plus internal energy stays exact.

use rayon::prelude::*;

use crate::domain::Domain;
use crate::kernel::{CubicSpline, TensorKernel};
use crate::linalg::{Mat, Vect};
use crate::neighbours::NeighbourList;
use crate::operator::{CorrectedOperator, Correction, OperatorConfig};

/// The reference-configuration data and work arrays of the hourglass control (serialisable:
/// a checkpoint carries it, `solver/packages/hourglass.rs`).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct HourglassControl<const D: usize> {
    /// The coefficient `alpha`.
    pub coefficient: f64,
    nl: NeighbourList,
    gv0: Vec<Vect<D>>,
    xref: Vec<Vect<D>>,
    kappa: Vec<f64>,
    e: Vec<Vect<D>>,
    a: Vec<Vect<D>>,
    b: Vec<Mat<D>>,
    /// Per-particle share of the stored energy (summed in particle order, so the total does
    /// not depend on the thread count).
    energy: Vec<f64>,
}

/// The floor `(l_i / 2)^2` of `|X_ij|^2` in the stiffness, `l_i = A_i^(1/D)` the particle
/// spacing from its (meridional, in RZ) volume `A_i`: a reference pair closer than half a
/// spacing (two particles squeezed together by the flow before a renewal, METHOD.md §10.4) is
/// stiffened no more than one at half a spacing. A lattice has no such pair, so its stiffness
/// is `1 / |X_ij|^2` unchanged.
pub fn pair_distance_floor_sq<const D: usize>(area: f64) -> f64 {
    let l = area.powf(1.0 / D as f64);
    0.25 * l * l
}

impl<const D: usize> HourglassControl<D> {
    /// Set up over reference positions `x`, volumes `vol`, smoothing tensors `g` and moduli
    /// `modulus` (per particle), with coefficient `alpha`.
    pub fn new(
        x: &[Vect<D>],
        vol: &[f64],
        g: &[Mat<D>],
        modulus: &[f64],
        domain: &Domain<D>,
        alpha: f64,
    ) -> Self {
        Self::new_weighted(x, vol, vol, g, modulus, domain, alpha)
    }

    /// As [`HourglassControl::new`], with the neighbour weights of the stiffness
    /// `kappa_ij = alpha M_i V_i (A_j W0_ij) / |X_ij|^2` given apart from the volumes `vol` of
    /// the operator: the `A_j` must make `sum_j A_j W0_ij` a partition of unity, so that
    /// `E_hg` is an energy density times `V_i`. In Cartesian geometry `A = vol`; in RZ the
    /// volumes are per radian (`V = r A`) and `A` is the meridional area `V / r` (METHOD.md
    /// §16.3).
    pub fn new_weighted(
        x: &[Vect<D>],
        vol: &[f64],
        neighbour_vol: &[f64],
        g: &[Mat<D>],
        modulus: &[f64],
        domain: &Domain<D>,
        alpha: f64,
    ) -> Self {
        let op = crate::operator::build_from_tensors(
            x,
            vol,
            g,
            domain,
            OperatorConfig {
                correction: Correction::Fpm,
                ..Default::default()
            },
        );
        let CorrectedOperator { nl, gv, .. } = op;
        let k = CubicSpline;
        let mut xref = Vec::with_capacity(nl.pairs());
        let mut kappa = Vec::with_capacity(nl.pairs());
        for i in 0..nl.len() {
            let tk = TensorKernel::new(&k, &g[i]);
            let floor = pair_distance_floor_sq::<D>(neighbour_vol[i]);
            for &j in nl.of(i) {
                let j = j as usize;
                let d = domain.delta(&x[i], &x[j]);
                xref.push(d);
                let r2 = d.norm_squared();
                kappa.push(if r2 > 0.0 {
                    alpha * modulus[i] * vol[i] * neighbour_vol[j] * tk.w(&k, &d) / r2.max(floor)
                } else {
                    0.0
                });
            }
        }
        let n = nl.len();
        let np = nl.pairs();
        Self {
            coefficient: alpha,
            nl,
            gv0: gv,
            xref,
            kappa,
            e: vec![Vect::<D>::zeros(); np],
            a: vec![Vect::<D>::zeros(); n],
            b: vec![Mat::<D>::zeros(); n],
            energy: vec![0.0; n],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.nl.len()
    }

    /// True if empty.
    pub fn is_empty(&self) -> bool {
        self.nl.is_empty()
    }

    /// Compute the mismatches `e_ij` at positions `x` (reference order) and add the
    /// stabilisation forces to `force`. Returns the stored energy `E_hg`.
    pub fn add_forces(&mut self, x: &[Vect<D>], domain: &Domain<D>, force: &mut [Vect<D>]) -> f64 {
        self.add_forces_given(x, domain, force, None)
    }

    /// [`HourglassControl::add_forces`] with the deformation gradients `F_i` at `x` already
    /// computed by [`HourglassControl::deformation_gradients`] (saves their pass over the
    /// pairs; the same bits either way).
    pub fn add_forces_given(
        &mut self,
        x: &[Vect<D>],
        domain: &Domain<D>,
        force: &mut [Vect<D>],
        grads: Option<&[Mat<D>]>,
    ) -> f64 {
        let nl = &self.nl;
        let gv0 = &self.gv0;
        let xref = &self.xref;
        let kappa = &self.kappa;
        // Per particle: F_i, then e_ij, a_i, B_i (writes only i's own pair slots).
        let mut e = std::mem::take(&mut self.e);
        {
            let mut slices: Vec<&mut [Vect<D>]> = Vec::with_capacity(nl.len());
            let mut rest: &mut [Vect<D>] = &mut e;
            for i in 0..nl.len() {
                let (s, r) = std::mem::take(&mut rest).split_at_mut(nl.count(i));
                slices.push(s);
                rest = r;
            }
            slices
                .into_par_iter()
                .zip(self.a.par_iter_mut())
                .zip(self.b.par_iter_mut())
                .zip(self.energy.par_iter_mut())
                .enumerate()
                .for_each(|(i, (((es, a), b), energy))| {
                    let off = nl.offsets[i];
                    let js = nl.of(i);
                    let f = match grads {
                        Some(g) => g[i],
                        None => deformation_gradient(nl, gv0, x, domain, i),
                    };
                    let mut ai = Vect::<D>::zeros();
                    let mut bi = Mat::<D>::zeros();
                    let mut en = 0.0;
                    for (k, &j) in js.iter().enumerate() {
                        let p = off + k;
                        let d = domain.delta(&x[i], &x[j as usize]);
                        let eij = d - f * xref[p];
                        es[k] = eij;
                        let ke = eij * kappa[p];
                        ai += ke;
                        bi.ger(1.0, &ke, &xref[p], 1.0);
                        en += 0.5 * kappa[p] * eij.norm_squared();
                    }
                    *a = ai;
                    *b = bi;
                    *energy = en;
                });
        }
        self.e = e;
        let (e, a, b) = (&self.e, &self.a, &self.b);
        force.par_iter_mut().enumerate().for_each(|(n, fo)| {
            let mut acc = a[n];
            for t in nl.t_offsets[n]..nl.t_offsets[n + 1] {
                let p = nl.t_pair[t] as usize;
                let i = nl.t_owner[t] as usize;
                acc -= e[p] * kappa[p];
                acc += b[i] * gv0[p];
            }
            *fo += acc;
        });
        self.energy.iter().sum()
    }

    /// An upper bound of the largest eigenvalue `omega_max^2` of `M^-1 H`, where `H` is the
    /// Hessian of `E_hg` (constant for a given reference: `e_ij` is linear in `x`) and `M` the
    /// masses `m`: leapfrog integrates the control's stiffness stably for `dt <= 2 / omega_max`
    /// (METHOD.md §10.4). It is Gershgorin's row bound on `M^-1 H`. With `G_i = sum_k |V_k g0_ik|`
    /// the coefficients of `e_ij = sum_n c_ijn x_n` are bounded as
    ///
    /// ```text
    /// |c_ijn| <= 1 (n = j) + (1 + |X_ij| G_i) (n = i) + |V_n g0_in| |X_ij| (n in N(i)),
    /// sum_n |c_ijn| <= S_ij = 2 (1 + |X_ij| G_i),
    /// row_n <= sum_{j in N(n)} w_nj (1 + |X_nj| G_n) + sum_{i : n in N(i)} (w_in + |V_n g0_in| Q_i)
    /// ```
    ///
    /// with `w_ij = kappa_ij S_ij` and `Q_i = sum_j w_ij |X_ij|`: one pass over the pairs and
    /// one over their transpose.
    pub fn frequency_squared_bound(&self, m: &[f64]) -> f64 {
        let nl = &self.nl;
        let n = nl.len();
        let pair_norm = |p: usize| self.xref[p].norm();
        let mut own = vec![0.0; n];
        let mut q = vec![0.0; n];
        let mut gsum = vec![0.0; n];
        for i in 0..n {
            let (a, b) = (nl.offsets[i], nl.offsets[i + 1]);
            gsum[i] = self.gv0[a..b].iter().map(|g| g.norm()).sum::<f64>();
        }
        let w = |p: usize, i: usize| self.kappa[p] * 2.0 * (1.0 + pair_norm(p) * gsum[i]);
        for i in 0..n {
            let (mut o, mut qi) = (0.0, 0.0);
            for p in nl.offsets[i]..nl.offsets[i + 1] {
                let wp = w(p, i);
                o += wp * (1.0 + pair_norm(p) * gsum[i]);
                qi += wp * pair_norm(p);
            }
            own[i] = o;
            q[i] = qi;
        }
        (0..n)
            .map(|k| {
                let mut row = own[k];
                for t in nl.t_offsets[k]..nl.t_offsets[k + 1] {
                    let p = nl.t_pair[t] as usize;
                    let i = nl.t_owner[t] as usize;
                    row += w(p, i) + self.gv0[p].norm() * q[i];
                }
                row / m[k]
            })
            .fold(0.0, f64::max)
    }

    /// The largest Green strain `|1/2 (F_i^T F_i - I)|` (Frobenius norm) of any particle at
    /// positions `x` (reference order), `F_i` the deformation gradient since the reference:
    /// zero for rigid motions, so only deformation renews the reference (METHOD.md §10.4).
    pub fn strain_max(&self, x: &[Vect<D>], domain: &Domain<D>) -> f64 {
        let (nl, gv0) = (&self.nl, &self.gv0);
        (0..nl.len())
            .into_par_iter()
            .map(|i| green_strain_norm(&deformation_gradient(nl, gv0, x, domain, i)))
            .reduce(|| 0.0, f64::max)
    }

    /// The deformation gradients `F_i` since the reference at positions `x` (reference
    /// order) into `out`, for [`HourglassControl::add_forces_given`].
    pub fn deformation_gradients(&self, x: &[Vect<D>], domain: &Domain<D>, out: &mut Vec<Mat<D>>) {
        let (nl, gv0) = (&self.nl, &self.gv0);
        out.resize(nl.len(), Mat::<D>::zeros());
        out.par_iter_mut()
            .enumerate()
            .for_each(|(i, f)| *f = deformation_gradient(nl, gv0, x, domain, i));
    }

    /// [`HourglassControl::strain_max`] of gradients from
    /// [`HourglassControl::deformation_gradients`].
    pub fn strain_max_of(grads: &[Mat<D>]) -> f64 {
        grads.par_iter().map(green_strain_norm).reduce(|| 0.0, f64::max)
    }

    /// Follow a re-sort of the particles (`new[k] = old[perm[k]]`, `inv[perm[k]] = k`): the
    /// reference data move with their particles and keep each particle's pair order and each
    /// transposed segment's order, so forces and powers are bit-identical to those computed
    /// before the re-sort.
    pub fn permute(&mut self, perm: &[usize], inv: &[usize]) {
        let n = self.nl.len();
        let np = self.nl.pairs();
        let old = &self.nl;
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0usize);
        // new pair index of each old pair
        let mut pair_map = vec![0u32; np];
        let mut j = Vec::with_capacity(np);
        let mut gv0 = Vec::with_capacity(np);
        let mut xref = Vec::with_capacity(np);
        let mut kappa = Vec::with_capacity(np);
        let mut e = Vec::with_capacity(np);
        for &o in perm {
            for p in old.offsets[o]..old.offsets[o + 1] {
                pair_map[p] = j.len() as u32;
                j.push(inv[old.j[p] as usize] as u32);
                gv0.push(self.gv0[p]);
                xref.push(self.xref[p]);
                kappa.push(self.kappa[p]);
                e.push(self.e[p]);
            }
            offsets.push(j.len());
        }
        let mut t_offsets = Vec::with_capacity(n + 1);
        t_offsets.push(0usize);
        let mut t_pair = Vec::with_capacity(np);
        let mut t_owner = Vec::with_capacity(np);
        for &o in perm {
            for t in old.t_offsets[o]..old.t_offsets[o + 1] {
                t_pair.push(pair_map[old.t_pair[t] as usize]);
                t_owner.push(inv[old.t_owner[t] as usize] as u32);
            }
            t_offsets.push(t_pair.len());
        }
        self.nl.offsets = offsets;
        self.nl.j = j;
        self.nl.t_offsets = t_offsets;
        self.nl.t_pair = t_pair;
        self.nl.t_owner = t_owner;
        self.gv0 = gv0;
        self.xref = xref;
        self.kappa = kappa;
        self.e = e;
        crate::sfc::apply_permutation(&mut self.a, perm);
        crate::sfc::apply_permutation(&mut self.b, perm);
        crate::sfc::apply_permutation(&mut self.energy, perm);
    }

    /// Per-particle power `P_i(v) = sum_j kappa_ij e_ij . (v_j - v_i - Lref_i X_ij)` with the
    /// mismatches of the last `add_forces`; `sum_i P_i = -sum_n v_n . F_n`.
    pub fn power(&self, v: &[Vect<D>], out: &mut [f64]) {
        out.par_iter_mut()
            .enumerate()
            .for_each(|(i, o)| *o = self.power_of(i, v, &self.reference_rate_of(i, v)));
    }

    /// The reference velocity gradients `Lref_i = sum_j v_j (V_j g0_ij)^T` of
    /// [`HourglassControl::power`] into `out`: they depend on `v` and the reference only, not
    /// on the mismatches, so a caller may reuse them over a force update.
    pub fn reference_rates(&self, v: &[Vect<D>], out: &mut Vec<Mat<D>>) {
        out.resize(self.nl.len(), Mat::<D>::zeros());
        out.par_iter_mut()
            .enumerate()
            .for_each(|(i, l)| *l = self.reference_rate_of(i, v));
    }

    /// [`HourglassControl::power`] with `lref` from [`HourglassControl::reference_rates`] of
    /// the same `v` (the same bits as `power`).
    pub fn power_given(&self, v: &[Vect<D>], lref: &[Mat<D>], out: &mut [f64]) {
        out.par_iter_mut()
            .enumerate()
            .for_each(|(i, o)| *o = self.power_of(i, v, &lref[i]));
    }

    #[inline]
    fn reference_rate_of(&self, i: usize, v: &[Vect<D>]) -> Mat<D> {
        let nl = &self.nl;
        let off = nl.offsets[i];
        let mut l = Mat::<D>::zeros();
        for (k, &j) in nl.of(i).iter().enumerate() {
            l.ger(1.0, &v[j as usize], &self.gv0[off + k], 1.0);
        }
        l
    }

    #[inline]
    fn power_of(&self, i: usize, v: &[Vect<D>], l: &Mat<D>) -> f64 {
        let nl = &self.nl;
        let off = nl.offsets[i];
        let mut s = 0.0;
        for (k, &j) in nl.of(i).iter().enumerate() {
            let p = off + k;
            let edot = v[j as usize] - v[i] - l * self.xref[p];
            s += self.kappa[p] * self.e[p].dot(&edot);
        }
        s
    }
}

/// `F_i = sum_j (x_j - x_i) (V_j g0_ij)^T` over the reference lists.
#[inline]
fn deformation_gradient<const D: usize>(
    nl: &NeighbourList,
    gv0: &[Vect<D>],
    x: &[Vect<D>],
    domain: &Domain<D>,
    i: usize,
) -> Mat<D> {
    let off = nl.offsets[i];
    let mut f = Mat::<D>::zeros();
    for (k, &j) in nl.of(i).iter().enumerate() {
        let d = domain.delta(&x[i], &x[j as usize]);
        f.ger(1.0, &d, &gv0[off + k], 1.0);
    }
    f
}

/// Frobenius norm of the Green strain `1/2 (F^T F - I)`.
#[inline]
fn green_strain_norm<const D: usize>(f: &Mat<D>) -> f64 {
    (0.5 * (f.transpose() * f - Mat::<D>::identity())).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testsets::{box_set, Distribution};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// In RZ the volumes are per radian (`V = r A`); with the meridional areas as the
    /// neighbour weights, a block far from the axis stores `r` times the plane energy of the
    /// same in-plane pattern (an energy density times the per-radian volume). With the
    /// per-radian volumes in both places it would store `r^2` times as much: a stiffness
    /// wrong by a factor `r` in metres.
    #[test]
    fn rz_weights_give_the_per_radian_energy_of_the_plane_pattern() {
        let set = box_set::<2>(10, 1.3, Distribution::Lattice, 0);
        let n = set.x.len();
        let modulus = vec![1.0; n];
        let d = Domain::open();
        let r0 = 100.0;
        let xr: Vec<Vect<2>> = set.x.iter().map(|p| p + Vect::<2>::new(r0, 0.0)).collect();
        let vr: Vec<f64> = set.vol.iter().zip(&xr).map(|(v, x)| v * x[0]).collect();
        let odd = |x: &[Vect<2>], base: &[Vect<2>]| -> Vec<Vect<2>> {
            x.iter()
                .zip(base)
                .map(|(p, b)| {
                    let s = ((b[0] * 10.0).floor() + (b[1] * 10.0).floor()) as i64 % 2;
                    p + Vect::<2>::new(0.0, if s == 0 { 1e-3 } else { -1e-3 })
                })
                .collect()
        };
        let mut plane = HourglassControl::new(&set.x, &set.vol, &set.g, &modulus, &d, 0.1);
        let mut rz = HourglassControl::new_weighted(&xr, &vr, &set.vol, &set.g, &modulus, &d, 0.1);
        let mut f = vec![Vect::<2>::zeros(); n];
        let e_plane = plane.add_forces(&odd(&set.x, &set.x), &d, &mut f);
        let e_rz = rz.add_forces(&odd(&xr, &set.x), &d, &mut f);
        let ratio = e_rz / (r0 * e_plane);
        assert!((ratio - 1.0).abs() < 0.01, "{ratio}");
    }

    /// The Gershgorin bound of `omega_max^2` is an upper bound of the largest eigenvalue of
    /// `M^-1 H` (found by power iteration, `H d = -F(X + d)`), and not a loose one, on a
    /// jittered lattice and on the same lattice squeezed ten times in one direction (a
    /// reference renewed after large plastic flow, whose close pairs stiffen the control).
    #[test]
    fn frequency_bound_holds_and_is_not_loose() {
        for squeeze in [1.0, 0.1] {
            let set = box_set::<2>(12, 1.3, Distribution::Jittered(0.2), 5);
            let n = set.x.len();
            let x: Vec<Vect<2>> = set
                .x
                .iter()
                .map(|p| Vect::<2>::new(p[0], squeeze * p[1]))
                .collect();
            let vol: Vec<f64> = set.vol.iter().map(|v| v * squeeze).collect();
            let m: Vec<f64> = vol.iter().map(|v| 7.8e3 * v).collect();
            let modulus = vec![80e9; n];
            let d = Domain::open();
            let mut hg = HourglassControl::new(&x, &vol, &set.g, &modulus, &d, 0.1);
            let bound = hg.frequency_squared_bound(&m);
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            let mut dv: Vec<Vect<2>> = (0..n)
                .map(|_| Vect::<2>::from_fn(|_, _| rng.random_range(-1.0..1.0)))
                .collect();
            let mut lambda = 0.0;
            for _ in 0..300 {
                // y = M^-1 H d, with H d = -F(X + d); normalise in the mass norm.
                let xd: Vec<Vect<2>> = x.iter().zip(&dv).map(|(a, b)| a + b).collect();
                let mut f = vec![Vect::<2>::zeros(); n];
                hg.add_forces(&xd, &d, &mut f);
                let y: Vec<Vect<2>> = f.iter().zip(&m).map(|(f, m)| -f / *m).collect();
                let num: f64 = y.iter().zip(&dv).zip(&m).map(|((a, b), m)| m * a.dot(b)).sum();
                let den: f64 = dv.iter().zip(&m).map(|(a, m)| m * a.norm_squared()).sum();
                lambda = num / den;
                let norm = y
                    .iter()
                    .zip(&m)
                    .map(|(a, m)| m * a.norm_squared())
                    .sum::<f64>()
                    .sqrt();
                dv = y.iter().map(|a| a / norm).collect();
            }
            assert!(
                lambda > 0.0 && lambda <= bound,
                "squeeze {squeeze}: {lambda} > bound {bound}"
            );
            assert!(
                bound < 20.0 * lambda,
                "squeeze {squeeze}: bound {bound} vs {lambda}"
            );
            eprintln!(
                "squeeze {squeeze}: lambda {lambda:.4e}, bound {bound:.4e}, ratio {:.2}",
                bound / lambda
            );
        }
    }

    /// A reference with two particles squeezed to a hundredth of a spacing apart (what a
    /// renewal after large plastic flow can meet, METHOD.md §10.4): with `1/|X_ij|^2` the pair
    /// would be 10^4 times stiffer than a lattice pair and need a 100 times shorter step; the
    /// floor of the distance keeps its frequency bound within a few times the lattice's.
    #[test]
    fn squeezed_reference_pair_is_not_stiffer_than_at_half_a_spacing() {
        let set = box_set::<2>(10, 1.3, Distribution::Lattice, 0);
        let n = set.x.len();
        let m: Vec<f64> = set.vol.iter().map(|v| 8.9e3 * v).collect();
        let modulus = vec![46e9; n];
        let d = Domain::open();
        let lattice =
            HourglassControl::new(&set.x, &set.vol, &set.g, &modulus, &d, 0.1).frequency_squared_bound(&m);
        let mut x = set.x.clone();
        let (a, b) = (44, 45);
        x[b] = x[a] + (x[b] - x[a]) * 0.01;
        let squeezed =
            HourglassControl::new(&x, &set.vol, &set.g, &modulus, &d, 0.1).frequency_squared_bound(&m);
        assert!(squeezed < 4.0 * lattice, "{squeezed} vs lattice {lattice}");
        assert!(squeezed > lattice, "{squeezed} vs lattice {lattice}");
    }

    #[test]
    fn vanishes_on_affine_motion_and_is_the_gradient_of_its_energy() {
        let set = box_set::<2>(10, 1.3, Distribution::Jittered(0.2), 3);
        let n = set.x.len();
        let modulus = vec![1.0; n];
        let d = Domain::open();
        let mut hg = HourglassControl::new(&set.x, &set.vol, &set.g, &modulus, &d, 0.1);
        // Affine: rotation + stretch + translation.
        let a = Mat::<2>::new(1.1 * 0.8, -0.6, 0.6, 0.9 * 0.8);
        let x: Vec<Vect<2>> = set.x.iter().map(|p| a * p + Vect::<2>::new(0.3, -0.2)).collect();
        let mut f = vec![Vect::<2>::zeros(); n];
        let e = hg.add_forces(&x, &d, &mut f);
        assert!(e < 1e-28, "energy on affine motion {e}");
        assert!(f.iter().all(|v| v.norm() < 1e-12));
        // Random perturbation: force = -dE/dx by central differences; momenta conserved.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let x: Vec<Vect<2>> = set
            .x
            .iter()
            .map(|p| p + Vect::<2>::from_fn(|_, _| rng.random_range(-0.02..0.02)))
            .collect();
        let mut f = vec![Vect::<2>::zeros(); n];
        hg.add_forces(&x, &d, &mut f);
        let fsum: Vect<2> = f.iter().sum();
        let fscale: f64 = f.iter().map(|v| v.norm()).sum();
        assert!(fsum.norm() < 1e-12 * fscale);
        let torque: f64 = x.iter().zip(&f).map(|(p, q)| p[0] * q[1] - p[1] * q[0]).sum();
        assert!(torque.abs() < 1e-12 * fscale);
        for &(pi, c) in &[(5usize, 0usize), (37, 1), (64, 0)] {
            let h = 1e-7;
            let mut xp = x.clone();
            xp[pi][c] += h;
            let mut xm = x.clone();
            xm[pi][c] -= h;
            let mut dummy = vec![Vect::<2>::zeros(); n];
            let ep = hg.add_forces(&xp, &d, &mut dummy);
            let em = hg.add_forces(&xm, &d, &mut dummy);
            let fd = -(ep - em) / (2.0 * h);
            assert!(
                (fd - f[pi][c]).abs() < 1e-6 * fscale / n as f64,
                "{fd} vs {}",
                f[pi][c]
            );
        }
        // Power identity: sum P(v) = -sum v . F.
        hg.add_forces(&x, &d, &mut f.clone());
        let v: Vec<Vect<2>> = (0..n)
            .map(|_| Vect::<2>::from_fn(|_, _| rng.random_range(-1.0..1.0)))
            .collect();
        let mut pw = vec![0.0; n];
        hg.power(&v, &mut pw);
        let lhs: f64 = pw.iter().sum();
        let rhs: f64 = -v.iter().zip(&f).map(|(a, b)| a.dot(b)).sum::<f64>();
        assert!(
            (lhs - rhs).abs() < 1e-12 * (lhs.abs() + rhs.abs()),
            "{lhs} vs {rhs}"
        );
    }
}
