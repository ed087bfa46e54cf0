//! What validation derives from a component's in-memory modal data alone,
//! remembered per data object: that its clamp grid is clamped, and a mode
//! selection (the kept modes, the selection report, the kept modes'
//! invariants). A sweep or a Monte Carlo run builds many models from the same
//! [`ModalData`] objects (`Model.from_dict` with `ModalData` values,
//! [`super::ModalInput::Memory`]); with this, only the first build of each
//! pays for the pass over all the modes of the source.
//!
//! An entry is keyed by the data's allocation, held as a [`Weak`]: while the
//! entry exists the allocation is not freed (so its address is not reused),
//! and `Arc::get_mut` cannot change the data in place; `Arc::make_mut` moves
//! it to a new allocation first. A hit is therefore the same, unchanged data.
//! The entries are small (indices, a report, `7 n_modes` invariant values;
//! never shapes) and at most [`CAPACITY`]; those whose data is gone are
//! dropped first. Data read from files is never remembered: each read is a
//! new object.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, Weak};

use nalgebra::Vector3;

use super::selection::ModeCriterion;
use super::spacecraft::ModeSelection;
use crate::modal::{GridId, Invariants, ModalData};

/// Entries kept per kind; the oldest goes first.
pub(crate) const CAPACITY: usize = 64;

/// A remembered mode selection: the kept 0-based mode indices of the
/// source, the report and the kept modes' invariants about `about`.
#[derive(Clone)]
pub(crate) struct Selection {
    pub kept: Vec<usize>,
    pub report: ModeSelection,
    pub invariants: Option<Invariants>,
}

struct SelectionEntry {
    data: Weak<ModalData>,
    crit: ModeCriterion,
    reference: Vector3<f64>,
    about: Vector3<f64>,
    value: Selection,
}

struct ClampEntry {
    data: Weak<ModalData>,
    grid: GridId,
}

static SELECTIONS: Mutex<VecDeque<SelectionEntry>> = Mutex::new(VecDeque::new());
static CLAMPS: Mutex<VecDeque<ClampEntry>> = Mutex::new(VecDeque::new());

fn same(w: &Weak<ModalData>, data: &Arc<ModalData>) -> bool {
    std::ptr::eq(w.as_ptr(), Arc::as_ptr(data))
}

/// Add `e` to `q`: entries whose data is gone are dropped, then the oldest
/// beyond [`CAPACITY`].
fn push<T>(q: &mut VecDeque<T>, e: T, alive: impl Fn(&T) -> bool) {
    q.retain(alive);
    if q.len() >= CAPACITY {
        q.pop_front();
    }
    q.push_back(e);
}

/// The selection of `data` by `crit`, reported about `reference` with the
/// invariants about `about`, if remembered.
pub(crate) fn selection(
    data: &Arc<ModalData>,
    crit: &ModeCriterion,
    reference: &Vector3<f64>,
    about: &Vector3<f64>,
) -> Option<Selection> {
    let q = SELECTIONS.lock().ok()?;
    q.iter()
        .find(|e| {
            same(&e.data, data) && e.crit == *crit && e.reference == *reference && e.about == *about
        })
        .map(|e| e.value.clone())
}

/// Remember the selection of `data` (see [`selection`]).
pub(crate) fn remember_selection(
    data: &Arc<ModalData>,
    crit: &ModeCriterion,
    reference: &Vector3<f64>,
    about: &Vector3<f64>,
    value: Selection,
) {
    if let Ok(mut q) = SELECTIONS.lock() {
        let e = SelectionEntry {
            data: Arc::downgrade(data),
            crit: crit.clone(),
            reference: *reference,
            about: *about,
            value,
        };
        push(&mut q, e, |e| e.data.strong_count() > 0);
    }
}

/// Whether `grid` of `data` was found clamped before.
pub(crate) fn clamped(data: &Arc<ModalData>, grid: GridId) -> bool {
    CLAMPS
        .lock()
        .map(|q| q.iter().any(|e| same(&e.data, data) && e.grid == grid))
        .unwrap_or(false)
}

/// Remember that `grid` of `data` is clamped.
pub(crate) fn remember_clamped(data: &Arc<ModalData>, grid: GridId) {
    if let Ok(mut q) = CLAMPS.lock() {
        let e = ClampEntry {
            data: Arc::downgrade(data),
            grid,
        };
        push(&mut q, e, |e| e.data.strong_count() > 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> Arc<ModalData> {
        Arc::new(ModalData {
            name: "memo-test".into(),
            ..Default::default()
        })
    }

    #[test]
    fn a_hit_needs_the_same_live_object() {
        let a = data();
        let b = Arc::new((*a).clone());
        assert!(!clamped(&a, GridId(7)));
        remember_clamped(&a, GridId(7));
        assert!(clamped(&a, GridId(7)));
        assert!(!clamped(&a, GridId(8)), "another grid");
        assert!(!clamped(&b, GridId(7)), "equal data, another object");
        // a clone of the Arc is the same object
        assert!(clamped(&a.clone(), GridId(7)));
    }

    #[test]
    fn the_data_cannot_change_under_an_entry() {
        let mut a = data();
        remember_clamped(&a, GridId(3));
        // the entry's Weak forbids changing the data in place ...
        assert!(Arc::get_mut(&mut a).is_none());
        // ... and make_mut moves it to a new allocation, which is not a hit
        Arc::make_mut(&mut a).name = "changed".into();
        assert!(!clamped(&a, GridId(3)));
    }

    #[test]
    fn selections_are_keyed_by_criterion_and_points() {
        let a = data();
        let crit = ModeCriterion {
            max_frequency_hz: Some(10.0),
            ..Default::default()
        };
        let (p, z) = (Vector3::new(1.0, 0.0, 0.0), Vector3::zeros());
        let s = Selection {
            kept: vec![0, 2],
            report: ModeSelection::default(),
            invariants: None,
        };
        remember_selection(&a, &crit, &p, &z, s);
        assert_eq!(
            selection(&a, &crit, &p, &z).map(|s| s.kept),
            Some(vec![0, 2])
        );
        assert!(selection(&a, &crit, &z, &z).is_none());
        assert!(selection(&a, &crit, &p, &p).is_none());
        let other = ModeCriterion {
            count: Some(2),
            ..crit.clone()
        };
        assert!(selection(&a, &other, &p, &z).is_none());
    }
}
