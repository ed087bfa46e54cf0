//! NASTRAN coordinate systems (CORD2R/C/S, CORD1R/C/S) resolved to the basic
//! frame (docs/nastran.md section f.4), and grid positions (CP) and displacement
//! frames (CD) in basic.
#![allow(non_snake_case)]

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

/// The geometry of a coordinate system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum CoordKind {
    /// Rectangular (x, y, z).
    Rectangular,
    /// Cylindrical (R, theta deg, z).
    Cylindrical,
    /// Spherical (R, theta deg from local z, phi deg from local x).
    Spherical,
}

impl CoordKind {
    /// The card-name letter: R, C or S.
    pub fn letter(self) -> char {
        match self {
            CoordKind::Rectangular => 'R',
            CoordKind::Cylindrical => 'C',
            CoordKind::Spherical => 'S',
        }
    }
}

/// How a coordinate system is defined in the deck.
#[derive(Debug, Clone, PartialEq)]
pub enum CoordDef {
    /// CORD2x: three points A (origin), B (on local z), C (in the x-z plane),
    /// written in system `rid`.
    Points {
        /// Reference system of A, B, C.
        rid: u32,
        /// A, B, C in the deck's length unit.
        abc: [[f64; 3]; 3],
    },
    /// CORD1x: three grids G1 (origin), G2 (on z), G3 (in the x-z plane).
    Grids([u32; 3]),
}

/// A coordinate system card.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordCard {
    /// CID.
    pub cid: u32,
    /// R, C or S.
    pub kind: CoordKind,
    /// Definition.
    pub def: CoordDef,
}

/// A coordinate system resolved to basic: origin `A` and rotation `T`
/// (columns = local i, j, k in basic), deck length unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// R, C or S.
    pub kind: CoordKind,
    /// Origin in basic.
    pub origin: Vector3<f64>,
    /// Columns are the local unit vectors in basic.
    pub T: Matrix3<f64>,
}

impl Frame {
    /// The basic frame.
    pub const BASIC: Frame = Frame {
        kind: CoordKind::Rectangular,
        origin: Vector3::new(0.0, 0.0, 0.0),
        T: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
    };

    /// Local rectangular coordinates of a point given in this system's own
    /// coordinates (R, theta, z) etc.
    fn local_rect(&self, x: &[f64; 3]) -> Vector3<f64> {
        match self.kind {
            CoordKind::Rectangular => Vector3::new(x[0], x[1], x[2]),
            CoordKind::Cylindrical => {
                let t = x[1].to_radians();
                Vector3::new(x[0] * t.cos(), x[0] * t.sin(), x[2])
            }
            CoordKind::Spherical => {
                let (t, p) = (x[1].to_radians(), x[2].to_radians());
                Vector3::new(
                    x[0] * t.sin() * p.cos(),
                    x[0] * t.sin() * p.sin(),
                    x[0] * t.cos(),
                )
            }
        }
    }

    /// Basic position of a point written in this system.
    pub fn to_basic(&self, x: &[f64; 3]) -> Vector3<f64> {
        self.origin + self.T * self.local_rect(x)
    }

    /// The displacement-frame rotation at basic point `p`: columns are the
    /// system's unit vectors at `p` (e_r, e_theta, e_z for cylindrical),
    /// so `u_basic = R * u_local`.
    pub fn axes_at(&self, p: &Vector3<f64>) -> Matrix3<f64> {
        match self.kind {
            CoordKind::Rectangular => self.T,
            CoordKind::Cylindrical => {
                let l = self.T.transpose() * (p - self.origin);
                let th = l.y.atan2(l.x);
                let (s, c) = th.sin_cos();
                let local = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
                self.T * local
            }
            CoordKind::Spherical => {
                let l = self.T.transpose() * (p - self.origin);
                let rxy = (l.x * l.x + l.y * l.y).sqrt();
                let th = rxy.atan2(l.z);
                let ph = l.y.atan2(l.x);
                let (st, ct) = th.sin_cos();
                let (sp, cp) = ph.sin_cos();
                let er = Vector3::new(st * cp, st * sp, ct);
                let et = Vector3::new(ct * cp, ct * sp, -st);
                let ep = Vector3::new(-sp, cp, 0.0);
                self.T * Matrix3::from_columns(&[er, et, ep])
            }
        }
    }
}

/// A frame from three basic points A, B, C (CORD2 step 2).
pub fn frame_from_points(
    kind: CoordKind,
    a: Vector3<f64>,
    b: Vector3<f64>,
    c: Vector3<f64>,
) -> Result<Frame, String> {
    let kz = b - a;
    if kz.norm().is_nan() || kz.norm() <= 0.0 || !kz.iter().all(|x| x.is_finite()) {
        return Err("points A and B coincide (no z axis)".into());
    }
    let k = kz.normalize();
    let jv = k.cross(&(c - a));
    if jv.norm().is_nan() || jv.norm() <= 1e-12 * kz.norm().max((c - a).norm()) {
        return Err("point C lies on the z axis through A and B (no x-z plane)".into());
    }
    let j = jv.normalize();
    let i = j.cross(&k);
    Ok(Frame {
        kind,
        origin: a,
        T: Matrix3::from_columns(&[i, j, k]),
    })
}

/// A grid as the deck gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridCard {
    /// Position system.
    pub cp: u32,
    /// Position in CP.
    pub x: [f64; 3],
    /// Displacement system.
    pub cd: u32,
}

/// Coordinate systems and grids resolved to basic, lazily and with cycle detection.
pub struct Resolver<'a> {
    cards: &'a HashMap<u32, CoordCard>,
    grids: &'a HashMap<u32, GridCard>,
    frames: HashMap<u32, Frame>,
    positions: HashMap<u32, Vector3<f64>>,
    visiting_c: Vec<u32>,
    visiting_g: Vec<u32>,
}

impl<'a> Resolver<'a> {
    /// A resolver over the deck's systems and grids.
    pub fn new(cards: &'a HashMap<u32, CoordCard>, grids: &'a HashMap<u32, GridCard>) -> Self {
        let mut frames = HashMap::new();
        frames.insert(0, Frame::BASIC);
        Resolver {
            cards,
            grids,
            frames,
            positions: HashMap::new(),
            visiting_c: Vec::new(),
            visiting_g: Vec::new(),
        }
    }

    /// System `cid` in basic; the error names the chain that failed.
    pub fn frame(&mut self, cid: u32) -> Result<Frame, String> {
        if let Some(f) = self.frames.get(&cid) {
            return Ok(*f);
        }
        if self.visiting_c.contains(&cid) {
            let chain: Vec<String> = self.visiting_c.iter().map(|c| c.to_string()).collect();
            return Err(format!(
                "coordinate system {cid} references itself (chain {} -> {cid})",
                chain.join(" -> ")
            ));
        }
        let Some(card) = self.cards.get(&cid) else {
            return Err(format!(
                "coordinate system {cid} is not defined in the deck"
            ));
        };
        self.visiting_c.push(cid);
        let r = self.build(card);
        self.visiting_c.pop();
        let f = r.map_err(|e| format!("coordinate system {cid}: {e}"))?;
        self.frames.insert(cid, f);
        Ok(f)
    }

    fn build(&mut self, card: &CoordCard) -> Result<Frame, String> {
        let (a, b, c) = match &card.def {
            CoordDef::Points { rid, abc } => {
                let r = self.frame(*rid)?;
                (
                    r.to_basic(&abc[0]),
                    r.to_basic(&abc[1]),
                    r.to_basic(&abc[2]),
                )
            }
            CoordDef::Grids(g) => (
                self.position(g[0])?,
                self.position(g[1])?,
                self.position(g[2])?,
            ),
        };
        frame_from_points(card.kind, a, b, c)
    }

    /// Basic position of grid `id`.
    pub fn position(&mut self, id: u32) -> Result<Vector3<f64>, String> {
        if let Some(p) = self.positions.get(&id) {
            return Ok(*p);
        }
        if self.visiting_g.contains(&id) {
            return Err(format!(
                "grid {id} depends on a coordinate system defined by itself"
            ));
        }
        let Some(g) = self.grids.get(&id).copied() else {
            return Err(format!("grid {id} is not in the bulk data"));
        };
        self.visiting_g.push(id);
        let r = self.frame(g.cp);
        self.visiting_g.pop();
        let f = r.map_err(|e| format!("grid {id} (CP {}): {e}", g.cp))?;
        let p = f.to_basic(&g.x);
        self.positions.insert(id, p);
        Ok(p)
    }

    /// Rotation from grid `id`'s displacement (CD) axes to basic.
    pub fn cd_axes(&mut self, id: u32) -> Result<Matrix3<f64>, String> {
        let Some(g) = self.grids.get(&id).copied() else {
            return Err(format!("grid {id} is not in the bulk data"));
        };
        if g.cd == 0 {
            return Ok(Matrix3::identity());
        }
        let p = self.position(id)?;
        let f = self
            .frame(g.cd)
            .map_err(|e| format!("grid {id} (CD {}): {e}", g.cd))?;
        Ok(f.axes_at(&p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpsc_cord2c_example() {
        // docs/nastran.md section f.4: CORD2C 20 with A = (0,0,120), B = (120,0,120), C = 0.
        let f = frame_from_points(
            CoordKind::Cylindrical,
            Vector3::new(0.0, 0.0, 120.0),
            Vector3::new(120.0, 0.0, 120.0),
            Vector3::zeros(),
        )
        .unwrap();
        let p = f.to_basic(&[58.628, 12.569, 12.758]);
        assert!(
            (p - Vector3::new(12.758, 12.7583, 62.777)).norm() < 2e-3,
            "{p}"
        );
    }

    #[test]
    fn self_reference_is_an_error() {
        let mut cards = HashMap::new();
        cards.insert(
            5,
            CoordCard {
                cid: 5,
                kind: CoordKind::Rectangular,
                def: CoordDef::Points {
                    rid: 5,
                    abc: [[0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
                },
            },
        );
        let grids = HashMap::new();
        let mut r = Resolver::new(&cards, &grids);
        let e = r.frame(5).unwrap_err();
        assert!(e.contains("references itself"), "{e}");
    }

    #[test]
    fn spherical_axes_are_orthonormal_and_radial() {
        let f = Frame {
            kind: CoordKind::Spherical,
            ..Frame::BASIC
        };
        let p = f.to_basic(&[2.0, 30.0, 40.0]);
        let R = f.axes_at(&p);
        assert!((R.transpose() * R - Matrix3::identity()).abs().max() < 1e-14);
        assert!((R.column(0) - p.normalize()).norm() < 1e-14);
    }
}
