//! Line and number helpers shared by the text formats (OBJ, ASCII PLY, ASCII STL).

use std::borrow::Cow;

use super::IoError;

/// The lines of `bytes` with 1-based numbers, `\r\n` or `\n` terminated. Invalid UTF-8
/// is replaced rather than rejected: it only ever appears in comments and names.
pub(super) fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, Cow<'_, str>)> {
    bytes.split(|&b| b == b'\n').enumerate().map(|(i, line)| {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        (i + 1, String::from_utf8_lossy(line))
    })
}

/// Parses a decimal number, naming `what` and the line in the error. NaN and infinities
/// parse here and are rejected later by validation with the vertex index.
pub(super) fn number(
    format: &'static str,
    line: usize,
    token: Option<&str>,
    what: &str,
) -> Result<f64, IoError> {
    let token = token.ok_or_else(|| {
        IoError::parse(
            format,
            Some(line),
            format!("expected {what}, found end of line"),
        )
    })?;
    token.parse::<f64>().map_err(|_| {
        IoError::parse(
            format,
            Some(line),
            format!("expected {what} (a number), found {token:?}"),
        )
    })
}
