//! Unit systems. dasfa is SI inside (m, kg, s, rad); files in other units are
//! converted once, at ingestion, with the factors defined here.

use std::fmt;
use std::str::FromStr;

/// A length unit of an input file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// metre
    Metre,
    /// millimetre
    Millimetre,
    /// centimetre
    Centimetre,
    /// inch
    Inch,
    /// foot
    Foot,
}

/// A mass unit of an input file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MassUnit {
    /// kilogram
    Kilogram,
    /// tonne (Mg), the mass unit of mm/t/s NASTRAN decks
    Tonne,
    /// gram
    Gram,
    /// pound mass
    PoundMass,
    /// slug (lbf s^2 / ft)
    Slug,
    /// slinch (lbf s^2 / in), the mass unit of in/lbf/s decks
    Slinch,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn to_si(self) -> f64 {
        match self {
            LengthUnit::Metre => 1.0,
            LengthUnit::Millimetre => 1e-3,
            LengthUnit::Centimetre => 1e-2,
            LengthUnit::Inch => 0.0254,
            LengthUnit::Foot => 0.3048,
        }
    }

    /// The names accepted in files (case-insensitive), each unit with its aliases.
    pub const NAMES: &'static str = "m (metre, meter), mm (millimetre, millimeter), cm (centimetre, centimeter), in (inch), ft (foot, feet)";
}

impl MassUnit {
    /// Kilograms per unit.
    pub fn to_si(self) -> f64 {
        match self {
            MassUnit::Kilogram => 1.0,
            MassUnit::Tonne => 1000.0,
            MassUnit::Gram => 1e-3,
            MassUnit::PoundMass => 0.453_592_37,
            MassUnit::Slug => 14.593_902_937_206_364,
            MassUnit::Slinch => 175.126_835_246_476_37,
        }
    }

    /// The names accepted in files (case-insensitive), each unit with its aliases.
    pub const NAMES: &'static str = "kg (kilogram), t (tonne, ton_metric), g (gram), lbm (lb, pound), slug, slinch (lbf*s^2/in, lbf-s2/in)";
}

/// Every length name accepted (lower case; matched case-insensitively).
/// [`LengthUnit::NAMES`] lists each of them (a test checks).
pub const LENGTH_ALIASES: &[(&str, LengthUnit)] = &[
    ("m", LengthUnit::Metre),
    ("metre", LengthUnit::Metre),
    ("meter", LengthUnit::Metre),
    ("mm", LengthUnit::Millimetre),
    ("millimetre", LengthUnit::Millimetre),
    ("millimeter", LengthUnit::Millimetre),
    ("cm", LengthUnit::Centimetre),
    ("centimetre", LengthUnit::Centimetre),
    ("centimeter", LengthUnit::Centimetre),
    ("in", LengthUnit::Inch),
    ("inch", LengthUnit::Inch),
    ("ft", LengthUnit::Foot),
    ("foot", LengthUnit::Foot),
    ("feet", LengthUnit::Foot),
];

/// Every mass name accepted (lower case; matched case-insensitively).
/// [`MassUnit::NAMES`] lists each of them (a test checks).
pub const MASS_ALIASES: &[(&str, MassUnit)] = &[
    ("kg", MassUnit::Kilogram),
    ("kilogram", MassUnit::Kilogram),
    ("t", MassUnit::Tonne),
    ("tonne", MassUnit::Tonne),
    ("ton_metric", MassUnit::Tonne),
    ("g", MassUnit::Gram),
    ("gram", MassUnit::Gram),
    ("lbm", MassUnit::PoundMass),
    ("lb", MassUnit::PoundMass),
    ("pound", MassUnit::PoundMass),
    ("slug", MassUnit::Slug),
    ("slinch", MassUnit::Slinch),
    ("lbf*s^2/in", MassUnit::Slinch),
    ("lbf-s2/in", MassUnit::Slinch),
];

impl FromStr for LengthUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let k = s.trim().to_ascii_lowercase();
        LENGTH_ALIASES
            .iter()
            .find(|(name, _)| *name == k)
            .map(|(_, u)| *u)
            .ok_or_else(|| {
                format!(
                    "unknown length unit `{s}`; expected one of {}",
                    LengthUnit::NAMES
                )
            })
    }
}

impl FromStr for MassUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let k = s.trim().to_ascii_lowercase();
        if k == "mg" {
            // Case-insensitive names cannot tell megagram from milligram.
            return Err(format!(
                "`{s}` is ambiguous (Mg = tonne, mg = milligram, and unit names are case-insensitive): write `t` for tonnes; expected one of {}",
                MassUnit::NAMES
            ));
        }
        MASS_ALIASES
            .iter()
            .find(|(name, _)| *name == k)
            .map(|(_, u)| *u)
            .ok_or_else(|| {
                format!(
                    "unknown mass unit `{s}`; expected one of {}",
                    MassUnit::NAMES
                )
            })
    }
}

impl fmt::Display for LengthUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LengthUnit::Metre => "m",
            LengthUnit::Millimetre => "mm",
            LengthUnit::Centimetre => "cm",
            LengthUnit::Inch => "in",
            LengthUnit::Foot => "ft",
        })
    }
}

impl fmt::Display for MassUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MassUnit::Kilogram => "kg",
            MassUnit::Tonne => "t",
            MassUnit::Gram => "g",
            MassUnit::PoundMass => "lbm",
            MassUnit::Slug => "slug",
            MassUnit::Slinch => "slinch",
        })
    }
}

/// The units of one input file (time is always seconds, angles radians
/// unless a key says `_deg`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitSystem {
    /// Length unit.
    pub length: LengthUnit,
    /// Mass unit.
    pub mass: MassUnit,
    /// Extra factor on every mass (NASTRAN `PARAM,WTMASS`), dimensionless; 1 otherwise.
    pub wtmass: f64,
}

impl Default for UnitSystem {
    fn default() -> Self {
        UnitSystem::SI
    }
}

impl UnitSystem {
    /// m / kg / s.
    pub const SI: UnitSystem = UnitSystem {
        length: LengthUnit::Metre,
        mass: MassUnit::Kilogram,
        wtmass: 1.0,
    };

    /// Metres per file length unit.
    pub fn length_factor(&self) -> f64 {
        self.length.to_si()
    }

    /// Kilograms per file mass unit (including WTMASS).
    pub fn mass_factor(&self) -> f64 {
        self.mass.to_si() * self.wtmass
    }

    /// Factor from file rotary inertia (mass * length^2) to kg m^2.
    pub fn inertia_factor(&self) -> f64 {
        self.mass_factor() * self.length_factor().powi(2)
    }

    /// True when no conversion is needed.
    pub fn is_si(&self) -> bool {
        self.length_factor() == 1.0 && self.mass_factor() == 1.0
    }
}

impl fmt::Display for UnitSystem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}/s", self.length, self.mass)?;
        if self.wtmass != 1.0 {
            write!(f, " (WTMASS {})", self.wtmass)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names of a `NAMES` list: `m (metre, meter), mm (...)` -> m, metre, meter, mm, ...
    fn listed(names: &str) -> Vec<String> {
        names
            .split([',', '(', ')'])
            .map(|w| w.trim().to_string())
            .filter(|w| !w.is_empty())
            .collect()
    }

    #[test]
    fn every_accepted_unit_name_is_documented_in_names_and_parses() {
        let l = listed(LengthUnit::NAMES);
        for (name, u) in LENGTH_ALIASES {
            assert!(l.iter().any(|w| w == name), "{name} not in NAMES");
            assert_eq!(name.parse::<LengthUnit>().unwrap(), *u);
            assert_eq!(name.to_ascii_uppercase().parse::<LengthUnit>().unwrap(), *u);
        }
        for w in &l {
            assert!(w.parse::<LengthUnit>().is_ok(), "NAMES lists {w}");
        }
        let m = listed(MassUnit::NAMES);
        for (name, u) in MASS_ALIASES {
            assert!(m.iter().any(|w| w == name), "{name} not in NAMES");
            assert_eq!(name.parse::<MassUnit>().unwrap(), *u);
        }
        for w in &m {
            assert!(w.parse::<MassUnit>().is_ok(), "NAMES lists {w}");
        }
        // the undocumented-alias regression: `meter` is accepted and listed
        assert!(LengthUnit::NAMES.contains("meter"));
    }

    #[test]
    fn mg_is_refused_as_ambiguous() {
        let e = "Mg".parse::<MassUnit>().unwrap_err();
        assert!(
            e.starts_with("`Mg` is ambiguous (Mg = tonne, mg = milligram"),
            "{e}"
        );
        assert!("mg".parse::<MassUnit>().is_err());
        assert!("furlong"
            .parse::<LengthUnit>()
            .unwrap_err()
            .contains("expected one of m (metre, meter), mm"));
    }
}
