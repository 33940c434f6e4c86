//! JSON documents and bodies: syntax errors (with line and column) told from values that
//! do not fit the schema (with the JSON pointer of the field, line and column).

use super::{DocumentError, Fault, Location};
use serde::de::DeserializeOwned;

/// Parses JSON into `T`.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, DocumentError> {
    let mut deserializer = serde_json::Deserializer::from_slice(bytes);
    let value: T = serde_path_to_error::deserialize(&mut deserializer)
        .map_err(|error| json_error(error.inner(), &json_pointer(error.path())))?;
    deserializer.end().map_err(|error| json_error(&error, ""))?;
    Ok(value)
}

fn json_error(error: &serde_json::Error, pointer: &str) -> DocumentError {
    let location = Location {
        message: error.to_string(),
        pointer: (!pointer.is_empty()).then(|| pointer.to_owned()),
        line: Some(error.line() as u64),
        column: Some(error.column() as u64),
        ..Location::default()
    };
    match error.classify() {
        serde_json::error::Category::Data => DocumentError::invalid(
            format!(
                "the JSON body does not match the expected schema at {}: {error}",
                if pointer.is_empty() {
                    "the top level"
                } else {
                    pointer
                }
            ),
            vec![location],
        ),
        _ => DocumentError {
            fault: Fault::Malformed,
            detail: format!("the body is not valid JSON: {error}"),
            locations: vec![location],
        },
    }
}

/// RFC 6901 pointer of a serde path.
fn json_pointer(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    let mut pointer = String::new();
    for segment in path.iter() {
        pointer.push('/');
        match segment {
            Segment::Seq { index } => pointer.push_str(&index.to_string()),
            Segment::Map { key } => pointer.push_str(&key.replace('~', "~0").replace('/', "~1")),
            Segment::Enum { variant } => pointer.push_str(variant),
            Segment::Unknown => pointer.push('?'),
        }
    }
    pointer
}
