//! Numbers as the CLI prints them.

/// `text`, a number printed rounded, without the sign of a value that
/// rounded to zero: `-0.0000` becomes `0.0000`, `-0.5` stays.
pub fn unsigned_zero(text: String) -> String {
    match text.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_owned(),
        _ => text,
    }
}

#[cfg(test)]
mod tests {
    use super::unsigned_zero;

    #[test]
    fn only_a_zero_loses_its_sign() {
        for (text, want) in
            [("-0.0000", "0.0000"), ("-0", "0"), ("-0.5", "-0.5"), ("-1e-5", "-1e-5"), ("0.0", "0.0")]
        {
            assert_eq!(unsigned_zero(text.to_owned()), want);
        }
    }
}
