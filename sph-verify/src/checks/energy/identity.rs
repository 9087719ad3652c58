//! Part 1 of `energy`: the semi-discrete identity on random states.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sph_core::diagnostics::{cross3, pad3};
use sph_core::operator::{build_from_tensors, Correction, OperatorConfig};
use sph_core::testsets::{box_set, Distribution};
use sph_core::{Domain, Mat, Vect};

use super::{norm3, IdentityRow, ETA};

/// A random orthogonal matrix (Gram-Schmidt on a random matrix).
pub(super) fn random_orthogonal<const D: usize>(rng: &mut ChaCha8Rng) -> Mat<D> {
    loop {
        let a = Mat::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
        let mut q = Mat::<D>::zeros();
        let mut ok = true;
        for c in 0..D {
            let mut v: Vect<D> = a.column(c).into_owned();
            for k in 0..c {
                let qk: Vect<D> = q.column(k).into_owned();
                v -= qk * qk.dot(&v);
            }
            let nv = v.norm();
            if nv < 1e-2 {
                ok = false;
                break;
            }
            q.set_column(c, &(v / nv));
        }
        if ok {
            return q;
        }
    }
}

/// `x x F`-type torque of `D`-vectors, as 3 components.
fn torque<const D: usize>(r: &Vect<D>, f: &Vect<D>) -> [f64; 3] {
    cross3(pad3(r), pad3(f))
}

pub(super) fn identity_one<const D: usize>(
    n: usize,
    aniso: bool,
    variant: Correction,
    seed: u64,
) -> IdentityRow {
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(7919).wrapping_add(17));
    let set = box_set::<D>(n, ETA, Distribution::Jittered(0.3), seed);
    let np = set.x.len();
    let vol: Vec<f64> = set
        .vol
        .iter()
        .map(|v| v * (1.0 + rng.random_range(-0.2..0.2)))
        .collect();
    let g: Vec<Mat<D>> = if aniso {
        (0..np)
            .map(|_| {
                let q1 = random_orthogonal::<D>(&mut rng);
                let q2 = random_orthogonal::<D>(&mut rng);
                let a = Vect::<D>::from_fn(|_, _| rng.random_range(0.75..1.35));
                q1 * Mat::<D>::from_diagonal(&a) * q2 / set.h
            })
            .collect()
    } else {
        set.g.clone()
    };
    let v: Vec<Vect<D>> = (0..np)
        .map(|_| Vect::<D>::from_fn(|_, _| 100.0 * rng.random_range(-1.0..1.0)))
        .collect();
    let s: Vec<Mat<D>> = (0..np)
        .map(|i| {
            let a = Mat::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            (a + a.transpose()) * (0.5e9 * vol[i])
        })
        .collect();
    let t = Instant::now();
    let op = build_from_tensors(
        &set.x,
        &vol,
        &g,
        &Domain::open(),
        OperatorConfig {
            correction: variant,
            ..Default::default()
        },
    );
    let mut l = vec![Mat::<D>::zeros(); np];
    let mut at = vec![Vect::<D>::zeros(); np];
    op.velocity_gradient(&v, &mut l);
    op.apply_transpose(&s, &mut at);
    let wall = t.elapsed().as_secs_f64();
    let f: Vec<Vect<D>> = at.iter().map(|a| -a).collect();
    let mut sum_vf = 0.0;
    let mut scale = 0.0;
    let mut sum_power = 0.0;
    let mut fsum = Vect::<D>::zeros();
    let mut fabs = 0.0;
    let xc: Vect<D> = set.x.iter().sum::<Vect<D>>() / np as f64;
    let mut tsum = [0.0; 3];
    let mut tabs = 0.0;
    for i in 0..np {
        let vf = v[i].dot(&f[i]);
        sum_vf += vf;
        scale += vf.abs();
        let eps_dot = (l[i] + l[i].transpose()) * 0.5;
        sum_power += s[i].dot(&eps_dot);
        fsum += f[i];
        fabs += f[i].norm();
        let r = set.x[i] - xc;
        let tq = torque(&r, &f[i]);
        for k in 0..3 {
            tsum[k] += tq[k];
        }
        tabs += r.norm() * f[i].norm();
    }
    IdentityRow {
        dim: D,
        set: if aniso { "jittered+anisotropic" } else { "jittered" },
        variant,
        seed,
        particles: np,
        mean_neighbours: op.nl.pairs() as f64 / np as f64,
        fallbacks: op.fallbacks.total(),
        sum_vf,
        sum_power,
        scale,
        err: (sum_vf + sum_power).abs() / scale,
        force_sum_err: fsum.norm() / fabs,
        torque_err: (D > 1).then(|| norm3(tsum) / tabs),
        wall,
    }
}
