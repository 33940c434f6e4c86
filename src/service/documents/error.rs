//! Why a document cannot be used, and where: the one error type of the documents, which
//! the HTTP layer turns into a problem (`http::problem`) and the workers into a job's
//! error message.

/// Where in a document a fault is. Only the fields that apply are set.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Location {
    /// What is wrong there.
    pub message: String,
    /// JSON pointer (RFC 6901) into the document, or a parameter or field name.
    pub pointer: Option<String>,
    /// 1-based line in a text document.
    pub line: Option<u64>,
    /// 1-based column in that line.
    pub column: Option<u64>,
    /// 0-based byte offset.
    pub byte_offset: Option<u64>,
    /// 0-based index of the record (row, point, reading) at fault.
    pub record_index: Option<u64>,
}

impl Location {
    /// A fault at a JSON pointer or named field.
    pub fn at_pointer(message: impl Into<String>, pointer: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            pointer: Some(pointer.into()),
            ..Self::default()
        }
    }
}

/// What kind of fault: the text cannot be read, it reads but cannot be used, or what came
/// with it (the labels of a GSI file) is incomplete.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fault {
    /// Not well-formed (JSON syntax); HTTP 400.
    Malformed,
    /// Well-formed but unusable (a wrong field, an unknown point, a line that does not
    /// parse); HTTP 422.
    Invalid,
    /// The parameters given with the document are missing or contradict it; HTTP 422.
    Parameters,
}

/// A document that cannot be used: what, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{detail}")]
pub struct DocumentError {
    pub fault: Fault,
    /// The whole story in one sentence.
    pub detail: String,
    /// The individual faults with their locations.
    pub locations: Vec<Location>,
}

impl DocumentError {
    /// An unusable document (422) with its faults.
    pub fn invalid(detail: impl Into<String>, locations: Vec<Location>) -> Self {
        Self {
            fault: Fault::Invalid,
            detail: detail.into(),
            locations,
        }
    }

    /// Parameters that do not fit the document (422).
    pub fn parameters(detail: impl Into<String>, locations: Vec<Location>) -> Self {
        Self {
            fault: Fault::Parameters,
            detail: detail.into(),
            locations,
        }
    }

    /// Text that does not parse, at a line and column (422).
    pub fn unparseable(
        what: &str,
        message: String,
        line: Option<u64>,
        column: Option<u64>,
    ) -> Self {
        Self::invalid(
            format!("the {what} cannot be read: {message}"),
            vec![Location {
                message,
                line,
                column,
                ..Location::default()
            }],
        )
    }

    /// Text that is not UTF-8, at the first byte that is not.
    pub fn not_utf8(what: &str, error: &std::str::Utf8Error) -> Self {
        Self::invalid(
            format!("the {what} is not UTF-8 text"),
            vec![Location {
                message: error.to_string(),
                byte_offset: Some(error.valid_up_to() as u64),
                ..Location::default()
            }],
        )
    }
}
