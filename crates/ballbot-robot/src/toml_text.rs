//! Numbers and strings as TOML text that reads back exactly: what the robot
//! writer and the scenario overrides write.

use std::fmt::Write as _;

/// `x` as a TOML float that reads back to the same bits: Rust's shortest
/// round-trip form (`0.1`, `1e-7`, `120.0`), TOML's words for the rest.
pub fn float(x: f64) -> String {
    if x.is_nan() {
        "nan".to_owned()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        format!("{x:?}")
    }
}

/// `s` as a TOML basic string.
pub fn string(s: &str) -> String {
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
