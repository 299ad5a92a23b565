//! Reading the small text files the simulator takes as input (robots,
//! scenarios), and pointing into them: file types in words, line and
//! column of a byte offset, messages with their long numbers shortened.

use std::fs::FileType;
use std::io::Read as _;
use std::path::Path;

use ballbot_core::display::Num;

/// The largest input file read (bytes): far above any real one, and a guard
/// against reading a huge file by mistake.
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// The text of the regular file at `path`, at most [`MAX_FILE_BYTES`] of
/// UTF-8; else why not, in words. Anything but a regular file (a folder, a
/// FIFO, a device) is refused before it is read.
pub fn read_text(path: &Path) -> Result<String, String> {
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err(format!("it is {}, not a regular file", describe(meta.file_type())));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(format!("it is larger than {MAX_FILE_BYTES} bytes"));
    }
    String::from_utf8(bytes).map_err(|_| "it is not UTF-8 text".to_owned())
}

/// What a file of type `kind` is, in words: "a folder", "a FIFO"...
pub fn describe(kind: FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return "a FIFO";
        }
        if kind.is_socket() {
            return "a socket";
        }
        if kind.is_block_device() || kind.is_char_device() {
            return "a device";
        }
    }
    if kind.is_dir() {
        "a folder"
    } else if kind.is_symlink() {
        "a symbolic link"
    } else {
        "not a regular file"
    }
}

/// A position in a text file (1-based line and column).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Line, from 1.
    pub line: usize,
    /// Column in characters, from 1.
    pub column: usize,
}

impl Location {
    /// The location of byte offset `offset` in `text`.
    pub fn of(text: &str, offset: usize) -> Self {
        let mut end = offset.min(text.len());
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let before = &text[..end];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        Self { line, column }
    }
}

/// `text` with every number of more than 20 characters (serde's message for a
/// `1.8e308` where a string belongs spells out all 309 digits) rewritten in
/// the exponent form of [`Num`].
pub fn short_numbers(text: &str) -> String {
    let is_number_char = |c: char| c.is_ascii_digit() || c == '.';
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        let (before, from) = rest.split_at(start);
        let len = from.find(|c: char| !is_number_char(c)).unwrap_or(from.len());
        let (digits, after) = from.split_at(len);
        out.push_str(before);
        match digits.parse::<f64>() {
            Ok(v) if digits.len() > 20 => out.push_str(&Num(v).to_string()),
            _ => out.push_str(digits),
        }
        rest = after;
    }
    out.push_str(rest);
    out
}

/// The one of `candidates` that `given` most likely misspells: the same
/// letters in another case, else the closest within an edit distance of a
/// third of its length (at least one edit); `None` if none is that close.
pub fn did_you_mean<'a>(given: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let given_lower = given.to_lowercase();
    let limit = (given.chars().count() / 3).max(1);
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let distance = if c.to_lowercase() == given_lower {
            0
        } else {
            strsim::levenshtein(&given_lower, &c.to_lowercase())
        };
        if distance <= limit && best.map_or(true, |(d, _)| distance < d) {
            best = Some((distance, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_numbers_in_messages_take_exponent_form() {
        let long = format!("{:.1}", f64::MAX);
        let text = format!("invalid type: floating point `{long}`, expected a string at 3.5, 12");
        assert_eq!(
            short_numbers(&text),
            "invalid type: floating point `1.7976931348623157e308`, expected a string at 3.5, 12"
        );
        assert_eq!(short_numbers("no numbers"), "no numbers");
        assert_eq!(short_numbers("12345678901234567890"), "12345678901234567890");
    }

    #[test]
    fn misspellings_find_their_name() {
        let names = ["kugle", "rezero", "thesis"];
        assert_eq!(did_you_mean("Kugle", names), Some("kugle"));
        assert_eq!(did_you_mean("kuggle", names), Some("kugle"));
        assert_eq!(did_you_mean("rezro", names), Some("rezero"));
        assert_eq!(did_you_mean("lqr-fats", ["lqr", "lqr-fast", "lqr-gentle"]), Some("lqr-fast"));
        assert_eq!(did_you_mean("banana", names), None);
        assert_eq!(did_you_mean("", names), None);
    }

    #[test]
    fn locations_count_lines_and_characters() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(Location::of(text, 0), Location { line: 1, column: 1 });
        assert_eq!(Location::of(text, 6), Location { line: 2, column: 1 });
        // After the two-byte é: the third character of its line.
        assert_eq!(Location::of(text, 9), Location { line: 2, column: 3 });
        // Inside a character, or past the end: clamped, never a panic.
        assert_eq!(Location::of(text, 8), Location { line: 2, column: 2 });
        assert_eq!(Location::of(text, 1000), Location { line: 3, column: 1 });
    }
}
