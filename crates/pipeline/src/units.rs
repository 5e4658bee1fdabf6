//! Quantities with units in configuration files.
//!
//! A scalar is a number in SI units (m, rad) or a string "value unit" with
//! unit one of m, mm, um (µm), rad, mrad, urad (µrad), deg. A vector is a
//! list of such scalars or one string of numbers followed by one unit,
//! e.g. "800 300 -300 mm". A number without a unit is SI (m or rad); the
//! plan notes an angle above 2π written that way, which is almost always
//! degrees meant.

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

fn unit(name: &str) -> Option<(f64, Dimension)> {
    Some(match name {
        "m" => (1.0, Dimension::Length),
        "mm" => (1e-3, Dimension::Length),
        "um" | "µm" => (1e-6, Dimension::Length),
        "rad" => (1.0, Dimension::Angle),
        "mrad" => (1e-3, Dimension::Angle),
        "urad" | "µrad" => (1e-6, Dimension::Angle),
        "deg" => (std::f64::consts::PI / 180.0, Dimension::Angle),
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
    pub fn get(&self, want: Dimension) -> Result<f64, String> {
        if let Some(d) = self.dimension {
            if d != want {
                return Err(format!("expected {}, got {}", want.name(), d.name()));
            }
        }
        if !self.si.is_finite() {
            return Err(format!("{} is not a finite number", self.written));
        }
        if self.si.abs() > MAX_QUANTITY {
            return Err(format!(
                "{:e} is implausibly large (more than {MAX_QUANTITY:e} m or rad)",
                self.written
            ));
        }
        Ok(self.si)
    }

    /// Whether the value was written without a unit.
    pub fn unitless(&self) -> bool {
        self.dimension.is_none()
    }
}

/// Largest magnitude (SI: m, rad) a configuration quantity may have, as for
/// URDF numbers: anything larger is a unit mistake or garbage.
pub const MAX_QUANTITY: f64 = 1.0e6;

fn parse_scalar(text: &str) -> Result<Quantity, String> {
    let mut words = text.split_whitespace();
    let value = words.next().ok_or("empty quantity")?;
    let value: f64 = value
        .parse()
        .map_err(|_| format!("\"{value}\" is not a number"))?;
    match (words.next(), words.next()) {
        (None, _) => Ok(Quantity {
            si: value,
            dimension: None,
            written: value,
        }),
        (Some(u), None) => {
            let (factor, dimension) = unit(u).ok_or_else(|| {
                format!("unknown unit \"{u}\" (use m, mm, um, rad, mrad, urad, deg)")
            })?;
            Ok(Quantity {
                si: value * factor,
                dimension: Some(dimension),
                written: value,
            })
        }
        _ => Err(format!("\"{text}\": expected a number and one unit")),
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawScalar {
    Number(f64),
    Text(String),
}

impl<'de> Deserialize<'de> for Quantity {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        match RawScalar::deserialize(d)? {
            RawScalar::Number(v) => Ok(Quantity {
                si: v,
                dimension: None,
                written: v,
            }),
            RawScalar::Text(t) => parse_scalar(&t).map_err(serde::de::Error::custom),
        }
    }
}

/// A 3-vector of quantities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vector3Q(pub [Quantity; 3]);

impl Vector3Q {
    /// The vector in SI units, each component of dimension `want`.
    pub fn get(&self, want: Dimension) -> Result<[f64; 3], String> {
        let mut out = [0.0; 3];
        for (o, q) in out.iter_mut().zip(&self.0) {
            *o = q.get(want)?;
        }
        Ok(out)
    }
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawVector {
    List(Vec<Quantity>),
    Text(String),
}

impl<'de> Deserialize<'de> for Vector3Q {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let items: Vec<Quantity> = match RawVector::deserialize(d)? {
            RawVector::List(v) => v,
            RawVector::Text(t) => {
                let words: Vec<&str> = t.split_whitespace().collect();
                let (numbers, unit_word) = match words.split_last() {
                    Some((last, rest)) if last.parse::<f64>().is_err() => (rest, Some(*last)),
                    _ => (&words[..], None),
                };
                numbers
                    .iter()
                    .map(|n| parse_scalar(&format!("{n} {}", unit_word.unwrap_or(""))))
                    .collect::<Result<_, _>>()
                    .map_err(serde::de::Error::custom)?
            }
        };
        let items: [Quantity; 3] = items.try_into().map_err(|v: Vec<Quantity>| {
            serde::de::Error::custom(format!("expected 3 components, found {}", v.len()))
        })?;
        Ok(Vector3Q(items))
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
            .contains("expected an angle"));
        assert!(serde_yaml::from_str::<Quantity>("2 furlong").is_err());
        let v: Vector3Q = serde_yaml::from_str("\"800 300 -300 mm\"").unwrap();
        let v = v.get(Dimension::Length).unwrap();
        assert!((v[0] - 0.8).abs() < 1e-15 && (v[2] + 0.3).abs() < 1e-15);
        let v: Vector3Q = serde_yaml::from_str("[0.1, 50 mm, 0]").unwrap();
        assert!((v.get(Dimension::Length).unwrap()[1] - 0.05).abs() < 1e-15);
        assert!(serde_yaml::from_str::<Vector3Q>("[1, 2]").is_err());
    }
}
