//! The headline metrics of the study and its acceptance criteria.

use std::collections::BTreeMap;

use sph_core::linear_stability::*;

use super::cases::*;
use super::study::Study;
use crate::report::fmt_num;

pub(super) fn metrics(st: &Study, m: &mut BTreeMap<String, f64>) {
    let mut put = |k: String, v: f64| {
        if v.is_finite() {
            m.insert(k, v);
        }
    };
    let z = Prestress::Zero;
    for v in Variant::ALL {
        let key = v.key();
        for (eta, suffix) in [(1.2, ""), (1.5, "_h1.5")] {
            for p in Prestress::ALL {
                if let Some(c) = st.case(2, 8, eta, false, v, p) {
                    put(
                        format!("negative_eigenvalues_{key}_{}{suffix}", p.name()),
                        c.negative as f64,
                    );
                }
                if p != z {
                    if let Some(b) = st.bloch(2, eta, v, p) {
                        put(
                            format!("bz_min_softening_{key}_{}{suffix}", p.name()),
                            b.bz_softening.0,
                        );
                    }
                }
            }
            if let Some(c) = st.case(2, 8, eta, false, v, z) {
                put(format!("spurious_zero_modes_{key}{suffix}"), c.spurious as f64);
                put(
                    format!("softest_nonzero_ratio_{key}{suffix}"),
                    c.softest_nonzero_ratio,
                );
            }
            if let Some(b) = st.bloch(2, eta, v, z) {
                put(format!("long_wave_cL_rel_err_{key}{suffix}"), b.long_wave.0.abs());
                if let Some(s) = b.long_wave.1 {
                    put(format!("long_wave_cS_rel_err_{key}{suffix}"), s.abs());
                }
            }
        }
    }
    let fpm = Variant::Fpm;
    if let Some(c) = st.case(2, 8, 1.2, false, fpm, z) {
        put("negative_eigenvalues_fpm_unstressed".into(), c.negative as f64);
        if let Some(a) = c.acoustic_ratio {
            put("acoustic_mode_ratio_fpm".into(), a);
        }
    }
    let unstressed_fpm: Vec<&CaseResult> = st
        .cases
        .iter()
        .filter(|c| {
            c.spec.variant == fpm && c.spec.prestress == z && c.spec.volume == VolumeModel::Continuity
        })
        .collect();
    if !unstressed_fpm.is_empty() {
        put(
            "negative_eigenvalues_fpm_unstressed_all".into(),
            unstressed_fpm.iter().map(|c| c.negative).max().unwrap_or(0) as f64,
        );
        put(
            "min_eigenvalue_ratio_fpm_unstressed".into(),
            unstressed_fpm
                .iter()
                .map(|c| c.min_ratio)
                .fold(f64::INFINITY, f64::min),
        );
    }
    put(
        "complex_eigenvalues_max".into(),
        st.cases.iter().map(|c| c.complex).max().unwrap_or(0) as f64,
    );
    for (eta, suffix) in [(1.5, ""), (1.2, "_h1.2")] {
        if let Some(c) = st.case(2, 8, eta, true, fpm, z) {
            put(
                format!("spurious_zero_modes_fpm_jittered{suffix}"),
                c.spurious as f64,
            );
            put(format!("zero_mode_ratio_jittered{suffix}"), c.cluster.1);
            put(format!("zero_mode_ratio_jittered_min{suffix}"), c.cluster.0);
            put(format!("softest_mode_ratio_jittered{suffix}"), c.after_cluster);
            if let Some((r, _)) = c.softest_non_nyquist {
                put(format!("softest_non_nyquist_ratio_jittered{suffix}"), r);
            }
            if let Some(a) = c.acoustic_ratio {
                put(format!("acoustic_mode_ratio_jittered{suffix}"), a);
            }
        }
        if let Some(c) = st.case(2, 8, eta, true, Variant::FpmStabilised, z) {
            put(
                format!("spurious_zero_modes_fpm_stabilised_jittered{suffix}"),
                c.spurious as f64,
            );
            put(
                format!("softest_nonzero_ratio_fpm_stabilised_jittered{suffix}"),
                c.softest_nonzero_ratio,
            );
        }
    }
    for (dim, n, key) in [(2usize, 12usize, "12x12"), (1, 16, "1d"), (3, 6, "3d")] {
        if let Some(c) = st.case(dim, n, 1.2, false, fpm, z) {
            put(format!("spurious_zero_modes_fpm_{key}"), c.spurious as f64);
        }
        if let Some(c) = st.case(dim, n, 1.2, false, Variant::FpmStabilised, z) {
            put(
                format!("spurious_zero_modes_fpm_stabilised_{key}"),
                c.spurious as f64,
            );
        }
    }
    for (dim, key) in [(1usize, "1d"), (3, "3d")] {
        if let Some(b) = st.bloch(dim, 1.2, fpm, z) {
            put(format!("long_wave_cL_rel_err_fpm_{key}"), b.long_wave.0.abs());
        }
    }
    let maxf = |f: &dyn Fn(&CaseResult) -> Option<f64>| -> f64 {
        st.cases.iter().filter_map(f).fold(f64::NAN, f64::max)
    };
    put(
        "stiffness_asymmetry_unstressed_max".into(),
        maxf(&|c| (c.spec.prestress == z).then_some(c.asymmetry)),
    );
    if let Some(c) = st.case(2, 8, 1.2, false, fpm, Prestress::Tension) {
        put("stiffness_asymmetry_fpm_tension".into(), c.asymmetry);
    }
    put("fd_vs_analytic_max".into(), maxf(&|c| c.fd_vs_analytic));
    put("bloch_vs_full_max".into(), maxf(&|c| c.bloch_vs_full));
    put(
        "zero_mode_gradient_ratio_max".into(),
        maxf(&|c| {
            if c.spec.lattice.jitter == 0.0 {
                c.zero_mode_gradient_ratio
            } else {
                None
            }
        }),
    );
    put("hourglass_alpha".into(), HOURGLASS_ALPHA);
    // Long-wave effect of the pre-stress (tension), 2D fpm h = 1.2 dx: shift of omega_L / (c_L k)
    // at k dx = LONG_WAVE_KDX against the unstressed value, with continuity and fixed volumes.
    if let Some(b0) = st.bloch(2, 1.2, fpm, z) {
        if let Some(b) = st.bloch(2, 1.2, fpm, Prestress::Tension) {
            put(
                "prestress_long_wave_shift_fpm".into(),
                b.long_wave.0 - b0.long_wave.0,
            );
        }
        if let Some(b) = st.bloch_fixed(1.2, fpm, Prestress::Tension) {
            put(
                "prestress_long_wave_shift_fpm_fixed_volume".into(),
                b.long_wave.0 - b0.long_wave.0,
            );
        }
    }
}

/// One acceptance criterion: (what, measured, ok).
pub(super) type Criterion = (String, String, bool);

pub(super) fn acceptance(st: &Study, m: &BTreeMap<String, f64>) -> (bool, String, Vec<Criterion>) {
    let get = |k: &str| m.get(k).copied();
    let num = |k: &str| get(k).map_or("missing".to_owned(), fmt_num);
    let mut c: Vec<Criterion> = Vec::new();
    let complex_unstressed_fpm = st
        .cases
        .iter()
        .filter(|r| r.spec.variant == Variant::Fpm && r.spec.prestress == Prestress::Zero)
        .map(|r| r.complex)
        .max()
        .unwrap_or(0);
    c.push((
        format!(
            "unstressed fpm: no eigenvalue below -{} lambda_max (every lattice, jittered set and dimension), none complex",
            fmt_num(NEGATIVE_TOL)
        ),
        format!(
            "{} negative, {} complex; most negative ratio {}",
            num("negative_eigenvalues_fpm_unstressed_all"),
            complex_unstressed_fpm,
            num("min_eigenvalue_ratio_fpm_unstressed")
        ),
        get("negative_eigenvalues_fpm_unstressed_all") == Some(0.0) && complex_unstressed_fpm == 0,
    ));
    c.push((
        format!(
            "unstressed K symmetric to round-off (asymmetry ≤ {})",
            fmt_num(SYMMETRY_TOL)
        ),
        format!("largest asymmetry {}", num("stiffness_asymmetry_unstressed_max")),
        get("stiffness_asymmetry_unstressed_max").is_some_and(|a| a <= SYMMETRY_TOL),
    ));
    c.push((
        format!("long-wave branches of unstressed fpm within 1 % of c_L and c_S (2D, h = 1.2 dx, k dx = {LONG_WAVE_KDX})"),
        format!(
            "c_L {}, c_S {}",
            num("long_wave_cL_rel_err_fpm"),
            num("long_wave_cS_rel_err_fpm")
        ),
        get("long_wave_cL_rel_err_fpm").is_some_and(|e| e < 0.01)
            && get("long_wave_cS_rel_err_fpm").is_some_and(|e| e < 0.01),
    ));
    let nq = nyquist_spurious(2) as f64;
    c.push((
        "8x8 periodic lattice, fpm, h = 1.2 dx and 1.5 dx: 6 spurious zero modes (METHOD.md §10.1)".into(),
        format!(
            "{} and {}",
            num("spurious_zero_modes_fpm"),
            num("spurious_zero_modes_fpm_h1.5")
        ),
        get("spurious_zero_modes_fpm") == Some(nq) && get("spurious_zero_modes_fpm_h1.5") == Some(nq),
    ));
    c.push((
        "hourglass control (alpha = 0.1) leaves no spurious zero mode (8x8, both h, lattice and jittered)"
            .into(),
        format!(
            "{}, {}, {}, {}",
            num("spurious_zero_modes_fpm_stabilised"),
            num("spurious_zero_modes_fpm_stabilised_h1.5"),
            num("spurious_zero_modes_fpm_stabilised_jittered_h1.2"),
            num("spurious_zero_modes_fpm_stabilised_jittered")
        ),
        [
            "spurious_zero_modes_fpm_stabilised",
            "spurious_zero_modes_fpm_stabilised_h1.5",
            "spurious_zero_modes_fpm_stabilised_jittered_h1.2",
            "spurious_zero_modes_fpm_stabilised_jittered",
        ]
        .iter()
        .all(|k| get(k) == Some(0.0)),
    ));
    c.push((
        "the analysis itself: central differences = analytic material stiffness, Bloch = full spectrum (≤ 1e-10)".into(),
        format!("{}, {}", num("fd_vs_analytic_max"), num("bloch_vs_full_max")),
        get("fd_vs_analytic_max").is_some_and(|e| e <= 1e-10) && get("bloch_vs_full_max").is_some_and(|e| e <= 1e-10),
    ));
    let cont = fixed_volume_shift_continuum();
    c.push((
        format!(
            "geometric stiffness at long waves (2D fpm, h = 1.2 dx, tension): the pre-stress shifts \
             omega_L/(c_L k) by 0 with continuity volumes (|shift| < 1e-5) and by the continuum {} with \
             fixed volumes (within 5 %)",
            fmt_num(cont)
        ),
        format!(
            "{} and {}",
            num("prestress_long_wave_shift_fpm"),
            num("prestress_long_wave_shift_fpm_fixed_volume")
        ),
        get("prestress_long_wave_shift_fpm").is_some_and(|x| x.abs() < 1e-5)
            && get("prestress_long_wave_shift_fpm_fixed_volume")
                .is_some_and(|x| ((x - cont) / cont).abs() < 0.05),
    ));
    let pass = c.iter().all(|x| x.2);
    let verdict = format!(
        "8x8 lattice h=1.2dx: {} spurious zero modes (fpm; gradient-only {}, none {}; {} with hourglass control); \
         unstressed fpm {} negative eigenvalues; ±1e-3 G pre-stress: fpm {} negative in tension, {} in compression \
         (h=1.5dx: {}, {}); long-wave c_L error {}",
        num("spurious_zero_modes_fpm"),
        num("spurious_zero_modes_gradient_only"),
        num("spurious_zero_modes_none"),
        num("spurious_zero_modes_fpm_stabilised"),
        num("negative_eigenvalues_fpm_unstressed_all"),
        num("negative_eigenvalues_fpm_tension"),
        num("negative_eigenvalues_fpm_compression"),
        num("negative_eigenvalues_fpm_tension_h1.5"),
        num("negative_eigenvalues_fpm_compression_h1.5"),
        num("long_wave_cL_rel_err_fpm"),
    );
    (pass, verdict, c)
}
