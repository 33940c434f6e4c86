//! Field deserializers for request bodies that serde's derives make too lenient: a struct
//! read from a JSON array. Used by the request types of the HTTP layer and by the records
//! they are stored as; imports nothing from the service.
//!
//! They hand the object's entries to the field's own `Deserialize` as they come, so an
//! error inside still names its full JSON pointer.

use serde::Deserialize;
use serde::de::value::MapAccessDeserializer;
use serde::de::{Deserializer, MapAccess, Visitor};
use std::fmt;
use std::marker::PhantomData;

/// `deserialize_with` for a field whose value is an object: serde's derived structs also
/// read a JSON array of their fields in order (`[12.0, 16.0]`), which the API's schema does
/// not allow and a reader would not expect to be accepted.
pub fn object<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    deserializer.deserialize_map(ObjectOnly(PhantomData))
}

/// [`object`] for an optional field: an object or `null`.
pub fn optional_object<'de, D, T>(deserializer: D) -> Result<Option<T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    deserializer.deserialize_option(OptionalObject(PhantomData))
}

struct ObjectOnly<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for ObjectOnly<T> {
    type Value = T;

    fn expecting(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
        formatter.write_str("an object")
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::deserialize(MapAccessDeserializer::new(map))
    }
}

struct OptionalObject<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for OptionalObject<T> {
    type Value = Option<T>;

    fn expecting(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
        formatter.write_str("an object or null")
    }

    fn visit_none<E: serde::de::Error>(self) -> Result<Option<T>, E> {
        Ok(None)
    }

    fn visit_unit<E: serde::de::Error>(self) -> Result<Option<T>, E> {
        Ok(None)
    }

    fn visit_some<D: Deserializer<'de>>(self, deserializer: D) -> Result<Option<T>, D::Error> {
        object(deserializer).map(Some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize, PartialEq)]
    struct Limits {
        speed_mps: f64,
    }

    #[derive(Debug, Deserialize, PartialEq)]
    struct Body {
        #[serde(deserialize_with = "object")]
        limits: Limits,
        #[serde(default, deserialize_with = "optional_object")]
        window: Option<Limits>,
    }

    #[test]
    fn objects_pass_arrays_are_refused_and_errors_keep_their_path() {
        let body: Body =
            serde_json::from_str(r#"{"limits": {"speed_mps": 12.0}, "window": null}"#).unwrap();
        assert_eq!(body.limits.speed_mps, 12.0);
        assert_eq!(body.window, None);
        let array = serde_json::from_str::<Body>(r#"{"limits": [12.0]}"#).unwrap_err();
        assert!(array.to_string().contains("expected an object"), "{array}");
        let array =
            serde_json::from_str::<Body>(r#"{"limits": {"speed_mps": 1}, "window": [1.0]}"#)
                .unwrap_err();
        assert!(array.to_string().contains("expected an object"), "{array}");
        let mut json = serde_json::Deserializer::from_str(r#"{"limits": {"speed_mps": "fast"}}"#);
        let error = serde_path_to_error::deserialize::<_, Body>(&mut json).unwrap_err();
        assert_eq!(error.path().to_string(), "limits.speed_mps");
    }
}
