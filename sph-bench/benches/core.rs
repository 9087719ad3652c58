//! Criterion benchmarks of the core numerics (see `reports/BENCHMARKS.md`):
//!
//! * `kernel/*`: one M4 kernel evaluation (value and gradient), scalar and tensor forms;
//! * `neighbour_build/*`: `NeighbourList::build` (gather lists and their transpose, fresh
//!   allocations); `neighbour_rebuild/*`: the same in place (`NeighbourList::rebuild`, as the
//!   solver does when its candidate lists expire); `neighbour_verlet_filter/*`:
//!   `VerletLists::update` served from stored candidates (skin 0.15, the solver's default):
//!   filter, compare and, since the positions alternate between two states whose lists
//!   differ, assemble and transpose: what the solver does on most steps;
//! * `fpm_rebuild/*`: `CorrectedOperator::rebuild` with the `fpm` correction;
//! * `velocity_gradient/*`, `apply_transpose/*`: one application of the operator and of its
//!   adjoint;
//! * `fpm_build_apply_transpose/*`: the three above in sequence (the target).
//!
//! Particle sets: jittered lattices of about 10^4 and 10^5 particles in 2D and 3D with
//! mildly anisotropic tensor smoothing (`sph_bench::standard_set`), 1 and 2 rayon threads.
//! Throughput is in neighbour pairs (self pairs included), per evaluation for the kernel.
//!
//! `cargo bench -p sph-bench` runs everything (a few minutes); `-- --test` is a smoke run.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput};
use sph_bench::{kernel_samples, neighbour_stats, pool, standard_set, BenchSet};
use sph_core::kernel::{grad_w_scalar, w_scalar, CubicSpline, TensorKernel};
use sph_core::linalg::{Mat, Vect};
use sph_core::neighbours::{NeighbourList, VerletLists};
use sph_core::{CorrectedOperator, Domain, OperatorConfig};

/// Particle counts (approximate: `side^D` with `side = round(n^(1/D))`).
const SIZES: [usize; 2] = [10_000, 100_000];
/// Thread counts.
const THREADS: [usize; 2] = [1, 2];

fn kernel_evaluation(c: &mut Criterion) {
    let mut group = c.benchmark_group("kernel");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    fn run<const D: usize>(group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>) {
        let k = CubicSpline;
        let h = 0.7;
        let r = kernel_samples::<D>(4096, h, 5);
        group.throughput(Throughput::Elements(r.len() as u64));
        group.bench_function(BenchmarkId::new("scalar_w_grad", format!("{D}d")), |b| {
            b.iter(|| {
                let mut acc = (0.0, Vect::<D>::zeros());
                for r in black_box(&r[..]) {
                    acc.0 += w_scalar(&k, r, h);
                    acc.1 += grad_w_scalar(&k, r, h);
                }
                acc
            })
        });
        // A mildly anisotropic, rotated G.
        let g = Mat::<D>::from_fn(|i, j| if i == j { 1.0 + 0.05 * i as f64 } else { 0.03 }) / h;
        let tk = TensorKernel::new(&k, &g);
        group.bench_function(BenchmarkId::new("tensor_w_grad", format!("{D}d")), |b| {
            b.iter(|| {
                let tk = black_box(&tk);
                let mut acc = (0.0, Vect::<D>::zeros());
                for r in black_box(&r[..]) {
                    let (w, g) = tk.w_grad(&k, r);
                    acc.0 += w;
                    acc.1 += g;
                }
                acc
            })
        });
    }
    run::<2>(&mut group);
    run::<3>(&mut group);
    group.finish();
}

/// Configure a group of heavy benchmarks: flat sampling, few samples, modest times.
fn heavy_group<'a>(
    c: &'a mut Criterion,
    name: &str,
    pairs: usize,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_millis(1500))
        .throughput(Throughput::Elements(pairs as u64));
    g
}

fn dimension<const D: usize>(c: &mut Criterion) {
    let domain = Domain::<D>::open();
    let k = CubicSpline;
    let config = OperatorConfig::default();
    for n in SIZES {
        let set: BenchSet<D> = standard_set::<D>(n);
        let nl = set.neighbours();
        let st = neighbour_stats(&set, &nl);
        eprintln!(
            "{D}D: {} particles (side {}), h/dx = {}, pairs {}, neighbours per particle (self \
             included): mean {:.2}, interior mean {:.2}, min {}, max {}",
            st.n,
            set.side,
            sph_bench::eta(D),
            st.pairs,
            st.mean,
            st.mean_interior,
            st.min,
            st.max
        );
        let pairs = st.pairs;
        let id = |t: usize| BenchmarkId::new(format!("{D}d_n{}", set.len()), format!("{t}t"));
        let mut op = CorrectedOperator::build(nl, &set.x, &set.vol, &set.kernels, &k, &domain, config);
        assert_eq!(op.fallbacks.total(), 0);
        let mut lg = vec![Mat::<D>::zeros(); set.len()];
        let mut force = vec![Vect::<D>::zeros(); set.len()];

        let mut g = heavy_group(c, "neighbour_build", pairs);
        for t in THREADS {
            let p = pool(t);
            g.bench_function(id(t), |b| {
                b.iter(|| p.install(|| NeighbourList::build(&set.x, &set.metric, &set.radius, &domain)))
            });
        }
        g.finish();

        // The solver's path: rebuild in place, reusing the allocations.
        let mut g = heavy_group(c, "neighbour_rebuild", pairs);
        for t in THREADS {
            let p = pool(t);
            let mut nl = set.neighbours();
            g.bench_function(id(t), |b| {
                b.iter(|| p.install(|| nl.rebuild(&set.x, &set.metric, &set.radius, &domain)))
            });
        }
        g.finish();

        // The solver's usual step: candidates from a search with a skin, filtered. Positions
        // alternate between the set and a copy stretched about the centre so that the
        // outermost particles move by 0.02 spacings: some pairs change every update (no
        // "unchanged" shortcut) while the candidates stay valid.
        let mut g = heavy_group(c, "neighbour_verlet_filter", pairs);
        let centre = set.x.iter().sum::<Vect<D>>() / set.x.len() as f64;
        let half = set.x.iter().map(|x| (x - centre).amax()).fold(0.0, f64::max);
        let f = 1.0 + 0.02 * set.dx / half;
        let stretched: Vec<Vect<D>> = set.x.iter().map(|x| centre + (x - centre) * f).collect();
        for t in THREADS {
            let p = pool(t);
            let mut vl = VerletLists::<D>::new(0.15);
            let mut nl = NeighbourList::default();
            p.install(|| vl.update(&set.x, &set.metric, &set.radius, &domain, &mut nl, true));
            let mut flip = false;
            g.bench_function(id(t), |b| {
                b.iter(|| {
                    flip = !flip;
                    let x = if flip { &stretched } else { &set.x };
                    p.install(|| vl.update(x, &set.metric, &set.radius, &domain, &mut nl, true))
                })
            });
            assert_eq!(vl.searches, 1, "the candidates must stay valid in this benchmark");
            assert!(
                vl.unchanged == 0,
                "the lists must change between the two position sets"
            );
        }
        g.finish();

        let mut g = heavy_group(c, "fpm_rebuild", pairs);
        for t in THREADS {
            let p = pool(t);
            g.bench_function(id(t), |b| {
                b.iter(|| p.install(|| op.rebuild(&set.x, &set.vol, &set.kernels, &k, &domain)))
            });
        }
        g.finish();

        let mut g = heavy_group(c, "velocity_gradient", pairs);
        for t in THREADS {
            let p = pool(t);
            g.bench_function(id(t), |b| {
                b.iter(|| p.install(|| op.velocity_gradient(&set.v, &mut lg)))
            });
        }
        g.finish();

        let mut g = heavy_group(c, "apply_transpose", pairs);
        for t in THREADS {
            let p = pool(t);
            g.bench_function(id(t), |b| {
                b.iter(|| p.install(|| op.apply_transpose(&set.s, &mut force)))
            });
        }
        g.finish();

        let mut g = heavy_group(c, "fpm_build_apply_transpose", pairs);
        for t in THREADS {
            let p = pool(t);
            g.bench_function(id(t), |b| {
                b.iter(|| {
                    p.install(|| {
                        op.rebuild(&set.x, &set.vol, &set.kernels, &k, &domain);
                        op.velocity_gradient(&set.v, &mut lg);
                        op.apply_transpose(&set.s, &mut force);
                    })
                })
            });
        }
        g.finish();
        black_box((&lg, &force));
    }
}

fn two_d(c: &mut Criterion) {
    dimension::<2>(c);
}

fn three_d(c: &mut Criterion) {
    dimension::<3>(c);
}

criterion_group!(benches, kernel_evaluation, two_d, three_d);
criterion_main!(benches);
