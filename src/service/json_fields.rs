//! Field deserializers for request bodies that serde's derives make too lenient: a struct
//! read from a JSON array. Used by the request types of the HTTP layer and by the records
//! they are stored as; imports nothing from the service.

use serde::de::DeserializeOwned;

/// `deserialize_with` for a field whose value is an object: serde's derived structs also
/// read a JSON array of their fields in order (`[12.0, 16.0]`), which the API's schema does
/// not allow and a reader would not expect to be accepted.
pub fn object<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
    T: DeserializeOwned,
{
    use serde::de::Error;
    let value = <serde_json::Value as serde::Deserialize>::deserialize(deserializer)?;
    if !value.is_object() {
        return Err(D::Error::invalid_type(unexpected(&value), &"an object"));
    }
    serde_json::from_value(value).map_err(D::Error::custom)
}

/// [`object`] for an optional field: an object or `null`.
pub fn optional_object<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: DeserializeOwned,
{
    use serde::de::Error;
    let value = <serde_json::Value as serde::Deserialize>::deserialize(deserializer)?;
    match value {
        serde_json::Value::Null => Ok(None),
        serde_json::Value::Object(_) => serde_json::from_value(value)
            .map(Some)
            .map_err(D::Error::custom),
        other => Err(D::Error::invalid_type(
            unexpected(&other),
            &"an object or null",
        )),
    }
}

fn unexpected(value: &serde_json::Value) -> serde::de::Unexpected<'_> {
    use serde::de::Unexpected;
    match value {
        serde_json::Value::Null => Unexpected::Unit,
        serde_json::Value::Bool(b) => Unexpected::Bool(*b),
        serde_json::Value::Number(_) => Unexpected::Other("a number"),
        serde_json::Value::String(s) => Unexpected::Str(s),
        serde_json::Value::Array(_) => Unexpected::Seq,
        serde_json::Value::Object(_) => Unexpected::Map,
    }
}
