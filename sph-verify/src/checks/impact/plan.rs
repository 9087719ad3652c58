//! The runs of a tier: resolutions per speed and dimension, and the job list.

use super::*;

impl Plan {
    pub(super) fn n3d(&self, v: u32) -> &[usize] {
        if v == 800 {
            &self.n3d800
        } else {
            &self.n3d200
        }
    }
}

pub(super) fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            n800: vec![10],
            n200: vec![5],
            variant_n800: 10,
            material_n800: 10,
            variant_n200: 5,
            n3d800: vec![5],
            n3d200: vec![],
        },
        Tier::Standard => Plan {
            n800: vec![10, 19, 38],
            n200: vec![5, 10],
            variant_n800: 38,
            material_n800: 19,
            variant_n200: 5,
            n3d800: vec![5, 10],
            n3d200: vec![5],
        },
        Tier::Full => Plan {
            n800: vec![10, 19, 38, 76],
            n200: vec![5, 10, 19, 38],
            variant_n800: 38,
            material_n800: 38,
            variant_n200: 10,
            n3d800: vec![5, 10, 19],
            n3d200: vec![5, 10],
        },
    }
}

pub(super) fn jobs(plan: &Plan) -> Vec<Job> {
    let mut jobs = Vec::new();
    let job = |speed: &Speed, dim, n, preset, smoothing, correction, hourglass| Job {
        speed: speed.clone(),
        dim,
        half_width: None,
        n,
        preset,
        smoothing,
        correction,
        hourglass,
    };
    use Correction::{Fpm, None as Plain};
    use SmoothingKind::{ConstantScalar as Sc, Tensor as Te};
    for (speed, ns, vn, mn) in [
        (speed_800(), &plan.n800, plan.variant_n800, plan.material_n800),
        (speed_200(), &plan.n200, plan.variant_n200, plan.variant_n200),
    ] {
        for &n in ns {
            for sm in [Sc, Te] {
                jobs.push(job(&speed, 2, n, "paper-steel", sm, Fpm, None));
            }
        }
        if speed.v == 800 {
            for sm in [Sc, Te] {
                jobs.push(job(&speed, 2, vn, "paper-steel", sm, Plain, None));
            }
            jobs.push(job(&speed, 2, vn, "paper-steel", Te, Fpm, Some(HOURGLASS_ALPHA)));
        }
        for preset in ["paper-steel-printed-yield", "steel-mie-gruneisen"] {
            for sm in [Sc, Te] {
                jobs.push(job(&speed, 2, mn, preset, sm, Fpm, None));
            }
        }
    }
    // 3D: the scalar/tensor pair at each 3D resolution; at the coarsest, plain SPH (scalar h)
    // at 800 m/s as the baseline and the 200 m/s tensor run on the narrower plate (width study).
    for speed in [speed_800(), speed_200()] {
        for &n in plan.n3d(speed.v) {
            for sm in [Sc, Te] {
                jobs.push(job(&speed, 3, n, "paper-steel", sm, Fpm, None));
            }
        }
        if let Some(&n) = plan.n3d(speed.v).first() {
            if speed.v == 800 {
                jobs.push(job(&speed, 3, n, "paper-steel", Sc, Plain, None));
            } else {
                let mut j = job(&speed, 3, n, "paper-steel", Te, Fpm, None);
                j.half_width = Some(HALF_WIDTH_3D_NARROW);
                jobs.push(j);
            }
        }
    }
    jobs
}
