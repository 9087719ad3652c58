//! Criterion benchmarks of one whole solver step (`Solver::step`: kick-drift-kick, `fpm`
//! correction, compatible energy update; see `reports/BENCHMARKS.md`, "Whole step").
//!
//! Blocks: the core benchmarks' jittered lattices (`sph_bench::impact_block`), 200^2 in 2D
//! (plane strain, h/dx = 1.035, about 13 neighbours) and 46^3 in 3D (h/dx = 0.975, about 30),
//! spacing 1 mm, two halves colliding at 300 m/s (the jump smoothed over two spacings).
//! Materials: `paper-steel-elastic` and `paper-steel` (J2 perfect plasticity, Y = 1.2 GPa).
//! Smoothing: constant scalar and tensor (eq. 18). 1 and 2 rayon threads.
//!
//! A benchmark iteration is the next step of one persistent solver, so work that a solver
//! reuses between steps is amortised as in a run. The solver starts from a state taken
//! `PRE_STEPS` steps into the impact (so the plastic material is already yielding: asserted
//! at setup) and is restarted from that state every `SEGMENT` steps so the motion stays in
//! the range validated for this setup. The restart and one untimed step after it (fresh
//! allocations fault in) are outside the timing (`iter_custom`). A failed step panics: it
//! is a benchmark bug. Throughput is in particle-steps.
//!
//! `cargo bench -p sph-bench --bench step` runs everything (a few minutes); `-- --test` is a
//! smoke run (each benchmark one step); `-- 3d_n97336` selects one set; `-- stage_strength`
//! the strength stage alone (elastic against elastic-plastic); `-- step_full` the
//! Mie-Grueneisen + Johnson-Cook step without and with hourglass control.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, SamplingMode, Throughput};
use sph_bench::{eta, impact_block, pool, STEP_DX};
use sph_core::material::{self, Material};
use sph_core::solver::{Solver, SolverConfig, State};
use sph_core::{Domain, SmoothingModel};

/// Thread counts.
const THREADS: [usize; 2] = [1, 2];
/// Steps from the initial impact state to the state the benchmarks start from; the plastic
/// material yields within them.
const PRE_STEPS: usize = 5;
/// Steps of one solver before it is restarted from the start state.
const SEGMENT: u64 = 100;

/// One benchmarked configuration: a start state and what the solver is built with.
struct Case<const D: usize> {
    name: String,
    start: State<D>,
    materials: Vec<Material>,
    config: SolverConfig,
}

fn build<const D: usize>(case: &Case<D>, state: State<D>) -> Solver<D> {
    let mut s = Solver::new(state, case.materials.clone(), Domain::open(), case.config.clone())
        .unwrap_or_else(|e| panic!("{}: setup failed: {e}", case.name));
    // As the verification runs do: no copies of the state for a failure report.
    s.discard_last_good();
    s
}

fn step_or_panic<const D: usize>(solver: &mut Solver<D>, name: &str) {
    if let Err(e) = solver.step() {
        panic!("{name}: step failed (benchmark bug): {e}");
    }
}

/// Largest equivalent plastic strain and the fraction of particles that have yielded.
fn plastic_summary<const D: usize>(s: &Solver<D>) -> (f64, f64) {
    let pl = s.state.plastic_state().unwrap_or(&[]);
    let max = pl.iter().map(|p| p.eps_p).fold(0.0, f64::max);
    let yielded = pl.iter().filter(|p| p.eps_p > 0.0).count();
    (max, yielded as f64 / s.len() as f64)
}

/// Mean neighbour count (self included) over all particles and over those farther than the
/// support radius from every face of the block (`side` spacings wide).
fn neighbour_means<const D: usize>(s: &Solver<D>, side: f64) -> (f64, f64, usize, usize) {
    let nl = s.neighbours();
    let p = &s.state.particles;
    let r = 2.0 * eta(D) * STEP_DX;
    let l = side * STEP_DX;
    let (mut sum_in, mut n_in) = (0usize, 0usize);
    let (mut min, mut max) = (usize::MAX, 0);
    for i in 0..s.len() {
        let c = nl.count(i);
        min = min.min(c);
        max = max.max(c);
        if (0..D).all(|k| p.x[i][k] > r && l - p.x[i][k] > r) {
            sum_in += c;
            n_in += 1;
        }
    }
    (
        nl.pairs() as f64 / s.len() as f64,
        sum_in as f64 / n_in.max(1) as f64,
        min,
        max,
    )
}

/// A persistent solver of one case: steps, restarts, energy bookkeeping.
struct Run<'a, const D: usize> {
    case: &'a Case<D>,
    solver: Solver<D>,
    /// Steps since the last restart.
    steps: u64,
    /// Timed steps over all segments.
    timed: u64,
    restarts: u64,
    /// Total energy at the start of the segment.
    e0: f64,
    /// Largest `|E - E0| / E0` at the end of a segment.
    energy_err: f64,
}

impl<'a, const D: usize> Run<'a, D> {
    fn new(case: &'a Case<D>) -> Self {
        let mut run = Run {
            case,
            solver: build(case, case.start.clone()),
            steps: 0,
            timed: 0,
            restarts: 0,
            e0: 0.0,
            energy_err: 0.0,
        };
        run.warm();
        run
    }

    /// The untimed first step of a segment.
    fn warm(&mut self) {
        self.e0 = self.solver.diagnostics().total;
        step_or_panic(&mut self.solver, &self.case.name);
        self.steps = 1;
    }

    fn end_segment(&mut self) {
        let e = self.solver.diagnostics().total;
        self.energy_err = self.energy_err.max((e - self.e0).abs() / self.e0);
    }

    fn restart(&mut self) {
        self.end_segment();
        self.solver = build(self.case, self.case.start.clone());
        self.restarts += 1;
        self.warm();
    }

    /// `iters` timed steps (in the current pool).
    fn time(&mut self, iters: u64) -> Duration {
        let mut total = Duration::ZERO;
        for _ in 0..iters {
            if self.steps >= SEGMENT {
                self.restart();
            }
            let t0 = Instant::now();
            let r = self.solver.step();
            total += t0.elapsed();
            if let Err(e) = r {
                panic!("{}: step failed (benchmark bug): {e}", self.case.name);
            }
            self.steps += 1;
            self.timed += 1;
        }
        total
    }
}

fn dimension<const D: usize>(c: &mut Criterion, n: usize) {
    let setup = pool(2);
    let mut cases: Vec<Case<D>> = Vec::new();
    for (mname, mat) in [
        ("elastic", material::paper_steel_elastic()),
        ("plastic", material::paper_steel()),
    ] {
        for (sname, smoothing) in [
            ("scalar", SmoothingModel::ConstantScalar),
            ("tensor", SmoothingModel::Tensor),
        ] {
            let config = SolverConfig {
                smoothing,
                ..Default::default()
            };
            let p = impact_block::<D>(n, mat.rho0);
            let np = p.len();
            let mut case = Case {
                name: format!("{D}d_n{np}_{mname}_{sname}"),
                start: State::new(p, vec![None; np]),
                materials: vec![mat.clone()],
                config,
            };
            case.start = setup.install(|| {
                let mut s = build(&case, case.start.clone());
                for _ in 0..PRE_STEPS {
                    step_or_panic(&mut s, &case.name);
                }
                let (eps_max, frac) = plastic_summary(&s);
                if mat.strength.has_plasticity() {
                    assert!(
                        eps_max > 0.0,
                        "{}: no plastic flow after {PRE_STEPS} steps: the benchmark would not \
                         exercise the return mapping",
                        case.name
                    );
                }
                let side = (np as f64).powf(1.0 / D as f64).round();
                let (mean, interior, min, max) = neighbour_means(&s, side);
                eprintln!(
                    "{}: {np} particles, h/dx = {}, dt = {:.3e} s; start state (step {PRE_STEPS}): \
                     neighbours mean {mean:.2}, interior {interior:.2}, min {min}, max {max}; eps_p \
                     max {eps_max:.3e}, yielded {:.1} %",
                    case.name,
                    eta(D),
                    s.dt_last,
                    100.0 * frac
                );
                s.state.clone()
            });
            cases.push(case);
        }
    }

    let mut g = c.benchmark_group("step");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_millis(1500));
    for case in &cases {
        g.throughput(Throughput::Elements(case.start.particles.len() as u64));
        for t in THREADS {
            let p = pool(t);
            let mut run = p.install(|| Run::new(case));
            g.bench_function(BenchmarkId::new(case.name.as_str(), format!("{t}t")), |b| {
                b.iter_custom(|iters| p.install(|| run.time(iters)))
            });
            if run.timed == 0 {
                // Filtered out (`cargo bench -- PATTERN`).
                continue;
            }
            run.end_segment();
            let s = &run.solver;
            let (eps_max, frac) = plastic_summary(s);
            let d = s.diagnostics();
            eprintln!(
                "{}/{t}t: {} timed steps, {} restarts; at step {}: eps_p max {eps_max:.3e}, yielded \
                 {:.1} %, neighbours mean {:.2} min {} max {}, aspect max {:.3}, v max {:.1} m/s, \
                 max segment |dE|/E0 {:.1e}",
                case.name,
                run.timed,
                run.restarts,
                s.state.step,
                100.0 * frac,
                d.neighbours_mean,
                d.neighbours_min,
                d.neighbours_max,
                d.aspect_max,
                d.v_max,
                run.energy_err
            );
        }
    }
    g.finish();
}

/// Stage benchmark `stage_strength`: the strength package's drift update alone (Jaumann
/// rate, plus the radial return for the plastic material), 1 thread, on the 3D start state of
/// the whole-step cases with tensor smoothing; an iteration advances the deviatoric stress by
/// the start state's time step with its velocity gradient, restarting from the start state
/// every `SEGMENT` iterations. The whole-step difference between the materials is within
/// the noise of a shared machine; this isolates the stage where they differ.
fn strength_stage(c: &mut Criterion) {
    let n = 97_336;
    let p1 = pool(1);
    let mut g = c.benchmark_group("stage_strength");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(1500));
    for (mname, mat) in [
        ("elastic", material::paper_steel_elastic()),
        ("plastic", material::paper_steel()),
    ] {
        let config = SolverConfig {
            smoothing: SmoothingModel::Tensor,
            ..Default::default()
        };
        let p = impact_block::<3>(n, mat.rho0);
        let np = p.len();
        let case = Case {
            name: format!("3d_n{np}_{mname}_tensor"),
            start: State::new(p, vec![None; np]),
            materials: vec![mat.clone()],
            config,
        };
        let mut s = p1.install(|| {
            let mut s = build(&case, case.start.clone());
            for _ in 0..PRE_STEPS {
                step_or_panic(&mut s, &case.name);
            }
            s
        });
        let start = s.state.clone();
        let dt = s.dt_last;
        g.throughput(Throughput::Elements(np as u64));
        let mut done = 0u64;
        g.bench_function(BenchmarkId::new(case.name.as_str(), "1t"), |b| {
            b.iter_custom(|iters| {
                p1.install(|| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        if done.is_multiple_of(SEGMENT) {
                            s.state.clone_from(&start);
                        }
                        let t0 = Instant::now();
                        assert!(s.advance_package("strength", dt), "no strength package");
                        total += t0.elapsed();
                        done += 1;
                    }
                    total
                })
            })
        });
    }
    g.finish();
}

/// Steel with Mie-Grueneisen and Johnson-Cook (4340-like: `A = 792 MPa`, `B = 510 MPa`,
/// `n = 0.26`, `C = 0.014`, `m = 1.03`): the full physics of the speed issue's scene.
fn steel_mg_jc() -> Material {
    Material {
        name: "steel-mg-jc".to_string(),
        rho0: 7830.0,
        eos: material::Eos::MieGruneisen {
            c0: 4569.0,
            s: 1.49,
            gamma0: 2.17,
        },
        strength: material::Strength::JohnsonCook {
            shear_modulus: 81.8e9,
            a: 792e6,
            b: 510e6,
            n: 0.26,
            c: 0.014,
            eps_dot0: 1.0,
            m: 1.03,
            t_room: 294.0,
            t_melt: 1793.0,
            heat_capacity: 477.0,
            taylor_quinney: 0.9,
        },
    }
}

/// Whole-step benchmarks `step_full/3d_n97336_mgjc_tensor{,_hg}/1t`: the 3D block of the
/// other cases in Mie-Grueneisen + Johnson-Cook steel, tensor smoothing, `fpm`, 1 thread,
/// without and with hourglass control (alpha 0.1, reference renewed at Green strain 0.05),
/// for the cost of the control per step.
fn full_physics(c: &mut Criterion) {
    let n = 97_336;
    let p1 = pool(1);
    let mat = steel_mg_jc();
    let mut g = c.benchmark_group("step_full");
    g.sampling_mode(SamplingMode::Flat)
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_millis(1500));
    for (suffix, hourglass) in [("", None), ("_hg", Some(0.1))] {
        let config = SolverConfig {
            smoothing: SmoothingModel::Tensor,
            hourglass,
            hourglass_reset_strain: hourglass.map(|_| 0.05),
            ..Default::default()
        };
        let p = impact_block::<3>(n, mat.rho0);
        let np = p.len();
        let mut case = Case {
            name: format!("3d_n{np}_mgjc_tensor{suffix}"),
            start: State::new(p, vec![None; np]),
            materials: vec![mat.clone()],
            config,
        };
        case.start = p1.install(|| {
            let mut s = build(&case, case.start.clone());
            for _ in 0..PRE_STEPS {
                step_or_panic(&mut s, &case.name);
            }
            let (eps_max, frac) = plastic_summary(&s);
            assert!(
                eps_max > 0.0,
                "{}: no plastic flow after {PRE_STEPS} steps",
                case.name
            );
            eprintln!(
                "{}: start state (step {PRE_STEPS}): eps_p max {eps_max:.3e}, yielded {:.1} %",
                case.name,
                100.0 * frac
            );
            s.state.clone()
        });
        g.throughput(Throughput::Elements(np as u64));
        let mut run = p1.install(|| Run::new(&case));
        g.bench_function(BenchmarkId::new(case.name.as_str(), "1t"), |b| {
            b.iter_custom(|iters| p1.install(|| run.time(iters)))
        });
        if run.timed > 0 {
            run.end_segment();
            let d = run.solver.diagnostics();
            eprintln!(
                "{}/1t: {} timed steps, {} restarts; hourglass resets {}, max segment |dE|/E0 {:.1e}",
                case.name, run.timed, run.restarts, d.hourglass_resets, run.energy_err
            );
        }
    }
    g.finish();
}

fn two_d(c: &mut Criterion) {
    dimension::<2>(c, 40_000);
}

fn three_d(c: &mut Criterion) {
    dimension::<3>(c, 97_336);
}

criterion_group!(benches, two_d, three_d, strength_stage, full_physics);
criterion_main!(benches);
