//! The command-line phase function specifications (`hg:g=0.8`, `mie:radius=1um:…`, …).

use std::path::Path;

use super::mie::{MieError, MieParticle, MieTable};
use super::tabulated::{PhaseTable, PhaseTableError};
use super::{PhaseFunction, analytic};

/// Why a phase function specification (or a directly built [`PhaseFunction`]) is rejected.
/// Each message names the kind and the offending field.
#[derive(Debug, thiserror::Error)]
pub enum PhaseSpecError {
    /// Nothing was given.
    #[error("empty phase function specification (expected e.g. `hg:g=0.8`)")]
    Empty,
    /// The part before the first `:` is not a known kind.
    #[error(
        "unknown phase function `{kind}` (expected rayleigh, hg, dhg, schlick, cornette, hazy, murky, mie or table)"
    )]
    UnknownKind {
        /// What was given.
        kind: String,
    },
    /// A `:`-separated item is not `field=value`.
    #[error("{kind}: `{item}` is not a `field=value` pair")]
    Malformed {
        /// The phase function kind.
        kind: &'static str,
        /// The item as given.
        item: String,
    },
    /// A field this kind does not take.
    #[error("{kind}: unknown field `{field}` (expected {expected})")]
    UnknownField {
        /// The phase function kind.
        kind: &'static str,
        /// The field as given.
        field: String,
        /// The fields this kind takes.
        expected: &'static str,
    },
    /// A field given more than once.
    #[error("{kind}: field `{field}` is given twice")]
    DuplicateField {
        /// The phase function kind.
        kind: &'static str,
        /// The field.
        field: String,
    },
    /// A required field is absent.
    #[error("{kind}: missing field `{field}`")]
    MissingField {
        /// The phase function kind.
        kind: &'static str,
        /// The field.
        field: &'static str,
    },
    /// A field's value is not a finite number.
    #[error("{kind}: field `{field}` = `{value}` is not a finite number")]
    BadNumber {
        /// The phase function kind.
        kind: &'static str,
        /// The field.
        field: &'static str,
        /// The value as given.
        value: String,
    },
    /// A field's value is outside its domain.
    #[error("{kind}: field `{field}` = {value} is out of range (expected {expected})")]
    OutOfRange {
        /// The phase function kind.
        kind: &'static str,
        /// The field.
        field: &'static str,
        /// The value.
        value: f64,
        /// The domain.
        expected: &'static str,
    },
    /// A length without a known unit.
    #[error("{kind}: field `{field}` = `{value}` needs a length unit (nm, um, µm, mm or m)")]
    BadUnit {
        /// The phase function kind.
        kind: &'static str,
        /// The field.
        field: &'static str,
        /// The value as given.
        value: String,
    },
    /// Fields that exclude each other.
    #[error("{kind}: give either `{first}` or `{second}`, not both")]
    Conflict {
        /// The phase function kind.
        kind: &'static str,
        /// One field.
        first: &'static str,
        /// The other.
        second: &'static str,
    },
    /// `table:` without a path.
    #[error("table: missing path (expected `table:PATH`)")]
    MissingPath,
    /// The Mie problem cannot be solved.
    #[error("mie: {0}")]
    Mie(#[from] MieError),
    /// The table file cannot be read.
    #[error("table: {0}")]
    Table(#[from] PhaseTableError),
}

/// The `field=value` items of one specification, checked against the fields a kind takes.
pub(crate) struct Fields<'a> {
    kind: &'static str,
    items: Vec<(&'a str, &'a str)>,
}

impl<'a> Fields<'a> {
    pub(crate) fn new(
        kind: &'static str,
        rest: &'a str,
        allowed: &[&'static str],
        expected: &'static str,
    ) -> Result<Fields<'a>, PhaseSpecError> {
        let mut items: Vec<(&str, &str)> = Vec::new();
        for item in rest.split(':').map(str::trim).filter(|s| !s.is_empty()) {
            let Some((field, value)) = item.split_once('=') else {
                return Err(PhaseSpecError::Malformed {
                    kind,
                    item: item.to_string(),
                });
            };
            let (field, value) = (field.trim(), value.trim());
            if !allowed.contains(&field) {
                return Err(PhaseSpecError::UnknownField {
                    kind,
                    field: field.to_string(),
                    expected,
                });
            }
            if items.iter().any(|(f, _)| *f == field) {
                return Err(PhaseSpecError::DuplicateField {
                    kind,
                    field: field.to_string(),
                });
            }
            items.push((field, value));
        }
        Ok(Fields { kind, items })
    }

    pub(crate) fn raw(&self, field: &'static str) -> Option<&'a str> {
        self.items
            .iter()
            .find(|(f, _)| *f == field)
            .map(|(_, v)| *v)
    }

    pub(crate) fn number(&self, field: &'static str) -> Result<Option<f64>, PhaseSpecError> {
        let Some(v) = self.raw(field) else {
            return Ok(None);
        };
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(PhaseSpecError::BadNumber {
                kind: self.kind,
                field,
                value: v.to_string(),
            }),
        }
    }

    pub(crate) fn required(&self, field: &'static str) -> Result<f64, PhaseSpecError> {
        self.number(field)?.ok_or(PhaseSpecError::MissingField {
            kind: self.kind,
            field,
        })
    }

    /// A length with a unit suffix, in metres.
    pub(crate) fn length_m(&self, field: &'static str) -> Result<f64, PhaseSpecError> {
        let v = self.raw(field).ok_or(PhaseSpecError::MissingField {
            kind: self.kind,
            field,
        })?;
        let bad_unit = || PhaseSpecError::BadUnit {
            kind: self.kind,
            field,
            value: v.to_string(),
        };
        let split = v
            .find(|c: char| c.is_alphabetic() && c != 'e' && c != 'E')
            .ok_or_else(bad_unit)?;
        let (num, unit) = v.split_at(split);
        let scale = match unit.trim() {
            "nm" => 1e-9,
            "um" | "µm" | "μm" => 1e-6,
            "mm" => 1e-3,
            "m" => 1.0,
            _ => return Err(bad_unit()),
        };
        match num.trim().parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x * scale),
            _ => Err(PhaseSpecError::BadNumber {
                kind: self.kind,
                field,
                value: v.to_string(),
            }),
        }
    }
}

fn open_unit(kind: &'static str, field: &'static str, v: f64) -> Result<f64, PhaseSpecError> {
    if v > -1.0 && v < 1.0 {
        Ok(v)
    } else {
        Err(PhaseSpecError::OutOfRange {
            kind,
            field,
            value: v,
            expected: "-1 < value < 1",
        })
    }
}

pub(crate) fn positive(
    kind: &'static str,
    field: &'static str,
    v: f64,
) -> Result<f64, PhaseSpecError> {
    if v > 0.0 {
        Ok(v)
    } else {
        Err(PhaseSpecError::OutOfRange {
            kind,
            field,
            value: v,
            expected: "value > 0",
        })
    }
}

/// Checks the parameters of an already built phase function (the same rules as parsing).
pub(crate) fn validate(p: &PhaseFunction) -> Result<(), PhaseSpecError> {
    match *p {
        PhaseFunction::HenyeyGreenstein { g } => open_unit("hg", "g", g).map(drop),
        PhaseFunction::DoubleHg { g1, g2, w } => {
            open_unit("dhg", "g1", g1)?;
            open_unit("dhg", "g2", g2)?;
            if (0.0..=1.0).contains(&w) {
                Ok(())
            } else {
                Err(PhaseSpecError::OutOfRange {
                    kind: "dhg",
                    field: "w",
                    value: w,
                    expected: "0 <= w <= 1",
                })
            }
        }
        PhaseFunction::Schlick { k } => open_unit("schlick", "k", k).map(drop),
        PhaseFunction::CornetteShanks { g } => open_unit("cornette", "g", g).map(drop),
        PhaseFunction::Rayleigh
        | PhaseFunction::HazyMie
        | PhaseFunction::MurkyMie
        | PhaseFunction::Mie(_)
        | PhaseFunction::Tabulated(_) => Ok(()),
    }
}

/// See [`PhaseFunction::parse`].
/// The model names a phase-function specification starts with (`NAME` or `NAME:FIELDS`).
pub const MODELS: [&str; 9] = [
    "rayleigh", "hazy", "murky", "hg", "dhg", "schlick", "cornette", "mie", "table",
];

pub(crate) fn parse(spec: &str) -> Result<PhaseFunction, PhaseSpecError> {
    let spec = spec.trim();
    if spec.is_empty() {
        return Err(PhaseSpecError::Empty);
    }
    let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
    let kind = kind.trim();
    let p = match kind {
        "rayleigh" | "hazy" | "murky" => {
            let name = match kind {
                "rayleigh" => "rayleigh",
                "hazy" => "hazy",
                _ => "murky",
            };
            Fields::new(name, rest, &[], "no fields")?;
            match kind {
                "rayleigh" => PhaseFunction::Rayleigh,
                "hazy" => PhaseFunction::HazyMie,
                _ => PhaseFunction::MurkyMie,
            }
        }
        "hg" => {
            let f = Fields::new("hg", rest, &["g"], "`g`")?;
            PhaseFunction::HenyeyGreenstein {
                g: open_unit("hg", "g", f.required("g")?)?,
            }
        }
        "dhg" => {
            let f = Fields::new("dhg", rest, &["g1", "g2", "w"], "`g1`, `g2` and `w`")?;
            let g1 = open_unit("dhg", "g1", f.required("g1")?)?;
            let g2 = open_unit("dhg", "g2", f.required("g2")?)?;
            let w = f.required("w")?;
            let p = PhaseFunction::DoubleHg { g1, g2, w };
            validate(&p)?;
            p
        }
        "schlick" => {
            let f = Fields::new("schlick", rest, &["g", "k"], "`g` or `k`")?;
            let k = match (f.number("g")?, f.number("k")?) {
                (Some(_), Some(_)) => {
                    return Err(PhaseSpecError::Conflict {
                        kind: "schlick",
                        first: "g",
                        second: "k",
                    });
                }
                (Some(g), None) => {
                    if g.abs() >= analytic::SCHLICK_G_MAX {
                        return Err(PhaseSpecError::OutOfRange {
                            kind: "schlick",
                            field: "g",
                            value: g,
                            expected: "|g| < 0.938, where k = 1.55g - 0.55g^3 stays below 1; give k instead",
                        });
                    }
                    analytic::schlick_k_from_g(g)
                }
                (None, Some(k)) => open_unit("schlick", "k", k)?,
                (None, None) => {
                    return Err(PhaseSpecError::MissingField {
                        kind: "schlick",
                        field: "g",
                    });
                }
            };
            PhaseFunction::Schlick { k }
        }
        "cornette" => {
            let f = Fields::new("cornette", rest, &["g"], "`g`")?;
            PhaseFunction::CornetteShanks {
                g: open_unit("cornette", "g", f.required("g")?)?,
            }
        }
        "mie" => {
            let f = Fields::new(
                "mie",
                rest,
                &["radius", "n", "k", "lambda", "medium"],
                "`radius`, `n`, `k`, `lambda` and `medium`",
            )?;
            let particle = MieParticle {
                radius_um: positive("mie", "radius", f.length_m("radius")?)? * 1e6,
                n: positive("mie", "n", f.required("n")?)?,
                k: {
                    let k = f.number("k")?.unwrap_or(0.0);
                    if k < 0.0 {
                        return Err(PhaseSpecError::OutOfRange {
                            kind: "mie",
                            field: "k",
                            value: k,
                            expected: "k >= 0 (absorption index)",
                        });
                    }
                    k
                },
                lambda_nm: positive("mie", "lambda", f.length_m("lambda")?)? * 1e9,
                medium: positive("mie", "medium", f.number("medium")?.unwrap_or(1.0))?,
            };
            PhaseFunction::Mie(Box::new(MieTable::for_particle(particle)?))
        }
        "table" => {
            let path = rest.trim();
            if path.is_empty() {
                return Err(PhaseSpecError::MissingPath);
            }
            PhaseFunction::Tabulated(Box::new(PhaseTable::read(
                Path::new(path),
                &crate::file::Limits::default(),
            )?))
        }
        other => {
            return Err(PhaseSpecError::UnknownKind {
                kind: other.to_string(),
            });
        }
    };
    Ok(p)
}
