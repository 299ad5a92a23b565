//! Numbers as the CLI prints them.

/// `text`, a number printed rounded, without the sign of a value that
/// rounded to zero: `-0.0000` becomes `0.0000`, `-0.5` stays.
pub fn unsigned_zero(text: String) -> String {
    match text.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_owned(),
        _ => text,
    }
}
