//! The Foxglove 3D scene of a simulation log: `foxglove.FrameTransforms` on
//! `/tf` and `foxglove.SceneUpdate` on `/scene`, protobuf-encoded with the
//! schema descriptors of the `foxglove` crate (the Foxglove SDK's message
//! types, MIT; docs/simulation.md "Open it in Foxglove").
//!
//! Frames (docs/theory.md section 1): `N` inertial; `B` the body axes with
//! origin at the reference point `O` (N -> B: translation `X_N`, the logged
//! position of `O`; rotation `q_NB`); the body module's own frame (named
//! after the module: B axes, origin at the model's coordinate origin, where
//! its modal-data positions are measured; B -> it: translation `-p_O`, no
//! rotation); one frame `A_i` per appendage, named after it, origin at its
//! clamp node `P_i`: B -> A_i has the translation `r_i + U_i eta_b` (the
//! hinge point from `O` carried by the module's elastic displacement there)
//! and the rotation `exp((Psi_i eta_b)~) C_i(theta_i)`, `C_i = R_BA0
//! Rot(h_i, theta_i)` (`Psi_i = 0` with `hinge_rotation = false` or on the
//! core).
//!
//! Each component is one scene entity (id = its name) in its own frame,
//! `frame_locked`: a `LINE_LIST` over its element edges whose points are
//! the deformed node positions `rho_j + Phi_j eta` (m, in the component's
//! frame; `Phi_j` the translation rows of node `j` of its kept modes), in
//! node order, `indices` = the edges; a component without edges is drawn
//! as one sphere per node. The rigid core is a box of its mass and
//! principal inertia (as in the report) in frame `B`: a translucent cube
//! and the line list of its 12 edges.
#![allow(non_snake_case)]

use foxglove::messages::{
    line_primitive, Color, CubePrimitive, FrameTransform, FrameTransforms, KeyValuePair,
    LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    TextPrimitive, Timestamp, Vector3,
};
use nalgebra::{Matrix3xX, UnitQuaternion};

use crate::error::{Error, Result};
use crate::sim::Sample;

/// The topic of the frame transforms.
pub const TF_TOPIC: &str = "/tf";
/// The topic of the scene entities.
pub const SCENE_TOPIC: &str = "/scene";
/// The inertial frame's id.
pub const FRAME_N: &str = "N";
/// The body frame's id (B axes, origin `O`).
pub const FRAME_B: &str = "B";

/// An appendage's hinge frame `A_i` (module doc).
#[derive(Debug, Clone)]
pub struct HingeFrame {
    /// The appendage's name: its frame id and its `/hinges` entry.
    pub name: String,
    /// `r_i`: the hinge point from `O`, m, B.
    pub r: nalgebra::Vector3<f64>,
    /// `U_i`: body mode translations at the hinge node (3 x n_b), m per unit `eta_b`, B.
    pub U: Matrix3xX<f64>,
    /// `Psi_i`: body mode rotations at the hinge node (3 x n_b), rad per unit `eta_b`, B.
    pub Psi: Matrix3xX<f64>,
    /// `R_BA0` as a unit quaternion: A's axes in B at zero hinge angle.
    pub q_BA0: UnitQuaternion<f64>,
    /// Unit hinge axis `h_i`, in A.
    pub axis: nalgebra::Vector3<f64>,
}

/// One component drawn: its undeformed nodes in its own frame, its edges
/// and the translation rows of its kept modes.
#[derive(Debug, Clone)]
pub struct DrawnComponent {
    /// Its name: the entity id (`core` for the rigid core).
    pub name: String,
    /// `core`, `body` or `appendage` (entity metadata).
    pub kind: &'static str,
    /// The frame its nodes are given in (module doc).
    pub frame: String,
    /// Undeformed node positions `rho_j`, m, in `frame`.
    pub positions: Vec<[f64; 3]>,
    /// Element edges as pairs of indices into `positions`.
    pub edges: Vec<[u32; 2]>,
    /// Translation rows of the kept modes, `phi[(k * n_nodes + j) * 3 + d]`
    /// (m per unit modal coordinate, in `frame`); empty for a rigid part.
    pub phi: Vec<f64>,
    /// Number of modes in `phi`.
    pub n_modes: usize,
    /// Its colour (r, g, b, a in 0..1).
    pub color: [f64; 4],
    /// A solid box drawn with it: centre and sides (m, in `frame`, axes
    /// along the frame's): the rigid core's box.
    pub cube: Option<([f64; 3], [f64; 3])>,
}

/// Everything the Foxglove topics need besides the samples: the frames and
/// the drawn components of one spacecraft (built by
/// [`crate::report::scene::log_scene`]).
#[derive(Debug, Clone)]
pub struct SceneGeometry {
    /// The body module's frame: its name and the model origin from `O`
    /// (`-p_O`, m, B); `None` without a flexible body.
    pub body_frame: Option<(String, nalgebra::Vector3<f64>)>,
    /// The name of the body's `/modes` entry (its `eta_b`), if any.
    pub body_modes: Option<String>,
    /// One per appendage, in `/hinges` order.
    pub hinges: Vec<HingeFrame>,
    /// The components: the core first, then the body, then the appendages.
    pub components: Vec<DrawnComponent>,
}

/// The log time of `t` (s) as a Foxglove timestamp (the same nanoseconds
/// as the MCAP log time).
pub fn timestamp(t: f64) -> Timestamp {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn v3(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

fn quat(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn color(c: [f64; 4]) -> Color {
    Color {
        r: c[0],
        g: c[1],
        b: c[2],
        a: c[3],
    }
}

fn missing(what: String) -> Error {
    Error::invalid("simulation log scene", what)
}

/// The modal coordinates `eta` of component `name` in sample `s`.
fn eta_of<'a>(s: &'a Sample, name: &str) -> Result<&'a [f64]> {
    s.modes
        .iter()
        .find(|m| m.0 == name)
        .map(|m| m.1.as_slice())
        .ok_or_else(|| missing(format!("the sample has no modal coordinates of `{name}`")))
}

impl SceneGeometry {
    /// The frame transforms at sample `s` (module doc), parents first.
    pub fn transforms(&self, s: &Sample) -> Result<FrameTransforms> {
        let ts = Some(timestamp(s.t));
        let tf = |parent: &str, child: &str, p: nalgebra::Vector3<f64>, q: UnitQuaternion<f64>| {
            FrameTransform {
                timestamp: ts,
                parent_frame_id: parent.into(),
                child_frame_id: child.into(),
                translation: Some(v3(&p)),
                rotation: Some(quat(&q)),
            }
        };
        let [w, x, y, z] = s.quaternion;
        let q_NB = nalgebra::Quaternion::new(w, x, y, z);
        let mut out = vec![FrameTransform {
            timestamp: ts,
            parent_frame_id: FRAME_N.into(),
            child_frame_id: FRAME_B.into(),
            translation: Some(Vector3 {
                x: s.position[0],
                y: s.position[1],
                z: s.position[2],
            }),
            // the logged quaternion as it is (not renormalised)
            rotation: Some(Quaternion {
                x: q_NB.i,
                y: q_NB.j,
                z: q_NB.k,
                w: q_NB.w,
            }),
        }];
        if let Some((name, p)) = &self.body_frame {
            out.push(tf(FRAME_B, name, *p, UnitQuaternion::identity()));
        }
        let eta_b = match &self.body_modes {
            Some(b) => eta_of(s, b)?,
            None => &[],
        };
        for (i, h) in self.hinges.iter().enumerate() {
            let theta = match s.hinges.get(i) {
                Some(x) if x.0 == h.name => x.1,
                _ => {
                    return Err(missing(format!(
                        "the sample has no hinge angle of `{}` at position {i}",
                        h.name
                    )))
                }
            };
            if eta_b.len() != h.U.ncols() {
                return Err(missing(format!(
                    "{} body modal coordinates for {} columns of U at `{}`",
                    eta_b.len(),
                    h.U.ncols(),
                    h.name
                )));
            }
            let e = nalgebra::DVectorView::from_slice(eta_b, eta_b.len());
            let p = h.r + &h.U * e;
            let phi = &h.Psi * e;
            // C_i = R_BA0 Rot(h_i, theta_i), composed as quaternions
            let axis = nalgebra::Unit::new_normalize(h.axis);
            let qC = h.q_BA0 * UnitQuaternion::from_axis_angle(&axis, theta);
            let q = UnitQuaternion::from_scaled_axis(phi) * qC;
            out.push(tf(FRAME_B, &h.name, p, q));
        }
        Ok(FrameTransforms { transforms: out })
    }

    /// The scene update at sample `s`: one entity per component with its
    /// deformed nodes (module doc).
    pub fn scene(&self, s: &Sample) -> Result<SceneUpdate> {
        let ts = Some(timestamp(s.t));
        let mut entities = Vec::with_capacity(self.components.len());
        let mut buf: Vec<f64> = Vec::new();
        for c in &self.components {
            let n = c.positions.len();
            buf.clear();
            buf.extend(c.positions.iter().flatten());
            if c.n_modes > 0 {
                let eta = eta_of(s, &c.name)?;
                if eta.len() != c.n_modes {
                    return Err(missing(format!(
                        "`{}`: {} modal coordinates, {} modes drawn",
                        c.name,
                        eta.len(),
                        c.n_modes
                    )));
                }
                for (k, e) in eta.iter().enumerate() {
                    let col = &c.phi[k * n * 3..(k + 1) * n * 3];
                    for (b, p) in buf.iter_mut().zip(col) {
                        *b += e * p;
                    }
                }
            }
            let points: Vec<Point3> = buf
                .chunks_exact(3)
                .map(|p| Point3 {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                })
                .collect();
            let label = TextPrimitive {
                pose: Some(Pose {
                    position: points.first().map(|p| Vector3 {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    }),
                    orientation: Some(quat(&UnitQuaternion::identity())),
                }),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Some(color(c.color)),
                text: c.name.clone(),
            };
            let mut e = SceneEntity {
                timestamp: ts,
                frame_id: c.frame.clone(),
                id: c.name.clone(),
                frame_locked: true,
                metadata: vec![
                    KeyValuePair {
                        key: "kind".into(),
                        value: c.kind.into(),
                    },
                    KeyValuePair {
                        key: "nodes".into(),
                        value: n.to_string(),
                    },
                    KeyValuePair {
                        key: "modes".into(),
                        value: c.n_modes.to_string(),
                    },
                ],
                texts: vec![label],
                ..Default::default()
            };
            if let Some((centre, side)) = c.cube {
                let [r, g, b, _] = c.color;
                e.cubes.push(CubePrimitive {
                    pose: Some(Pose {
                        position: Some(Vector3 {
                            x: centre[0],
                            y: centre[1],
                            z: centre[2],
                        }),
                        orientation: Some(quat(&UnitQuaternion::identity())),
                    }),
                    size: Some(Vector3 {
                        x: side[0],
                        y: side[1],
                        z: side[2],
                    }),
                    color: Some(color([r, g, b, 0.35])),
                });
            }
            if c.edges.is_empty() {
                let size = sphere_size(&c.positions);
                e.spheres = points
                    .iter()
                    .map(|p| SpherePrimitive {
                        pose: Some(Pose {
                            position: Some(Vector3 {
                                x: p.x,
                                y: p.y,
                                z: p.z,
                            }),
                            orientation: Some(quat(&UnitQuaternion::identity())),
                        }),
                        size: Some(Vector3 {
                            x: size,
                            y: size,
                            z: size,
                        }),
                        color: Some(color(c.color)),
                    })
                    .collect();
            } else {
                e.lines = vec![LinePrimitive {
                    r#type: line_primitive::Type::LineList as i32,
                    pose: Some(Pose {
                        position: Some(Vector3::default()),
                        orientation: Some(quat(&UnitQuaternion::identity())),
                    }),
                    thickness: 2.0,
                    scale_invariant: true,
                    points,
                    color: Some(color(c.color)),
                    colors: Vec::new(),
                    indices: c.edges.iter().flatten().copied().collect(),
                }];
            }
            entities.push(e);
        }
        Ok(SceneUpdate {
            deletions: Vec::new(),
            entities,
        })
    }
}

/// A node sphere's diameter: 2 % of the component's largest extent, at
/// least 1 cm, m.
fn sphere_size(p: &[[f64; 3]]) -> f64 {
    let mut ext: f64 = 0.0;
    for d in 0..3 {
        let lo = p.iter().map(|x| x[d]).fold(f64::INFINITY, f64::min);
        let hi = p.iter().map(|x| x[d]).fold(f64::NEG_INFINITY, f64::max);
        if hi > lo {
            ext = ext.max(hi - lo);
        }
    }
    (0.02 * ext).max(0.01)
}

/// A colour per component: the core grey, then the report's palette.
pub fn component_color(k: usize) -> [f64; 4] {
    const PALETTE: [[u8; 3]; 8] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [23, 190, 207],
    ];
    if k == 0 {
        return [0.6, 0.6, 0.6, 1.0];
    }
    let c = PALETTE[(k - 1) % PALETTE.len()];
    [
        c[0] as f64 / 255.0,
        c[1] as f64 / 255.0,
        c[2] as f64 / 255.0,
        1.0,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Vector3 as V3};

    fn geometry() -> SceneGeometry {
        let mut U = Matrix3xX::zeros(1);
        U[(1, 0)] = 0.5;
        let mut Psi = Matrix3xX::zeros(1);
        Psi[(2, 0)] = 0.25;
        SceneGeometry {
            body_frame: Some(("bus".into(), V3::new(0.0, 0.0, -0.5))),
            body_modes: Some("bus".into()),
            hinges: vec![HingeFrame {
                name: "wing".into(),
                r: V3::new(1.0, 0.0, 0.0),
                U,
                Psi,
                q_BA0: UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
                axis: V3::new(0.0, 2.0, 0.0),
            }],
            components: vec![DrawnComponent {
                name: "wing".into(),
                kind: "appendage",
                frame: "wing".into(),
                positions: vec![[0.0, 0.0, 0.0], [0.0, 2.0, 0.0]],
                edges: vec![],
                // one mode: node 0 still, node 1 moves along z
                phi: vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.1],
                n_modes: 1,
                color: component_color(1),
                cube: None,
            }],
        }
    }

    fn sample() -> Sample {
        Sample {
            t: 1.25,
            quaternion: [0.8, 0.0, 0.6, 0.0],
            position: [1.0, 2.0, 3.0],
            hinges: vec![(
                "wing".into(),
                0.3,
                0.0,
                0.0,
                crate::model::HingeKind::Driven,
            )],
            modes: vec![
                ("bus".into(), vec![0.2], vec![0.0]),
                ("wing".into(), vec![3.0], vec![0.0]),
            ],
            ..Sample::default()
        }
    }

    /// B -> A: translation `r + U eta_b`, rotation `exp((Psi eta_b)~) R_BA0
    /// Rot(h, theta)` as rotation matrices; N -> B the logged attitude.
    #[test]
    fn transforms_are_the_hinge_kinematics() {
        let tf = geometry().transforms(&sample()).unwrap();
        let names: Vec<_> = tf
            .transforms
            .iter()
            .map(|t| (t.parent_frame_id.as_str(), t.child_frame_id.as_str()))
            .collect();
        assert_eq!(names, [("N", "B"), ("B", "bus"), ("B", "wing")]);
        let nb = tf.transforms[0].rotation.as_ref().unwrap();
        assert_eq!([nb.w, nb.x, nb.y, nb.z], [0.8, 0.0, 0.6, 0.0]);
        assert_eq!(
            tf.transforms[0].timestamp,
            Some(Timestamp::new(1, 250_000_000))
        );
        let w = &tf.transforms[2];
        let p = w.translation.as_ref().unwrap();
        assert_eq!([p.x, p.y, p.z], [1.0, 0.1, 0.0]);
        let q = w.rotation.as_ref().unwrap();
        let got = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
        let want = Rotation3::from_axis_angle(&V3::z_axis(), 0.05)
            * Rotation3::from_euler_angles(0.0, 0.0, 0.5)
            * Rotation3::from_axis_angle(&V3::y_axis(), 0.3);
        let d: Matrix3<f64> = got.to_rotation_matrix().into_inner() - want.into_inner();
        assert!(d.abs().max() < 1e-15, "{d}");
    }

    /// A component without edges is a sphere per node at `rho + Phi eta`.
    #[test]
    fn nodes_without_edges_are_spheres_at_the_deformed_positions() {
        let sc = geometry().scene(&sample()).unwrap();
        let e = &sc.entities[0];
        assert!(e.lines.is_empty() && e.frame_locked && e.frame_id == "wing");
        let z: Vec<[f64; 3]> = e
            .spheres
            .iter()
            .map(|s| {
                let p = s.pose.as_ref().unwrap().position.as_ref().unwrap();
                [p.x, p.y, p.z]
            })
            .collect();
        assert_eq!(z, [[0.0, 0.0, 0.0], [0.0, 2.0, 0.30000000000000004]]);
        // a sample without the component's modal coordinates is an error
        let mut s = sample();
        s.modes.pop();
        let err = geometry().scene(&s).unwrap_err().to_string();
        assert!(err.contains("no modal coordinates of `wing`"), "{err}");
    }
}
