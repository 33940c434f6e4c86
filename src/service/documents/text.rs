//! Text documents: UTF-8 with an optional byte order mark.

use super::DocumentError;

/// The UTF-8 byte order mark some editors write at the start of a text file.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Text without a leading byte order mark (it says "UTF-8", nothing else).
pub fn without_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes)
}

/// The bytes as UTF-8 text, or an error at the first byte that is not.
pub fn utf8<'a>(what: &str, bytes: &'a [u8]) -> Result<&'a str, DocumentError> {
    std::str::from_utf8(bytes).map_err(|e| DocumentError::not_utf8(what, &e))
}
