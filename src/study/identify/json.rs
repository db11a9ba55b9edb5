//! f64 in the checkpoints' JSON with NaN and ±∞ kept: JSON has no such numbers (serde_json
//! writes them as `null`, which does not read back as f64), so they are written as the strings
//! `"NaN"`, `"inf"`, `"-inf"`; finite numbers stay numbers (exact with serde_json's
//! `float_roundtrip`). A metric of a short or failed run is often NaN.

use serde::de::{self, Visitor};
use serde::ser::SerializeSeq;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// One f64 as JSON.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.0;
        if v.is_finite() {
            s.serialize_f64(v)
        } else if v.is_nan() {
            s.serialize_str("NaN")
        } else if v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }
}

struct NumVisitor;

impl Visitor<'_> for NumVisitor {
    type Value = Num;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a number or \"NaN\", \"inf\", \"-inf\"")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
        Ok(Num(v))
    }

    #[allow(clippy::cast_precision_loss)]
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
        Ok(Num(v as f64))
    }

    #[allow(clippy::cast_precision_loss)]
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
        Ok(Num(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Num, E> {
        match v {
            "NaN" => Ok(Num(f64::NAN)),
            "inf" => Ok(Num(f64::INFINITY)),
            "-inf" => Ok(Num(f64::NEG_INFINITY)),
            _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
        }
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(NumVisitor)
    }
}

/// `#[serde(with = "num")]` for an f64 field.
pub mod num {
    use super::{Deserialize, Deserializer, Num, Serialize, Serializer};

    /// Serialises an f64 ([`Num`]).
    ///
    /// # Errors
    /// The serialiser's.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        Num(*v).serialize(s)
    }

    /// Deserialises an f64 ([`Num`]).
    ///
    /// # Errors
    /// The deserialiser's, or a string other than `NaN`, `inf`, `-inf`.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Num::deserialize(d).map(|n| n.0)
    }
}

/// `#[serde(with = "nums")]` for a `Vec<f64>` field.
pub mod nums {
    use super::{Deserialize, Deserializer, Num, SerializeSeq, Serializer};

    /// Serialises the numbers as a JSON array of [`Num`].
    ///
    /// # Errors
    /// The serialiser's.
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(v.len()))?;
        for x in v {
            seq.serialize_element(&Num(*x))?;
        }
        seq.end()
    }

    /// Deserialises a JSON array of [`Num`].
    ///
    /// # Errors
    /// The deserialiser's.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Num>::deserialize(d).map(|v| v.into_iter().map(|n| n.0).collect())
    }
}

/// `#[serde(with = "named")]` for a `Vec<(String, f64)>` field.
pub mod named {
    use super::{Deserialize, Deserializer, Num, SerializeSeq, Serializer};

    /// Serialises the pairs as `[name, Num]` arrays.
    ///
    /// # Errors
    /// The serialiser's.
    pub fn serialize<S: Serializer>(v: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(v.len()))?;
        for (k, x) in v {
            seq.serialize_element(&(k, Num(*x)))?;
        }
        seq.end()
    }

    /// Deserialises `[name, Num]` arrays.
    ///
    /// # Errors
    /// The deserialiser's.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<(String, f64)>, D::Error> {
        Vec::<(String, Num)>::deserialize(d).map(|v| v.into_iter().map(|(k, n)| (k, n.0)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_numbers_round_trip() {
        let v = [
            0.1,
            -2.5e-300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1.0 / 3.0,
        ];
        let json = serde_json::to_string(&v.iter().map(|x| Num(*x)).collect::<Vec<_>>()).unwrap();
        let back: Vec<Num> = serde_json::from_str(&json).unwrap();
        for (a, b) in v.iter().zip(&back) {
            assert_eq!(a.to_bits(), b.0.to_bits(), "{json}");
        }
        assert!(serde_json::from_str::<Num>("\"nan\"").is_err());
    }
}
