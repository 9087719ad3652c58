//! Particles held on a sliding wall (METHOD.md §11.3): the frictionless `u_n = 0` contact
//! face of the finite-element Taylor references. The particles that start within one spacing
//! of a wall declared `kind = "sliding"` keep zero velocity along its normal for the whole
//! run and slide freely along it; they never separate from it. The kick drops the normal part
//! of their force (the wall's reaction). Since their velocity has no normal part, that
//! reaction does no work and the compatible energy identity holds with no boundary work
//! (METHOD.md §11.4).

use super::penalty::spacing_of;
use super::Package;
use crate::contact::Wall;
use crate::linalg::Vect;
use crate::solver::fields::{FieldId, FieldRegistry};
use crate::solver::State;

/// Name of the held-normal field (`Some(n)`: held on the wall of normal `n`).
pub const HELD_NORMAL: &str = "held_normal";

/// The sliding-wall package: the kick keeps the held particles on their wall.
pub struct Sliding<const D: usize> {
    count: usize,
    _d: std::marker::PhantomData<Vect<D>>,
}

impl<const D: usize> Sliding<D> {
    /// Hold on each sliding wall the particles closer to it than their spacing `l`
    /// (`l = V^(1/D)`, in RZ from the meridional area `V / r`), set their normal velocity to
    /// zero and register the field; `None` if no particle is held.
    pub fn hold(state: &mut State<D>, walls: &[Wall<D>], axisymmetric: bool) -> Option<Self> {
        let n = state.particles.len();
        let mut held: Vec<Option<Vect<D>>> = vec![None; n];
        for w in walls.iter().filter(|w| w.sliding) {
            let normal = w.normal.normalize();
            for (i, h) in held.iter_mut().enumerate() {
                let d = (state.particles.x[i] - w.point).dot(&normal);
                if h.is_none() && d < spacing_of(state, i, axisymmetric) {
                    *h = Some(normal);
                }
            }
        }
        let count = held.iter().filter(|h| h.is_some()).count();
        if count == 0 {
            return None;
        }
        for (v, h) in state.particles.v.iter_mut().zip(&held) {
            if let Some(nrm) = h {
                *v = tangential(*v, nrm);
            }
        }
        register(&mut state.fields, held);
        Some(Self {
            count,
            _d: std::marker::PhantomData,
        })
    }

    /// The field, if the state has held particles.
    pub fn field(state: &State<D>) -> Option<FieldId<Option<Vect<D>>>> {
        state.fields.find(HELD_NORMAL)
    }
}

fn register<const D: usize>(
    fields: &mut FieldRegistry,
    held: Vec<Option<Vect<D>>>,
) -> FieldId<Option<Vect<D>>> {
    fields.register(HELD_NORMAL, "sliding", || held)
}

/// The part of `f` along the wall of unit normal `n`: `f - (f . n) n`.
#[inline]
pub fn tangential<const D: usize>(f: Vect<D>, n: &Vect<D>) -> Vect<D> {
    f - n * f.dot(n)
}

impl<const D: usize> Package<D> for Sliding<D> {
    fn name(&self) -> &'static str {
        "sliding"
    }

    fn summary(&self) -> String {
        format!("{} particles held on sliding wall(s)", self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tangential_part_has_no_normal_component() {
        let n = Vect::<2>::new(0.6, 0.8);
        let f = Vect::<2>::new(3.0, -1.0);
        let t = tangential(f, &n);
        assert!(t.dot(&n).abs() < 1e-15);
        assert!((t + n * f.dot(&n) - f).norm() < 1e-15);
    }
}
