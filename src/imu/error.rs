//! The one error type of every IMU decoder: where it happened and what was expected.

use super::ImuFormat;
use crate::bounded::quoted;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// What went wrong, coarsely; the message fields say exactly what.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum DecodeErrorKind {
    /// The reader failed (not a property of the file).
    Io,
    /// The format could not be recognised from the first bytes and none was named.
    UnknownFormat,
    /// The file header is malformed or inconsistent.
    Header,
    /// The file ends inside a header, record or frame.
    Truncated,
    /// A record holds a value that cannot be decoded (bad number, bad sync byte, …).
    InvalidRecord,
    /// A frame's checksum does not match its contents.
    Checksum,
    /// An XIO log ID that the layout description does not describe.
    UnknownLogId,
    /// The layout description itself (XIO, CSV columns) is unusable.
    Layout,
    /// Rates cannot be converted to increments because the sample rate is unknown.
    UnknownRate,
}

/// A decoding error, naming the byte offset, the record, and what was expected there.
///
/// Decoders stop at the first error: a stream that yields an `Err` yields nothing after it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema, thiserror::Error)]
#[error("{}", self.describe())]
pub struct DecodeError {
    /// Coarse classification.
    pub kind: DecodeErrorKind,
    /// The format being decoded, once known.
    pub format: Option<ImuFormat>,
    /// Byte offset (0-based, from the start of the file) of the offending item.
    pub byte_offset: u64,
    /// 0-based index of the record (sample, frame) being decoded, if inside the data.
    pub record_index: Option<u64>,
    /// 1-based line number, for text formats.
    pub line: Option<u64>,
    /// The field or column concerned (e.g. `"dDataRateHz"`, `"gz"`, `"column 4"`).
    pub field: Option<String>,
    /// What the decoder expected.
    pub expected: String,
    /// What it found.
    pub found: String,
}

impl DecodeError {
    /// A new error with the mandatory parts; add context with the builder methods.
    /// `expected`, `found` and the field are kept to a prefix and their length
    /// ([`crate::bounded::quoted`]): whatever a decoder quotes from the input, the error
    /// stays short.
    pub fn new(
        kind: DecodeErrorKind,
        byte_offset: u64,
        expected: impl Into<String>,
        found: impl Into<String>,
    ) -> Self {
        DecodeError {
            kind,
            format: None,
            byte_offset,
            record_index: None,
            line: None,
            field: None,
            expected: quoted(&expected.into()),
            found: quoted(&found.into()),
        }
    }

    /// An I/O failure of the underlying reader at `byte_offset`.
    pub fn io(byte_offset: u64, error: &std::io::Error) -> Self {
        DecodeError::new(
            DecodeErrorKind::Io,
            byte_offset,
            "a readable input",
            error.to_string(),
        )
    }

    /// Attach the format.
    pub fn in_format(mut self, format: ImuFormat) -> Self {
        self.format = Some(format);
        self
    }

    /// Attach the record index.
    pub fn at_record(mut self, index: u64) -> Self {
        self.record_index = Some(index);
        self
    }

    /// Attach the line number (1-based).
    pub fn at_line(mut self, line: u64) -> Self {
        self.line = Some(line);
        self
    }

    /// Attach the field name.
    pub fn in_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(quoted(&field.into()));
        self
    }

    fn describe(&self) -> String {
        let mut where_ = format!("at byte offset {}", self.byte_offset);
        if let Some(r) = self.record_index {
            where_ += &format!(", record {r}");
        }
        if let Some(l) = self.line {
            where_ += &format!(", line {l}");
        }
        if let Some(f) = &self.field {
            where_ += &format!(", field {f}");
        }
        let format = self
            .format
            .map(|f| format!("{} ", f.name()))
            .unwrap_or_default();
        format!(
            "{format}{kind} error {where_}: expected {}, found {}",
            self.expected,
            self.found,
            kind = self.kind.label()
        )
    }
}

impl DecodeErrorKind {
    fn label(self) -> &'static str {
        match self {
            DecodeErrorKind::Io => "I/O",
            DecodeErrorKind::UnknownFormat => "format",
            DecodeErrorKind::Header => "header",
            DecodeErrorKind::Truncated => "truncation",
            DecodeErrorKind::InvalidRecord => "record",
            DecodeErrorKind::Checksum => "checksum",
            DecodeErrorKind::UnknownLogId => "log ID",
            DecodeErrorKind::Layout => "layout",
            DecodeErrorKind::UnknownRate => "sample rate",
        }
    }
}

/// Show a few bytes for an error message, as hex.
pub(crate) fn hex_preview(bytes: &[u8]) -> String {
    let shown: Vec<String> = bytes.iter().take(16).map(|b| format!("{b:02x}")).collect();
    let ellipsis = if bytes.len() > 16 { " …" } else { "" };
    if bytes.is_empty() {
        "no bytes (end of file)".to_string()
    } else {
        format!("bytes {}{ellipsis}", shown.join(" "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_names_offset_record_field_and_expectation() {
        let e = DecodeError::new(DecodeErrorKind::Truncated, 544, "32 bytes", "7 bytes")
            .in_format(ImuFormat::Imr)
            .at_record(1)
            .in_field("record");
        let text = e.to_string();
        assert_eq!(
            text,
            "imr truncation error at byte offset 544, record 1, field record: expected 32 bytes, found 7 bytes"
        );
    }

    #[test]
    fn quoted_input_is_bounded() {
        let e = DecodeError::new(DecodeErrorKind::Header, 0, "a name", "n".repeat(1 << 20))
            .in_field("f".repeat(1 << 20));
        assert!(e.to_string().len() < 1000, "{}", e.to_string().len());
        assert!(e.found.ends_with("(1048576 bytes in all)"));
    }
}
