//! NASTRAN ingestion against the real solver files in `tests/data/nastran/`
//! (copied from `../shared/fixtures/nastran/`): the numbers compared here
//! were read from the files by hand (printed eigenvalue tables, printed
//! eigenvector rows rotated by hand from the deck's CORD2R), not produced by
//! dasfa.
#![allow(non_snake_case)]

use std::path::{Path, PathBuf};

use dasfa_core::io::nastran::{self, bdf::read_bdf, check_invariants, coord::Resolver};
use dasfa_core::io::{read_modal, ModalSource};
use dasfa_core::modal::{GridId, ModalData};
use dasfa_core::units::{LengthUnit, MassUnit, UnitSystem};
use dasfa_core::Error;
use nalgebra::Vector3;

fn fx(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/nastran")
        .join(p)
}

const MM_T: UnitSystem = UnitSystem {
    length: LengthUnit::Millimetre,
    mass: MassUnit::Tonne,
    wtmass: 1.0,
};

fn src(p: &str, units: Option<UnitSystem>) -> ModalSource {
    ModalSource {
        path: fx(p),
        units,
        ..Default::default()
    }
}

fn read(p: &str, units: Option<UnitSystem>) -> ModalData {
    read_modal(&src(p, units)).unwrap_or_else(|e| panic!("{p}: {e}"))
}

fn node(d: &ModalData, g: u32) -> usize {
    d.node_index(GridId(g))
        .unwrap_or_else(|| panic!("grid {g} missing"))
}

/// Max |a - b| over two shape arrays, allowing a sign flip per mode.
fn shape_diff(a: &ModalData, b: &ModalData) -> f64 {
    let (sa, sb) = (a.shapes.as_ref().unwrap(), b.shapes.as_ref().unwrap());
    assert_eq!((sa.n_modes(), sa.n_nodes()), (sb.n_modes(), sb.n_nodes()));
    assert_eq!(a.node_ids, b.node_ids);
    let mut worst: f64 = 0.0;
    for k in 0..sa.n_modes() {
        let (x, y) = (sa.mode(k), sb.mode(k));
        let d1 = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        let d2 = x
            .iter()
            .zip(y)
            .map(|(p, q)| (p + q).abs())
            .fold(0.0, f64::max);
        worst = worst.max(d1.min(d2));
    }
    worst
}

fn max_abs(d: &ModalData) -> f64 {
    d.shapes
        .as_ref()
        .unwrap()
        .as_slice()
        .iter()
        .fold(0.0, |m, x| m.max(x.abs()))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

// ---------------------------------------------------------------- MYSTRAN

#[test]
fn mystran_f06_frequencies_equal_the_eigenvalue_table() {
    let d = read("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T));
    assert_eq!(d.n_modes(), 48);
    // REAL EIGENVALUES, CYCLES column
    for (k, f) in [3.206207, 4.055567, 21.34650, 24.03639, 30.40390]
        .iter()
        .enumerate()
    {
        assert_eq!(d.frequencies_hz[k], *f, "mode {}", k + 1);
    }
    assert_eq!(d.frequencies_hz[47], 2.576087E+04);
    assert_eq!(d.clamped, vec![GridId(301)]);
}

#[test]
fn mystran_eigenvectors_rotated_from_cd_10_to_basic_and_si() {
    // CORD2R 10: A = (500,-300,200), B = (500,-300,1200), C = (1100,500,200):
    // x = (0.6, 0.8, 0), y = (-0.8, 0.6, 0), z = (0, 0, 1) (by hand).
    // the printed numbers exactly: no re-orthonormalisation against the masses
    let d = read_modal(&ModalSource {
        raw_shapes: true,
        ..src("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T))
    })
    .unwrap();
    let j = node(&d, 309);
    // grid 309 at x = 2000 mm along CORD2R 10's x: basic (1700, 1300, 200) mm
    assert!(
        (d.positions[j] - Vector3::new(1.7, 1.3, 0.2)).norm() < 1e-12,
        "{}",
        d.positions[j]
    );
    let s = d.shapes.as_ref().unwrap();
    let t = 1.0 / 1000f64.sqrt(); // 1/sqrt(t) -> 1/sqrt(kg)
    let r = t / 1e-3; // rad / (sqrt(t) mm) -> rad / (sqrt(kg) m)
                      // mode 1, printed row: 309 10 0.0 0.0 1.755461E+01 7.851331E-17 -1.281851E-02 0.0
    let v = s.at(0, j);
    assert!(close(v[2], 1.755461e1 * t, 1e-12));
    let R2 = -1.281851e-2;
    let R1 = 7.851331e-17;
    assert!(close(v[3], (0.6 * R1 - 0.8 * R2) * r, 1e-9), "{v:?}");
    assert!(close(v[4], (0.8 * R1 + 0.6 * R2) * r, 1e-9), "{v:?}");
    // mode 2, punch row: 309 G -7.698715E-13 1.755461E+01 0.0 / -CONT- 0 0 1.281851E-02
    let v = s.at(1, j);
    let (T1, T2) = (-7.698715e-13, 1.755461e1);
    assert!(close(v[0], (0.6 * T1 - 0.8 * T2) * t, 1e-9), "{v:?}");
    assert!(close(v[1], (0.8 * T1 + 0.6 * T2) * t, 1e-9), "{v:?}");
    assert!(close(v[5], 1.281851e-2 * r, 1e-12));
}

#[test]
fn mystran_f06_and_pch_give_the_same_arrays() {
    let a = read("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T));
    let b = read("mystran_antenna_boom_mm_t/antenna_boom.PCH", Some(MM_T));
    assert_eq!(a.node_ids, b.node_ids);
    assert_eq!(a.positions, b.positions);
    // f06 prints 7 digits; pch frequencies come from its 8-digit eigenvalues
    for (x, y) in a.frequencies_hz.iter().zip(&b.frequencies_hz) {
        assert!(close(*x, *y, 1e-6), "{x} {y}");
    }
    assert!(shape_diff(&a, &b) <= 1e-6 * max_abs(&a));
    assert_eq!(a.masses, b.masses);
}

#[test]
fn mystran_norm_max_renormalised_equals_the_norm_mass_run() {
    let mass = read("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T));
    for f in [
        "mystran_antenna_boom_mm_t/antenna_boom_max.F06",
        "mystran_antenna_boom_mm_t/antenna_boom_max.PCH",
    ] {
        let max = read(f, Some(MM_T));
        assert!(
            max.notes.iter().any(|n| n.contains("renormalised")),
            "{f}: {:?}",
            max.notes
        );
        let m10 = mass.select_modes(&(0..10).collect::<Vec<_>>());
        // independent runs agree to the printed precision (7 digits, and the
        // generalized mass 3.245022E-03 has 7 digits)
        let d = shape_diff(&m10, &max);
        assert!(d <= 2e-6 * max_abs(&m10), "{f}: {d}");
    }
}

#[test]
fn mystran_gpwg_mass_equals_conm2_and_both_invariant_routes_agree() {
    let d = read("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T));
    let rm = d.rigid_mass.as_ref().expect("GPWG");
    let lumped: f64 = d.masses.as_ref().unwrap().iter().sum();
    // Total mass = 7.000000E-03 t in the f06; the CONM2 masses sum to 7e-3 t
    assert!(close(rm.matrix[(0, 0)], 7.0, 1e-12));
    assert!(close(lumped, 7.0, 1e-12));
    // reference point is grid 301 = CORD2R 10 origin (500, -300, 200) mm
    assert!((rm.reference_point - Vector3::new(0.5, -0.3, 0.2)).norm() < 1e-12);
    let c = check_invariants(&d, &rm.reference_point)
        .unwrap()
        .expect("both routes");
    for q in &c.discrepancies {
        // 7 printed digits
        assert!(
            q.relative < 2e-6,
            "{} differs by {:e}",
            q.quantity,
            q.relative
        );
    }
    // MYSTRAN's printed factor for mode 1 T3 is -6.867648E-02 sqrt(t) mm^0: the
    // lumped L_z is +0.0686765 sqrt(t) (the sign convention the reader corrects).
    let L = &c.lumped.L;
    assert!(
        close(L[(2, 0)], 6.867648e-2 * 1000f64.sqrt(), 1e-6),
        "{}",
        L[(2, 0)]
    );
}

// ---------------------------------------------------------------- MSC beam

#[test]
fn beam_modes_f06_and_both_op2_agree_and_match_the_print() {
    let f = read("pynastran_beam_modes_msc2005/beam_modes.f06", None);
    for o in [
        "pynastran_beam_modes_msc2005/beam_modes_m1.op2",
        "pynastran_beam_modes_msc2005/beam_modes_m2.op2",
    ] {
        // the op2 carries its own geometry (GEOM1/GEOM2/GEOM4)
        let b = read_modal(&ModalSource {
            bdf: Some(fx("pynastran_beam_modes_msc2005/beam_modes.dat")),
            ..src(o, None)
        })
        .unwrap();
        assert_eq!(f.node_ids, b.node_ids);
        for (x, y) in f.frequencies_hz.iter().zip(&b.frequencies_hz) {
            assert!(close(*x, *y, 1e-6), "{x} {y}");
        }
        assert!(shape_diff(&f, &b) <= 1e-6 * max_abs(&f), "{o}");
        let g = read(o, None);
        assert_eq!(g.clamped, vec![GridId(1)], "{o}: SPC from GEOM4");
        assert!(shape_diff(&f, &g) <= 1e-6 * max_abs(&f), "{o}");
    }
    assert_eq!(f.frequencies_hz[0], 4.566603E+02);
    assert_eq!(f.frequencies_hz[9], 1.111158E+04);
    // mode 1 grid 11: T2 1.491852E-01, T3 1.000000E+00, R2 -1.388265E-01, NORM=MAX
    // with generalized mass 8.719168E-03 (all basic: CD = 0)
    let s = 1.0 / 8.719168e-3f64.sqrt();
    let v = f.shapes.as_ref().unwrap().at(0, node(&f, 11));
    assert!(
        close(v[1], 1.491852e-1 * s, 1e-12)
            && close(v[2], s, 1e-12)
            && close(v[4], -1.388265e-1 * s, 1e-12),
        "{v:?}"
    );
    assert_eq!(f.clamped, vec![GridId(1)]);
    // GPWG: 2.610514E-02 about the origin; the one CONM2 holds 2.59E-03: the
    // rest is the bars' structural mass
    let rm = f.rigid_mass.as_ref().unwrap();
    assert_eq!(rm.matrix[(0, 0)], 2.610514e-2);
    assert_eq!(rm.matrix[(1, 5)], 1.434757e-1);
    assert_eq!(f.masses.as_ref().unwrap().iter().sum::<f64>(), 2.59e-3);
}

#[test]
fn beam_modes_pch_without_eigenvectors_is_a_missing_table() {
    let e = read_modal(&src("pynastran_beam_modes_msc2005/beam_modes.pch", None)).unwrap_err();
    match e {
        Error::MissingTable { request, path, .. } => {
            assert!(request.contains("DISP(PUNCH)"), "{request}");
            assert!(path.ends_with("beam_modes.pch"));
        }
        e => panic!("{e}"),
    }
}

// ---------------------------------------------------------------- CoFE (MSC 2013)

#[test]
fn tenbar_pch_and_op2_agree_with_generalized_masses_from_the_f06() {
    // NORM=MAX and no LAMA in the op2: the generalized masses come from modes.f06
    // (scalar CMASS1 masses only: no invariant route, so load + to_modal)
    let bdf = Some(fx("cofe_tenbar_msc2013/Modes.dat"));
    let modal = |s: ModalSource| {
        let (r, d) = nastran::load(&s, None).unwrap();
        nastran::to_modal(&r, d.as_ref(), &s).unwrap()
    };
    let p = modal(ModalSource {
        bdf: bdf.clone(),
        ..src("cofe_tenbar_msc2013/modes.pch", None)
    });
    let o = modal(ModalSource {
        bdf,
        ..src("cofe_tenbar_msc2013/modes.op2", None)
    });
    assert_eq!(p.n_modes(), 8);
    assert!(
        p.notes
            .iter()
            .any(|n| n.contains("generalized masses taken from the REAL EIGENVALUES")),
        "{:?}",
        p.notes
    );
    assert!(shape_diff(&p, &o) <= 1e-6 * max_abs(&p));
    // f06 table mode 1: CYCLES 8.949500E+00; generalized mass 1.085627E+01.
    // The frequency comes from the punch's $EIGENVALUE = 3.1619670E+03 (the
    // more precise source, issue 10), and agrees with the printed CYCLES.
    assert_eq!(
        p.frequencies_hz[0],
        3.1619670e3f64.sqrt() / (2.0 * std::f64::consts::PI)
    );
    assert!(close(p.frequencies_hz[0], 8.9495, 5e-7));
    // mode 3 grid 1 punch: 6.783732E-01 0 -2.737710E-01 (MAX), renormalised
    let f = read_f06_table("cofe_tenbar_msc2013/modes.f06");
    let gm3 = f[2].generalized_mass;
    let v = p.shapes.as_ref().unwrap().at(2, node(&p, 1));
    assert!(close(v[0], 6.783732e-1 / gm3.sqrt(), 1e-12), "{v:?}");
    assert!(close(v[2], -2.737710e-1 / gm3.sqrt(), 1e-12), "{v:?}");
    assert_eq!(p.clamped, vec![GridId(5), GridId(6)]);
}

fn read_f06_table(p: &str) -> Vec<nastran::EigenvalueRow> {
    let r = nastran::f06::read_f06(&fx(p), None).unwrap();
    r.subcases[0].eigenvalues.clone()
}

#[test]
fn tenbar_f06_without_eigenvectors_names_the_request() {
    let e = read_modal(&src("cofe_tenbar_msc2013/modes.f06", None)).unwrap_err();
    let s = e.to_string();
    assert!(
        matches!(e, Error::MissingTable { .. })
            && s.contains("DISP(PRINT)=ALL")
            && s.contains("modes.f06"),
        "{s}"
    );
    // its GPWG: mass 20.71 (docs/nastran.md section c)
    let r = nastran::f06::read_f06(&fx("cofe_tenbar_msc2013/modes.f06"), None).unwrap();
    assert!(close(r.gpwg.unwrap().mo[(0, 0)], 2.071197e1, 1e-6));
}

#[test]
fn svanberg_msc2013_pch_and_op2_agree() {
    let bdf = Some(fx("cofe_svanberg_beam/msc2013/Modes.dat"));
    let p = nastran::load(
        &ModalSource {
            bdf: bdf.clone(),
            ..src("cofe_svanberg_beam/msc2013/modes.pch", None)
        },
        None,
    )
    .unwrap();
    let o = nastran::load(
        &ModalSource {
            bdf: bdf.clone(),
            ..src("cofe_svanberg_beam/msc2013/modes.op2", None)
        },
        None,
    )
    .unwrap();
    let s = ModalSource {
        bdf,
        ..src("cofe_svanberg_beam/msc2013/modes.pch", None)
    };
    let a = nastran::to_modal(&p.0, p.1.as_ref(), &s).unwrap();
    let b = nastran::to_modal(&o.0, o.1.as_ref(), &s).unwrap();
    assert_eq!(a.n_modes(), 10);
    assert!(shape_diff(&a, &b) <= 1e-6 * max_abs(&a));
    // non-zero rotations on the -CONT- lines (CBEAM)
    assert!(a
        .shapes
        .as_ref()
        .unwrap()
        .as_slice()
        .chunks(6)
        .any(|c| c[3..].iter().any(|x| x.abs() > 1e-3)));
}

// ---------------------------------------------------------------- NX

#[test]
fn satk_op2_with_large_field_deck_in_mm_kg() {
    let d = read("pynastran_satk_nx2022/pn_mwe_s-solution_1.op2", None);
    assert!(
        d.notes.iter().any(|n| n.contains("deck units mm/kg/s")),
        "{:?}",
        d.notes
    );
    // LAMA: 89.5607 Hz twice, 1044.76 Hz (float32)
    assert!(
        close(d.frequencies_hz[0], 89.5607, 1e-5) && close(d.frequencies_hz[2], 1044.76, 1e-5),
        "{:?}",
        d.frequencies_hz
    );
    // The CONM2 (5 kg) miss the bar's own mass (RBMASSS: 5.076652 kg), so
    // the nodal masses are dropped for the GPWG + participation route.
    assert!(d.masses.is_none(), "{:?}", d.notes);
    let j = node(&d, 3);
    assert!((d.positions[j] - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
    assert_eq!(d.mode_ids, vec![1, 2, 3]);
    // CONM2 7 at grid 3, 5 kg (glued field `05.000000`), kept by to_modal
    let (res, deck) = nastran::load(
        &src("pynastran_satk_nx2022/pn_mwe_s-solution_1.op2", None),
        None,
    )
    .unwrap();
    let full = nastran::to_modal(
        &res,
        deck.as_ref(),
        &src("pynastran_satk_nx2022/pn_mwe_s-solution_1.op2", None),
    )
    .unwrap();
    assert!(close(full.masses.as_ref().unwrap()[j], 5.0, 1e-12));
}

/// MEFFMASS matrices of the NX 2022 op2 (docs/nastran.md section g.9): the invariants
/// from the op2 alone. References: the values pyNastran 1.4.1 reads from the
/// same file (MPFACS, RBMASSS), the file's own MEFMASS = MPFACS^2 (unit
/// generalized mass), and the lumped estimate 5 kg x phi at grid 3.
#[test]
fn satk_op2_participation_and_rigid_mass_from_meffmass_matrices() {
    let p = "pynastran_satk_nx2022/pn_mwe_s-solution_1.op2";
    let r = nastran::op2::read_op2(&fx(p), None).unwrap();
    for t in ["MPFACS", "MEFMASS", "RBMASSS", "EFMASSS", "EFMFACS"] {
        assert!(r.matrix(t).is_some(), "{t}: {:?}", r.tables);
    }
    let mp = r.matrix("MPFACS").unwrap();
    let me = r.matrix("MEFMASS").unwrap();
    assert_eq!((mp.nrows, mp.ncols, me.nrows, me.ncols), (6, 3, 6, 3));
    assert_eq!(r.matrix("EFMFACS").unwrap().nrows, 5); // docs/nastran.md g.9: 5 rows, not 6
                                                       // pyNastran: MPFACS[2,0] = 2.230050, MPFACS[4,0] = -222.6441, MPFACS[0,2] = -2.248622
    assert!(close(mp.at(2, 0), 2.230050, 1e-6), "{}", mp.at(2, 0));
    assert!(close(mp.at(4, 0), -222.6441, 1e-6), "{}", mp.at(4, 0));
    assert!(close(mp.at(0, 2), -2.248622, 1e-6), "{}", mp.at(0, 2));
    // the file's effective masses are the squared factors (generalized mass 1)
    for i in 0..6 {
        for k in 0..3 {
            let (g, e) = (mp.at(i, k), me.at(i, k));
            assert!(
                (g * g - e).abs() <= 1e-9 * e.abs().max(1e-20),
                "({i},{k}): {g}^2 vs {e}"
            );
        }
    }
    // RBMASSS: 5.076652 kg, m x_cg = 504.2584 kg mm (pyNastran)
    let g = r.gpwg.as_ref().unwrap();
    assert!(close(g.mo[(0, 0)], 5.076652, 1e-6) && close(g.mo[(1, 5)], 504.2584, 1e-6));
    // The route from the op2 alone (the deck only gives positions)
    let d = read(p, None);
    let (rm, pf) = (
        d.rigid_mass.as_ref().unwrap(),
        d.participation.as_ref().unwrap(),
    );
    assert!(close(rm.matrix[(0, 0)], 5.076652, 1e-6));
    // SI: phi^T M D with unit generalized mass, kg^0.5 (R rows kg^0.5 m)
    assert!(close(pf.factors[(2, 0)], 2.230050, 1e-6), "{}", pf.factors);
    assert!(
        close(pf.factors[(4, 0)], -0.2226441, 1e-6),
        "{}",
        pf.factors
    );
    let inv = d.invariants_from_participation(&Vector3::zeros()).unwrap();
    assert!(close(inv.m, 5.076652, 1e-6));
    // sign and size against the lumped estimate 5 kg x T3(grid 3) = 2.2156
    // (the bar adds 1.5 % of mass): same sign, within 2 %
    let (res, deck) = nastran::load(&src(p, None), None).unwrap();
    let full = nastran::to_modal(&res, deck.as_ref(), &src(p, None)).unwrap();
    let lumped = 5.0 * full.shapes.as_ref().unwrap().at(0, node(&full, 3))[2];
    assert!(close(lumped, 5.0 * 4.431216e-1, 1e-6), "{lumped}");
    assert!(
        close(pf.factors[(2, 0)], lumped, 0.02),
        "{} vs {lumped}",
        pf.factors[(2, 0)]
    );
    // both routes compared: the mass discrepancy is the bar's 0.0767 kg
    let c = check_invariants(&full, &Vector3::zeros()).unwrap().unwrap();
    let dm = c.discrepancies.iter().find(|x| x.quantity == "m").unwrap();
    assert!(close(dm.absolute, 5.076652 - 5.0, 1e-4), "{dm:?}");
}

#[test]
fn op2_without_meffmass_or_conm2_names_the_request() {
    let s = ModalSource {
        bdf: Some(fx("cofe_tenbar_msc2013/Modes.dat")),
        ..src("cofe_tenbar_msc2013/modes.op2", None)
    };
    let e = read_modal(&s).unwrap_err();
    let m = e.to_string();
    assert!(
        matches!(e, Error::MissingTable { .. })
            && m.contains("MEFFMASS(ALL)=YES")
            && m.contains("PARAM,POST,-1")
            && m.contains("modes.op2"),
        "{m}"
    );
}

#[test]
fn gpsc_cylindrical_cp_and_wtmass_from_pvt0() {
    let d = read("pynastran_gpsc_spacecraft_nx8/gpsc1.op2", None);
    // docs/nastran.md section f.4: grid 3 (CP = CORD2C 20) is at basic (12.758, 12.7583, 62.777)
    // per the solver's own BGPDT (inches; no units given -> taken as SI)
    let j = node(&d, 3);
    assert!(
        (d.positions[j] - Vector3::new(12.758, 12.7583, 62.777)).norm() < 2e-3,
        "{}",
        d.positions[j]
    );
    assert!(
        d.notes.iter().any(|n| n.contains("WTMASS")),
        "{:?}",
        d.notes
    );
    // 3 CONM2 (200, 425, 250) x WTMASS 0.00259
    let m: f64 = d.masses.as_ref().unwrap().iter().sum();
    assert!(close(m, 875.0 * 0.00259, 1e-6), "{m}");
    assert_eq!(d.n_modes(), 17);
}

#[test]
fn gpsc_wtmass_deck_in_pounds_or_slinch_gives_the_same_si_model() {
    // An in / lbf / s deck with WTMASS = 0.00259: naming its mass unit lbm
    // (the input weights) or slinch (the solver's lbf s^2/in) is the same
    // physics. The 3 CONM2 weigh 875 lb = 396.89 kg; the grid point weight
    // generator's 5712.47 lb are the whole structure.
    let unit = |mass| UnitSystem {
        length: LengthUnit::Inch,
        mass,
        wtmass: 1.0,
    };
    let lbm = read(
        "pynastran_gpsc_spacecraft_nx8/gpsc1.op2",
        Some(unit(MassUnit::PoundMass)),
    );
    let slinch = read(
        "pynastran_gpsc_spacecraft_nx8/gpsc1.op2",
        Some(unit(MassUnit::Slinch)),
    );
    let m: f64 = lbm.masses.as_ref().unwrap().iter().sum();
    assert!(close(m, 875.0 * 0.453_592_37, 1e-6), "{m}");
    // slinch: 875 x 0.00259 slinch = 875 x 0.00259 x 175.127 kg (WTMASS is 1/386.1, not 1/386.09)
    let m2: f64 = slinch.masses.as_ref().unwrap().iter().sum();
    assert!(
        close(m2, 875.0 * 0.00259 * 175.126_835_246_476_37, 1e-6),
        "{m2}"
    );
    assert!(close(m, m2, 1e-3), "{m} vs {m2}");
    let gp = lbm.rigid_mass.as_ref().unwrap().matrix[(0, 0)];
    assert!(close(gp, 5712.471 * 0.453_592_37, 1e-5), "{gp}");
    // mode shapes per unit modal coordinate in kg^-1/2 m: the same to WTMASS's rounding
    let (a, b) = (
        lbm.shapes.as_ref().unwrap(),
        slinch.shapes.as_ref().unwrap(),
    );
    let scale = b.as_slice().iter().fold(0.0f64, |x, v| x.max(v.abs()));
    let diff = a
        .as_slice()
        .iter()
        .zip(b.as_slice())
        .fold(0.0f64, |x, (p, q)| x.max((p - q).abs()));
    assert!(diff < 1e-3 * scale, "{diff} vs {scale}");
    assert!(
        lbm.notes.iter().any(|n| n.contains("lbm/WTMASS")),
        "{:?}",
        lbm.notes
    );
    // the CONM2 miss most of the structure and no participation factors exist: said loudly
    assert!(
        lbm.notes
            .iter()
            .any(|n| n.starts_with("WARNING") && n.contains("MEFFMASS(ALL)=YES")),
        "{:?}",
        lbm.notes
    );
}

// ---------------------------------------------------------------- decks

#[test]
fn cbus129_lower_case_free_field_cord1r() {
    let deck = read_bdf(&fx("pynastran_bdf_decks/cbus129.bdf")).unwrap();
    assert_eq!(deck.coords.len(), 3);
    let mut r = Resolver::new(&deck.coords, &deck.grids);
    // cord1r,1,1,4,2: origin grid 1 (0,0,0), z toward grid 4 (0,0,1), x-z plane through grid 2 (1,0,0)
    let f = r.frame(1).unwrap();
    assert!((f.T - nalgebra::Matrix3::identity()).abs().max() < 1e-15);
    // cord1r,2,1,4,3: x toward grid 3 = (0,1,0)
    let f = r.frame(2).unwrap();
    assert!((f.T.column(0) - Vector3::y()).norm() < 1e-15);
}

#[test]
fn bdf_beside_the_results_is_found_by_stem_case_insensitively() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to) in [
        ("mystran_antenna_boom_mm_t/antenna_boom.PCH", "boom.PCH"),
        ("mystran_antenna_boom_mm_t/antenna_boom.bdf", "BOOM.BDF"),
    ] {
        std::fs::copy(fx(from), dir.path().join(to)).unwrap();
    }
    let d = read_modal(&ModalSource {
        path: dir.path().join("boom.PCH"),
        units: Some(MM_T),
        ..Default::default()
    })
    .unwrap();
    assert_eq!(d.n_nodes(), 9);
}

// ---------------------------------------------------------------- model.toml

#[test]
fn model_toml_nastran_source_works_like_the_open_format() {
    let dir = tempfile::tempdir().unwrap();
    for f in ["antenna_boom.F06", "antenna_boom.bdf"] {
        std::fs::copy(
            fx(&format!("mystran_antenna_boom_mm_t/{f}")),
            dir.path().join(f),
        )
        .unwrap();
    }
    let d = read("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T));
    dasfa_core::io::open::write_open(&d, &dir.path().join("boom.json"), false).unwrap();
    let model = |modal: &str| {
        format!(
            "[model]\nname = \"t\"\nunits = {{ length = \"m\", mass = \"kg\" }}\nhinge_rotation = false\nreference = \"center_of_mass\"\n\n[core]\nmass = 100.0\ncenter_of_mass = [0.0, 0.0, 0.0]\ninertia = [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]]\n\n[[appendage]]\nname = \"boom\"\nmodal = {modal}\nclamp_grid = 301\nattach = {{ core = [0.5, 0.0, 0.0] }}\norientation = {{ euler_deg = [0.0, 0.0, 0.0], sequence = \"ZYX\" }}\nhinge = {{ axis = [1.0, 0.0, 0.0], kind = \"fixed\", angle_deg = 0.0 }}\n"
        )
    };
    let load = |m: &str| {
        let p = dir.path().join("model.toml");
        std::fs::write(&p, model(m)).unwrap();
        dasfa_core::model::load_model(&p).unwrap_or_else(|e| panic!("{m}: {e}"))
    };
    let a = load("{ path = \"antenna_boom.F06\", bdf = \"antenna_boom.bdf\", subcase = 1, units = { length = \"mm\", mass = \"t\" } }");
    let b = load("\"boom.json\"");
    let (x, y) = (
        &a.spacecraft.appendages[0].data,
        &b.spacecraft.appendages[0].data,
    );
    assert_eq!(x.frequencies_hz, y.frequencies_hz);
    assert_eq!(x.node_ids, y.node_ids);
    assert!(shape_diff(x, y) <= 1e-15);
    // and the plain string form, with the deck found by stem, in the model's units
    let p = dir.path().join("model.toml");
    std::fs::write(
        &p,
        model("\"antenna_boom.F06\"")
            .replace(
                "length = \"m\", mass = \"kg\"",
                "length = \"mm\", mass = \"t\"",
            )
            .replace("mass = 100.0", "mass = 0.1")
            .replace("[0.5, 0.0, 0.0]", "[500.0, 0.0, 0.0]")
            .replace(
                "10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0",
                "1e7, 0.0, 0.0], [0.0, 1e7, 0.0], [0.0, 0.0, 1e7",
            ),
    )
    .unwrap();
    let c = dasfa_core::model::load_model(&p).unwrap();
    let z = &c.spacecraft.appendages[0].data;
    assert_eq!(z.frequencies_hz, y.frequencies_hz);
    assert!(shape_diff(z, y) <= 1e-15);
}

// ---------------------------------------------------------------- hostile input

fn copy_to(dir: &Path, from: &str, to: &str) -> PathBuf {
    let p = dir.join(to);
    std::fs::copy(fx(from), &p).unwrap();
    p
}

fn edit(p: &Path, f: impl FnOnce(Vec<u8>) -> Vec<u8>) {
    let b = std::fs::read(p).unwrap();
    std::fs::write(p, f(b)).unwrap();
}

fn replace(b: Vec<u8>, from: &str, to: &str) -> Vec<u8> {
    let s: String = b.iter().map(|&c| c as char).collect();
    assert!(s.contains(from), "fixture lacks `{from}`");
    s.replacen(from, to, 1).chars().map(|c| c as u8).collect()
}

fn expect_err(s: &ModalSource, want: &[&str]) {
    match read_modal(s) {
        Ok(_) => panic!("{}: accepted", s.path.display()),
        Err(e) => {
            let m = e.to_string();
            for w in want {
                assert!(m.contains(w), "error `{m}` lacks `{w}`");
            }
        }
    }
}

#[test]
fn hostile_truncated_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.bdf", "t.bdf");
    // f06 cut inside the last eigenvector block
    let f = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.F06", "t.F06");
    edit(&f, |b| {
        let s: String = b.iter().map(|&c| c as char).collect();
        let i = s.rfind("OUTPUT FOR EIGENVECTOR").unwrap();
        b[..i + 900].to_vec()
    });
    expect_err(
        &ModalSource {
            path: f,
            ..Default::default()
        },
        &["t.F06", "line", "expected 6"],
    );
    // pch cut after a G line
    let p = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.PCH", "t.PCH");
    edit(&p, |b| {
        let s: String = b.iter().map(|&c| c as char).collect();
        let i = s.rfind("-CONT-").unwrap();
        b[..i].to_vec()
    });
    expect_err(
        &ModalSource {
            path: p,
            ..Default::default()
        },
        &["t.PCH", "-CONT-"],
    );
    // op2 cut in the middle
    let o = copy_to(d, "pynastran_beam_modes_msc2005/beam_modes_m1.op2", "t.op2");
    edit(&o, |b| b[..b.len() / 2].to_vec());
    expect_err(
        &ModalSource {
            path: o.clone(),
            ..Default::default()
        },
        &["t.op2", "truncated"],
    );
    // not an op2 at all
    std::fs::write(&o, b"hello world").unwrap();
    expect_err(
        &ModalSource {
            path: o,
            ..Default::default()
        },
        &["t.op2", "OUTPUT2"],
    );
}

#[test]
fn hostile_wrong_columns_and_nan_name_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.bdf", "t.bdf");
    let f = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.F06", "t.F06");
    edit(&f, |b| {
        replace(
            b,
            "  1.755461E+01  7.851331E-17 -1.281851E-02  0.0",
            "  1.755461E+01  7.851331E-17 -1.281851E-02",
        )
    });
    expect_err(
        &ModalSource {
            path: f.clone(),
            ..Default::default()
        },
        &["t.F06", "line", "5 values, expected 6"],
    );
    let f = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.F06", "t.F06");
    edit(&f, |b| replace(b, "1.755461E+01", "NaN         "));
    expect_err(
        &ModalSource {
            path: f,
            ..Default::default()
        },
        &["t.F06", "line", "`NaN` is not a finite number"],
    );
    let p = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.PCH", "t.PCH");
    edit(&p, |b| {
        replace(b, "      4.147548E-01", "  4.147548E-01 1.0")
    });
    expect_err(
        &ModalSource {
            path: p,
            ..Default::default()
        },
        &["t.PCH", "line 17", "more than 3 values"],
    );
    // bdf with a NaN coordinate
    let f = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.F06", "t.F06");
    edit(&d.join("t.bdf"), |b| {
        replace(
            b,
            "GRID         309      10   2000.",
            "GRID         309      10     NaN",
        )
    });
    expect_err(
        &ModalSource {
            path: f,
            ..Default::default()
        },
        &["t.bdf", "GRID", "expected a finite real"],
    );
}

#[test]
fn hostile_grid_missing_from_bdf_and_self_referencing_system() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let f = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.F06", "t.F06");
    let b = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.bdf", "t.bdf");
    edit(&b, |x| {
        replace(
            x,
            "GRID         305      10   1000.      0.      0.      10\n",
            "",
        )
    });
    expect_err(
        &ModalSource {
            path: f.clone(),
            ..Default::default()
        },
        &["t.bdf", "grid 305", "not in this deck"],
    );
    let b = copy_to(d, "mystran_antenna_boom_mm_t/antenna_boom.bdf", "t.bdf");
    edit(&b, |x| {
        replace(x, "CORD2R        10       0", "CORD2R        10      10")
    });
    expect_err(
        &ModalSource {
            path: f,
            ..Default::default()
        },
        &["t.bdf", "references itself"],
    );
}

#[test]
fn subcase_that_does_not_exist_is_named() {
    let s = ModalSource {
        subcase: Some(7),
        ..src("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T))
    };
    expect_err(&s, &["no subcase 7", "[1]"]);
}

// ---------------------------------------------------------------- proptest

mod mutation {
    use super::*;
    use proptest::prelude::*;

    /// Parse mutated bytes with the reader of `ext`; it must return, not panic.
    fn survive(orig: &[u8], ext: &str, edits: &[(usize, u8)], cut: usize) {
        let dir = tempfile::tempdir().unwrap();
        let mut b = orig.to_vec();
        for (i, v) in edits {
            let n = b.len();
            if n > 0 {
                b[i % n] = *v;
            }
        }
        b.truncate(b.len() - cut % (b.len().max(1)));
        let p = dir.path().join(format!("m.{ext}"));
        std::fs::write(&p, &b).unwrap();
        let _ = match ext {
            "bdf" => nastran::bdf::read_bdf(&p).map(|_| ()),
            _ => nastran::read_results(&p, None).map(|_| ()),
        };
    }

    fn cases() -> u32 {
        std::env::var("DASFA_FUZZ_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(64)
    }

    macro_rules! fuzz {
        ($name:ident, $file:expr, $ext:expr) => {
            proptest! {
                #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]
                #[test]
                fn $name(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..24), cut in any::<usize>()) {
                    let orig = std::fs::read(fx($file)).unwrap();
                    survive(&orig, $ext, &edits, cut);
                }
            }
        };
    }

    fuzz!(
        f06_mutations_never_panic,
        "mystran_antenna_boom_mm_t/antenna_boom_max.F06",
        "f06"
    );
    fuzz!(
        f06_msc_mutations_never_panic,
        "pynastran_beam_modes_msc2005/beam_modes.f06",
        "f06"
    );
    fuzz!(
        pch_mutations_never_panic,
        "cofe_tenbar_msc2013/modes.pch",
        "pch"
    );
    fuzz!(
        op2_mutations_never_panic,
        "pynastran_beam_modes_msc2005/beam_modes_m1.op2",
        "op2"
    );
    fuzz!(
        op2_nx_mutations_never_panic,
        "pynastran_satk_nx2022/pn_mwe_s-solution_1.op2",
        "op2"
    );
    fuzz!(
        bdf_mutations_never_panic,
        "pynastran_satk_nx2022/pn_mwe_s-solution_1.dat",
        "bdf"
    );

    /// The whole build step (parse results and deck, CD -> basic, units,
    /// renormalisation, clamps, invariant route) on a results file and its
    /// deck with one of the two mutated: an error or finite `ModalData`, never
    /// a panic.
    fn survive_build(
        results: &str,
        deck: &str,
        mutate_deck: bool,
        units: Option<UnitSystem>,
        edits: &[(usize, u8)],
        cut: usize,
    ) {
        let dir = tempfile::tempdir().unwrap();
        let r = copy_to(
            dir.path(),
            results,
            Path::new(results).file_name().unwrap().to_str().unwrap(),
        );
        let d = copy_to(
            dir.path(),
            deck,
            Path::new(deck).file_name().unwrap().to_str().unwrap(),
        );
        edit(if mutate_deck { &d } else { &r }, |mut b| {
            for (i, v) in edits {
                let n = b.len();
                if n > 0 {
                    b[i % n] = *v;
                }
            }
            let n = b.len();
            b.truncate(n - cut % n.max(1) / 8); // mostly keep the file whole
            b
        });
        let s = ModalSource {
            path: r,
            bdf: Some(d),
            units,
            ..Default::default()
        };
        if let Ok(m) = read_modal(&s) {
            assert!(m.frequencies_hz.iter().all(|f| f.is_finite()));
            assert!(
                m.positions.iter().all(|p| p.iter().all(|x| x.is_finite())),
                "{:?}",
                m.positions
            );
            assert!(m
                .shapes
                .as_ref()
                .unwrap()
                .as_slice()
                .iter()
                .all(|x| x.is_finite()));
            if let Some(ms) = &m.masses {
                assert!(ms.iter().all(|x| x.is_finite()));
            }
        }
    }

    macro_rules! fuzz_build {
        ($name:ident, $results:expr, $deck:expr, $mutate_deck:expr, $units:expr) => {
            proptest! {
                #![proptest_config(ProptestConfig { cases: cases(), ..ProptestConfig::default() })]
                #[test]
                fn $name(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..12), cut in any::<usize>()) {
                    survive_build($results, $deck, $mutate_deck, $units, &edits, cut);
                }
            }
        };
    }

    const BOOM: &str = "mystran_antenna_boom_mm_t/antenna_boom.F06";
    const BOOM_BDF: &str = "mystran_antenna_boom_mm_t/antenna_boom.bdf";
    const SATK_DAT: &str = "pynastran_satk_nx2022/pn_mwe_s-solution_1.dat";
    fuzz_build!(
        build_f06_mutated_never_panics,
        BOOM,
        BOOM_BDF,
        false,
        Some(MM_T)
    );
    fuzz_build!(
        build_bdf_mutated_never_panics,
        BOOM,
        BOOM_BDF,
        true,
        Some(MM_T)
    );
    fuzz_build!(build_op2_mutated_never_panics, SATK, SATK_DAT, false, None);
    fuzz_build!(build_dat_mutated_never_panics, SATK, SATK_DAT, true, None);
}

/// Every text fixture under `tests/data/nastran/`, recursively.
fn text_fixtures() -> Vec<PathBuf> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else if p
                .extension()
                .map(|x| x.to_string_lossy().to_ascii_lowercase())
                .is_some_and(|x| x == "f06" || x == "pch")
            {
                out.push(p);
            }
        }
    }
    let mut v = Vec::new();
    walk(&fx(""), &mut v);
    // DASFA_NASTRAN_FIXTURES=/path/to/shared/fixtures/nastran adds the files
    // not copied into the repository (svanberg msc2019).
    if let Some(d) = std::env::var_os("DASFA_NASTRAN_FIXTURES") {
        walk(Path::new(&d), &mut v);
    }
    v.sort();
    v
}

/// The fast fixed-field real parser against `str::parse::<f64>` (the
/// reference) on every whitespace token of every f06 and pch fixture, and on
/// the fixed fields of every punch data line: equal bits whenever the fast
/// path accepts, and it must accept every fixed field of the data lines.
#[test]
fn fixed_field_parser_round_trips_every_fixture_number() {
    use dasfa_core::io::nastran::num::{parse_fixed_real, parse_real};
    let files = text_fixtures();
    assert!(files.len() >= 8, "{files:?}");
    let (mut checked, mut fields) = (0usize, 0usize);
    for f in &files {
        let bytes = std::fs::read(f).unwrap();
        let mut in_vec = false; // inside a punch $EIGENVECTOR block
        for (ln, line) in bytes.split(|c| *c == b'\n').enumerate() {
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            if line.starts_with(b"$EIGENVECTOR") {
                in_vec = true;
            } else if line.starts_with(b"$ELEMENT") || line.starts_with(b"$DISPLACEMENT") {
                in_vec = false;
            }
            for t in line.split(|c| *c == b' ').filter(|t| !t.is_empty()) {
                let Ok(s) = std::str::from_utf8(t) else {
                    continue;
                };
                let std_form = s.replace(['D', 'd'], "E");
                let Ok(want) = std_form.parse::<f64>() else {
                    continue;
                };
                if !want.is_finite() {
                    continue;
                }
                if let Some(got) = parse_fixed_real(t) {
                    assert_eq!(
                        got.to_bits(),
                        want.to_bits(),
                        "{}:{}: `{s}`",
                        f.display(),
                        ln + 1
                    );
                    checked += 1;
                }
                let slow = parse_real(t).unwrap();
                assert_eq!(
                    slow.to_bits(),
                    want.to_bits(),
                    "{}:{}: `{s}`",
                    f.display(),
                    ln + 1
                );
            }
            let is_pch = f.extension().is_some_and(|x| x.eq_ignore_ascii_case("pch"));
            let data =
                line.len() >= 72 && (line.get(17) == Some(&b'G') || line.starts_with(b"-CONT-"));
            if is_pch && in_vec && data && line.first() != Some(&b'$') {
                for (a, b) in [(18, 36), (36, 54), (54, 72)] {
                    let fld = &line[a..b];
                    let want: f64 = std::str::from_utf8(fld).unwrap().trim().parse().unwrap();
                    let got = parse_fixed_real(fld).unwrap_or_else(|| {
                        panic!("{}:{}: field {a}..{b} refused", f.display(), ln + 1)
                    });
                    assert_eq!(got.to_bits(), want.to_bits(), "{}:{}", f.display(), ln + 1);
                    fields += 1;
                }
            }
        }
    }
    assert!(checked > 20_000, "only {checked} numbers checked");
    assert!(fields > 3_000, "only {fields} punch fields checked");
}

// ---------------------------------------------------------------- units and clamps

const SATK: &str = "pynastran_satk_nx2022/pn_mwe_s-solution_1.op2";

#[test]
fn deck_declared_units_win_over_model_units_and_lose_to_explicit_ones() {
    // the Simcenter deck declares mm / kg (banner and PARAM UNITSYS MN-MM)
    let inch = UnitSystem {
        length: LengthUnit::Inch,
        mass: MassUnit::Slinch,
        wtmass: 1.0,
    };
    // [model].units (default) in inches: the deck's own mm win, with a note
    let d = read_modal(&ModalSource {
        default_units: Some(inch),
        ..src(SATK, None)
    })
    .unwrap();
    let j = node(&d, 3);
    assert!(
        (d.positions[j] - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-12,
        "{}",
        d.positions[j]
    );
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("[model].units in/slinch not applied")),
        "{:?}",
        d.notes
    );
    // explicit modal.units that agree: fine
    let mm_kg = UnitSystem {
        length: LengthUnit::Millimetre,
        mass: MassUnit::Kilogram,
        wtmass: 1.0,
    };
    let e = read_modal(&src(SATK, Some(mm_kg))).unwrap();
    assert_eq!(e.positions, d.positions);
    // explicit modal.units that contradict the deck: an error naming both
    let err = read_modal(&src(SATK, Some(UnitSystem::SI)))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("m/kg") && err.contains("mm/kg") && err.contains("pn_mwe_s-solution_1.dat"),
        "{err}"
    );
    // a deck that declares nothing takes [model].units (the MYSTRAN boom, mm / t)
    let b = read_modal(&ModalSource {
        default_units: Some(MM_T),
        ..src("mystran_antenna_boom_mm_t/antenna_boom.F06", None)
    })
    .unwrap();
    let a = read("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T));
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.masses, b.masses);
}

#[test]
fn clamped_grids_come_from_spcadd_not_from_an_unconnected_all_zero_grid() {
    // satk: SPC = 100 -> SPCADD 100 = sets 1 (grid 1, 456) + 2 (grid 1, 123).
    // Grid 2 (x = 100 mm, no element, no mass) has zero rows in every mode
    // too, but it is not part of the structure.
    let (res, deck) = nastran::load(&src(SATK, None), None).unwrap();
    let d = nastran::to_modal(&res, deck.as_ref(), &src(SATK, None)).unwrap();
    let s = d.shapes.as_ref().unwrap();
    let zero = |g: u32| (0..d.n_modes()).all(|k| s.at(k, node(&d, g)).iter().all(|x| *x == 0.0));
    assert!(
        zero(1) && zero(2),
        "grids 1 and 2 print all-zero rows in the op2"
    );
    assert_eq!(d.clamped, vec![GridId(1)]);
    // The same deck without its SPC cards: the all-zero fallback keeps grid 1
    // (CBAR 2 connects it) and leaves out the unconnected grid 2.
    let dir = tempfile::tempdir().unwrap();
    let op2 = copy_to(dir.path(), SATK, "satk.op2");
    let dat = copy_to(
        dir.path(),
        "pynastran_satk_nx2022/pn_mwe_s-solution_1.dat",
        "satk.dat",
    );
    edit(&dat, |b| {
        let t = String::from_utf8_lossy(&b).to_string();
        t.lines()
            .filter(|l| !l.starts_with("SPC"))
            .collect::<Vec<_>>()
            .join("\n")
            .into_bytes()
    });
    let s2 = ModalSource {
        path: op2,
        ..Default::default()
    };
    let (res, deck) = nastran::load(&s2, None).unwrap();
    assert!(!deck.as_ref().unwrap().has_constraints());
    let d = nastran::to_modal(&res, deck.as_ref(), &s2).unwrap();
    assert_eq!(d.clamped, vec![GridId(1)], "{:?}", d.notes);
    assert!(
        d.notes
            .iter()
            .any(|n| n.contains("1 other all-zero grid(s) not clamped")),
        "{:?}",
        d.notes
    );
}

/// The femap op2 (2.8 MB), copied into `tests/data/nastran/`.
fn femap_op2() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/nastran/pynastran_femap_modal_nx8/modal_example.op2")
}

/// NX 8 FEMAP op2, 4472 grids, eigenvectors in rotated CORD2R / CORD2C CD
/// frames, geometry from its own GEOM1. References: the LAMA cycles and the
/// OUGV1 / GEOM1 numbers as pyNastran 1.4.1 reads them from the file, rotated
/// to basic by hand (numpy) from the CORD2R 36 and CORD2C 30 definition points.
#[test]
fn femap_op2_cd_frames_by_hand() {
    let s = ModalSource {
        path: femap_op2(),
        ..Default::default()
    };
    let (res, deck) = nastran::load(&s, None).unwrap();
    assert!(res.tables.iter().any(|t| t == "MEFF"), "{:?}", res.tables);
    let d = nastran::to_modal(&res, deck.as_ref(), &s).unwrap();
    assert_eq!((d.n_modes(), d.node_ids.len()), (10, 4472));
    let f = [3.5024507, 71.9576, 93.66592, 166.83867];
    for (k, want) in [0, 1, 2, 9].into_iter().zip(f) {
        assert!(
            close(d.frequencies_hz[k], want, 1e-6),
            "mode {}: {}",
            k + 1,
            d.frequencies_hz[k]
        );
    }
    let sh = d.shapes.as_ref().unwrap();
    let check = |g: u32, want: [f64; 6], pos: [f64; 3]| {
        let j = node(&d, g);
        let v = sh.at(0, j);
        for c in 0..6 {
            assert!(
                (v[c] - want[c]).abs() < 2e-6 * (1.0 + want[c].abs()),
                "grid {g} comp {}: {v:?} vs {want:?}",
                c + 1
            );
        }
        let p = d.positions[j];
        assert!((p - Vector3::from(pos)).norm() < 1e-4, "grid {g}: {p}");
    };
    // CD 0: the printed values; CD 36 (rotated CORD2R); CD 30 (rotated CORD2C, axes at the grid)
    check(
        15130,
        [
            0.19403906,
            1.7313622,
            -2.4820611,
            -0.5763704,
            -0.06346432,
            -0.08735246,
        ],
        [-76.0373, 16.622, -23.319],
    );
    check(
        15146,
        [
            -0.610485788,
            4.657749195,
            0.712704347,
            -0.575006679,
            -0.063214107,
            -0.086890301,
        ],
        [-61.5732, 12.6562, -16.0456],
    );
    check(
        14166,
        [
            -0.498174611,
            2.453421255,
            1.569846354,
            -0.57505798,
            -0.06323972,
            -0.086730758,
        ],
        [-59.8093, 11.3591, -19.6125],
    );
    // No CONM2: the invariants come from OGPWG + the INTMOD participation factors.
    let d = read_modal(&s).unwrap();
    assert!(d.masses.is_none());
    let m = d.rigid_mass.as_ref().unwrap().matrix[(0, 0)];
    assert!(close(m, 27.43 * 0.00259, 2e-3), "{m}");
    let inv = d
        .invariants(&d.rigid_mass.as_ref().unwrap().reference_point)
        .unwrap();
    assert!(close(inv.m, m, 1e-12) && inv.L.iter().all(|x| x.is_finite()));
}

/// NX 8 INTMOD / MEFF of the femap op2 (modes x 6, float32). Reference: the
/// words of the file's INTMOD and MEFF column records, decoded by hand
/// (python `struct`), and pyNastran 1.4.1's `matrices["MEFF"]` (10 x 6;
/// its column sums below; it skips INTMOD). Independent checks:
/// MEFF = INTMOD^2 / WTMASS for every entry (the solver wrote both), and
/// with 10 modes each direction's effective weight sum stays below the
/// OGPWG weight 27.43 (Hughes).
#[test]
fn femap_op2_intmod_meff() {
    let s = ModalSource {
        path: femap_op2(),
        ..Default::default()
    };
    let (res, _) = nastran::load(&s, None).unwrap();
    let intmod = res.matrix("INTMOD").unwrap();
    let meff = res.matrix("MEFF").unwrap();
    assert_eq!(
        (intmod.nrows, intmod.ncols, meff.nrows, meff.ncols),
        (10, 6, 10, 6)
    );
    // INTMOD T1 modes 1, 5, 9; T2 mode 9; MEFF T1 mode 5, R1 mode 1 (lbf, lbf in^2)
    for (got, want) in [
        (intmod.at(0, 0), -0.01541),
        (intmod.at(4, 0), -0.16792),
        (intmod.at(8, 1), -0.17339),
        (meff.at(4, 0), 10.887128),
        (meff.at(0, 3), 1941.662598),
    ] {
        assert!(close(got, want, 5e-4), "{got} vs {want}");
    }
    let wtmass = 0.00259;
    let weight = res.gpwg.as_ref().unwrap().mo[(0, 0)];
    assert!(close(weight, 27.43, 2e-3), "{weight}");
    for a in 0..3 {
        let mut sum = 0.0;
        for k in 0..10 {
            let g = intmod.at(k, a);
            assert!(
                close(g * g / wtmass, meff.at(k, a), 1e-4),
                "mode {} dir {a}",
                k + 1
            );
            sum += meff.at(k, a);
        }
        assert!(
            sum > 0.0 && sum < weight,
            "direction {a}: {sum} vs {weight}"
        );
    }
    // pyNastran 1.4.1: read_op2(...).matrices["MEFF"].data.sum(axis=0)
    let sums = [
        22.283947, 25.303741, 23.96801, 3870.2373, 16147.454, 11815.976,
    ];
    for (a, want) in sums.into_iter().enumerate() {
        let got: f64 = (0..10).map(|k| meff.at(k, a)).sum();
        assert!(close(got, want, 1e-6), "MEFF column {a}: {got} vs {want}");
    }
    for a in 3..6 {
        for k in 0..10 {
            let g = intmod.at(k, a);
            assert!(
                close(g * g / wtmass, meff.at(k, a), 1e-4),
                "mode {} dir {a}",
                k + 1
            );
        }
    }
    // The participation table is INTMOD, mode by mode.
    let t = res
        .subcases
        .iter()
        .find_map(|c| c.participation.as_ref())
        .unwrap();
    assert_eq!(t.modes, (1..=10).collect::<Vec<u32>>());
    assert_eq!(t.factors[4][0], intmod.at(4, 0));
    assert!(
        res.notes.iter().any(|n| n.contains("INTMOD")),
        "{:?}",
        res.notes
    );
}

// ---------------------------------------------------------------- issue 10: truncation, units, precision

const BOOM: &str = "mystran_antenna_boom_mm_t/antenna_boom";

/// The boom's f06 cut where the block of mode 23 begins (about half the
/// file): the eigenvalue table lists 48 modes, 22 eigenvectors remain.
fn boom_cut_at_mode_23(dir: &Path) -> PathBuf {
    copy_to(dir, &format!("{BOOM}.bdf"), "cut.bdf");
    let f = copy_to(dir, &format!("{BOOM}.F06"), "cut.F06");
    edit(&f, |b| {
        let s: String = b.iter().map(|&c| c as char).collect();
        let i = s.find("OUTPUT FOR EIGENVECTOR       23").unwrap();
        let i = s[..i].rfind('\n').unwrap() + 1;
        b[..i].to_vec()
    });
    f
}

#[test]
fn f06_cut_at_a_block_boundary_is_an_error_naming_the_first_missing_mode() {
    let dir = tempfile::tempdir().unwrap();
    let f = boom_cut_at_mode_23(dir.path());
    let s = ModalSource {
        path: f.clone(),
        units: Some(MM_T),
        ..Default::default()
    };
    let (res, _) = nastran::load(&s, None).unwrap();
    assert_eq!(
        (
            res.subcases[0].eigenvalues.len(),
            res.subcases[0].vectors.len()
        ),
        (48, 22)
    );
    let e = read_modal(&s).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: eigenvector of mode 23: the eigenvalue table of subcase 1 lists 48 modes but 26 of them have no eigenvector \
             (modes 23..48), the first being mode 23: the file looks truncated (re-run or copy it whole), or the output request \
             covers fewer modes than were extracted; to use only the modes that have eigenvectors, select them in model.toml \
             with `modes = {{ count = 22 }}` (or another `modes` criterion)",
            f.display()
        )
    );
    // asking for fewer modes reads the 22 there are, with a WARNING note
    let d = read_modal(&ModalSource {
        partial_modes: true,
        ..s
    })
    .unwrap();
    assert_eq!(d.n_modes(), 22);
    assert!(
        d.notes.iter().any(|n| n.starts_with("WARNING: ")
            && n.contains("26 of them have no eigenvector (modes 23..48)")),
        "{:?}",
        d.notes
    );
}

/// model.toml with the boom on a 20 kg core, `extra` lines added to the appendage.
fn boom_model(dir: &Path, modal: &str, units: &str, extra: &str) -> PathBuf {
    let p = dir.join("model.toml");
    std::fs::write(
        &p,
        format!(
            "[model]\nname = \"boom\"\n{units}\n[core]\nmass = 20.0\ninertia = [[2.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 4.0]]\n\n\
             [[appendage]]\nname = \"boom\"\nmodal = {modal}\nclamp_grid = 301\nattach = {{ core = [0.5, 0.0, 0.0] }}\n{extra}"
        ),
    )
    .unwrap();
    p
}

#[test]
fn model_toml_modes_criterion_allows_a_truncated_f06_and_without_it_names_mode_23() {
    let dir = tempfile::tempdir().unwrap();
    boom_cut_at_mode_23(dir.path());
    let modal = "{ path = \"cut.F06\", units = { length = \"mm\", mass = \"t\" } }";
    let p = boom_model(dir.path(), modal, "", "");
    let e = dasfa_core::model::load_model(&p).unwrap_err().to_string();
    assert!(
        e.contains("eigenvector of mode 23") && e.contains("cut.F06"),
        "{e}"
    );
    let p = boom_model(dir.path(), modal, "", "modes = { count = 10 }\n");
    let m = dasfa_core::model::load_model(&p).unwrap();
    let a = &m.spacecraft.appendages[0].data;
    assert_eq!(a.n_modes(), 10);
    assert!(a
        .notes
        .iter()
        .any(|n| n.starts_with("WARNING") && n.contains("mode 23")));
}

#[test]
fn nastran_units_from_the_model_fallback_are_a_warning_with_mass_and_size() {
    // the mm / t boom read under [model].units = m / kg: 0.007 kg, 2000 m
    let dir = tempfile::tempdir().unwrap();
    for f in ["antenna_boom.F06", "antenna_boom.bdf"] {
        copy_to(dir.path(), &format!("mystran_antenna_boom_mm_t/{f}"), f);
    }
    let p = boom_model(
        dir.path(),
        "\"antenna_boom.F06\"",
        "units = { length = \"m\", mass = \"kg\" }",
        "",
    );
    let m = dasfa_core::model::load_model(&p).unwrap();
    let notes = &m.spacecraft.appendages[0].data.notes;
    let w: Vec<&String> = notes.iter().filter(|n| n.starts_with("WARNING")).collect();
    assert_eq!(w.len(), 1, "{notes:?}");
    let f06 = dir.path().join("antenna_boom.F06");
    let bdf = dir.path().join("antenna_boom.bdf");
    assert_eq!(
        *w[0],
        format!(
            "WARNING: {}: NASTRAN files carry no units and neither `modal.units` nor the deck {} declares them: \
             m/kg assumed from model.toml `[model].units`, which makes the component's total mass 7.0000e-3 kg and its size \
             2.0000e3 m (diagonal of the grids' bounding box); if that is wrong, give the deck's units: \
             `modal = {{ path = \"antenna_boom.F06\", units = {{ length = \"mm\", mass = \"t\" }} }}`",
            f06.display(),
            bdf.display()
        )
    );
    // stated units (modal.units) or units stated by the caller: no warning
    for s in [
        src(&format!("{BOOM}.F06"), Some(MM_T)),
        ModalSource {
            default_units: Some(MM_T),
            default_units_stated: true,
            ..src(&format!("{BOOM}.F06"), None)
        },
    ] {
        let d = read_modal(&s).unwrap();
        assert!(
            !d.notes.iter().any(|n| n.starts_with("WARNING")),
            "{:?}",
            d.notes
        );
    }
    // nothing said anywhere: SI assumed, also a warning
    let d = read_modal(&src(&format!("{BOOM}.F06"), None)).unwrap();
    assert!(
        d.notes.iter().any(|n| n.starts_with("WARNING")
            && n.contains("m/kg assumed (SI; no `[model].units` either)")
            && n.contains("7.0000e-3 kg")),
        "{:?}",
        d.notes
    );
    // a deck that declares its units: no warning (satk, mm / kg)
    let d = read(SATK, None);
    assert!(
        !d.notes.iter().any(|n| n.starts_with("WARNING")),
        "{:?}",
        d.notes
    );
}

#[test]
fn pch_frequencies_come_from_its_8_digit_eigenvalues_not_the_f06_cycles() {
    // antenna boom mode 3: punch $EIGENVALUE = 1.7989255E+04, f06 CYCLES 2.134650E+01
    let p = read(&format!("{BOOM}.PCH"), Some(MM_T));
    let want = 1.7989255e4f64.sqrt() / (2.0 * std::f64::consts::PI);
    assert_eq!(p.frequencies_hz[2], want);
    assert!((want - 21.34650211).abs() < 1e-8);
    let f = read(&format!("{BOOM}.F06"), Some(MM_T));
    assert_eq!(f.frequencies_hz[2], 21.34650);
    assert!(
        p.notes
            .iter()
            .any(|n| n.starts_with("frequencies from the 8-digit $EIGENVALUE lines of")),
        "{:?}",
        p.notes
    );
    // every mode agrees with the printed CYCLES to their 7 digits
    for (a, b) in p.frequencies_hz.iter().zip(&f.frequencies_hz) {
        assert!(close(*a, *b, 5e-7), "{a} {b}");
    }
}

#[test]
fn printed_shapes_are_reorthonormalised_against_the_nodal_masses() {
    let raw = read_modal(&ModalSource {
        raw_shapes: true,
        ..src(&format!("{BOOM}.F06"), Some(MM_T))
    })
    .unwrap();
    let fixed = read(&format!("{BOOM}.F06"), Some(MM_T));
    let dev = |d: &ModalData| {
        let G = d.modal_mass_lumped().unwrap();
        (G - nalgebra::DMatrix::identity(d.n_modes(), d.n_modes())).amax()
    };
    // 7 printed digits: Phi^T M Phi = I only to ~1e-7 .. 1e-6
    let before = dev(&raw);
    assert!(before > 1e-8 && before < 1e-5, "{before:e}");
    assert!(dev(&fixed) < 1e-13, "{:e}", dev(&fixed));
    assert!(
        fixed.notes.iter().any(|n| n
            .starts_with("shapes re-orthonormalised against the nodal masses")
            && n.contains(&format!("{before:.2e}"))),
        "{:?}",
        fixed.notes
    );
    // the correction is of the size of the printing error
    assert!(shape_diff(&raw, &fixed) <= 2e-6 * max_abs(&raw));
    // nodal masses that are not the whole mass model (gpsc: CONM2 only a
    // part of the GPWG mass, no participation factors) are left alone
    let g = read("pynastran_gpsc_spacecraft_nx8/gpsc1.op2", None);
    assert!(
        !g.notes
            .iter()
            .any(|n| n.starts_with("shapes re-orthonormalised")),
        "{:?}",
        g.notes
    );
}

/// The antenna boom of `antenna_boom.bdf` rebuilt with the independent beam
/// FE assembler of `tests/src` in basic, SI (by hand from the cards: CORD2R
/// 10 axes x = (0.6, 0.8, 0), y = (-0.8, 0.6, 0), z = (0, 0, 1), origin
/// (500, -300, 200) mm; MAT1 E = 70000 MPa, G = 27000 MPa, no density; PBAR
/// A = 200 mm^2, I1 = 80000, I2 = 50000, J = 120000 mm^4; CBAR v = y10;
/// CONM2 masses and inertias in CID 10). Node 0 is grid 301.
fn boom_fe() -> dasfa_tests::FeModel {
    use dasfa_tests::{BeamProps, FeModel};
    use nalgebra::Matrix3;
    let x10 = Vector3::new(0.6, 0.8, 0.0);
    let y10 = Vector3::new(-0.8, 0.6, 0.0);
    let R10 = Matrix3::from_columns(&[x10, y10, Vector3::z()]);
    let o = Vector3::new(0.5, -0.3, 0.2);
    let p = BeamProps {
        E: 7.0e10,
        G: 2.7e10,
        A: 2.0e-4,
        Iy: 5.0e-8, // I2: bending out of the x-v plane
        Iz: 8.0e-8, // I1: bending in the x-v plane
        J: 1.2e-7,
        rho_A: 0.0,
    };
    let mut fe = FeModel::new();
    // t mm^2 -> kg m^2: 1e3 * 1e-6
    let conm2 = |m_t: f64, i11: f64, i22: f64| {
        (
            m_t * 1e3,
            R10 * Matrix3::from_diagonal(&Vector3::new(i11, i22, i22)) * 1e-3 * R10.transpose(),
        )
    };
    for k in 0..9 {
        let j = fe.add_node(301 + k, o + x10 * (0.25 * k as f64));
        let (m, J) = match k {
            0 => conm2(3.125e-4, 0.01, 0.005),
            8 => conm2(2.3125e-3, 90.01, 45.005),
            _ => conm2(6.25e-4, 0.02, 0.01),
        };
        fe.add_mass(j, m, J);
        if k > 0 {
            fe.add_beam(j - 1, j, &p, &y10);
        }
    }
    fe
}

#[test]
fn boom_fe_rebuilt_by_hand_reproduces_the_printed_frequencies() {
    // the reference below is only as good as this match
    let fe = boom_fe();
    let ref_hz = fe.clamped_modes("boom", &[0]).frequencies_hz;
    let d = read(&format!("{BOOM}.F06"), Some(MM_T));
    assert_eq!(ref_hz.len(), d.n_modes());
    for (k, (a, b)) in ref_hz.iter().zip(&d.frequencies_hz).enumerate() {
        assert!(
            close(*a, *b, 1e-6),
            "mode {}: FE {a} Hz, MYSTRAN {b} Hz",
            k + 1
        );
    }
}

/// Worst relative error of the elastic free-free frequencies of the boom on a
/// rigid core, hybrid model from `data` vs the whole-spacecraft FE model.
fn boom_on_core_worst_error(data: ModalData) -> f64 {
    use dasfa_core::assembly::{system_modes, Assembler};
    use dasfa_core::model::{
        Appendage, Hinge, ModeSelection, Mount, Reference, RigidCore, Spacecraft,
    };
    use dasfa_tests::Merge;
    use nalgebra::Matrix3;
    use std::collections::HashMap;
    let core = RigidCore {
        mass: 20.0,
        center_of_mass: Vector3::new(0.05, -0.02, 0.01),
        inertia: Matrix3::new(2.0, 0.1, 0.0, 0.1, 3.0, -0.2, 0.0, -0.2, 4.0),
    };
    let P = Vector3::new(0.4, 0.1, -0.1);
    let fe = boom_fe();
    // A = the deck's basic frame with its origin at the clamp (grid 301)
    let mut merge = Merge::new(1 + fe.n_nodes());
    merge.add_rigid(0, core.mass, &core.center_of_mass, &core.inertia);
    let map: Vec<usize> = (1..=fe.n_nodes()).collect();
    merge.add(&fe, &map, &Matrix3::identity(), &(P - fe.pos[0]));
    let links = HashMap::from([(1usize, 0usize)]);
    let reference_hz = merge.frequencies_hz(&links);
    let n = data.n_modes();
    let sc = Spacecraft {
        name: "boom on core".into(),
        hinge_rotation: true,
        reference: Reference::CenterOfMass,
        core,
        body: None,
        appendages: vec![Appendage {
            name: "boom".into(),
            data,
            clamp: GridId(301),
            mount: Mount::Core(P),
            R_BA0: Matrix3::identity(),
            hinge: Hinge::locked(),
            damping: vec![0.0; n],
            selection: ModeSelection::default(),
        }],
    };
    let asm = Assembler::new(&sc).unwrap();
    let model = asm.assemble().unwrap();
    let kinds: Vec<_> = sc.appendages.iter().map(|a| a.hinge.kind).collect();
    let modes = system_modes(&model, &kinds).unwrap();
    assert_eq!(modes.frequencies_hz.len(), reference_hz.len());
    modes
        .frequencies_hz
        .iter()
        .zip(&reference_hz)
        .skip(6)
        .map(|(a, b)| ((a - b) / b).abs())
        .fold(0.0, f64::max)
}

/// The boom (all 48 modes, so the hybrid model is exact up to the file's
/// printed digits) on a rigid core against the same spacecraft as one FE
/// model: re-orthonormalised shapes give coupled frequencies closer to it.
#[test]
fn reorthonormalised_shapes_bring_coupled_frequencies_closer_to_the_whole_fe_model() {
    for f in ["F06", "PCH"] {
        let raw = read_modal(&ModalSource {
            raw_shapes: true,
            ..src(&format!("{BOOM}.{f}"), Some(MM_T))
        })
        .unwrap();
        let fixed = read(&format!("{BOOM}.{f}"), Some(MM_T));
        let e_raw = boom_on_core_worst_error(raw);
        let e_fixed = boom_on_core_worst_error(fixed);
        println!("{f}: worst coupled-frequency error: printed shapes {e_raw:.3e}, re-orthonormalised {e_fixed:.3e}");
        assert!(e_fixed <= e_raw, "{f}: {e_fixed:e} vs {e_raw:e}");
        if f == "PCH" {
            // 8-digit frequencies: the shapes' 7 digits were the error
            // (measured 3.3e-7 -> 2.0e-8)
            assert!(e_raw > 1e-7 && e_fixed < 5e-8, "{e_raw:e} -> {e_fixed:e}");
        } else {
            // the f06's 7-digit CYCLES bound the error at ~5e-7 either way
            assert!(e_fixed < 5e-7, "{e_fixed:e}");
        }
    }
}

/// The element edges of the fixtures' decks, counted by hand from their
/// element cards: ten CRODs of the ten-bar truss (all ten pairs distinct),
/// the eight CBARs of the antenna boom (grids 301-309 in a chain), nine
/// CBARs and a CBEAM of the beam-modes deck (grids 1-11 in a chain) and the
/// five CBEAMs of the Svanberg beam.
#[test]
fn element_edges_come_from_the_bdf_element_cards() {
    let bdf = Some(fx("cofe_tenbar_msc2013/Modes.dat"));
    let s = ModalSource {
        bdf,
        ..src("cofe_tenbar_msc2013/modes.pch", None)
    };
    let (r, d) = nastran::load(&s, None).unwrap();
    let t = nastran::to_modal(&r, d.as_ref(), &s).unwrap();
    let pairs =
        |d: &ModalData| -> Vec<(u32, u32)> { d.edges.iter().map(|(a, b)| (a.0, b.0)).collect() };
    // CROD,1,101,5,3 ... CROD,10,901,4,1, in card order, smaller id first
    assert_eq!(
        pairs(&t),
        vec![
            (3, 5),
            (1, 3),
            (4, 6),
            (2, 4),
            (3, 4),
            (1, 2),
            (4, 5),
            (3, 6),
            (2, 3),
            (1, 4)
        ]
    );
    let boom = read("mystran_antenna_boom_mm_t/antenna_boom.F06", Some(MM_T));
    assert_eq!(
        pairs(&boom),
        (301..309).map(|g| (g, g + 1)).collect::<Vec<_>>()
    );
    let beam = read("pynastran_beam_modes_msc2005/beam_modes.f06", None);
    assert_eq!(
        pairs(&beam),
        (1..11).map(|g| (g, g + 1)).collect::<Vec<_>>()
    );
    let deck = read_bdf(&fx("cofe_svanberg_beam/msc2013/svanberg.bdf")).unwrap();
    assert_eq!(deck.edges, (1..6).map(|g| (g, g + 1)).collect::<Vec<_>>());
    // every edge joins two nodes of the component (validate checks it; the
    // ten-bar truss has scalar masses only, which validate refuses)
    for d in [&boom, &beam] {
        d.validate().unwrap();
    }
    assert!(t
        .edges
        .iter()
        .all(|(a, b)| t.node_index(*a).is_some() && t.node_index(*b).is_some()));
}
