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

    /// The names accepted in files.
    pub const NAMES: &'static str = "m, mm, cm, in, ft";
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

    /// The names accepted in files.
    pub const NAMES: &'static str = "kg, t (tonne), g, lbm, slug, slinch (lbf*s^2/in)";
}

impl FromStr for LengthUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "m" | "metre" | "meter" => LengthUnit::Metre,
            "mm" | "millimetre" | "millimeter" => LengthUnit::Millimetre,
            "cm" | "centimetre" | "centimeter" => LengthUnit::Centimetre,
            "in" | "inch" => LengthUnit::Inch,
            "ft" | "foot" | "feet" => LengthUnit::Foot,
            _ => {
                return Err(format!(
                    "unknown length unit `{s}`; expected one of {}",
                    LengthUnit::NAMES
                ))
            }
        })
    }
}

impl FromStr for MassUnit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "kg" | "kilogram" => MassUnit::Kilogram,
            "t" | "tonne" | "mg" | "ton_metric" => MassUnit::Tonne,
            "g" | "gram" => MassUnit::Gram,
            "lbm" | "lb" | "pound" => MassUnit::PoundMass,
            "slug" => MassUnit::Slug,
            "slinch" | "lbf*s^2/in" | "lbf-s2/in" => MassUnit::Slinch,
            _ => {
                return Err(format!(
                    "unknown mass unit `{s}`; expected one of {}",
                    MassUnit::NAMES
                ))
            }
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
