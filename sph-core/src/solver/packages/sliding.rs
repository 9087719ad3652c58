//! Particles held on a sliding wall (METHOD.md §11.3): the frictionless, non-separating
//! contact face of the finite-element Taylor references. The particles that start within one
//! spacing of a wall declared `kind = "sliding"` are its face. Each feels the wall's penalty
//! like any particle until it would separate: the first half kick that would leave it moving
//! away from the wall while it is beyond the penalty's reach (`d >= l/2`) stops its normal
//! motion instead, and from then on it is held at that distance: zero velocity along the
//! normal, free motion along the wall, no separation and no penalty from that wall (other
//! walls still push it). The kick applies the wall's reaction
//! as a force (`Solver::half_kick`), so the compatible energy identity holds and the
//! reaction's work is booked as boundary work: zero for a held particle, whose velocity has
//! no normal part, and the last normal kinetic energy at the capture.

use super::penalty::spacing_of;
use super::Package;
use crate::contact::Wall;
use crate::linalg::Vect;
use crate::solver::fields::FieldId;
use crate::solver::State;

/// Name of the face field (`Some` for a face particle).
pub const SLIDING_FACE: &str = "sliding_face";

/// A face particle's wall and whether it is held on it yet.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FaceParticle<const D: usize> {
    /// Index of the wall in the solver's wall list.
    pub wall: u32,
    /// The wall's unit normal.
    pub normal: Vect<D>,
    /// A point of the wall.
    pub point: Vect<D>,
    /// Held: no normal motion, no penalty from this wall.
    pub held: bool,
}

/// Per particle: its sliding wall, if it is on a face.
pub type Face<const D: usize> = Option<FaceParticle<D>>;

/// The sliding-wall package: the kick holds the face particles on their wall.
pub struct Sliding<const D: usize> {
    count: usize,
    _d: std::marker::PhantomData<Vect<D>>,
}

impl<const D: usize> Sliding<D> {
    /// Mark as face particles of each sliding wall those closer to it than their spacing `l`
    /// (`l = V^(1/D)`, in RZ from the meridional area `V / r`; a particle near two sliding
    /// walls belongs to the first) and register the field (replacing an earlier marking);
    /// `None` if no particle is on a face.
    pub fn mark(state: &mut State<D>, walls: &[Wall<D>], axisymmetric: bool) -> Option<Self> {
        let n = state.particles.len();
        let mut face: Vec<Face<D>> = vec![None; n];
        for (k, w) in walls.iter().enumerate().filter(|(_, w)| w.sliding) {
            let normal = w.normal.normalize();
            for (i, f) in face.iter_mut().enumerate() {
                if f.is_none()
                    && distance(&state.particles.x[i], &w.point, &normal) < spacing_of(state, i, axisymmetric)
                {
                    *f = Some(FaceParticle {
                        wall: k as u32,
                        normal,
                        point: w.point,
                        held: false,
                    });
                }
            }
        }
        let count = face.iter().filter(|f| f.is_some()).count();
        if count == 0 {
            return None;
        }
        match state.fields.find::<Face<D>>(SLIDING_FACE) {
            Some(id) => *state.fields.get_mut(id) = face,
            None => {
                state.fields.register(SLIDING_FACE, "sliding", || face);
            }
        }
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
    f.is_some_and(|f| f.held)
}

/// True if particle face `f` is held on wall `k` (which then exerts no penalty on it).
#[inline]
pub fn held_on<const D: usize>(f: &Face<D>, k: usize) -> bool {
    f.is_some_and(|f| f.held && f.wall as usize == k)
}

/// Distance of `x` from the plane through `point` with unit normal `n`, as the wall penalty
/// measures it (`crate::contact::add_wall_penalty`).
#[inline]
pub fn distance<const D: usize>(x: &Vect<D>, point: &Vect<D>, n: &Vect<D>) -> f64 {
    (x - point).dot(n)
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
    let Some(fp) = face else { return f };
    let n = fp.normal;
    if !fp.held && ((v + f * (0.5 * dt / m)).dot(&n) <= 0.0 || distance(x, &fp.point, &n) < 0.5 * l) {
        return f;
    }
    fp.held = true;
    tangential(f, &n) - n * (2.0 * m * v.dot(&n) / dt)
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
        let mut face: Face<2> = Some(FaceParticle {
            wall: 0,
            normal: n,
            point: Vect::<2>::new(0.0, 1.0),
            held: false,
        }); // the wall y = 1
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
        assert!(is_held(&face) && held_on(&face, 0) && !held_on(&face, 1));
        let vb = v + f * (0.5 * dt / m);
        assert!(vb.dot(&n).abs() < 1e-15 && (vb[0] - (1.0 + 0.5 * 0.5 * dt / m)).abs() < 1e-15);
        let f = acting_force(&mut face, &outside, l, m, &vb, Vect::<2>::new(-1.0, -50.0), dt);
        assert_eq!((vb + f * (0.5 * dt / m)).dot(&n), 0.0);
        let mut none: Face<2> = None;
        assert_eq!(acting_force(&mut none, &outside, l, m, &v, strong, dt), strong);
    }
}
