//! The study: what each tier runs, and its results with lookups.

use sph_core::linear_stability::*;

use super::cases::*;
use crate::check::Tier;

/// The smoothing lengths studied, in `dx`.
pub const ETAS: [f64; 2] = [1.2, 1.5];

/// Coefficients of the hourglass-control sweep (standard and full tiers).
pub const ALPHA_SWEEP: [f64; 5] = [0.01, 0.03, 0.1, 0.3, 1.0];

/// What each tier runs.
pub(super) struct Plan {
    pub(super) d1: Vec<usize>,
    pub(super) d2: Vec<usize>,
    /// 3D lattices (n, eta).
    pub(super) d3: Vec<(usize, f64)>,
    pub(super) bloch3: Vec<f64>,
    pub(super) alphas: Vec<f64>,
}

pub(super) fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            d1: vec![16],
            d2: vec![8],
            d3: vec![],
            bloch3: vec![],
            alphas: vec![],
        },
        Tier::Standard => Plan {
            d1: vec![16],
            d2: vec![8, 12],
            d3: vec![(6, 1.2)],
            bloch3: vec![1.2],
            alphas: ALPHA_SWEEP.to_vec(),
        },
        Tier::Full => Plan {
            d1: vec![16, 32],
            d2: vec![8, 12, 16],
            d3: vec![(6, 1.2), (8, 1.5)],
            bloch3: vec![1.2, 1.5],
            alphas: ALPHA_SWEEP.to_vec(),
        },
    }
}

pub(super) fn case_list(plan: &Plan) -> Vec<CaseSpec> {
    let mut cases = Vec::new();
    for (dim, ns) in [(1usize, &plan.d1), (2, &plan.d2)] {
        for &n in ns.iter() {
            for eta in ETAS {
                for lat in [LatticeSpec::regular(n, eta), LatticeSpec::jittered(n, eta)] {
                    for v in Variant::ALL {
                        for p in Prestress::ALL {
                            cases.push(CaseSpec::new(dim, lat, v, p));
                        }
                    }
                }
            }
        }
    }
    for &(n, eta) in &plan.d3 {
        for v in Variant::ALL {
            for p in Prestress::ALL {
                let mut c = CaseSpec::new(3, LatticeSpec::regular(n, eta), v, p);
                c.modes = p == Prestress::Zero && matches!(v, Variant::Fpm | Variant::FpmStabilised);
                cases.push(c);
            }
        }
        for v in [Variant::Fpm, Variant::FpmStabilised] {
            cases.push(CaseSpec::new(
                3,
                LatticeSpec::jittered(n, eta),
                v,
                Prestress::Zero,
            ));
        }
    }
    // Sensitivity: volumes held fixed.
    for eta in ETAS {
        for v in [Variant::Fpm, Variant::None] {
            for p in [Prestress::Tension, Prestress::Compression] {
                let mut c = CaseSpec::new(2, LatticeSpec::regular(8, eta), v, p);
                c.volume = VolumeModel::Fixed;
                cases.push(c);
            }
        }
    }
    // Hourglass coefficient sweep.
    for &alpha in plan.alphas.iter().filter(|&&a| a != HOURGLASS_ALPHA) {
        for eta in ETAS {
            for p in Prestress::ALL {
                let mut c = CaseSpec::new(2, LatticeSpec::regular(8, eta), Variant::FpmStabilised, p);
                c.alpha = alpha;
                c.modes = false;
                cases.push(c);
            }
            let mut c = CaseSpec::new(
                2,
                LatticeSpec::jittered(8, eta),
                Variant::FpmStabilised,
                Prestress::Zero,
            );
            c.alpha = alpha;
            c.modes = false;
            cases.push(c);
        }
    }
    cases
}

pub(super) fn bloch_list(plan: &Plan) -> Vec<BlochSpec> {
    let mut out = Vec::new();
    let dims: Vec<(usize, f64)> = ETAS
        .iter()
        .flat_map(|&e| [(1usize, e), (2, e)])
        .chain(plan.bloch3.iter().map(|&e| (3, e)))
        .collect();
    for (dim, eta) in dims {
        for variant in Variant::ALL {
            for prestress in Prestress::ALL {
                out.push(BlochSpec::new(dim, eta, variant, prestress));
            }
        }
    }
    // Sensitivity: volumes held fixed (the long-wave effect of the pre-stress).
    for eta in ETAS {
        for variant in [Variant::Fpm, Variant::None] {
            for prestress in [Prestress::Tension, Prestress::Compression] {
                let mut b = BlochSpec::new(2, eta, variant, prestress);
                b.volume = VolumeModel::Fixed;
                out.push(b);
            }
        }
    }
    for &alpha in plan.alphas.iter().filter(|&&a| a != HOURGLASS_ALPHA) {
        for eta in ETAS {
            let mut b = BlochSpec::new(2, eta, Variant::FpmStabilised, Prestress::Zero);
            b.alpha = alpha;
            out.push(b);
        }
    }
    out
}

/// The study's results, with lookups.
pub(super) struct Study {
    pub(super) cases: Vec<CaseResult>,
    pub(super) blochs: Vec<BlochResult>,
}

impl Study {
    /// The default case (continuity volumes, default alpha).
    pub(super) fn case(
        &self,
        dim: usize,
        n: usize,
        eta: f64,
        jittered: bool,
        v: Variant,
        p: Prestress,
    ) -> Option<&CaseResult> {
        self.case_alpha(dim, n, eta, jittered, v, p, HOURGLASS_ALPHA)
    }

    pub(super) fn case_alpha(
        &self,
        dim: usize,
        n: usize,
        eta: f64,
        jittered: bool,
        v: Variant,
        p: Prestress,
        alpha: f64,
    ) -> Option<&CaseResult> {
        self.cases.iter().find(|c| {
            let s = &c.spec;
            s.dim == dim
                && s.lattice.n == n
                && s.lattice.eta == eta
                && (s.lattice.jitter > 0.0) == jittered
                && s.variant == v
                && s.prestress == p
                && s.volume == VolumeModel::Continuity
                && (!v.stabilised() || s.alpha == alpha)
        })
    }

    pub(super) fn fixed_volume(&self, eta: f64, v: Variant, p: Prestress) -> Option<&CaseResult> {
        self.cases.iter().find(|c| {
            let s = &c.spec;
            s.volume == VolumeModel::Fixed && s.lattice.eta == eta && s.variant == v && s.prestress == p
        })
    }

    pub(super) fn bloch(&self, dim: usize, eta: f64, v: Variant, p: Prestress) -> Option<&BlochResult> {
        self.bloch_alpha(dim, eta, v, p, HOURGLASS_ALPHA)
    }

    pub(super) fn bloch_alpha(
        &self,
        dim: usize,
        eta: f64,
        v: Variant,
        p: Prestress,
        alpha: f64,
    ) -> Option<&BlochResult> {
        self.blochs.iter().find(|b| {
            let s = &b.spec;
            s.dim == dim
                && s.eta == eta
                && s.variant == v
                && s.prestress == p
                && s.volume == VolumeModel::Continuity
                && (!v.stabilised() || s.alpha == alpha)
        })
    }

    pub(super) fn bloch_fixed(&self, eta: f64, v: Variant, p: Prestress) -> Option<&BlochResult> {
        self.blochs.iter().find(|b| {
            let s = &b.spec;
            s.dim == 2 && s.eta == eta && s.variant == v && s.prestress == p && s.volume == VolumeModel::Fixed
        })
    }
}
