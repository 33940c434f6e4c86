//! Typed ids of the service's records, where two ids side by side could be swapped
//! unnoticed as bare `Uuid`s (a file id given for a campaign id, a net version for a
//! campaign). Each is the record's UUID, written the same way in JSON and text.

use serde::{Deserialize, Serialize};
use std::fmt;
use uuid::Uuid;

macro_rules! record_id {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub Uuid);

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                self.0.fmt(f)
            }
        }

        impl From<Uuid> for $name {
            fn from(id: Uuid) -> Self {
                Self(id)
            }
        }

        impl From<$name> for Uuid {
            fn from(id: $name) -> Self {
                id.0
            }
        }
    };
}

record_id!(
    /// A campaign's id.
    CampaignId
);
record_id!(
    /// A net version's id.
    NetVersionId
);
record_id!(
    /// An uploaded file's id.
    FileId
);
record_id!(
    /// A job's id.
    JobId
);
record_id!(
    /// A stored navigation's id.
    NavigationId
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_their_uuid_in_json_and_text() {
        let u = Uuid::now_v7();
        let id = FileId(u);
        assert_eq!(serde_json::to_value(id).unwrap(), serde_json::json!(u));
        assert_eq!(id.to_string(), u.to_string());
        assert_eq!(Uuid::from(id), u);
    }
}
