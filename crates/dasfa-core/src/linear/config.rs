//! The `[linear]` table of model.toml (`docs/linear.md`):
//!
//! ```toml
//! [linear]
//! angles = { array_py = 30.0 }          # hinge angles, degrees (default: the model's)
//! translation = "eliminate"             # or "keep"
//! inputs = ["torque", { kind = "force", node = "array_py:106" }]
//! outputs = ["attitude", "rate", "rate@truss_module:120", "modes"]
//! ```

use super::{InputSpec, LinearOptions, OutputSpec, Translation};
use crate::error::{Error, Result};
use crate::model::{Spacecraft, SpecOrigin};

/// The parsed `[linear]` table.
#[derive(Debug, Clone)]
pub struct LinearConfig {
    /// Hinge angle overrides `(appendage, angle in rad)`.
    pub angles: Vec<(String, f64)>,
    /// Inputs, outputs and translation.
    pub options: LinearOptions,
}

impl Default for LinearConfig {
    fn default() -> Self {
        LinearConfig {
            angles: vec![],
            options: LinearOptions {
                inputs: vec![InputSpec::parse("torque").unwrap_or(InputSpec {
                    kind: super::InputKind::Torque,
                    axes: vec![0, 1, 2],
                })],
                outputs: vec![
                    OutputSpec {
                        kind: super::OutputKind::Attitude,
                        axes: vec![0, 1, 2],
                    },
                    OutputSpec {
                        kind: super::OutputKind::Rate,
                        axes: vec![0, 1, 2],
                    },
                ],
                translation: Translation::Eliminate,
            },
        }
    }
}

impl LinearConfig {
    /// Read the `[linear]` table of a model (the defaults when absent);
    /// `origin` places errors (file and line of the key).
    pub fn from_table(table: Option<&toml::Table>, origin: &SpecOrigin) -> Result<LinearConfig> {
        let mut cfg = LinearConfig::default();
        let Some(t) = table else { return Ok(cfg) };
        let err = |key: String, message: String| origin.locate(Error::spec(key, message));
        for (k, v) in t {
            match k.as_str() {
                "angles" => {
                    let a = v.as_table().ok_or_else(|| {
                        err(
                            "linear.angles".into(),
                            "expected a table { NAME = DEGREES }".into(),
                        )
                    })?;
                    for (name, d) in a {
                        let deg = d
                            .as_float()
                            .or_else(|| d.as_integer().map(|i| i as f64))
                            .filter(|x| x.is_finite())
                            .ok_or_else(|| {
                                err(
                                    format!("linear.angles.{name}"),
                                    "expected a number of degrees".into(),
                                )
                            })?;
                        cfg.angles.push((name.clone(), deg.to_radians()));
                    }
                }
                "translation" | "inputs" | "outputs" => {
                    apply_channel_key(&mut cfg.options, k, v, &|key, msg| {
                        err(format!("linear.{key}"), msg)
                    })?;
                }
                _ => {
                    return Err(err(
                        format!("linear.{k}"),
                        "unknown key; expected angles, translation, inputs, outputs".into(),
                    ))
                }
            }
        }
        Ok(cfg)
    }

    /// The hinge angles to linearise at, rad: the model's, with the overrides.
    pub fn angles_for(&self, sc: &Spacecraft) -> Result<Vec<f64>> {
        let mut a = sc.default_angles();
        for (name, t) in &self.angles {
            let i = sc.appendage_index(name).ok_or_else(|| {
                Error::invalid("linear.angles", format!("no appendage named `{name}`"))
            })?;
            a[i] = *t;
        }
        Ok(a)
    }
}

/// Apply one `translation`, `inputs` or `outputs` key of a model.toml table
/// (`[linear]`, `[reduction]`) to `options`; `err(key, message)` makes the
/// error for `key` (`inputs[2]`, relative to the table). Returns false, with
/// `options` untouched, for any other key.
pub fn apply_channel_key(
    options: &mut LinearOptions,
    k: &str,
    v: &toml::Value,
    err: &dyn Fn(&str, String) -> Error,
) -> Result<bool> {
    match k {
        "translation" => {
            let s = v
                .as_str()
                .ok_or_else(|| err(k, "expected \"keep\" or \"eliminate\"".into()))?;
            options.translation = Translation::parse(s).map_err(|e| err(k, e.to_string()))?;
        }
        "inputs" | "outputs" => {
            let arr = v
                .as_array()
                .ok_or_else(|| err(k, "expected an array of channel names or tables".into()))?;
            if k == "inputs" {
                options.inputs.clear();
            } else {
                options.outputs.clear();
            }
            for (i, x) in arr.iter().enumerate() {
                let key = format!("{k}[{i}]");
                if k == "inputs" {
                    options
                        .inputs
                        .push(InputSpec::from_toml(x, &key).map_err(|e| err(&key, e.to_string()))?);
                } else {
                    options.outputs.push(
                        OutputSpec::from_toml(x, &key).map_err(|e| err(&key, e.to_string()))?,
                    );
                }
            }
        }
        _ => return Ok(false),
    }
    Ok(true)
}
