//! A robot written back as a robot file: what [`crate::parse`] reads to
//! the same robot, bit for bit (edited or fitted numbers saved as a new
//! robot).

use std::fmt::Write as _;

use ballbot_core::BallbotParams;

use crate::robot::{Robot, ZENITH};
use crate::units;

/// `x` as a TOML float that reads back to the same bits: Rust's shortest
/// round-trip form (`0.1`, `1e-7`, `120.0`), TOML's words for the rest.
fn float(x: f64) -> String {
    if x.is_nan() {
        "nan".to_owned()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        format!("{x:?}")
    }
}

/// `s` as a TOML basic string.
fn string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

impl Robot {
    /// The robot file of this robot (format: `robots/README.md`): angles in
    /// degrees, each the shortest that reads back to the same radians, the
    /// parameters in the table's order with their units as comments.
    pub fn to_toml(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "name = {}", string(&self.name));
        let _ = writeln!(s, "description = {}", string(&self.description));
        let _ = writeln!(s, "source = {}", string(&self.source));
        let azimuths: Vec<String> = self.azimuths.iter().map(|a| float(units::degrees(*a))).collect();
        let _ = writeln!(s, "\n[wheels]\nazimuths_deg = [{}]", azimuths.join(", "));
        let _ = writeln!(s, "zenith_deg = {}", float(self.zenith_deg()));
        s.push_str("\n[params]\n");
        let table = BallbotParams::<f64>::NAMES.iter().zip(BallbotParams::<f64>::UNITS).zip(self.scalars);
        for ((name, unit), value) in table.filter(|((name, _), _)| **name != ZENITH) {
            let _ = writeln!(s, "{name} = {}  # {unit}", float(value));
        }
        let _ = writeln!(s, "\n[limits]\ntorque = {}  # N m", float(self.torque_limit));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strings_and_floats_are_toml_that_reads_back() {
        for text in ["plain", "quote \" and \\ back", "line\nbreak\ttab \u{1} é"] {
            let doc: toml::Table = toml::from_str(&format!("k = {}", string(text))).unwrap();
            assert_eq!(doc["k"].as_str(), Some(text));
        }
        for x in [0.1, 1e-7, 120.0, -0.0, 1.7976931348623157e308, 5e-324, f64::INFINITY, f64::NEG_INFINITY] {
            let doc: toml::Table = toml::from_str(&format!("k = {}", float(x))).unwrap();
            assert_eq!(doc["k"].as_float().map(f64::to_bits), Some(x.to_bits()), "{x}");
        }
        let doc: toml::Table = toml::from_str(&format!("k = {}", float(f64::NAN))).unwrap();
        assert!(doc["k"].as_float().is_some_and(f64::is_nan));
    }
}
