//! What the flexible body and the appendages share as components of the
//! spacecraft: a name, a kind, the kept modal data and its damping, the mode
//! selection, the invariants about the component's reference point and its
//! completeness about the grid it is clamped at (docs/theory.md section 2).
//! model.json's `components`, the build summary and the completeness check
//! read both kinds through one [`ComponentView`].

use crate::modal::{Completeness, Invariants, ModalData};
use crate::model::ModeSelection;

use super::Assembler;

/// Which kind of flexible component.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComponentKind {
    /// The central body (`[body]`): the flexible modules clamped to the core.
    Body,
    /// An appendage (`[[appendage]]`), hinged to the core or to a body grid.
    Appendage,
}

impl ComponentKind {
    /// The name written in model.json's `kind` and the build summary:
    /// `body` or `appendage`.
    pub fn name(self) -> &'static str {
        match self {
            ComponentKind::Body => "body",
            ComponentKind::Appendage => "appendage",
        }
    }

    /// The model.toml key of the grid the component is clamped at, the point
    /// its completeness is about: `interface_grid` (body) or `clamp_grid`
    /// (appendage).
    pub fn clamp_key(self) -> &'static str {
        match self {
            ComponentKind::Body => "interface_grid",
            ComponentKind::Appendage => "clamp_grid",
        }
    }
}

/// One flexible component as the outputs read it, borrowed from the
/// [`Assembler`] ([`Assembler::components`]).
#[derive(Debug, Clone, Copy)]
pub struct ComponentView<'a> {
    /// Its name (`[body] name`, `[[appendage]] name`).
    pub name: &'a str,
    /// Body or appendage.
    pub kind: ComponentKind,
    /// Its modal data (SI), kept modes only.
    pub data: &'a ModalData,
    /// Damping ratio per kept mode.
    pub damping: &'a [f64],
    /// What component-level mode selection did.
    pub selection: &'a ModeSelection,
    /// Its invariants about its reference point (`Invariants::reference_point`):
    /// the B origin for the body, the clamp node (in A) for an appendage.
    pub invariants: &'a Invariants,
    /// Its invariants about the grid it is clamped at
    /// ([`ComponentKind::clamp_key`]), where completeness is measured; the
    /// same as `invariants` for an appendage.
    pub at_clamp: &'a Invariants,
}

impl ComponentView<'_> {
    /// Completeness of the kept modes about the clamp grid (fractions per
    /// axis and per mode).
    pub fn completeness(&self) -> Completeness {
        self.at_clamp.completeness()
    }
}

impl Assembler {
    /// The flexible components: the body first (if any), then the
    /// appendages in order.
    pub fn components(&self) -> Vec<ComponentView<'_>> {
        let sc = &self.spacecraft;
        let mut out = Vec::with_capacity(1 + sc.appendages.len());
        if let (Some(b), Some(inv), Some(at)) = (&sc.body, &self.body, &self.body_at_interface) {
            out.push(ComponentView {
                name: &b.name,
                kind: ComponentKind::Body,
                data: &b.data,
                damping: &b.damping,
                selection: &b.selection,
                invariants: inv,
                at_clamp: at,
            });
        }
        for (a, inv) in sc.appendages.iter().zip(&self.appendages) {
            out.push(ComponentView {
                name: &a.name,
                kind: ComponentKind::Appendage,
                data: &a.data,
                damping: &a.damping,
                selection: &a.selection,
                invariants: inv,
                at_clamp: inv,
            });
        }
        out
    }
}
