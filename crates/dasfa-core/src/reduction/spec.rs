//! The `[reduction]` table of model.toml.

use super::{Cut, Method, ReductionSpec};
use crate::error::{Error, Result};
use crate::linear::{apply_channel_key, LinearConfig, LinearOptions};
use crate::model::SpecOrigin;

const KEYS: [&str; 8] = [
    "method",
    "order",
    "tolerance",
    "cluster_tolerance",
    "residualize",
    "inputs",
    "outputs",
    "translation",
];

/// Validate the `[reduction]` table of a model; `origin` places errors
/// (file and line of the key).
pub fn parse_spec(table: &toml::Table, origin: &SpecOrigin) -> Result<ReductionSpec> {
    let err = |key: &str, msg: String| {
        if key.is_empty() {
            origin.locate(Error::spec("reduction", msg))
        } else {
            origin.locate(Error::spec(format!("reduction.{key}"), msg))
        }
    };
    for k in table.keys() {
        if !KEYS.contains(&k.as_str()) {
            return Err(err(
                k,
                format!("unknown key; expected one of {}", KEYS.join(", ")),
            ));
        }
    }
    let method = match table.get("method") {
        None => return Err(err("", "missing `method`: \"modal_cost\", \"balanced\", \"modal_balanced\" or \"subsystem_balanced\"".into())),
        Some(toml::Value::String(s)) => Method::from_name(s).ok_or_else(|| {
            err(
                "method",
                format!("`{s}`: expected \"modal_cost\", \"balanced\", \"modal_balanced\" or \"subsystem_balanced\""),
            )
        })?,
        Some(v) => return Err(err("method", format!("expected a string, found {}", v.type_str()))),
    };
    let cut = match (table.get("order"), table.get("tolerance")) {
        (Some(_), Some(_)) => return Err(err("tolerance", "give `order` or `tolerance`, not both".into())),
        (None, None) => return Err(err("", "give `order = N` (states of the reduced model) or `tolerance = 1e-3` (relative Hankel value)".into())),
        (Some(toml::Value::Integer(n)), None) => {
            if *n < 0 {
                return Err(err("order", format!("is {n}, expected a number of states >= 0")));
            }
            Cut::Order(*n as usize)
        }
        (Some(v), None) => return Err(err("order", format!("expected an integer number of states, found {}", v.type_str()))),
        (None, Some(v)) => {
            let t = match v {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                _ => return Err(err("tolerance", format!("expected a number, found {}", v.type_str()))),
            };
            if !(t.is_finite() && t > 0.0 && t < 1.0) {
                return Err(err("tolerance", format!("is {t}, expected a relative value in (0, 1)")));
            }
            Cut::Tolerance(t)
        }
    };
    let cluster_tolerance = match table.get("cluster_tolerance") {
        None => None,
        Some(v) => {
            if method != Method::SubsystemBalanced {
                return Err(err(
                    "cluster_tolerance",
                    format!(
                        "is used only by method = \"subsystem_balanced\" (method is \"{}\")",
                        method.name()
                    ),
                ));
            }
            let t = match v {
                toml::Value::Float(f) => *f,
                toml::Value::Integer(i) => *i as f64,
                _ => {
                    return Err(err(
                        "cluster_tolerance",
                        format!("expected a number, found {}", v.type_str()),
                    ))
                }
            };
            if !(t.is_finite() && t >= 0.0) {
                return Err(err(
                    "cluster_tolerance",
                    format!("is {t}, expected a relative frequency gap >= 0 (e.g. 0.02)"),
                ));
            }
            Some(t)
        }
    };
    let residualize = match table.get("residualize") {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(v) => {
            return Err(err(
                "residualize",
                format!("expected true or false, found {}", v.type_str()),
            ))
        }
    };
    Ok(ReductionSpec {
        method,
        cut,
        cluster_tolerance,
        residualize,
    })
}

/// The channels the system-level reduction works on: the `inputs`,
/// `outputs` and `translation` keys of `[reduction]` (model file `path`), each
/// one absent taken from `[linear]`, and when that is absent too the default
/// (torque at `O` in; attitude and rate out; translation eliminated).
pub fn parse_options(
    reduction: Option<&toml::Table>,
    linear: Option<&toml::Table>,
    origin: &SpecOrigin,
) -> Result<LinearOptions> {
    let mut opts = LinearConfig::from_table(linear, origin)?.options;
    let Some(table) = reduction else {
        return Ok(opts);
    };
    for (k, v) in table {
        apply_channel_key(&mut opts, k, v, &|key, msg| {
            origin.locate(Error::spec(format!("reduction.{key}"), msg))
        })?;
    }
    Ok(opts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::TomlSpans;
    use std::path::Path;
    use std::sync::Arc;

    fn origin(text: &str) -> (SpecOrigin, toml::Table) {
        let (spans, doc) = TomlSpans::parse(Path::new("model.toml"), text).unwrap();
        (SpecOrigin::Toml(Arc::new(spans)), doc)
    }

    fn parse(s: &str) -> Result<ReductionSpec> {
        let text = format!("[model]\nname = \"x\"\n\n[reduction]\n{s}\n");
        let (o, doc) = origin(&text);
        let t = doc["reduction"].as_table().unwrap().clone();
        parse_spec(&t, &o)
    }

    #[test]
    fn valid_tables() {
        let s = parse("method = \"balanced\"\norder = 20\nresidualize = true").unwrap();
        assert_eq!(s.method, Method::Balanced);
        assert_eq!(s.cut, Cut::Order(20));
        assert!(s.residualize);
        let s =
            parse("method = \"subsystem_balanced\"\ntolerance = 1e-3\ncluster_tolerance = 0.02")
                .unwrap();
        assert_eq!(s.cut, Cut::Tolerance(1e-3));
        assert_eq!(s.cluster_tolerance, Some(0.02));
    }

    fn options(linear: &str, reduction: &str) -> Result<LinearOptions> {
        let text = format!(
            "[model]\nname = \"x\"\n\n[linear]\n{linear}\n\n[reduction]\nmethod = \"balanced\"\norder = 8\n{reduction}\n"
        );
        let (p, doc) = origin(&text);
        let t = |k: &str| doc[k].as_table().unwrap().clone();
        parse_spec(&t("reduction"), &p)?;
        parse_options(Some(&t("reduction")), Some(&t("linear")), &p)
    }

    #[test]
    fn channels_from_reduction_then_linear_then_default() {
        let names = |o: &LinearOptions| {
            (
                o.inputs.iter().map(|s| s.kind.clone()).collect::<Vec<_>>(),
                o.outputs.iter().map(|s| s.kind.clone()).collect::<Vec<_>>(),
            )
        };
        use crate::linear::{InputKind, OutputKind, Translation};
        let o = options(
            "inputs = [\"hinge_torque:a\"]\noutputs = [\"attitude\"]",
            "outputs = [\"disp@a:7\"]\ntranslation = \"keep\"",
        )
        .unwrap();
        let (i, out) = names(&o);
        assert_eq!(i, [InputKind::HingeTorque("a".into())]);
        assert_eq!(out, [OutputKind::NodeDisp("a:7".into())]);
        assert_eq!(o.translation, Translation::Keep);
        let o = options("translation = \"keep\"", "").unwrap();
        let (i, out) = names(&o);
        assert_eq!(i, [InputKind::Torque]);
        assert_eq!(out, [OutputKind::Attitude, OutputKind::Rate]);
        assert_eq!(o.translation, Translation::Keep);
        let o = parse_options(None, None, &SpecOrigin::Memory).unwrap();
        assert_eq!(names(&o).1, [OutputKind::Attitude, OutputKind::Rate]);
        assert_eq!(o.translation, Translation::Eliminate);
        let e = options(
            "",
            "inputs = [\"torque\"]\noutputs = [\"rate\", \"atitude\"]",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("reduction.outputs[1]") && e.contains("line 11") && e.contains("atitude"),
            "{e}"
        );
        // [linear]'s errors name their line too
        let e = options("inputs = [\"torq\"]", "").unwrap_err().to_string();
        assert!(
            e.contains("linear.inputs[0]") && e.contains("line 5") && e.contains("torq"),
            "{e}"
        );
        let e = options("", "translation = \"drop\"")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("reduction.translation") && e.contains("line 10"),
            "{e}"
        );
    }

    #[test]
    fn errors_name_key_and_line() {
        let msg = |s: &str| parse(s).unwrap_err().to_string();
        let e = msg("method = \"balanced\"\norder = 20\nordr = 3");
        assert!(
            e.contains("reduction.ordr") && e.contains("line 7") && e.contains("unknown key"),
            "{e}"
        );
        let e = msg("method = \"balance\"\norder = 20");
        assert!(
            e.contains("reduction.method") && e.contains("line 5") && e.contains("`balance`"),
            "{e}"
        );
        let e = msg("method = \"balanced\"");
        assert!(e.contains("order = N"), "{e}");
        let e = msg("method = \"balanced\"\norder = 2\ntolerance = 0.1");
        assert!(e.contains("not both"), "{e}");
        let e = msg("method = \"balanced\"\ntolerance = 2.0");
        assert!(
            e.contains("reduction.tolerance") && e.contains("(0, 1)"),
            "{e}"
        );
        let e = msg("method = \"balanced\"\norder = 4.5");
        assert!(
            e.contains("reduction.order") && e.contains("integer"),
            "{e}"
        );
        let e = msg("method = \"balanced\"\norder = 4\ncluster_tolerance = 0.02");
        assert!(e.contains("subsystem_balanced"), "{e}");
        let e = msg("method = \"balanced\"\norder = 4\nresidualize = \"yes\"");
        assert!(
            e.contains("reduction.residualize") && e.contains("true or false"),
            "{e}"
        );
    }
}
