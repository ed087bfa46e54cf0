//! The HTML report of `dasfa report` (docs/report.md): one self-contained
//! file, every style, script, plot and number inline, so it opens offline in
//! any browser and can be mailed.
//!
//! Sections (element ids): `spacecraft` (components, hinges, units, frames
//! and the 3D view `view3d`), `components` (each component's kept and
//! dropped modes, effective-mass fractions, completeness against 90 %),
//! `system-modes` (the table `mode-table`: frequency, the `hinge_rotation`
//! shift, kinetic-energy share per DOF group; the 3D view animates the mode
//! picked), `frequency-response` (Bode magnitude and phase of the linear
//! model, full and reduced overlaid, the Hankel values with the cut and the
//! error bound), `campbell` when an appendage rotates (a driven or free
//! hinge: the system frequencies over its whole turn, modes tracked by MAC,
//! [`crate::campbell`]) and, with a log, `time-histories`. The plots are SVG from
//! [`super::figures`]; the 3D view is a small canvas-2D wireframe viewer
//! (`viewer.js`, no WebGL: it draws in headless and software browsers too).
//! The numbers behind the plots and the view are in the JSON block
//! `dasfa-data`.
#![allow(non_snake_case)]

use nalgebra::{Complex, DMatrix};
use serde_json::{json, Value};

use super::figures::{Chart, Series, Style};
use super::scene::{energy_shares, mode_vector, Scene};
use crate::error::{Error, Result};
use crate::io::mcap_log::{Log, LogColumn};
use crate::linear::{frequency_response, log_grid, FrequencyResponse, StateSpace};
use crate::reduction::Reduction;
use crate::workflow::{AngleOverride, Build, ReductionArgs, Stage, Study};

const CSS: &str = include_str!("report.css");
const VIEWER_JS: &str = include_str!("viewer.js");

/// The frequency grid of the report's Bode plots: that of `dasfa linearize
/// --bode` by default (0.01 to 100 Hz, 200 log-spaced points).
pub const BODE_GRID: (f64, f64, usize) = (0.01, 100.0, 200);

/// The Campbell panel's grid: the rotating hinge's angle from 0 to 360 deg in steps of this, deg.
pub const CAMPBELL_STEP_DEG: f64 = 15.0;

/// The Campbell panel plots this many branches (the lowest at 0 deg).
const CAMPBELL_BRANCHES: usize = 8;

/// At most this many channel pairs get a Bode plot.
const MAX_PAIRS: usize = 6;

/// At most this many modal coordinates per component are plotted from a log.
const MAX_LOG_MODES: usize = 6;

/// The report: the HTML text and each plot as SVG (`--figures`).
#[derive(Debug, Clone)]
pub struct ReportDocument {
    /// The whole HTML file.
    pub html: String,
    /// `(file name, SVG text)` per plot, in the order of the report.
    pub figures: Vec<(String, String)>,
}

/// HTML-escape `s`.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn num(x: f64, prec: usize) -> String {
    if x.is_finite() {
        format!("{x:.prec$}")
    } else {
        "-".into()
    }
}

struct Doc {
    body: String,
    figures: Vec<(String, String)>,
}

impl Doc {
    fn figure(&mut self, file: &str, chart: &Chart) -> Result<()> {
        let svg = chart.svg()?;
        self.body.push_str(&format!(
            "<figure class=\"plot\" data-figure=\"{}\">{}</figure>\n",
            esc(file),
            svg
        ));
        self.figures.push((format!("{file}.svg"), svg));
        Ok(())
    }
}

/// The pairs of a Bode section: every input with the output of the same
/// axis (`torque_z` with `attitude_z`, `rate_z`, ...), else every pair; at
/// most [`MAX_PAIRS`].
fn bode_pairs(inputs: &[String], outputs: &[String]) -> Vec<(usize, usize)> {
    let axis = |n: &str| -> Option<char> {
        let base = n.split('@').next().unwrap_or(n);
        let b = base.as_bytes();
        (b.len() > 2 && b[b.len() - 2] == b'_')
            .then(|| b[b.len() - 1] as char)
            .filter(|c| "xyz".contains(*c))
    };
    let all: Vec<(usize, usize)> = (0..inputs.len())
        .flat_map(|i| (0..outputs.len()).map(move |o| (i, o)))
        .collect();
    let same: Vec<(usize, usize)> = all
        .iter()
        .copied()
        .filter(|&(i, o)| axis(&inputs[i]).is_some() && axis(&inputs[i]) == axis(&outputs[o]))
        .collect();
    let mut v = if same.is_empty() { all } else { same };
    v.truncate(MAX_PAIRS);
    v
}

/// `G(jw) = C (jw I - A)^-1 B + D` of `ss` for `pairs` (input, output) at `freqs_hz`.
pub fn state_space_response(
    ss: &StateSpace,
    pairs: &[(usize, usize)],
    freqs_hz: &[f64],
) -> Result<Vec<Vec<Complex<f64>>>> {
    let n = ss.A.nrows();
    let mut out = vec![Vec::with_capacity(freqs_hz.len()); pairs.len()];
    let Bc = ss.B.map(|x| Complex::new(x, 0.0));
    for &f in freqs_hz {
        let w = 2.0 * std::f64::consts::PI * f;
        let Z = DMatrix::from_fn(n, n, |i, j| {
            Complex::new(-ss.A[(i, j)], if i == j { w } else { 0.0 })
        });
        let X = Z.lu().solve(&Bc).ok_or_else(|| {
            Error::numerical("reduced frequency response", format!("singular at {f} Hz"))
        })?;
        for (k, &(i, o)) in pairs.iter().enumerate() {
            let mut g = Complex::new(ss.D[(o, i)], 0.0);
            for d in 0..n {
                g += X[(d, i)] * ss.C[(o, d)];
            }
            out[k].push(g);
        }
    }
    Ok(out)
}

fn db(g: &Complex<f64>) -> f64 {
    20.0 * g.norm().max(1e-300).log10()
}

fn unwrap_deg(gs: &[Complex<f64>]) -> Vec<f64> {
    FrequencyResponse {
        frequencies_hz: Vec::new(),
        pairs: Vec::new(),
        gain: vec![gs.to_vec()],
    }
    .phase_deg(0)
}

/// Build the report of `study` from its `built` results (at the hinge
/// angles of `overrides`), with the time histories of `log` when given.
/// `model_label` names the model file in the title block.
pub fn report_html(
    study: &Study,
    built: &Build,
    overrides: &[AngleOverride],
    log: Option<&Log>,
    model_label: &str,
) -> Result<ReportDocument> {
    let sc = study.spacecraft();
    let j = &built.json;
    let model = &built.model;
    let modes = &built.modes;
    let mut doc = Doc {
        body: String::new(),
        figures: Vec::new(),
    };
    let mut data = serde_json::Map::new();
    let b = &mut doc.body;
    b.push_str(&format!(
        "<header><h1>{}</h1><p>dasfa {} report of <code>{}</code>{}. Units: m, kg, s, rad (angles shown in degrees where marked).</p>\n<nav><a href=\"#spacecraft\">Spacecraft</a> <a href=\"#components\">Component modes</a> <a href=\"#system-modes\">System modes</a> <a href=\"#frequency-response\">Frequency responses</a>{}{}</nav></header>\n",
        esc(&model.name),
        crate::VERSION,
        esc(model_label),
        study
            .description()
            .map(|d| format!(": {}", esc(d)))
            .unwrap_or_default(),
        if rotating(sc).is_some() {
            " <a href=\"#campbell\">Campbell diagram</a>"
        } else {
            ""
        },
        if log.is_some() {
            " <a href=\"#time-histories\">Time histories</a>"
        } else {
            ""
        }
    ));

    // 1. the spacecraft
    b.push_str("<section id=\"spacecraft\"><h2>The spacecraft</h2>\n");
    b.push_str(&format!(
        "<p>Total mass {} kg, centre of mass [{}] m in B, reference point O [{}] m, {} DOFs, <code>hinge_rotation = {}</code>.</p>\n",
        num(model.total_mass, 3),
        model.center_of_mass.iter().map(|x| num(*x, 4)).collect::<Vec<_>>().join(", "),
        model.reference_point.iter().map(|x| num(*x, 4)).collect::<Vec<_>>().join(", "),
        model.layout.n,
        model.hinge_rotation
    ));
    b.push_str("<p>Frames: N inertial; B the core's body frame (all positions below from B's origin, in B axes); each appendage's frame A_i is placed at its hinge point r_i with axes R_BA = R_BA0 Rot(h, theta).</p>\n");
    b.push_str("<table id=\"component-table\"><thead><tr><th>component</th><th>kind</th><th>mass [kg]</th><th>modes kept</th><th>nodes</th><th>edges</th><th>source</th></tr></thead><tbody>\n");
    b.push_str(&format!(
        "<tr><td>core</td><td>rigid core</td><td>{}</td><td>0</td><td>-</td><td>-</td><td>model.toml [core]</td></tr>\n",
        num(sc.core.mass, 3)
    ));
    let mut datas: Vec<(&str, &str, &crate::modal::ModalData)> = Vec::new();
    if let Some(bd) = &sc.body {
        datas.push((&bd.name, "flexible body", &bd.data));
    }
    for a in &sc.appendages {
        datas.push((&a.name, "appendage", &a.data));
    }
    if let Some(comps) = j["components"].as_array() {
        for (c, (_, kind, d)) in comps.iter().zip(&datas) {
            b.push_str(&format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                esc(c["name"].as_str().unwrap_or("")),
                kind,
                num(c["mass"].as_f64().unwrap_or(f64::NAN), 3),
                c["n_modes"],
                d.n_nodes(),
                d.edges.len(),
                esc(c["source"].as_str().unwrap_or(""))
            ));
        }
    }
    b.push_str("</tbody></table>\n");
    b.push_str("<table id=\"hinge-table\"><thead><tr><th>appendage</th><th>hinge kind</th><th>axis (A)</th><th>angle [deg]</th><th>hinge point r [m] (from O, B)</th><th>DOFs</th></tr></thead><tbody>\n");
    for (i, a) in sc.appendages.iter().enumerate() {
        let p = &model.placements[i];
        let ja = &j["appendages"][i];
        b.push_str(&format!(
            "<tr><td>{}</td><td>{}</td><td>[{}]</td><td>{}</td><td>[{}]</td><td>{}</td></tr>\n",
            esc(&a.name),
            esc(ja["hinge"]["kind"].as_str().unwrap_or("")),
            a.hinge
                .axis
                .iter()
                .map(|x| num(*x, 3))
                .collect::<Vec<_>>()
                .join(", "),
            num(p.theta.to_degrees(), 3),
            p.r.iter()
                .map(|x| num(*x, 3))
                .collect::<Vec<_>>()
                .join(", "),
            esc(&ja["dofs"].to_string())
        ));
    }
    b.push_str("</tbody></table>\n");
    b.push_str(
        "<div id=\"view3d\"><canvas id=\"canvas3d\" width=\"900\" height=\"520\"></canvas>\n\
         <div class=\"controls\"><label>mode <select id=\"mode-select\"><option value=\"-1\">undeformed</option></select></label>\n\
         <label>amplitude <input id=\"amplitude\" type=\"range\" min=\"0\" max=\"100\" value=\"30\"></label>\n\
         <label><input id=\"animate\" type=\"checkbox\" checked> animate</label>\n\
         <button id=\"reset-view\" type=\"button\">reset view</button>\n\
         <span class=\"hint\">drag: rotate, shift+drag: pan, wheel: zoom; the undeformed shape is ghosted in grey</span></div>\n\
         <div id=\"legend3d\"></div></div>\n",
    );
    b.push_str("</section>\n");

    // the scene and the mode shapes (data for the viewer)
    let scene = Scene::new(sc, model)?;
    let comps: Vec<Value> = scene
        .components
        .iter()
        .map(|c| {
            json!({
                "name": c.name, "kind": c.kind, "node_ids": c.node_ids,
                "positions": c.positions.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
                "edges": c.edges.iter().map(|(a, b)| [a, b]).collect::<Vec<_>>(),
            })
        })
        .collect();
    let mut shapes = Vec::new();
    let mut mode_rows = Vec::new();
    for k in 0..modes.frequencies_hz.len() {
        let q = mode_vector(model, modes, k);
        let disp = scene.displacements(&q);
        shapes.push(
            disp.iter()
                .map(|c| c.iter().map(|d| [d.x, d.y, d.z]).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
        );
        mode_rows.push(energy_shares(sc, model, &q));
    }
    data.insert(
        "scene".into(),
        json!({"components": comps, "modes": {
            "frequencies_hz": modes.frequencies_hz, "n_rigid": modes.n_rigid, "displacements": shapes}}),
    );

    // 2. component modes
    let b = &mut doc.body;
    b.push_str("<section id=\"components\"><h2>Component modes</h2>\n<p>Per component: the modes kept and dropped by its <code>modes</code> selection, each kept mode's effective-mass fraction per axis (translation about its interface / clamp grid), and the completeness (sum over the kept modes) against the 90 % target.</p>\n");
    let shortfalls = j["completeness_check"]["below_target"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let comps_json = j["components"].as_array().cloned().unwrap_or_default();
    let axes = ["Tx", "Ty", "Tz", "Rx", "Ry", "Rz"];
    for c in &comps_json {
        let name = c["name"].as_str().unwrap_or("").to_string();
        let b = &mut doc.body;
        b.push_str(&format!(
            "<article class=\"component\" id=\"component-{}\"><h3>{}</h3>\n",
            esc(&name),
            esc(&name)
        ));
        let sel = &c["selection"];
        let kept = sel["kept"].as_array().map_or(0, |v| v.len());
        let dropped = sel["dropped"].as_array().map_or(0, |v| v.len());
        let freqs: Vec<f64> = c["frequencies_hz"]
            .as_array()
            .map(|v| v.iter().filter_map(Value::as_f64).collect())
            .unwrap_or_default();
        b.push_str(&format!(
            "<p>Selection: {}; {kept} modes kept ({}), {dropped} dropped{}.</p>\n",
            esc(sel["criterion"].as_str().unwrap_or("all modes")),
            if freqs.is_empty() {
                "none".to_string()
            } else {
                format!(
                    "{} to {} Hz",
                    num(freqs[0], 3),
                    num(*freqs.last().unwrap_or(&0.0), 3)
                )
            },
            sel["dropped_frequencies_hz"]
                .as_array()
                .and_then(|v| v.first())
                .and_then(Value::as_f64)
                .map(|f| format!(", the first dropped at {} Hz", num(f, 3)))
                .unwrap_or_default()
        ));
        let comp = &c["completeness"];
        let mut vals = Vec::new();
        for key in ["translation", "rotation"] {
            for k in 0..3 {
                vals.push(comp[key][k].as_f64().unwrap_or(f64::NAN));
            }
        }
        b.push_str("<table class=\"completeness\"><thead><tr><th>axis</th>");
        for a in axes {
            b.push_str(&format!("<th>{a}</th>"));
        }
        b.push_str("</tr></thead><tbody><tr><td>completeness</td>");
        for v in &vals {
            let cls = if *v >= 0.9 { "ok" } else { "low" };
            b.push_str(&format!("<td class=\"{cls}\">{} %</td>", num(100.0 * v, 1)));
        }
        b.push_str("</tr></tbody></table>\n");
        for s in shortfalls.iter().filter(|s| s["component"] == c["name"]) {
            let ax = s["axis"].as_u64().unwrap_or(0) as usize;
            let add: Vec<String> = s["add_modes"]
                .as_array()
                .map(|v| v.iter().map(|m| m.to_string()).collect())
                .unwrap_or_default();
            let advice = if add.is_empty() {
                format!(
                    "all the source's modes reach only {} %: request more modes from the FE run (a higher EIGRL V2 / ND, or residual vectors)",
                    num(100.0 * s["all_modes"].as_f64().unwrap_or(f64::NAN), 1)
                )
            } else {
                format!(
                    "keeping source modes {} raises it to {} %",
                    add.join(", "),
                    num(100.0 * s["with_added"].as_f64().unwrap_or(f64::NAN), 1)
                )
            };
            b.push_str(&format!(
                "<p class=\"low\">{} below 90 % ({} %): {}.</p>\n",
                axes.get(ax).unwrap_or(&"?"),
                num(100.0 * s["reached"].as_f64().unwrap_or(f64::NAN), 1),
                advice
            ));
        }
        let fr: Vec<Vec<f64>> = c["effective_mass_fraction"]
            .as_array()
            .map(|rows| {
                rows.iter()
                    .map(|r| {
                        r.as_array()
                            .map(|v| v.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
                            .unwrap_or_default()
                    })
                    .collect()
            })
            .unwrap_or_default();
        if !fr.is_empty() {
            let bars = (0..6)
                .map(|a| Series {
                    name: axes[a].into(),
                    points: fr
                        .iter()
                        .enumerate()
                        .map(|(m, r)| ((m + 1) as f64, r.get(a).copied().unwrap_or(f64::NAN)))
                        .collect(),
                    style: Style::Bars,
                    color: None,
                })
                .collect();
            doc.figure(
                &format!("modes-{name}-effective-mass"),
                &Chart {
                    title: format!("{name}: effective-mass fraction per kept mode"),
                    x_label: "kept mode (ascending frequency)".into(),
                    y_label: "effective-mass fraction [-]".into(),
                    log_x: false,
                    log_y: false,
                    series: bars,
                },
            )?;
            let mut cum: Vec<Series> = (0..6)
                .map(|a| {
                    let mut s = 0.0;
                    Series::line(
                        axes[a],
                        fr.iter()
                            .enumerate()
                            .map(|(m, r)| {
                                s += r.get(a).copied().unwrap_or(0.0);
                                ((m + 1) as f64, s)
                            })
                            .collect(),
                    )
                })
                .collect();
            cum.push(Series {
                name: "90 % target".into(),
                points: vec![(1.0, 0.9), (fr.len().max(2) as f64, 0.9)],
                style: Style::Dashed,
                color: None,
            });
            doc.figure(
                &format!("modes-{name}-completeness"),
                &Chart {
                    title: format!("{name}: completeness (cumulative effective mass)"),
                    x_label: "kept modes".into(),
                    y_label: "completeness [-]".into(),
                    log_x: false,
                    log_y: false,
                    series: cum,
                },
            )?;
        }
        doc.body.push_str("</article>\n");
    }
    doc.body.push_str("</section>\n");

    // 3. system modes
    let b = &mut doc.body;
    b.push_str("<section id=\"system-modes\"><h2>System modes</h2>\n<p>Free-free modes of the assembled spacecraft at its hinge angles (driven hinges held). Kinetic-energy share per DOF group: <code>q_g . (M q)_g / q^T M q</code>. The <code>hinge_rotation</code> shift is the frequency of the model with the other <code>hinge_rotation</code> setting. Pick a mode in the 3D view above (or click a row) to see it animated.</p>\n");
    let groups: Vec<String> = mode_rows
        .first()
        .map(|r| r.iter().map(|(n, _)| n.clone()).collect())
        .unwrap_or_default();
    let alt = built.effect.as_ref();
    b.push_str("<table id=\"mode-table\"><thead><tr><th>mode</th><th>f [Hz]</th>");
    if let Some(e) = alt {
        b.push_str(&format!(
            "<th>f with hinge_rotation = {} [Hz]</th><th>shift [%]</th>",
            e.alternative
        ));
    }
    for g in &groups {
        b.push_str(&format!("<th>KE {} [%]</th>", esc(g)));
    }
    b.push_str("</tr></thead><tbody>\n");
    for (k, f) in modes.frequencies_hz.iter().enumerate() {
        let rigid = k < modes.n_rigid;
        b.push_str(&format!(
            "<tr class=\"mode-row{}\" data-mode=\"{k}\" data-frequency-hz=\"{f:e}\"><td>{}</td><td>{}</td>",
            if rigid { " rigid" } else { "" },
            k + 1,
            if rigid {
                format!("{} (rigid)", num(*f, 4))
            } else {
                num(*f, 4)
            }
        ));
        if let Some(e) = alt {
            let fa = e.frequencies_hz.get(k).copied().unwrap_or(f64::NAN);
            let rel = if rigid {
                f64::NAN
            } else {
                e.relative_difference
                    .get(k - modes.n_rigid)
                    .copied()
                    .unwrap_or(f64::NAN)
            };
            b.push_str(&format!(
                "<td>{}</td><td>{}</td>",
                num(fa, 4),
                num(100.0 * rel, 3)
            ));
        }
        for (_, s) in &mode_rows[k] {
            b.push_str(&format!("<td>{}</td>", num(100.0 * s, 1)));
        }
        b.push_str("</tr>\n");
    }
    b.push_str("</tbody></table>\n</section>\n");

    // 4. frequency responses
    doc.body
        .push_str("<section id=\"frequency-response\"><h2>Frequency responses</h2>\n");
    let (f0, f1, nf) = BODE_GRID;
    let grid = log_grid(f0, f1, nf);
    let cfg = study.linear_config()?;
    let la = study.angles(Stage::Linearize, overrides)?;
    let lin = match &built.linear {
        Some(l) => l.clone(),
        None => study.linearize(&la, &cfg.options, Some(model))?,
    };
    let so = &lin.second_order;
    let pairs = bode_pairs(&so.input_names, &so.output_names);
    let fr = frequency_response(so, &pairs, &grid)?;
    doc.body.push_str(&format!(
        "<h3>Linear model</h3><p>The channels of <code>[linear]</code> (the defaults when the model has none) at hinge angles [{}] deg; the same numbers as <code>dasfa linearize MODEL --bode INPUT:OUTPUT</code> on its default grid ({f0} to {f1} Hz, {nf} points).</p>\n",
        la.iter().map(|a| num(a.to_degrees(), 3)).collect::<Vec<_>>().join(", ")
    ));
    let mut bode_data = Vec::new();
    for (k, (i, o)) in fr.pairs.iter().enumerate() {
        let (m, p) = (fr.magnitude_db(k), fr.phase_deg(k));
        bode_data.push(json!({"input": i, "output": o, "frequencies_hz": grid, "magnitude_db": m, "phase_deg": p}));
        let pts = |v: &[f64]| {
            grid.iter()
                .copied()
                .zip(v.iter().copied())
                .collect::<Vec<_>>()
        };
        let slug = format!("bode-{}-{}", slugify(i), slugify(o));
        doc.figure(
            &format!("{slug}-magnitude"),
            &Chart {
                title: format!("{i} -> {o}: magnitude"),
                x_label: "frequency [Hz]".into(),
                y_label: "|G| [dB]".into(),
                log_x: true,
                log_y: false,
                series: vec![Series::line("full model", pts(&m))],
            },
        )?;
        doc.figure(
            &format!("{slug}-phase"),
            &Chart {
                title: format!("{i} -> {o}: phase"),
                x_label: "frequency [Hz]".into(),
                y_label: "phase [deg]".into(),
                log_x: true,
                log_y: false,
                series: vec![Series::line("full model", pts(&p))],
            },
        )?;
    }
    data.insert("bode".into(), Value::Array(bode_data));
    reduction_section(study, built, &grid, &mut doc, &mut data)?;
    doc.body.push_str("</section>\n");

    // 4b. the Campbell diagram of a rotating appendage
    if let Some(i) = rotating(sc) {
        campbell_section(study, &model.angles, i, &mut doc, &mut data)?;
    }

    // 5. time histories
    if let Some(log) = log {
        time_histories(log, &mut doc)?;
    }

    let data_text = serde_json::to_string(&Value::Object(data))
        .map_err(|e| Error::invalid("report data", e.to_string()))?
        .replace("</", "<\\/");
    let html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width\">\n<title>dasfa report: {}</title>\n<style>\n{CSS}</style></head>\n<body>\n{}\n<script type=\"application/json\" id=\"dasfa-data\">{data_text}</script>\n<script>\n{VIEWER_JS}</script>\n</body></html>\n",
        esc(&model.name),
        doc.body
    );
    Ok(ReportDocument {
        html,
        figures: doc.figures,
    })
}

/// The first appendage whose hinge turns (driven or free), if any.
fn rotating(sc: &crate::model::Spacecraft) -> Option<usize> {
    use crate::model::HingeKind;
    sc.appendages
        .iter()
        .position(|a| matches!(a.hinge.kind, HingeKind::Driven | HingeKind::Free))
}

/// The `campbell` section: the free-free frequencies over a whole turn of
/// appendage `i` (the others at `angles`), the branches tracked by MAC.
fn campbell_section(
    study: &Study,
    angles: &[f64],
    i: usize,
    doc: &mut Doc,
    data: &mut serde_json::Map<String, Value>,
) -> Result<()> {
    let name = study.spacecraft().appendages[i].name.clone();
    let n = (360.0 / CAMPBELL_STEP_DEG).round() as usize;
    let grid = crate::workflow::AngleGrid {
        name: name.clone(),
        angles: (0..=n)
            .map(|k| (k as f64 * CAMPBELL_STEP_DEG).to_radians())
            .collect(),
    };
    let c = crate::campbell::CampbellDiagram::new(study, angles, &grid)?;
    let nb = c.n_branches().min(CAMPBELL_BRANCHES);
    let min_mac = c
        .mac_to_previous
        .iter()
        .skip(1)
        .flat_map(|m| m.iter().take(nb))
        .fold(1.0f64, |a, &b| a.min(b));
    doc.body.push_str(&format!(
        "<section id=\"campbell\"><h2>Campbell diagram</h2>\n<p>Free-free system frequencies over a whole turn of <code>{}</code> (0 to 360 deg in steps of {} deg, the other hinges at the model's angles; driven hinges held). Each branch follows one mode shape from angle to angle: the mode at the next angle with the largest MAC (modal assurance criterion, <code>(a.b)^2 / (|a|^2 |b|^2)</code> of the shapes in the hybrid coordinates), so branches that cross keep their identity. The {nb} lowest branches at 0 deg are drawn; their smallest MAC between neighbouring angles is {}. The same table for any grid: <code>dasfa linearize MODEL --angle NAME=0:360:5 --campbell</code> (campbell.csv, docs/lpv.md).</p>\n",
        esc(&name),
        CAMPBELL_STEP_DEG,
        num(min_mac, 4)
    ));
    let series = (0..nb)
        .map(|b| {
            Series::line(
                format!(
                    "branch {} ({} Hz at 0 deg)",
                    b + 1,
                    num(c.frequencies_hz[0][b], 3)
                ),
                c.angles
                    .iter()
                    .zip(&c.frequencies_hz)
                    .map(|(t, f)| (t.to_degrees(), f[b]))
                    .collect(),
            )
        })
        .collect();
    doc.figure(
        &format!("campbell-{}", slugify(&name)),
        &Chart {
            title: format!("Campbell diagram: system frequencies vs the angle of {name}"),
            x_label: format!("{name} hinge angle [deg]"),
            y_label: "frequency [Hz]".into(),
            log_x: false,
            log_y: false,
            series,
        },
    )?;
    doc.body.push_str("</section>\n");
    data.insert(
        "campbell".into(),
        json!({
            "appendage": name,
            "angles_deg": c.angles.iter().map(|t| t.to_degrees()).collect::<Vec<_>>(),
            "frequencies_hz": c.frequencies_hz,
            "mac_to_previous": c.mac_to_previous.iter().map(|m| m.iter().map(|x| if x.is_finite() { json!(x) } else { Value::Null }).collect::<Vec<_>>()).collect::<Vec<_>>(),
        }),
    );
    Ok(())
}

fn slugify(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// The reduced model against the full one: the model's `[reduction]`, or
/// balanced truncation at tolerance 1e-3 when it has none.
fn reduction_section(
    study: &Study,
    built: &Build,
    grid: &[f64],
    doc: &mut Doc,
    data: &mut serde_json::Map<String, Value>,
) -> Result<()> {
    let model = &built.model;
    let opts = study.reduction_channels()?;
    let (red, how): (Reduction, String) = match &built.reduction {
        Some(r) => (r.clone(), "the model's <code>[reduction]</code>".into()),
        None => {
            let spec = study.reduction_spec(&ReductionArgs {
                method: Some("balanced".into()),
                tolerance: Some(1e-3),
                ..Default::default()
            })?;
            let (_, r) = study.reduce(model, &opts, &spec)?;
            (
                r,
                "balanced truncation at tolerance 1e-3 (the model has no <code>[reduction]</code> table)".into(),
            )
        }
    };
    let rep = &red.report;
    let full = study.linearize(&model.angles, &opts, Some(model))?;
    let so = &full.second_order;
    let ss = &red.model;
    let pairs = bode_pairs(&ss.input_names, &ss.output_names);
    // the same channels by name in the full model
    let full_pairs: Vec<(usize, usize)> = pairs
        .iter()
        .filter_map(|&(i, o)| {
            Some((
                so.input_names
                    .iter()
                    .position(|n| *n == ss.input_names[i])?,
                so.output_names
                    .iter()
                    .position(|n| *n == ss.output_names[o])?,
            ))
        })
        .collect();
    if full_pairs.len() != pairs.len() {
        return Err(Error::invalid(
            "report",
            "the reduced model's channels are not those of the full model",
        ));
    }
    let ff = frequency_response(so, &full_pairs, grid)?;
    let rr = state_space_response(ss, &pairs, grid)?;
    doc.body.push_str(&format!(
        "<h3>Reduced model</h3><p>{how}: {} of {} states kept ({} rigid), method <code>{}</code>{}; error bound {} ({}).</p>\n",
        rep.order,
        rep.n_full_states,
        rep.n_rigid_states,
        rep.method.name(),
        if rep.residualize { ", residualised" } else { "" },
        rep.error_bound.map_or("-".into(), |e| format!("{e:.3e}")),
        esc(&rep.bound_kind.to_string())
    ));
    let mut red_data = Vec::new();
    for (k, (i, o)) in ff.pairs.iter().enumerate() {
        let (m, p) = (ff.magnitude_db(k), ff.phase_deg(k));
        let mr: Vec<f64> = rr[k].iter().map(db).collect();
        let pr = unwrap_deg(&rr[k]);
        let pts = |v: &[f64]| {
            grid.iter()
                .copied()
                .zip(v.iter().copied())
                .collect::<Vec<_>>()
        };
        let slug = format!("reduced-{}-{}", slugify(i), slugify(o));
        let dashed = |name: &str, v: &[f64]| Series {
            name: name.into(),
            points: pts(v),
            style: Style::Dashed,
            color: None,
        };
        doc.figure(
            &format!("{slug}-magnitude"),
            &Chart {
                title: format!("{i} -> {o}: full and reduced, magnitude"),
                x_label: "frequency [Hz]".into(),
                y_label: "|G| [dB]".into(),
                log_x: true,
                log_y: false,
                series: vec![
                    Series::line("full model", pts(&m)),
                    dashed(&format!("reduced ({} states)", rep.order), &mr),
                ],
            },
        )?;
        doc.figure(
            &format!("{slug}-phase"),
            &Chart {
                title: format!("{i} -> {o}: full and reduced, phase"),
                x_label: "frequency [Hz]".into(),
                y_label: "phase [deg]".into(),
                log_x: true,
                log_y: false,
                series: vec![
                    Series::line("full model", pts(&p)),
                    dashed(&format!("reduced ({} states)", rep.order), &pr),
                ],
            },
        )?;
        red_data.push(
            json!({"input": i, "output": o, "magnitude_db_full": m, "magnitude_db_reduced": mr}),
        );
    }
    let kept: Vec<(f64, f64)> = rep
        .states
        .iter()
        .enumerate()
        .filter(|(_, s)| s.kept)
        .map(|(k, s)| ((k + 1) as f64, s.value))
        .collect();
    let cut: Vec<(f64, f64)> = rep
        .states
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.kept)
        .map(|(k, s)| ((k + 1) as f64, s.value))
        .collect();
    let mut series = vec![
        Series {
            name: "kept".into(),
            points: kept,
            style: Style::Points,
            color: None,
        },
        Series {
            name: "truncated".into(),
            points: cut,
            style: Style::Points,
            color: None,
        },
    ];
    let vmax = rep.states.iter().map(|s| s.value).fold(0.0, f64::max);
    if rep.cut_after > 0 && vmax > 0.0 {
        let vmin = rep
            .states
            .iter()
            .map(|s| s.value)
            .filter(|v| *v > 0.0)
            .fold(vmax, f64::min);
        let x = rep.cut_after as f64 + 0.5;
        series.push(Series {
            name: format!("cut after state {}", rep.cut_after),
            points: vec![(x, vmin), (x, vmax)],
            style: Style::Dashed,
            color: None,
        });
    }
    if let Some(e) = rep.error_bound.filter(|e| *e > 0.0) {
        series.push(Series {
            name: format!("error bound {e:.2e}"),
            points: vec![(1.0, e), (rep.states.len().max(2) as f64, e)],
            style: Style::Line,
            color: None,
        });
    }
    doc.figure(
        "reduction-values",
        &Chart {
            title: format!("{} of the elastic states", rep.value_kind),
            x_label: "elastic state (descending value)".into(),
            y_label: format!("{} [output/input units]", rep.value_kind),
            log_x: false,
            log_y: true,
            series,
        },
    )?;
    data.insert("reduction".into(), Value::Array(red_data));
    Ok(())
}

/// The unit of a node output channel from its kind (`rate@...` rad/s, ...).
fn node_unit(name: &str) -> &'static str {
    match name.split(['@', '_']).next().unwrap_or("") {
        "disp" => "m",
        "vel" => "m/s",
        "acc" => "m/s^2",
        "rate" => "rad/s",
        "rot" => "rad",
        _ => "",
    }
}

/// The `/topic` field `f` as `width` series over `t`.
fn columns(log: &Log, topic: &str, field: &str) -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
    let tp = log.topics.get(topic)?;
    let t = tp.get("t")?.numbers()?.to_vec();
    let LogColumn::Numbers { values, width } = tp.get(field)? else {
        return None;
    };
    let w = width.unwrap_or(1);
    let cols = (0..w)
        .map(|k| values.iter().skip(k).step_by(w).copied().collect())
        .collect();
    Some((t, cols))
}

fn time_histories(log: &Log, doc: &mut Doc) -> Result<()> {
    doc.body
        .push_str("<section id=\"time-histories\"><h2>Time histories</h2>\n");
    if let Some(name) = log.meta("dasfa", "scenario") {
        doc.body.push_str(&format!(
            "<p>Scenario <code>{}</code>, status {}.</p>\n",
            esc(name),
            esc(log.meta("result", "status").unwrap_or("?"))
        ));
    }
    let xyz = ["x", "y", "z"];
    let panel =
        |doc: &mut Doc, file: &str, title: &str, y: &str, series: Vec<Series>| -> Result<()> {
            if series.is_empty() {
                return Ok(());
            }
            doc.figure(
                file,
                &Chart {
                    title: title.into(),
                    x_label: "time [s]".into(),
                    y_label: y.into(),
                    log_x: false,
                    log_y: false,
                    series,
                },
            )
        };
    let vec3 = |topic: &str, field: &str, label: &str| -> Vec<Series> {
        columns(log, topic, field)
            .map(|(t, cols)| {
                cols.iter()
                    .enumerate()
                    .map(|(k, c)| {
                        Series::line(
                            format!("{label}_{}", xyz.get(k).unwrap_or(&"?")),
                            t.iter().copied().zip(c.iter().copied()).collect(),
                        )
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    // the attitude and, with the scenario's PD controller, its target
    // (`/target`: q_NT of the slew profile), dashed in the colour of its axis
    let mut attitude = vec3("/attitude", "rotation_vector_deg", "phi");
    let target = vec3("/target", "rotation_vector_deg", "target phi");
    let title = if target.is_empty() {
        "attitude (rotation vector of q_NB)"
    } else {
        "attitude (rotation vector of q_NB) and its target q_NT (dashed)"
    };
    for (k, mut s) in target.into_iter().enumerate() {
        s.style = Style::Dashed;
        s.color = Some(k);
        attitude.push(s);
    }
    panel(doc, "log-attitude", title, "angle [deg]", attitude)?;
    let error: Vec<Series> = columns(log, "/target", "error_angle_deg")
        .and_then(|(t, c)| {
            let c = c.into_iter().next()?;
            Some(vec![Series::line(
                "angle from q_NT to q_NB",
                t.into_iter().zip(c).collect(),
            )])
        })
        .unwrap_or_default();
    panel(
        doc,
        "log-attitude-error",
        "attitude error (the controller's q_e = q_T^-1 q_NB)",
        "angle [deg]",
        error,
    )?;
    panel(
        doc,
        "log-rates",
        "body rates omega_NB in B",
        "rate [deg/s]",
        vec3("/rates", "omega_deg_s", "omega"),
    )?;
    panel(
        doc,
        "log-control-torque",
        "control torque in B",
        "torque [N m]",
        vec3("/inputs", "control_torque", "tau"),
    )?;
    // per hinge: angle and drive torque
    let hinge_fields = |suffix: &str| -> Vec<Series> {
        let Some(tp) = log.topics.get("/hinges") else {
            return Vec::new();
        };
        let names: Vec<String> = tp
            .keys()
            .filter_map(|k| k.strip_suffix(suffix).map(str::to_string))
            .collect();
        names
            .iter()
            .filter_map(|n| {
                let (t, c) = columns(log, "/hinges", &format!("{n}{suffix}"))?;
                Some(Series::line(
                    n.clone(),
                    t.into_iter().zip(c.into_iter().next()?).collect(),
                ))
            })
            .collect()
    };
    panel(
        doc,
        "log-hinge-angles",
        "hinge angles",
        "angle [deg]",
        hinge_fields(".angle_deg"),
    )?;
    panel(
        doc,
        "log-hinge-torques",
        "hinge drive torques",
        "torque [N m]",
        hinge_fields(".drive_torque"),
    )?;
    // modal coordinates, the first few per component
    if let Some(tp) = log.topics.get("/modes") {
        let comps: Vec<String> = tp
            .keys()
            .filter_map(|k| k.strip_suffix(".eta").map(str::to_string))
            .collect();
        for c in comps {
            let Some((t, cols)) = columns(log, "/modes", &format!("{c}.eta")) else {
                continue;
            };
            let series = cols
                .iter()
                .take(MAX_LOG_MODES)
                .enumerate()
                .map(|(k, v)| {
                    Series::line(
                        format!("eta_{}", k + 1),
                        t.iter().copied().zip(v.iter().copied()).collect(),
                    )
                })
                .collect();
            panel(
                doc,
                &format!("log-modes-{}", slugify(&c)),
                &format!(
                    "{c}: modal coordinates (first {})",
                    cols.len().min(MAX_LOG_MODES)
                ),
                "eta [kg^0.5 m]",
                series,
            )?;
        }
    }
    if let Some(tp) = log.topics.get("/nodes") {
        for n in tp.keys().filter(|k| *k != "t") {
            let s = vec3("/nodes", n, n.split('@').next().unwrap_or(n));
            panel(
                doc,
                &format!("log-node-{}", slugify(n)),
                &format!("node output {n} (B)"),
                &format!("{} [{}]", n.split('@').next().unwrap_or(n), node_unit(n)),
                s,
            )?;
        }
    }
    let energy: Vec<Series> = ["kinetic", "potential", "total"]
        .iter()
        .filter_map(|f| {
            let (t, c) = columns(log, "/energy", f)?;
            Some(Series::line(
                *f,
                t.into_iter().zip(c.into_iter().next()?).collect(),
            ))
        })
        .collect();
    panel(doc, "log-energy", "energy", "energy [J]", energy)?;
    doc.body.push_str("</section>\n");
    Ok(())
}

/// The whole report of `study` at the build angles with `overrides`, the
/// time histories of the MCAP log at `log` when given (read here), as both
/// fronts make it (`dasfa report`, Python's `Model.report`).
pub fn study_report(
    study: &Study,
    overrides: &[AngleOverride],
    log: Option<&std::path::Path>,
    model_label: &str,
) -> Result<ReportDocument> {
    let log = log.map(crate::io::mcap_log::read_log).transpose()?;
    let built = study.build(overrides)?;
    report_html(study, &built, overrides, log.as_ref(), model_label)
}

/// Write `doc` to `html` and, with `figures`, each plot to `figures/NAME.svg`,
/// all renamed into place together (nothing is left half-written).
pub fn write_report(
    doc: &ReportDocument,
    html: &std::path::Path,
    figures: Option<&std::path::Path>,
) -> Result<()> {
    let mut out = crate::io::OutputSet::new();
    out.write_bytes(html, doc.html.as_bytes())?;
    if let Some(dir) = figures {
        for (name, svg) in &doc.figures {
            out.write_bytes(&dir.join(name), svg.as_bytes())?;
        }
    }
    out.commit()
}
