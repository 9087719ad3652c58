//! Prescribed particles (METHOD.md §7.6): particles whose velocity is given (`Some(0)`:
//! fixed). They keep it through the kicks, and the work the continuum does on them is booked
//! as boundary work.

use super::Package;
use crate::linalg::Vect;
use crate::solver::fields::{FieldId, FieldRegistry};
use crate::solver::State;

/// Name of the prescribed-velocity field.
pub const PRESCRIBED_VELOCITY: &str = "prescribed_velocity";

/// The prescribed-particles package: the kick skips these particles.
pub struct Prescribed<const D: usize> {
    id: FieldId<Option<Vect<D>>>,
    count: usize,
}

impl<const D: usize> Prescribed<D> {
    /// Store prescribed velocities in a new state's registry, only if some particle has one.
    pub fn store(fields: &mut FieldRegistry, prescribed: Vec<Option<Vect<D>>>) {
        if prescribed.iter().any(|p| p.is_some()) {
            fields.register(PRESCRIBED_VELOCITY, "prescribed", || prescribed);
        }
    }

    /// The field, if the state has prescribed particles.
    pub fn field(state: &State<D>) -> Option<FieldId<Option<Vect<D>>>> {
        state.fields.find(PRESCRIBED_VELOCITY)
    }

    /// The package over a registered field.
    pub fn new(id: FieldId<Option<Vect<D>>>) -> Self {
        Self { id, count: 0 }
    }

    /// The prescribed velocities (`None`: free).
    pub fn velocities<'s>(&self, state: &'s State<D>) -> &'s [Option<Vect<D>>] {
        state.fields.get(self.id)
    }
}

impl<const D: usize> Package<D> for Prescribed<D> {
    fn name(&self) -> &'static str {
        "prescribed"
    }

    fn summary(&self) -> String {
        format!("{} particles with prescribed velocity", self.count)
    }

    fn register(
        &mut self,
        state: &mut State<D>,
        _materials: &[crate::material::Material],
        _domain: &crate::domain::Domain<D>,
    ) {
        // Prescribed particles move with their prescribed velocity from the start.
        let pres = state.fields.get(self.id).clone();
        self.count = pres.iter().filter(|p| p.is_some()).count();
        for (v, p) in state.particles.v.iter_mut().zip(&pres) {
            if let Some(pv) = p {
                *v = *pv;
            }
        }
    }
}
