//! Reading the small text files a run takes as input (scenarios, robots).

use std::io::Read as _;
use std::path::Path;

use crate::output::describe;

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
