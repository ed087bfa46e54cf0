//! The physical description of a spacecraft, independent of any file format:
//! what model.toml (or Python's `Model.from_dict`) turns into.
#![allow(non_snake_case)]

use nalgebra::{Matrix3, Vector3};

use crate::modal::{GridId, ModalData, RigidBody};

/// The point `O` the body frame B's equations are written about.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Reference {
    /// The undeformed centre of mass of the whole spacecraft at the model's hinge angles.
    CenterOfMass,
    /// A fixed point, m, in B.
    Point(Vector3<f64>),
}

/// The rigid core, in B.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct RigidCore {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass, m, in B.
    pub center_of_mass: Vector3<f64>,
    /// Inertia about its centre of mass, kg m^2, B axes.
    pub inertia: Matrix3<f64>,
}

impl RigidCore {
    /// The core's `m`, `s`, `J` about the point `p` (m, B).
    pub fn about(&self, p: &Vector3<f64>) -> RigidBody {
        RigidBody::from_center_of_mass(self.mass, &(self.center_of_mass - p), &self.inertia)
    }
}

/// The flexible modules clamped to the core (the central body's FE model), in B.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FlexBody {
    /// Name for reports.
    pub name: String,
    /// Modal data (SI, B frame), kept modes only.
    pub data: ModalData,
    /// The node clamped to the core.
    pub interface: GridId,
    /// Damping ratio per kept mode.
    pub damping: Vec<f64>,
    /// What component-level mode selection did.
    pub selection: ModeSelection,
}

/// How an appendage is attached.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Mount {
    /// Hinged on the rigid core at this point, m, in B (DASFA 1.0).
    Core(Vector3<f64>),
    /// Hinged at a node of the central body's FE model (DASFA 2.0).
    BodyGrid(GridId),
}

/// The kind of hinge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HingeKind {
    /// Locked at its angle: no degree of freedom.
    Fixed,
    /// A degree of freedom driven by torques (optional spring and damper).
    Free,
    /// A prescribed angle profile (solar-array drive): a DOF whose motion is imposed.
    Driven,
}

impl HingeKind {
    /// The model.toml spelling (`hinge.kind`): `fixed`, `free` or `driven`.
    pub fn name(self) -> &'static str {
        match self {
            HingeKind::Fixed => "fixed",
            HingeKind::Free => "free",
            HingeKind::Driven => "driven",
        }
    }
}

/// A revolute hinge between an appendage and its mount.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Hinge {
    /// Unit axis `h`, in the appendage frame A, through the clamp node.
    pub axis: Vector3<f64>,
    /// Fixed, free or driven.
    pub kind: HingeKind,
    /// Angle `theta`, rad: the locked angle, or the initial / linearisation angle.
    pub angle: f64,
    /// Torsional spring, N m/rad.
    pub stiffness: f64,
    /// Torsional damper, N m s/rad.
    pub damping: f64,
    /// Drive rate for a driven hinge, rad/s (the simulation issue adds profiles).
    pub rate: f64,
}

impl Hinge {
    /// A hinge locked at zero about A's z axis.
    pub fn locked() -> Hinge {
        Hinge {
            axis: Vector3::z(),
            kind: HingeKind::Fixed,
            angle: 0.0,
            stiffness: 0.0,
            damping: 0.0,
            rate: 0.0,
        }
    }

    /// True when the hinge has a degree of freedom (free or driven).
    pub fn is_dof(&self) -> bool {
        self.kind != HingeKind::Fixed
    }
}

/// One flexible appendage.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Appendage {
    /// Unique name.
    pub name: String,
    /// Modal data (SI, in the appendage's own basic frame), kept modes only.
    pub data: ModalData,
    /// The node clamped in its modal analysis: the origin of frame A.
    pub clamp: GridId,
    /// Where it is attached.
    pub mount: Mount,
    /// `R_BA0`: A's axes in B at zero hinge angle.
    pub R_BA0: Matrix3<f64>,
    /// The hinge.
    pub hinge: Hinge,
    /// Damping ratio per kept mode.
    pub damping: Vec<f64>,
    /// What component-level mode selection did.
    pub selection: ModeSelection,
}

/// What a component-level criterion kept and dropped.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct ModeSelection {
    /// The criterion, as text (e.g. `max_frequency_hz = 50`), or `all`.
    pub criterion: String,
    /// Mode ids kept.
    pub kept: Vec<u32>,
    /// Mode ids dropped.
    pub dropped: Vec<u32>,
    /// Frequencies of the dropped modes, Hz.
    pub dropped_frequencies_hz: Vec<f64>,
    /// Frequencies of the kept modes, Hz.
    pub kept_frequencies_hz: Vec<f64>,
    /// Effective-mass fractions of each kept mode about the clamp
    /// (`Tx, Ty, Tz, Rx, Ry, Rz`); empty when the invariants are unavailable.
    pub kept_effective_mass_fraction: Vec<[f64; 6]>,
    /// Effective-mass fractions of each dropped mode.
    pub dropped_effective_mass_fraction: Vec<[f64; 6]>,
    /// Completeness targets `[translation, rotation]`, when the criterion has them.
    pub completeness_target: Option<[f64; 2]>,
    /// Completeness reached by the kept modes, per axis `Tx..Rz`.
    pub completeness_reached: Option<[f64; 6]>,
    /// Completeness of all the modes the FE run extracted, per axis `Tx..Rz`.
    pub completeness_all_modes: Option<[f64; 6]>,
}

/// A whole spacecraft: core, optional flexible body, appendages.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Spacecraft {
    /// Model name.
    pub name: String,
    /// Include the body's rotation at the hinge (`Psi_i`) in the coupling
    /// (`true`, exact); `false` reproduces the paper's DASFA 2.0 model.
    pub hinge_rotation: bool,
    /// The reference point `O`.
    pub reference: Reference,
    /// The rigid core.
    pub core: RigidCore,
    /// The flexible modules, if any.
    pub body: Option<FlexBody>,
    /// The appendages.
    pub appendages: Vec<Appendage>,
}

impl Spacecraft {
    /// Index of the appendage called `name`.
    pub fn appendage_index(&self, name: &str) -> Option<usize> {
        self.appendages.iter().position(|a| a.name == name)
    }

    /// The hinge angles the model was defined at, rad, one per appendage.
    pub fn default_angles(&self) -> Vec<f64> {
        self.appendages.iter().map(|a| a.hinge.angle).collect()
    }
}
