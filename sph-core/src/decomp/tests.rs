//! Rank-count comparison on threads: a decomposed run's particles, gathered in the global
//! order, are bit-identical to the undecomposed run's after every step checked.

use super::*;
use crate::run::{build_solver, solver_config};
use crate::scene::Scene;
use crate::solver::Solver;

/// `text` with `edits` applied (each `(from, to)` must occur).
fn edited(text: &str, edits: &[(&str, &str)]) -> String {
    let mut s = text.to_owned();
    for (a, b) in edits {
        assert!(s.contains(a), "the case file has `{a}`");
        s = s.replace(a, b);
    }
    s
}

fn solver_of<const D: usize>(text: &str, resort_every: u64) -> Solver<D> {
    let scene = Scene::from_toml_str(text, "test").expect("scene parses");
    let mut config = solver_config(&scene);
    config.resort_every = resort_every;
    build_solver::<D>(&scene, config).expect("solver builds").0
}

/// Step the undecomposed run and the run on 1-4 thread ranks `steps` times towards `t_end`;
/// assert the gathered state equals the undecomposed one's bit for bit after every step.
fn compare_rank_counts<const D: usize>(text: &str, resort_every: u64, steps: usize, t_end: f64) {
    let mut reference = solver_of::<D>(text, resort_every);
    let n = reference.len();
    let all: Vec<usize> = (0..n).collect();
    let mut want = Vec::new();
    for _ in 0..steps {
        reference.step_towards(t_end).expect("the undecomposed run steps");
        want.push(reference.export_rows(&all).state_bits().expect("bits"));
    }
    for ranks in 1..=4 {
        let got = run_threads(ranks, |comm| {
            let mut d = Decomposed::new(comm, solver_of::<D>(text, resort_every)).expect("splits");
            let mut bits = Vec::new();
            for _ in 0..steps {
                d.step_towards(t_end).expect("the decomposed run steps");
                bits.push(d.gather_rows().expect("gathers").state_bits().expect("bits"));
            }
            (bits, d.solver().len(), d.owned_range())
        });
        for (rank, (bits, local, owned)) in got.iter().enumerate() {
            for (s, (b, w)) in bits.iter().zip(&want).enumerate() {
                let first = b.iter().zip(w).position(|(x, y)| x != y);
                assert!(
                    b.len() == w.len() && first.is_none(),
                    "{ranks} ranks, rank {rank}: step {} differs from the undecomposed run \
                     (first differing word {first:?}; {} words, want {})",
                    s + 1,
                    b.len(),
                    w.len()
                );
            }
            assert!(
                *local <= n && owned.end > owned.start,
                "rank {rank} of {ranks} owns particles"
            );
        }
    }
}

#[test]
fn decomposed_impact_2d_is_bit_identical_on_1_to_4_ranks() {
    let text = edited(
        include_str!("../../../cases/cylinder-impact-800-2d-tensor.toml"),
        &[
            ("dx = 2e-6", "dx = 4e-6"),
            ("-0.46e-3", "-0.1e-3"),
            ("0.46e-3, 0.0]", "0.1e-3, 0.0]"),
        ],
    );
    // Re-sorts at steps 7 and 14: the Morton order of the whole run is kept across ranks.
    compare_rank_counts::<2>(&text, 7, 16, 0.05e-6);
}

#[test]
fn decomposed_impact_3d_is_bit_identical_on_1_to_4_ranks() {
    let text = edited(
        include_str!("../../../cases/cylinder-impact-800-3d-tensor.toml"),
        &[
            ("dx = 7.6e-6", "dx = 15.2e-6"),
            ("min = [-0.304e-3, -0.304e-3,", "min = [-0.1e-3, -0.1e-3,"),
            ("max = [0.304e-3, 0.304e-3,", "max = [0.1e-3, 0.1e-3,"),
        ],
    );
    compare_rank_counts::<3>(&text, 5, 12, 0.05e-6);
}

#[test]
fn partition_cuts_equal_work() {
    assert_eq!(partition(&[1; 8], 4), vec![0, 2, 4, 6, 8]);
    assert_eq!(partition(&[4, 1, 1, 1, 1], 2), vec![0, 1, 5]);
    assert_eq!(partition(&[1, 1], 3), vec![0, 1, 2, 2]);
}

#[test]
fn decomposed_schedule_gives_the_undecomposed_diagnostics_at_every_output() {
    let text = edited(
        include_str!("../../../cases/cylinder-impact-800-2d-tensor.toml"),
        &[
            ("dx = 2e-6", "dx = 4e-6"),
            ("-0.46e-3", "-0.1e-3"),
            ("0.46e-3, 0.0]", "0.1e-3, 0.0]"),
        ],
    );
    let schedule = [1e-9, 2e-9, 3e-9];
    let mut reference = solver_of::<2>(&text, 7);
    let (want, stopped) = crate::run::run_schedule(&mut reference, &schedule, |_, _, _| {}, |_| {}, || false);
    assert!(stopped.is_none());
    let want: Vec<String> = want.iter().map(|d| format!("{d:?}")).collect();
    for ranks in [1, 3] {
        let got = run_threads(ranks, |comm| {
            let mut d = Decomposed::new(comm, solver_of::<2>(&text, 7)).expect("splits");
            let mut mirror = (comm.rank() == 0).then(|| solver_of::<2>(&text, 7));
            let mut seen = Vec::new();
            let (diags, stopped) = run_schedule(
                &mut d,
                mirror.as_mut(),
                &schedule,
                |_, k, dg| seen.push((k, format!("{dg:?}"))),
                |_| {},
                || false,
            )
            .expect("runs");
            assert!(stopped.is_none());
            (comm.rank(), seen, diags.len())
        });
        let (_, seen, n) = &got[0];
        assert_eq!(*n, schedule.len() + 1);
        assert_eq!(
            seen.len(),
            schedule.len() + 1,
            "{ranks} ranks: rank 0 saw every output"
        );
        for (k, d) in seen {
            assert_eq!(d, &want[*k], "{ranks} ranks: output {k}");
        }
        assert!(
            got[1..].iter().all(|(_, s, _)| s.is_empty()),
            "only the mirror's rank sees outputs"
        );
    }
}

/// A doubly periodic elastic square with a shear wave `v_y = 20 sin(2 pi x / L)` m/s: the halo
/// crosses the periodic faces (minimum image), and no face is free.
const PERIODIC_WAVE: &str = r#"
[scene]
name = "periodic-wave"
dimension = 2
[domain]
periodic = { x = [0.0, 32e-6], y = [0.0, 32e-6] }
[discretisation]
dx = 1e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 1e-9
cfl = 0.3
[[materials]]
name = "steel"
preset = "paper-steel"
[[bodies]]
name = "square"
material = "steel"
shapes = [ { type = "box", min = [0.0, 0.0], max = [32e-6, 32e-6] } ]
velocity_field = { type = "expression", expression = "20 * sin(2 * 3.141592653589793 * x / 32e-6)", component = 1 }
"#;

#[test]
fn decomposed_periodic_wave_is_bit_identical_on_1_to_4_ranks() {
    compare_rank_counts::<2>(PERIODIC_WAVE, 6, 14, 1e-9);
}
