//! Particles held on a sliding wall (METHOD.md §11.3): the frictionless, non-separating
//! contact face of the finite-element Taylor references. The particles that start within one
//! spacing of a wall declared `kind = "sliding"` are its face. Each feels the wall's penalty
//! like any particle until it would separate: the first half kick that would leave it moving
//! away from the wall while it is beyond the penalty's reach (`d >= l/2`) stops its normal
//! motion instead, and from then on it is held there: zero velocity along the normal, free
//! motion along the wall, no separation and no penalty. The kick applies the wall's reaction
//! as a force (`Solver::half_kick`), so the compatible energy identity holds and the
//! reaction's work is booked as boundary work: zero for a held particle, whose velocity has
//! no normal part, and the last normal kinetic energy at the capture.

use super::penalty::spacing_of;
use super::Package;
use crate::contact::Wall;
use crate::linalg::Vect;
use crate::solver::fields::FieldId;
use crate::solver::State;

/// Name of the face field: `Some((n, n . p, held))` for a face particle of the wall of normal
/// `n` through the point `p`.
pub const SLIDING_FACE: &str = "sliding_face";

/// A face particle's wall (normal and offset `n . p`) and whether it is held yet.
pub type Face<const D: usize> = Option<(Vect<D>, f64, bool)>;

/// The sliding-wall package: the kick holds the face particles on their wall.
pub struct Sliding<const D: usize> {
    count: usize,
    _d: std::marker::PhantomData<Vect<D>>,
}

impl<const D: usize> Sliding<D> {
    /// Mark as face particles of each sliding wall those closer to it than their spacing `l`
    /// (`l = V^(1/D)`, in RZ from the meridional area `V / r`) and register the field;
    /// `None` if no particle is on a face.
    pub fn mark(state: &mut State<D>, walls: &[Wall<D>], axisymmetric: bool) -> Option<Self> {
        let n = state.particles.len();
        let mut face: Vec<Face<D>> = vec![None; n];
        for w in walls.iter().filter(|w| w.sliding) {
            let normal = w.normal.normalize();
            for (i, f) in face.iter_mut().enumerate() {
                let d = (state.particles.x[i] - w.point).dot(&normal);
                if f.is_none() && d < spacing_of(state, i, axisymmetric) {
                    *f = Some((normal, normal.dot(&w.point), false));
                }
            }
        }
        let count = face.iter().filter(|f| f.is_some()).count();
        if count == 0 {
            return None;
        }
        state.fields.register(SLIDING_FACE, "sliding", || face);
        Some(Self {
            count,
            _d: std::marker::PhantomData,
        })
    }

    /// The field, if the state has face particles.
    pub fn field(state: &State<D>) -> Option<FieldId<Face<D>>> {
        state.fields.find(SLIDING_FACE)
    }
}

/// True if face particle `f` is held on its wall.
#[inline]
pub fn is_held<const D: usize>(f: &Face<D>) -> bool {
    matches!(f, Some((_, _, true)))
}

/// The part of `f` along the wall of unit normal `n`: `f - (f . n) n`.
#[inline]
pub fn tangential<const D: usize>(f: Vect<D>, n: &Vect<D>) -> Vect<D> {
    f - n * f.dot(n)
}

/// The force a half kick of length `dt/2` applies to a face particle (position `x`, spacing
/// `l`, mass `m`, velocity `v`, force `f`): `f` itself while it is free, unless the kick would
/// leave it moving away from the wall beyond the penalty's reach (`d >= l/2`: it would
/// separate); then, and once held, the tangential part of `f` plus the normal force that
/// stops its normal motion in this kick, `-(2 m / dt) (v . n) n` (zero once held). Marks the
/// particle held.
#[inline]
pub fn acting_force<const D: usize>(
    face: &mut Face<D>,
    x: &Vect<D>,
    l: f64,
    m: f64,
    v: &Vect<D>,
    f: Vect<D>,
    dt: f64,
) -> Vect<D> {
    let Some((n, offset, held)) = face else { return f };
    if !*held && ((v + f * (0.5 * dt / m)).dot(n) <= 0.0 || x.dot(n) - *offset < 0.5 * l) {
        return f;
    }
    *held = true;
    tangential(f, n) - *n * (2.0 * m * v.dot(n) / dt)
}

impl<const D: usize> Package<D> for Sliding<D> {
    fn name(&self) -> &'static str {
        "sliding"
    }

    fn summary(&self) -> String {
        format!(
            "{} face particles held on sliding wall(s) if they would separate",
            self.count
        )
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

    /// A face particle keeps its force while it approaches the wall, and while it moves away
    /// within the penalty's reach; the kick that would carry it away beyond the reach stops
    /// its normal motion exactly and holds it, and a held particle keeps zero normal velocity
    /// under any force.
    #[test]
    fn face_particle_is_held_when_it_would_separate() {
        let n = Vect::<2>::new(0.0, 1.0);
        let mut face: Face<2> = Some((n, 1.0, false)); // the wall y = 1
        let (l, m, dt) = (0.2, 2.0, 0.1);
        let v = Vect::<2>::new(1.0, -3.0);
        let inside = Vect::<2>::new(0.0, 1.05);
        let outside = Vect::<2>::new(0.0, 1.1);
        let weak = Vect::<2>::new(0.5, 10.0); // v_n after the kick: -3 + 0.25 < 0
        let strong = Vect::<2>::new(0.5, 200.0); // turns it round: v_n after the kick 2
        assert_eq!(acting_force(&mut face, &outside, l, m, &v, weak, dt), weak);
        assert_eq!(acting_force(&mut face, &inside, l, m, &v, strong, dt), strong);
        assert!(!is_held(&face));
        let f = acting_force(&mut face, &outside, l, m, &v, strong, dt);
        assert!(is_held(&face));
        let vb = v + f * (0.5 * dt / m);
        assert!(vb.dot(&n).abs() < 1e-15 && (vb[0] - (1.0 + 0.5 * 0.5 * dt / m)).abs() < 1e-15);
        let f = acting_force(&mut face, &outside, l, m, &vb, Vect::<2>::new(-1.0, -50.0), dt);
        assert_eq!((vb + f * (0.5 * dt / m)).dot(&n), 0.0);
        let mut none: Face<2> = None;
        assert_eq!(acting_force(&mut none, &outside, l, m, &v, strong, dt), strong);
    }
}
