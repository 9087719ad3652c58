//! The field registry: per-particle arrays that physics packages declare once.
//!
//! A package registers each array it owns (`register`) and keeps the returned typed
//! [`FieldId`]; the registry then permutes every array on a Morton re-sort, clones them all
//! into a snapshot, and lists them (name, owner, bytes per particle) for `--plan`. Adding a
//! per-particle field is therefore one `register` call in the package that owns it: nothing
//! else in the solver has to remember it (ARCHITECTURE.md shows the plastic state as the
//! worked example). Every field is serialisable, so a checkpoint carries every registered
//! array without knowing its type ([`FieldRegistry::to_records`], `solver/checkpoint.rs`).

use std::any::Any;
use std::marker::PhantomData;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The bounds of a registered field's element type.
pub trait FieldValue: Clone + Send + Sync + Serialize + DeserializeOwned + 'static {}
impl<T: Clone + Send + Sync + Serialize + DeserializeOwned + 'static> FieldValue for T {}

/// Type-erased operations on one registered array.
trait AnyField: Send + Sync {
    fn len(&self) -> usize;
    fn permute(&mut self, perm: &[usize]);
    /// Keep rows `rows` (old indices, in their new order; a subset or repeats allowed).
    fn select(&mut self, rows: &[usize]);
    /// Append `other`'s values (a field of the same type).
    fn append_from(&mut self, other: &dyn AnyField);
    fn clone_box(&self) -> Box<dyn AnyField>;
    fn assign_from(&mut self, other: &dyn AnyField);
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
    fn element_bytes(&self) -> usize;
    fn type_tag(&self) -> &'static str;
    fn encode(&self) -> Result<Vec<u8>, postcard::Error>;
    fn decode_into(&mut self, bytes: &[u8]) -> Result<(), postcard::Error>;
}

impl<T: FieldValue> AnyField for Vec<T> {
    fn len(&self) -> usize {
        Vec::len(self)
    }
    fn permute(&mut self, perm: &[usize]) {
        crate::sfc::apply_permutation(self, perm);
    }
    fn select(&mut self, rows: &[usize]) {
        *self = rows.iter().map(|&i| self[i].clone()).collect();
    }
    fn append_from(&mut self, other: &dyn AnyField) {
        let o = other
            .as_any()
            .downcast_ref::<Vec<T>>()
            .expect("appended fields have the registry's types");
        self.extend_from_slice(o);
    }
    fn clone_box(&self) -> Box<dyn AnyField> {
        Box::new(self.clone())
    }
    fn assign_from(&mut self, other: &dyn AnyField) {
        let o = other
            .as_any()
            .downcast_ref::<Vec<T>>()
            .expect("snapshot fields have the registry's types");
        self.clone_from(o);
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
    fn element_bytes(&self) -> usize {
        std::mem::size_of::<T>()
    }
    fn type_tag(&self) -> &'static str {
        std::any::type_name::<T>()
    }
    fn encode(&self) -> Result<Vec<u8>, postcard::Error> {
        postcard::to_stdvec(self)
    }
    fn decode_into(&mut self, bytes: &[u8]) -> Result<(), postcard::Error> {
        *self = postcard::from_bytes(bytes)?;
        Ok(())
    }
}

/// One serialised field of [`FieldRegistry::to_records`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FieldRecord {
    /// Field name.
    pub name: String,
    /// The element type's name (`std::any::type_name`), checked on load.
    pub type_tag: String,
    /// The values, postcard-encoded.
    pub bytes: Vec<u8>,
}

/// Typed handle of a registered field.
pub struct FieldId<T> {
    index: usize,
    _t: PhantomData<fn() -> T>,
}

impl<T> Clone for FieldId<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for FieldId<T> {}

impl<T> std::fmt::Debug for FieldId<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FieldId({})", self.index)
    }
}

struct Entry {
    name: &'static str,
    owner: &'static str,
    data: Box<dyn AnyField>,
}

/// One line of [`FieldRegistry::describe`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldInfo {
    /// Field name (e.g. `deviatoric_stress`).
    pub name: &'static str,
    /// The package that registered it.
    pub owner: &'static str,
    /// Bytes per particle.
    pub bytes: usize,
}

/// The per-particle arrays registered by the physics packages (see the module docs).
#[derive(Default)]
pub struct FieldRegistry {
    entries: Vec<Entry>,
}

impl Clone for FieldRegistry {
    fn clone(&self) -> Self {
        Self {
            entries: self
                .entries
                .iter()
                .map(|e| Entry {
                    name: e.name,
                    owner: e.owner,
                    data: e.data.clone_box(),
                })
                .collect(),
        }
    }

    fn clone_from(&mut self, src: &Self) {
        let same_layout = self.entries.len() == src.entries.len()
            && self
                .entries
                .iter()
                .zip(&src.entries)
                .all(|(a, b)| a.name == b.name);
        if !same_layout {
            *self = src.clone();
            return;
        }
        for (a, b) in self.entries.iter_mut().zip(&src.entries) {
            a.data.assign_from(b.data.as_ref());
        }
    }
}

impl std::fmt::Debug for FieldRegistry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.describe()).finish()
    }
}

impl FieldRegistry {
    /// Register `values` under `name` for package `owner`; a second registration of the same
    /// name and type returns the existing field (its values are kept).
    pub fn register<T: FieldValue>(
        &mut self,
        name: &'static str,
        owner: &'static str,
        values: impl FnOnce() -> Vec<T>,
    ) -> FieldId<T> {
        if let Some(id) = self.find::<T>(name) {
            return id;
        }
        self.entries.push(Entry {
            name,
            owner,
            data: Box::new(values()),
        });
        FieldId {
            index: self.entries.len() - 1,
            _t: PhantomData,
        }
    }

    /// The field named `name`, if one of type `T` is registered.
    pub fn find<T: 'static>(&self, name: &str) -> Option<FieldId<T>> {
        self.entries
            .iter()
            .position(|e| e.name == name && e.data.as_any().is::<Vec<T>>())
            .map(|index| FieldId {
                index,
                _t: PhantomData,
            })
    }

    /// The values of a field.
    pub fn get<T: 'static>(&self, id: FieldId<T>) -> &Vec<T> {
        self.entries[id.index]
            .data
            .as_any()
            .downcast_ref()
            .expect("a FieldId names a field of its type")
    }

    /// The values of a field, mutably.
    pub fn get_mut<T: 'static>(&mut self, id: FieldId<T>) -> &mut Vec<T> {
        self.entries[id.index]
            .data
            .as_any_mut()
            .downcast_mut()
            .expect("a FieldId names a field of its type")
    }

    /// Two different fields, mutably.
    pub fn get2_mut<A: 'static, B: 'static>(
        &mut self,
        a: FieldId<A>,
        b: FieldId<B>,
    ) -> (&mut Vec<A>, &mut Vec<B>) {
        assert_ne!(a.index, b.index, "get2_mut of one field");
        let (lo, hi, swap) = if a.index < b.index {
            (a.index, b.index, false)
        } else {
            (b.index, a.index, true)
        };
        let (left, right) = self.entries.split_at_mut(hi);
        let (x, y) = (&mut left[lo].data, &mut right[0].data);
        let (ea, eb) = if swap { (y, x) } else { (x, y) };
        (
            ea.as_any_mut().downcast_mut().expect("typed field"),
            eb.as_any_mut().downcast_mut().expect("typed field"),
        )
    }

    /// Values of the field named `name` (of type `T`), if registered.
    pub fn values<T: 'static>(&self, name: &str) -> Option<&Vec<T>> {
        self.find::<T>(name).map(|id| self.get(id))
    }

    /// Apply the re-sort permutation (`new[k] = old[perm[k]]`) to every field.
    pub fn permute(&mut self, perm: &[usize]) {
        for e in &mut self.entries {
            e.data.permute(perm);
        }
    }

    /// The registry of rows `rows` only (old indices, in their new order): what a rank sends
    /// of its particles to another (METHOD.md §17).
    pub fn select(&self, rows: &[usize]) -> FieldRegistry {
        let mut out = self.clone();
        for e in &mut out.entries {
            e.data.select(rows);
        }
        out
    }

    /// Append the rows of `other`, a registry of the same fields (built for the same scene).
    pub fn append(&mut self, other: &FieldRegistry) -> Result<(), String> {
        if other.entries.len() != self.entries.len()
            || other
                .entries
                .iter()
                .zip(&self.entries)
                .any(|(a, b)| a.name != b.name || a.data.type_tag() != b.data.type_tag())
        {
            return Err("appending a registry of other fields".into());
        }
        for (e, o) in self.entries.iter_mut().zip(&other.entries) {
            e.data.append_from(&*o.data);
        }
        Ok(())
    }

    /// Name, owner and size of every registered field, in registration order.
    pub fn describe(&self) -> Vec<FieldInfo> {
        self.entries
            .iter()
            .map(|e| FieldInfo {
                name: e.name,
                owner: e.owner,
                bytes: e.data.element_bytes(),
            })
            .collect()
    }

    /// True if a field named `name` is registered.
    pub fn contains(&self, name: &str) -> bool {
        self.entries.iter().any(|e| e.name == name)
    }

    /// Every field as (name, type tag, postcard bytes), in registration order.
    pub fn to_records(&self) -> Result<Vec<FieldRecord>, String> {
        self.entries
            .iter()
            .map(|e| {
                Ok(FieldRecord {
                    name: e.name.to_owned(),
                    type_tag: e.data.type_tag().to_owned(),
                    bytes: e
                        .data
                        .encode()
                        .map_err(|err| format!("field `{}`: {err}", e.name))?,
                })
            })
            .collect()
    }

    /// Load the values of [`FieldRegistry::to_records`] into this registry, which must hold
    /// the same fields (names and types, in order: a registry built for the same scene). On
    /// error the registry is unchanged.
    pub fn load_records(&mut self, records: &[FieldRecord]) -> Result<(), String> {
        let names = |it: &mut dyn Iterator<Item = String>| it.collect::<Vec<_>>().join(", ");
        if records.len() != self.entries.len()
            || records.iter().zip(&self.entries).any(|(r, e)| r.name != e.name)
        {
            return Err(format!(
                "fields [{}] where this run registers [{}]",
                names(&mut records.iter().map(|r| r.name.clone())),
                names(&mut self.entries.iter().map(|e| e.name.to_owned()))
            ));
        }
        let mut loaded = self.clone();
        for (r, e) in records.iter().zip(&mut loaded.entries) {
            if r.type_tag != e.data.type_tag() {
                return Err(format!(
                    "field `{}` has type {} where this run has {}",
                    r.name,
                    r.type_tag,
                    e.data.type_tag()
                ));
            }
            e.data
                .decode_into(&r.bytes)
                .map_err(|err| format!("field `{}`: {err}", r.name))?;
        }
        *self = loaded;
        Ok(())
    }

    /// Length of every field (they all have one entry per particle).
    pub fn lengths(&self) -> impl Iterator<Item = (&'static str, usize)> + '_ {
        self.entries.iter().map(|e| (e.name, e.data.len()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registered_fields_permute_snapshot_and_are_found_by_name() {
        let mut r = FieldRegistry::default();
        let a = r.register("a", "test", || vec![1.0f64, 2.0, 3.0]);
        let b = r.register("b", "test", || vec![10u32, 20, 30]);
        // A second registration returns the existing field.
        assert_eq!(r.register("a", "other", || vec![0.0f64]).index, a.index);
        let snap = r.clone();
        r.permute(&[2, 0, 1]);
        assert_eq!(r.get(a), &vec![3.0, 1.0, 2.0]);
        assert_eq!(r.get(b), &vec![30, 10, 20]);
        let (va, vb) = r.get2_mut(b, a);
        va[0] = 7;
        vb[0] = 7.0;
        assert_eq!(r.values::<u32>("b").unwrap()[0], 7);
        assert!(r.values::<f64>("b").is_none(), "wrong type is not found");
        r.clone_from(&snap);
        assert_eq!(r.get(a), &vec![1.0, 2.0, 3.0]);
        let names: Vec<_> = r.describe().into_iter().map(|f| (f.name, f.bytes)).collect();
        assert_eq!(names, vec![("a", 8), ("b", 4)]);
    }

    /// Records round-trip every field bit for bit; a registry of another layout or type is
    /// refused and left unchanged; corrupt bytes are an error, not a panic.
    #[test]
    fn field_records_round_trip_and_refuse_other_layouts() {
        let mut r = FieldRegistry::default();
        let a = r.register("a", "test", || vec![0.1f64, -2.5e-300, f64::MAX]);
        let b = r.register("b", "test", || vec![Some(3u32), None, Some(7)]);
        let recs = r.to_records().unwrap();
        let mut q = FieldRegistry::default();
        let qa = q.register("a", "test", || vec![0.0f64; 3]);
        let qb = q.register("b", "test", || vec![None::<u32>; 3]);
        q.load_records(&recs).unwrap();
        let bits = |v: &Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(q.get(qa)), bits(r.get(a)));
        assert_eq!(q.get(qb), r.get(b));

        let mut other = FieldRegistry::default();
        other.register("a", "test", || vec![0.0f64; 3]);
        let e = other.load_records(&recs).unwrap_err();
        assert!(e.contains("fields [a, b]"), "{e}");
        let mut typed = FieldRegistry::default();
        typed.register("a", "test", || vec![0.0f32; 3]);
        typed.register("b", "test", || vec![None::<u32>; 3]);
        let e = typed.load_records(&recs).unwrap_err();
        assert!(e.contains("field `a` has type f64"), "{e}");
        let mut bad = recs.clone();
        bad[1].bytes.truncate(2);
        let e = q.load_records(&bad).unwrap_err();
        assert!(e.contains("field `b`"), "{e}");
        assert_eq!(q.get(qb), r.get(b), "a failed load leaves the registry unchanged");
    }
}
