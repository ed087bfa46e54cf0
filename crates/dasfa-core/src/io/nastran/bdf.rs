//! Bulk-data deck (.bdf / .dat) reader: the cards dasfa needs (GRID, GRDSET,
//! CORD2R/C/S, CORD1R/C/S, CONM2, CONM1, PARAM, SPC, SPC1, SPCADD, EIGRL,
//! EIGR, INCLUDE) in small-field, large-field and free-field form (docs/nastran.md
//! section f), and the grids of common element cards (connectivity only). Every
//! other card is skipped.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use super::coord::{CoordCard, CoordDef, CoordKind, GridCard};
use super::num::{parse_int, parse_real};
use crate::error::{Error, Result};
use crate::units::{LengthUnit, MassUnit, UnitSystem};

/// A CONM2 (or CONM1 reduced to mass and inertia) as written in the deck.
#[derive(Debug, Clone, PartialEq)]
pub struct Conm2 {
    /// Element id.
    pub eid: u32,
    /// The grid it is attached to.
    pub grid: u32,
    /// CID: 0 basic, > 0 a system, -1 offsets are basic CG coordinates.
    pub cid: i64,
    /// Mass, deck units (before WTMASS).
    pub mass: f64,
    /// CG offset from the grid (or basic CG position when `cid == -1`).
    pub offset: [f64; 3],
    /// I11, I21, I22, I31, I32, I33 about the CG (products entered with the
    /// positive sign convention; the tensor has `-I21` etc.).
    pub inertia: [f64; 6],
}

/// The parts of a deck dasfa uses. Lengths and masses are in the deck's units.
#[derive(Debug, Clone, Default)]
pub struct Deck {
    /// The main file.
    pub path: PathBuf,
    /// Every file read (the main file and its INCLUDEs).
    pub files: Vec<PathBuf>,
    /// Grids by id.
    pub grids: HashMap<u32, GridCard>,
    /// Coordinate systems by id.
    pub coords: HashMap<u32, CoordCard>,
    /// Concentrated masses.
    pub conm2: Vec<Conm2>,
    /// CONM1 cards that carried coupling terms dasfa cannot keep.
    pub conm1_coupled: usize,
    /// PARAM name -> value text (upper case).
    pub params: HashMap<String, String>,
    /// SPC/SPC1: (set id, grid, components).
    pub spcs: Vec<(u32, u32, String)>,
    /// GRID PS fields: (grid, components).
    pub permanent_spc: Vec<(u32, String)>,
    /// The case-control `SPC = n`, if present.
    pub spc_case: Option<u32>,
    /// SPCADD: set id -> the SPC sets it combines.
    pub spcadd: HashMap<u32, Vec<u32>>,
    /// Grids that an element card connects (CBAR, CQUAD4, RBE2, ...; see
    /// [`element_grids`]); empty when the deck has no element cards read.
    pub connected: HashSet<u32>,
    /// Number of element cards whose grids were read into `connected`.
    pub elements: usize,
    /// Element edges for drawing the structure, `(grid a, grid b)` with
    /// `a < b`, each once, in the order first met: the two grids of a line
    /// element (CBAR, CBEAM, CROD, CONROD, CELAS1/2, ...), the sides of a
    /// shell (CQUAD4, CTRIA3, ...; corner grids only), the edges of a solid,
    /// and RBE2 / RBE3 / RBAR as links from their reference grid.
    pub edges: Vec<(u32, u32)>,
    /// The eigenvector normalisation (EIGRL / EIGR NORM), upper case.
    pub eig_norm: Option<String>,
    /// `SOL` of the executive section.
    pub sol: Option<String>,
    /// Units the deck states (PARAM UNITSYS or a Simcenter banner).
    pub units: Option<UnitSystem>,
}

impl Deck {
    /// PARAM,WTMASS, when given.
    pub fn wtmass(&self) -> Option<f64> {
        self.params
            .get("WTMASS")
            .and_then(|v| parse_real(v.as_bytes()))
    }

    /// PARAM,GRDPNT, when given.
    pub fn grdpnt(&self) -> Option<i64> {
        self.params
            .get("GRDPNT")
            .and_then(|v| parse_int(v.as_bytes()))
    }

    /// Grids clamped in all six DOFs by SPC/SPC1 (of the case-control set when
    /// known) or by their GRID PS field, sorted.
    pub fn clamped_grids(&self) -> Vec<u32> {
        let mut comps: HashMap<u32, [bool; 6]> = HashMap::new();
        let mut add = |g: u32, c: &str| {
            let e = comps.entry(g).or_default();
            for ch in c.chars() {
                if let Some(d) = ch.to_digit(10) {
                    if (1..=6).contains(&d) {
                        e[d as usize - 1] = true;
                    }
                }
            }
        };
        let sets = self.spc_sets();
        for (sid, g, c) in &self.spcs {
            if sets.as_ref().is_none_or(|s| s.contains(sid)) {
                add(*g, c);
            }
        }
        for (g, c) in &self.permanent_spc {
            add(*g, c);
        }
        let mut out: Vec<u32> = comps
            .into_iter()
            .filter(|(_, c)| c.iter().all(|x| *x))
            .map(|(g, _)| g)
            .collect();
        out.sort_unstable();
        out
    }

    /// True when the deck constrains anything (SPC, SPC1 or a GRID PS field).
    pub fn has_constraints(&self) -> bool {
        !self.spcs.is_empty() || !self.permanent_spc.is_empty()
    }

    /// The SPC set ids selected by the case control `SPC = n`, through
    /// SPCADD (nested, cycles ignored); `None` when no set is selected.
    fn spc_sets(&self) -> Option<HashSet<u32>> {
        let top = self.spc_case?;
        let mut out = HashSet::new();
        let mut todo = vec![top];
        while let Some(s) = todo.pop() {
            if out.insert(s) {
                if let Some(v) = self.spcadd.get(&s) {
                    todo.extend(v.iter().copied());
                }
            }
        }
        Some(out)
    }
}

/// The field indices (0 = NASTRAN field 2) holding grid ids in an element
/// card, for the common structural elements; `None` for other cards.
/// Orientation grids (CBAR/CBEAM G0, CBUSH GO) are deliberately left out:
/// they do not connect the grid to the structure.
pub fn element_grids(name: &str) -> Option<std::ops::Range<usize>> {
    Some(match name {
        "CBAR" | "CBEAM" | "CROD" | "CTUBE" | "CBUSH" | "CGAP" | "CVISC" | "CBEND" | "CBUSH1D" => {
            2..4
        }
        "CONROD" | "RBAR" | "RROD" => 1..3,
        "CTRIA3" | "CTRIAR" => 2..5,
        "CQUAD4" | "CQUADR" | "CSHEAR" => 2..6,
        "CTRIA6" => 2..8,
        "CQUAD8" => 2..10,
        "CTETRA" => 2..12,
        "CPENTA" => 2..17,
        "CHEXA" => 2..22,
        _ => return None,
    })
}

/// How an element's grids (in card order) make edges to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EdgePattern {
    /// Consecutive grids (a line element: G1-G2).
    Chain,
    /// A closed polygon of the first `n` grids (the corners of a shell).
    Ring(usize),
    /// The first grid to each of the others (rigid elements from their
    /// independent / reference grid).
    Star,
    /// The 12 edges of a hexahedron (CHEXA corners G1..G8).
    Hexa,
    /// The 9 edges of a pentahedron (CPENTA corners G1..G6).
    Penta,
    /// The 6 edges of a tetrahedron (CTETRA corners G1..G4).
    Tetra,
}

impl EdgePattern {
    /// The node pairs of `grids` (too few grids give fewer edges, never a panic).
    fn edges(self, g: &[u32]) -> Vec<(u32, u32)> {
        let pairs = |list: &[(usize, usize)]| -> Vec<(u32, u32)> {
            list.iter()
                .filter(|(a, b)| *a < g.len() && *b < g.len())
                .map(|(a, b)| (g[*a], g[*b]))
                .collect()
        };
        match self {
            EdgePattern::Chain => g.windows(2).map(|w| (w[0], w[1])).collect(),
            EdgePattern::Ring(n) => {
                let n = n.min(g.len());
                if n < 2 {
                    return Vec::new();
                }
                (0..n).map(|k| (g[k], g[(k + 1) % n])).collect()
            }
            EdgePattern::Star => g.iter().skip(1).map(|b| (g[0], *b)).collect(),
            EdgePattern::Tetra => pairs(&[(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]),
            EdgePattern::Penta => pairs(&[
                (0, 1),
                (1, 2),
                (2, 0),
                (3, 4),
                (4, 5),
                (5, 3),
                (0, 3),
                (1, 4),
                (2, 5),
            ]),
            EdgePattern::Hexa => pairs(&[
                (0, 1),
                (1, 2),
                (2, 3),
                (3, 0),
                (4, 5),
                (5, 6),
                (6, 7),
                (7, 4),
                (0, 4),
                (1, 5),
                (2, 6),
                (3, 7),
            ]),
        }
    }
}

/// The edge pattern of an element card named by [`element_grids`].
fn edge_pattern(name: &str) -> EdgePattern {
    match name {
        "CTRIA3" | "CTRIAR" | "CTRIA6" => EdgePattern::Ring(3),
        "CQUAD4" | "CQUADR" | "CSHEAR" | "CQUAD8" => EdgePattern::Ring(4),
        "CTETRA" => EdgePattern::Tetra,
        "CPENTA" => EdgePattern::Penta,
        "CHEXA" => EdgePattern::Hexa,
        "RBAR" | "RROD" => EdgePattern::Star,
        _ => EdgePattern::Chain,
    }
}

/// One card: its name, fields 2.. (index 0 = NASTRAN field 2), file and line.
struct Card {
    name: String,
    fields: Vec<String>,
    file: usize,
    line: usize,
}

struct Reader {
    deck: Deck,
    /// The edges in `deck.edges`, for their uniqueness.
    edge_set: HashSet<(u32, u32)>,
    cards: Vec<Card>,
    depth: usize,
}

/// Read a deck and everything it INCLUDEs.
pub fn read_bdf(path: &Path) -> Result<Deck> {
    let mut r = Reader {
        deck: Deck {
            path: path.to_path_buf(),
            ..Default::default()
        },
        cards: Vec::new(),
        depth: 0,
        edge_set: HashSet::new(),
    };
    r.read_file(path, true)?;
    let cards = std::mem::take(&mut r.cards);
    for c in &cards {
        r.card(c)?;
    }
    Ok(r.deck)
}

fn latin1(b: &[u8]) -> String {
    b.iter().map(|&c| c as char).collect()
}

/// Expand tabs to 8-column stops.
fn expand_tabs(s: &str) -> String {
    if !s.contains('\t') {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 16);
    for ch in s.chars() {
        if ch == '\t' {
            let n = 8 - out.chars().count() % 8;
            out.extend(std::iter::repeat_n(' ', n));
        } else {
            out.push(ch);
        }
    }
    out
}

fn fixed(s: &str, a: usize, b: usize) -> String {
    let chars: Vec<char> = s.chars().collect();
    if a >= chars.len() {
        return String::new();
    }
    chars[a..b.min(chars.len())]
        .iter()
        .collect::<String>()
        .trim()
        .to_string()
}

impl Reader {
    fn read_file(&mut self, path: &Path, main: bool) -> Result<()> {
        if self.depth > 20 {
            return Err(Error::parse(
                path,
                "INCLUDE",
                "INCLUDE nesting deeper than 20 (a file includes itself?)",
            ));
        }
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let file = self.deck.files.len();
        self.deck.files.push(path.to_path_buf());
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let text = latin1(&bytes);
        let has_begin = main
            && text.lines().any(|l| {
                l.trim_start()
                    .to_ascii_uppercase()
                    .starts_with("BEGIN BULK")
            });
        let mut in_bulk = !has_begin;
        let mut cur: Option<Card> = None;
        for (ln0, raw) in text.lines().enumerate() {
            let line_no = ln0 + 1;
            let raw = raw.trim_end_matches(['\r', '\n']);
            // Units from a Simcenter banner: `$*  ... LENGTH : mm`.
            if raw.starts_with('$') {
                self.banner_units(raw);
                continue;
            }
            let line = match raw.find('$') {
                Some(i) => &raw[..i],
                None => raw,
            };
            let line = expand_tabs(line);
            if line.trim().is_empty() {
                continue;
            }
            let up = line.trim_start().to_ascii_uppercase();
            if !in_bulk {
                if up.starts_with("BEGIN BULK") {
                    in_bulk = true;
                } else if let Some(rest) = up.strip_prefix("SOL ") {
                    self.deck.sol.get_or_insert_with(|| rest.trim().to_string());
                } else if up.starts_with("SPC") && up.contains('=') && !up.starts_with("SPCF") {
                    if let Some(v) = up.split('=').nth(1).and_then(|v| v.trim().parse().ok()) {
                        self.deck.spc_case = Some(v);
                    }
                }
                continue;
            }
            if up.starts_with("ENDDATA") {
                break;
            }
            if up.starts_with("INCLUDE") {
                if let Some(c) = cur.take() {
                    self.cards.push(c);
                }
                let arg = line.trim_start()[7..]
                    .trim()
                    .trim_matches(['\'', '"'])
                    .trim()
                    .to_string();
                if arg.is_empty() {
                    return Err(Error::parse(
                        path,
                        format!("line {line_no}"),
                        "INCLUDE without a file name",
                    ));
                }
                let p = dir.join(&arg);
                self.depth += 1;
                let r = self.read_file(&p, false);
                self.depth -= 1;
                r?;
                continue;
            }
            let first = line.chars().next().unwrap_or(' ');
            let is_cont = matches!(first, '+' | '*' | ',' | ' ');
            if is_cont {
                let Some(c) = cur.as_mut() else {
                    // A continuation of a card we did not start (or stray text): skip.
                    continue;
                };
                let fields = if line.contains(',') {
                    free_fields(&line).1
                } else {
                    // `*` continues in large field, anything else in small field
                    fixed_fields(&line, first == '*')
                };
                c.fields.extend(fields);
                continue;
            }
            if let Some(c) = cur.take() {
                self.cards.push(c);
            }
            let (name, fields) = if line.contains(',') {
                free_fields(&line)
            } else {
                let n = fixed(&line, 0, 8).to_ascii_uppercase();
                let large = n.ends_with('*');
                (n, fixed_fields(&line, large))
            };
            cur = Some(Card {
                name: name.trim_end_matches('*').to_string(),
                fields,
                file,
                line: line_no,
            });
        }
        if let Some(c) = cur.take() {
            self.cards.push(c);
        }
        Ok(())
    }

    fn banner_units(&mut self, raw: &str) {
        let up = raw.to_ascii_uppercase();
        let Some(i) = up.find("... ") else { return };
        let rest = &up[i + 4..];
        let Some((key, val)) = rest.split_once(':') else {
            return;
        };
        let word = val.split_whitespace().next().unwrap_or("");
        let u = self.deck.units.get_or_insert(UnitSystem::SI);
        match key.trim() {
            "LENGTH" => {
                if let Ok(l) = word.parse::<LengthUnit>() {
                    u.length = l;
                }
            }
            "MASS" => {
                if let Ok(m) = word.parse::<MassUnit>() {
                    u.mass = m;
                }
            }
            _ => {}
        }
    }

    fn err(&self, c: &Card, msg: impl Into<String>) -> Error {
        let path = self.deck.files.get(c.file).cloned().unwrap_or_default();
        Error::parse(path, format!("line {} ({} card)", c.line, c.name), msg)
    }

    fn field<'c>(&self, c: &'c Card, i: usize) -> &'c str {
        c.fields.get(i).map_or("", |s| s.as_str())
    }

    fn int(&self, c: &Card, i: usize, default: Option<i64>) -> Result<i64> {
        let f = self.field(c, i);
        if f.is_empty() {
            return default.ok_or_else(|| {
                self.err(c, format!("field {} is blank, expected an integer", i + 2))
            });
        }
        parse_int(f.as_bytes())
            .ok_or_else(|| self.err(c, format!("field {} is `{f}`, expected an integer", i + 2)))
    }

    fn uint(&self, c: &Card, i: usize, default: Option<u32>) -> Result<u32> {
        let v = self.int(c, i, default.map(i64::from))?;
        u32::try_from(v).map_err(|_| {
            self.err(
                c,
                format!("field {} is {v}, expected a non-negative id", i + 2),
            )
        })
    }

    fn real(&self, c: &Card, i: usize, default: Option<f64>) -> Result<f64> {
        let f = self.field(c, i);
        if f.is_empty() {
            return default
                .ok_or_else(|| self.err(c, format!("field {} is blank, expected a real", i + 2)));
        }
        match parse_real(f.as_bytes()) {
            Some(v) if v.is_finite() => Ok(v),
            _ => Err(self.err(
                c,
                format!("field {} is `{f}`, expected a finite real", i + 2),
            )),
        }
    }

    /// One bulk-data card, dispatched by name to the method that reads it;
    /// any other element card is read for its grids (connectivity) only.
    fn card(&mut self, c: &Card) -> Result<()> {
        match c.name.as_str() {
            "GRID" => self.grid(c),
            "GRDSET" => self.grdset_card(c),
            "CORD2R" | "CORD2C" | "CORD2S" => self.cord2(c),
            "CORD1R" | "CORD1C" | "CORD1S" => self.cord1(c),
            "CONM2" => self.conm2(c),
            "CONM1" => self.conm1(c),
            "PARAM" => self.param(c),
            "SPC" => self.spc(c),
            "SPC1" => self.spc1(c),
            "EIGRL" => self.eigrl(c),
            "EIGR" => self.eigr(c),
            "SPCADD" => self.spcadd(c),
            "CELAS1" | "CELAS2" | "CDAMP1" | "CDAMP2" | "CMASS1" | "CMASS2" => {
                self.scalar_element(c)
            }
            "RBE2" => self.rbe2(c),
            "RBE3" => self.rbe3(c),
            name => {
                if let Some(r) = element_grids(name) {
                    let grids = self.connect(c, r);
                    self.add_edges(&grids, edge_pattern(name));
                }
                Ok(())
            }
        }
    }

    /// GRID: id, CP, X1-X3, CD, PS (GRDSET defaults).
    fn grid(&mut self, c: &Card) -> Result<()> {
        let id = self.uint(c, 0, None)?;
        let (dcp, dcd, dps) = self.grdset();
        let cp = self.uint(c, 1, Some(dcp))?;
        let x = [
            self.real(c, 2, Some(0.0))?,
            self.real(c, 3, Some(0.0))?,
            self.real(c, 4, Some(0.0))?,
        ];
        let cd_raw = self.int(c, 5, Some(i64::from(dcd)))?;
        let cd = u32::try_from(cd_raw).unwrap_or(0); // CD = -1: fluid grid
        let ps = self.field(c, 6).to_string();
        let ps = if ps.is_empty() { dps } else { ps };
        if !ps.is_empty() {
            self.deck.permanent_spc.push((id, ps));
        }
        if self.deck.grids.insert(id, GridCard { cp, x, cd }).is_some() {
            return Err(self.err(c, format!("grid {id} is defined twice")));
        }
        Ok(())
    }

    /// GRDSET: the CP, CD and PS defaults of later GRID cards.
    fn grdset_card(&mut self, c: &Card) -> Result<()> {
        self.deck
            .params
            .insert("__GRDSET_CP".into(), self.field(c, 1).to_string());
        self.deck
            .params
            .insert("__GRDSET_CD".into(), self.field(c, 5).to_string());
        self.deck
            .params
            .insert("__GRDSET_PS".into(), self.field(c, 6).to_string());
        Ok(())
    }

    /// CORD2R/C/S: a system from three points A, B, C in RID.
    fn cord2(&mut self, c: &Card) -> Result<()> {
        let kind = kind_of(&c.name);
        let cid = self.uint(c, 0, None)?;
        let rid = self.uint(c, 1, Some(0))?;
        let mut abc = [[0.0; 3]; 3];
        for (p, row) in abc.iter_mut().enumerate() {
            for (q, v) in row.iter_mut().enumerate() {
                *v = self.real(c, 2 + 3 * p + q, Some(0.0))?;
            }
        }
        self.coord(
            c,
            CoordCard {
                cid,
                kind,
                def: CoordDef::Points { rid, abc },
            },
        )?;
        Ok(())
    }

    /// CORD1R/C/S: one or two systems from three grids each.
    fn cord1(&mut self, c: &Card) -> Result<()> {
        let kind = kind_of(&c.name);
        for k in 0..2 {
            let o = 4 * k;
            if self.field(c, o).is_empty() {
                continue;
            }
            let cid = self.uint(c, o, None)?;
            let g = [
                self.uint(c, o + 1, None)?,
                self.uint(c, o + 2, None)?,
                self.uint(c, o + 3, None)?,
            ];
            self.coord(
                c,
                CoordCard {
                    cid,
                    kind,
                    def: CoordDef::Grids(g),
                },
            )?;
        }
        Ok(())
    }

    /// CONM2: a concentrated mass with CG offset and inertia (CID 0, > 0 or -1).
    fn conm2(&mut self, c: &Card) -> Result<()> {
        let eid = self.uint(c, 0, None)?;
        let grid = self.uint(c, 1, None)?;
        let cid = self.int(c, 2, Some(0))?;
        let mass = self.real(c, 3, Some(0.0))?;
        let offset = [
            self.real(c, 4, Some(0.0))?,
            self.real(c, 5, Some(0.0))?,
            self.real(c, 6, Some(0.0))?,
        ];
        let mut inertia = [0.0; 6];
        for (k, v) in inertia.iter_mut().enumerate() {
            *v = self.real(c, 8 + k, Some(0.0))?;
        }
        self.deck.conm2.push(Conm2 {
            eid,
            grid,
            cid,
            mass,
            offset,
            inertia,
        });
        Ok(())
    }

    /// CONM1: a 6x6 mass matrix; its M11 and rotational block are kept (coupling noted).
    fn conm1(&mut self, c: &Card) -> Result<()> {
        // Lower triangle M11, M21, M22, M31, ... M66 in fields 4..24.
        let eid = self.uint(c, 0, None)?;
        let grid = self.uint(c, 1, None)?;
        let cid = self.int(c, 2, Some(0))?;
        let mut m = [[0.0; 6]; 6];
        let mut k = 3;
        #[allow(clippy::needless_range_loop)]
        for i in 0..6 {
            for j in 0..=i {
                let v = self.real(c, k, Some(0.0))?;
                m[i][j] = v;
                m[j][i] = v;
                k += 1;
            }
        }
        let mass = m[0][0];
        let iso = (m[1][1] - mass).abs() <= 1e-9 * mass.abs()
            && (m[2][2] - mass).abs() <= 1e-9 * mass.abs();
        let coupled = (0..3).any(|i| (3..6).any(|j| m[i][j] != 0.0))
            || m[1][0] != 0.0
            || m[2][0] != 0.0
            || m[2][1] != 0.0;
        if !iso || coupled {
            self.deck.conm1_coupled += 1;
        }
        self.deck.conm2.push(Conm2 {
            eid,
            grid,
            cid,
            mass,
            offset: [0.0; 3],
            inertia: [m[3][3], -m[4][3], m[4][4], -m[5][3], -m[5][4], m[5][5]],
        });
        Ok(())
    }

    /// PARAM: WTMASS (checked > 0), UNITSYS (deck units), the rest kept by name.
    fn param(&mut self, c: &Card) -> Result<()> {
        let name = self.field(c, 0).to_ascii_uppercase();
        let val = self.field(c, 1).to_ascii_uppercase();
        if name == "WTMASS" {
            let w = self.real(c, 1, None)?;
            if w.is_nan() || w <= 0.0 {
                return Err(self.err(c, format!("PARAM,WTMASS is {w}, expected > 0")));
            }
        }
        if name == "UNITSYS" {
            if let Some(u) = unitsys(&val) {
                self.deck.units = Some(u);
            }
        }
        self.deck.params.insert(name, val);
        Ok(())
    }

    /// SPC: up to two (grid, components) pairs of a set.
    fn spc(&mut self, c: &Card) -> Result<()> {
        let sid = self.uint(c, 0, None)?;
        for k in 0..2 {
            let o = 1 + 3 * k;
            if self.field(c, o).is_empty() {
                continue;
            }
            let g = self.uint(c, o, None)?;
            self.deck
                .spcs
                .push((sid, g, self.field(c, o + 1).to_string()));
        }
        Ok(())
    }

    /// SPC1: components of a list of grids, or `a THRU b`.
    fn spc1(&mut self, c: &Card) -> Result<()> {
        let sid = self.uint(c, 0, None)?;
        let comps = self.field(c, 1).to_string();
        let rest: Vec<&str> = c
            .fields
            .iter()
            .skip(2)
            .map(|s| s.as_str())
            .filter(|s| !s.is_empty())
            .collect();
        if rest.len() == 3 && rest[1].eq_ignore_ascii_case("THRU") {
            let a = parse_int(rest[0].as_bytes())
                .ok_or_else(|| self.err(c, "SPC1 THRU: expected grid ids"))?;
            let b = parse_int(rest[2].as_bytes())
                .ok_or_else(|| self.err(c, "SPC1 THRU: expected grid ids"))?;
            if b < a || b - a > 10_000_000 || a < 0 {
                return Err(self.err(c, format!("SPC1 {a} THRU {b}: bad range")));
            }
            for g in a..=b {
                self.deck.spcs.push((sid, g as u32, comps.clone()));
            }
        } else {
            for s in rest {
                let g = parse_int(s.as_bytes())
                    .and_then(|g| u32::try_from(g).ok())
                    .ok_or_else(|| self.err(c, format!("SPC1 grid `{s}` is not a grid id")))?;
                self.deck.spcs.push((sid, g, comps.clone()));
            }
        }
        Ok(())
    }

    /// EIGRL: NORM (field 8; default MASS).
    fn eigrl(&mut self, c: &Card) -> Result<()> {
        let n = self.field(c, 7).to_ascii_uppercase();
        self.deck.eig_norm = Some(if n.is_empty() { "MASS".into() } else { n });
        Ok(())
    }

    /// EIGR: NORM (field 9; default MASS).
    fn eigr(&mut self, c: &Card) -> Result<()> {
        let n = self.field(c, 8).to_ascii_uppercase();
        self.deck.eig_norm = Some(if n.is_empty() { "MASS".into() } else { n });
        Ok(())
    }

    /// SPCADD: a set made of other SPC sets.
    fn spcadd(&mut self, c: &Card) -> Result<()> {
        let sid = self.uint(c, 0, None)?;
        let mut sets = Vec::new();
        for f in c.fields.iter().skip(1).filter(|f| !f.is_empty()) {
            let s = parse_int(f.as_bytes())
                .and_then(|v| u32::try_from(v).ok())
                .ok_or_else(|| self.err(c, format!("SPCADD set `{f}` is not a set id")))?;
            sets.push(s);
        }
        self.deck.spcadd.entry(sid).or_default().extend(sets);
        Ok(())
    }

    /// CELAS1/2, CDAMP1/2, CMASS1/2: connectivity of G1, G2.
    fn scalar_element(&mut self, c: &Card) -> Result<()> {
        // EID, PID or value, G1, C1, G2, C2 (a blank G2 is ground: no edge)
        let grids = self.connect(c, [2usize, 4].into_iter());
        self.add_edges(&grids, EdgePattern::Chain);
        Ok(())
    }

    /// RBE2: connectivity of GN and the GMi.
    fn rbe2(&mut self, c: &Card) -> Result<()> {
        // EID, GN, CM, GM1, ... (then ALPHA, a real)
        let n = c.fields.len();
        let grids = self.connect(c, std::iter::once(1).chain(3..n));
        self.add_edges(&grids, EdgePattern::Star);
        Ok(())
    }

    /// RBE3: connectivity of REFGRID and the grids of the weight groups.
    fn rbe3(&mut self, c: &Card) -> Result<()> {
        // EID, blank, REFGRID, REFC, then groups WT C G...; UM ...
        let mut idx = vec![2];
        let mut k = 4;
        let mut after_weight = 0;
        while k < c.fields.len() {
            let f = self.field(c, k);
            if f.eq_ignore_ascii_case("UM") || f.eq_ignore_ascii_case("ALPHA") {
                break;
            }
            if f.contains('.') {
                after_weight = 1; // the next field is the components
            } else if after_weight == 1 {
                after_weight = 0;
            } else {
                idx.push(k);
            }
            k += 1;
        }
        let grids = self.connect(c, idx.into_iter());
        self.add_edges(&grids, EdgePattern::Star);
        Ok(())
    }

    /// Record the integer grid ids of `c` at field indices `idx` (blanks and
    /// non-integers skipped: an element card is only read for its
    /// connectivity) and return them in card order.
    fn connect(&mut self, c: &Card, idx: impl Iterator<Item = usize>) -> Vec<u32> {
        self.deck.elements += 1;
        let mut grids = Vec::new();
        for i in idx {
            if let Some(g) =
                parse_int(self.field(c, i).as_bytes()).and_then(|v| u32::try_from(v).ok())
            {
                if g > 0 {
                    self.deck.connected.insert(g);
                    grids.push(g);
                }
            }
        }
        grids
    }

    /// Add the edges `pattern` makes of an element's `grids` (each edge once).
    fn add_edges(&mut self, grids: &[u32], pattern: EdgePattern) {
        for (a, b) in pattern.edges(grids) {
            if a != b {
                let e = (a.min(b), a.max(b));
                if self.edge_set.insert(e) {
                    self.deck.edges.push(e);
                }
            }
        }
    }

    fn grdset(&self) -> (u32, u32, String) {
        let g = |k: &str| self.deck.params.get(k).cloned().unwrap_or_default();
        let cp = parse_int(g("__GRDSET_CP").as_bytes())
            .and_then(|v| u32::try_from(v).ok())
            .unwrap_or(0);
        let cd = parse_int(g("__GRDSET_CD").as_bytes())
            .and_then(|v| u32::try_from(v).ok())
            .unwrap_or(0);
        (cp, cd, g("__GRDSET_PS"))
    }

    fn coord(&mut self, c: &Card, card: CoordCard) -> Result<()> {
        if card.cid == 0 {
            return Err(self.err(
                c,
                "coordinate system 0 is the basic system and cannot be redefined",
            ));
        }
        let cid = card.cid;
        if self.deck.coords.insert(cid, card).is_some() {
            return Err(self.err(c, format!("coordinate system {cid} is defined twice")));
        }
        Ok(())
    }
}

/// The data fields of a fixed-format line after its 8-column name field:
/// four 16-column fields (large field) or eight 8-column fields.
fn fixed_fields(line: &str, large: bool) -> Vec<String> {
    let (n, w) = if large { (4, 16) } else { (8, 8) };
    (0..n)
        .map(|k| fixed(line, 8 + w * k, 8 + w * (k + 1)))
        .collect()
}

fn kind_of(name: &str) -> CoordKind {
    match name.as_bytes().last() {
        Some(b'C') => CoordKind::Cylindrical,
        Some(b'S') => CoordKind::Spherical,
        _ => CoordKind::Rectangular,
    }
}

/// NX `PARAM,UNITSYS` values (force-length; the mass unit follows).
fn unitsys(v: &str) -> Option<UnitSystem> {
    let (l, m) = match v {
        "MN-MM" => (LengthUnit::Millimetre, MassUnit::Kilogram),
        "N-MM" => (LengthUnit::Millimetre, MassUnit::Tonne),
        "N-M" => (LengthUnit::Metre, MassUnit::Kilogram),
        "LBF-IN" => (LengthUnit::Inch, MassUnit::Slinch),
        "LBF-FT" => (LengthUnit::Foot, MassUnit::Slug),
        _ => return None,
    };
    Some(UnitSystem {
        length: l,
        mass: m,
        wtmass: 1.0,
    })
}

/// Free-field line: (name or continuation marker, data fields padded to 8 per line).
fn free_fields(line: &str) -> (String, Vec<String>) {
    let parts: Vec<String> = line.split(',').map(|s| s.trim().to_string()).collect();
    let name = parts
        .first()
        .cloned()
        .unwrap_or_default()
        .to_ascii_uppercase();
    let mut out = Vec::new();
    let data = &parts[1..];
    // 8 data fields per physical line; a 9th is a continuation marker.
    for (k, chunk) in data.chunks(9).enumerate() {
        let _ = k;
        let mut f: Vec<String> = chunk.iter().take(8).cloned().collect();
        f.resize(8, String::new());
        out.extend(f);
    }
    if out.is_empty() {
        out.resize(8, String::new());
    }
    (name, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deck(text: &str) -> Result<Deck> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.bdf");
        std::fs::write(&p, text).unwrap();
        read_bdf(&p)
    }

    #[test]
    fn glued_small_field() {
        let d = deck("CONM2          7       3       05.000000\nGRID    110             27.11325+5.     0.\n").unwrap();
        assert_eq!(d.conm2[0].mass, 5.0);
        assert_eq!(d.conm2[0].grid, 3);
        let g = d.grids[&110];
        assert_eq!(g.x, [27.11325, 5.0, 0.0]);
    }

    #[test]
    fn large_field_and_free_field() {
        let d = deck(
            "GRID*                  1               00.0000000000E+001.0000000000E+02+\n*       2.0000000000E+00               0\ngrid,12,,0.,1.5-3,.5+2\nSPC1,1,123456,12,,,,,,\n",
        )
        .unwrap();
        assert_eq!(d.grids[&1].x, [0.0, 100.0, 2.0]);
        assert_eq!(d.grids[&12].x, [0.0, 1.5e-3, 50.0]);
        assert_eq!(d.clamped_grids(), vec![12]);
    }

    #[test]
    fn nan_field_is_an_error() {
        let e = deck("GRID           1       0     NaN     0.0     0.0       0\n").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("line 1") && s.contains("field 4"), "{s}");
    }

    #[test]
    fn element_edges_by_kind() {
        // a bar, a spring to ground (no edge), a spring between grids, a
        // quad, a triangle sharing a side with it, an RBE2 star, a CONROD
        let d = deck(concat!(
            "CBAR,1,1,1,2,0.,0.,1.\n",
            "CELAS2,2,1.e3,3,1\n",
            "CELAS2,3,1.e3,3,1,4,1\n",
            "CQUAD4,4,1,10,11,12,13\n",
            "CTRIA3,5,1,10,13,14\n",
            "RBE2,6,20,123456,21,22,23\n",
            "CONROD,7,2,3,1\n",
        ))
        .unwrap();
        assert_eq!(
            d.edges,
            vec![
                (1, 2),
                (3, 4),
                (10, 11),
                (11, 12),
                (12, 13),
                (10, 13),
                (13, 14),
                (10, 14),
                (20, 21),
                (20, 22),
                (20, 23),
                (2, 3),
            ]
        );
        assert_eq!(EdgePattern::Hexa.edges(&[1, 2, 3, 4, 5, 6, 7, 8]).len(), 12);
        assert_eq!(EdgePattern::Hexa.edges(&[1, 2]).len(), 1);
        assert!(EdgePattern::Ring(4).edges(&[1]).is_empty());
    }
}
