//! Quantities with units in configuration files.
//!
//! A scalar is a number in SI units (m, rad) or a string "value unit" with
//! unit one of m, mm, um (µm), rad, mrad, urad (µrad), deg. A vector is a
//! list of such scalars or one string of numbers followed by one unit,
//! e.g. "800 300 -300 mm". A number without a unit is SI (m or rad); the
//! set-up notes an angle above 2π written that way, which is almost always
//! degrees meant.

use std::fmt;

use serde::de::{self, SeqAccess, Visitor};
use serde::Deserialize;

/// What a quantity measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dimension {
    /// Metres.
    Length,
    /// Radians.
    Angle,
}

impl Dimension {
    /// "a length (m, mm, um)" or "an angle (rad, mrad, urad, deg)".
    pub fn name(self) -> &'static str {
        match self {
            Dimension::Length => "a length (m, mm, um)",
            Dimension::Angle => "an angle (rad, mrad, urad, deg)",
        }
    }
}

/// How a unit turns a value into SI: a multiplier, or a divisor for the
/// decimal prefixes (so that `700 mm` is exactly 0.7 m: 700 / 1000 rounds
/// correctly, 700 × 0.001 does not).
#[derive(Clone, Copy)]
enum Scale {
    Times(f64),
    Over(f64),
}

fn unit(name: &str) -> Option<(Scale, Dimension)> {
    Some(match name {
        "m" => (Scale::Times(1.0), Dimension::Length),
        "mm" => (Scale::Over(1e3), Dimension::Length),
        "um" | "µm" => (Scale::Over(1e6), Dimension::Length),
        "rad" => (Scale::Times(1.0), Dimension::Angle),
        "mrad" => (Scale::Over(1e3), Dimension::Angle),
        "urad" | "µrad" => (Scale::Over(1e6), Dimension::Angle),
        "deg" => (Scale::Times(std::f64::consts::PI / 180.0), Dimension::Angle),
        _ => return None,
    })
}

/// A number with an optional unit, converted to SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantity {
    /// Value in SI units (m, rad).
    pub si: f64,
    /// The unit's dimension, if a unit was written.
    pub dimension: Option<Dimension>,
    /// The value as written (for messages).
    pub written: f64,
}

impl Quantity {
    /// The value in SI units, checking that it is of dimension `want`,
    /// finite, and of a plausible size; the error says what is wrong.
    pub fn get(&self, want: Dimension) -> Result<f64, QuantityError> {
        if let Some(got) = self.dimension {
            if got != want {
                return Err(QuantityError::Dimension { want, got });
            }
        }
        if !self.si.is_finite() {
            return Err(QuantityError::NotFinite {
                written: self.written,
            });
        }
        if self.si.abs() > MAX_QUANTITY {
            return Err(QuantityError::TooLarge {
                written: self.written,
            });
        }
        Ok(self.si)
    }

    /// Whether the value was written without a unit.
    pub fn unitless(&self) -> bool {
        self.dimension.is_none()
    }

    /// A quantity as written on a command line: "0.02 mm" or "0.02mm".
    pub fn parse(text: &str) -> Result<Quantity, QuantityError> {
        let t = text.trim();
        let number = t.trim_end_matches(|c: char| c.is_alphabetic());
        let unit = &t[number.len()..];
        parse_scalar(&format!("{} {unit}", number.trim()))
    }
}

/// Largest magnitude (SI: m, rad) a configuration quantity may have, as for
/// URDF numbers: anything larger is a unit mistake or garbage.
pub const MAX_QUANTITY: f64 = 1.0e6;

/// What is wrong with a quantity.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum QuantityError {
    /// A unit of the other dimension.
    #[error("expected {}, got {}", want.name(), got.name())]
    Dimension {
        /// The dimension wanted.
        want: Dimension,
        /// The unit's.
        got: Dimension,
    },
    /// Not finite.
    #[error("{written} is not a finite number")]
    NotFinite {
        /// The value as written.
        written: f64,
    },
    /// Larger than any real quantity.
    #[error("{written:e} is implausibly large (more than {MAX_QUANTITY:e} m or rad)")]
    TooLarge {
        /// The value as written.
        written: f64,
    },
    /// Nothing written.
    #[error("empty quantity")]
    Empty,
    /// Not a number.
    #[error("\"{word}\" is not a number")]
    NotANumber {
        /// The word.
        word: String,
    },
    /// A unit robocal does not know.
    #[error("unknown unit \"{unit}\" in \"{text}\" (use m, mm, um, rad, mrad, urad, deg)")]
    UnknownUnit {
        /// The unit.
        unit: String,
        /// The quantity written.
        text: String,
    },
    /// More than a number and a unit.
    #[error("\"{text}\": expected a number and one unit")]
    Shape {
        /// The quantity written.
        text: String,
    },
    /// A vector of another length than 3.
    #[error("expected 3 components, found {found}")]
    Components {
        /// The components found.
        found: usize,
    },
}

fn parse_scalar(text: &str) -> Result<Quantity, QuantityError> {
    let mut words = text.split_whitespace();
    let value = words.next().ok_or(QuantityError::Empty)?;
    let value: f64 = value.parse().map_err(|_| QuantityError::NotANumber {
        word: value.to_string(),
    })?;
    match (words.next(), words.next()) {
        (None, _) => Ok(Quantity {
            si: value,
            dimension: None,
            written: value,
        }),
        (Some(u), None) => {
            let (scale, dimension) = unit(u).ok_or_else(|| QuantityError::UnknownUnit {
                unit: u.to_string(),
                text: text.to_string(),
            })?;
            let si = match scale {
                Scale::Times(f) => value * f,
                Scale::Over(d) => value / d,
            };
            Ok(Quantity {
                si,
                dimension: Some(dimension),
                written: value,
            })
        }
        _ => Err(QuantityError::Shape {
            text: text.to_string(),
        }),
    }
}

fn plain(v: f64) -> Quantity {
    Quantity {
        si: v,
        dimension: None,
        written: v,
    }
}

/// A scalar: a number, or a "value unit" string.
struct ScalarVisitor;

impl<'de> Visitor<'de> for ScalarVisitor {
    type Value = Quantity;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number (SI: m or rad) or a string \"value unit\" such as \"2 mm\"")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Quantity, E> {
        Ok(plain(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Quantity, E> {
        Ok(plain(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Quantity, E> {
        Ok(plain(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Quantity, E> {
        parse_scalar(v).map_err(E::custom)
    }
}

impl<'de> Deserialize<'de> for Quantity {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ScalarVisitor)
    }
}

/// A 3-vector of quantities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vector3Q(pub [Quantity; 3]);

impl Vector3Q {
    /// The vector in SI units, each component of dimension `want`.
    pub fn get(&self, want: Dimension) -> Result<[f64; 3], QuantityError> {
        let mut out = [0.0; 3];
        for (o, q) in out.iter_mut().zip(&self.0) {
            *o = q.get(want)?;
        }
        Ok(out)
    }
}

/// A 3-vector: a list of scalars, or one string of numbers and a unit.
struct VectorVisitor;

fn three<E: de::Error>(items: Vec<Quantity>) -> Result<Vector3Q, E> {
    let n = items.len();
    let items: [Quantity; 3] = items
        .try_into()
        .map_err(|_| E::custom(QuantityError::Components { found: n }))?;
    Ok(Vector3Q(items))
}

impl<'de> Visitor<'de> for VectorVisitor {
    type Value = Vector3Q;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(
            "3 components: a list such as [0.1, 20 mm, 0] or a string such as \"800 300 -300 mm\"",
        )
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vector3Q, A::Error> {
        let mut items = Vec::new();
        while let Some(q) = seq.next_element::<Quantity>()? {
            items.push(q);
        }
        three(items)
    }

    fn visit_str<E: de::Error>(self, t: &str) -> Result<Vector3Q, E> {
        let words: Vec<&str> = t.split_whitespace().collect();
        let (numbers, unit_word) = match words.split_last() {
            Some((last, rest)) if last.parse::<f64>().is_err() => (rest, Some(*last)),
            _ => (&words[..], None),
        };
        let items = numbers
            .iter()
            .map(|n| parse_scalar(&format!("{n} {}", unit_word.unwrap_or(""))))
            .collect::<Result<Vec<_>, _>>()
            .map_err(E::custom)?;
        three(items)
    }
}

impl<'de> Deserialize<'de> for Vector3Q {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(VectorVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_convert_to_si() {
        let q: Quantity = serde_yaml::from_str("3.1480 mrad").unwrap();
        assert!((q.get(Dimension::Angle).unwrap() - 3.148e-3).abs() < 1e-18);
        let q: Quantity = serde_yaml::from_str("90 deg").unwrap();
        assert!((q.si - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        let q: Quantity = serde_yaml::from_str("0.25").unwrap();
        assert_eq!(q.get(Dimension::Length).unwrap(), 0.25);
        assert!(q.unitless());
        let q: Quantity = serde_yaml::from_str("2 mm").unwrap();
        assert!(q
            .get(Dimension::Angle)
            .unwrap_err()
            .to_string()
            .contains("expected an angle"));
        assert!(serde_yaml::from_str::<Quantity>("2 furlong").is_err());
        let v: Vector3Q = serde_yaml::from_str("\"800 300 -300 mm\"").unwrap();
        let v = v.get(Dimension::Length).unwrap();
        assert!((v[0] - 0.8).abs() < 1e-15 && (v[2] + 0.3).abs() < 1e-15);
        let v: Vector3Q = serde_yaml::from_str("[0.1, 50 mm, 0]").unwrap();
        assert!((v.get(Dimension::Length).unwrap()[1] - 0.05).abs() < 1e-15);
        assert!(serde_yaml::from_str::<Vector3Q>("[1, 2]").is_err());
        // Decimal prefixes divide: 700 mm is the same f64 as 0.7.
        let q: Quantity = serde_yaml::from_str("700 mm").unwrap();
        assert_eq!(q.si, 0.7);
        let q: Quantity = serde_yaml::from_str("3.148 mrad").unwrap();
        assert_eq!(q.si, 0.003148);
        // What is wrong, in words.
        let e = serde_yaml::from_str::<Quantity>("[1, 2]")
            .unwrap_err()
            .to_string();
        assert!(e.contains("a number") && e.contains("2 mm"), "{e}");
        let e = serde_yaml::from_str::<Quantity>("1.5 mmm")
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"mmm\"") && e.contains("1.5 mmm"), "{e}");
    }
}
