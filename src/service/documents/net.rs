//! Net versions as the survey library reads them.

use crate::service::storage::{NetVersionRecord, StorageError};
use crate::survey::net::NetIndex;
use crate::survey::{Net, NetPoint};

/// The survey library's view of a stored net version: its id is the version's UUID, and
/// `supersedes` the UUID of the version it revises.
pub fn net_of(record: &NetVersionRecord) -> Result<Net, StorageError> {
    let points: Vec<NetPoint> = serde_json::from_value(record.points.clone())
        .map_err(|e| StorageError::corrupt("net_versions.points", e))?;
    Ok(Net {
        id: record.summary.id.to_string(),
        name: record.summary.name.clone(),
        description: record.summary.description.clone(),
        supersedes: record.summary.supersedes_id.map(|id| id.to_string()),
        points,
    })
}

/// The index of a stored net (which was checked when it was published: a failure here
/// means the stored points are corrupt).
pub fn index_of(net: &Net) -> Result<NetIndex<'_>, StorageError> {
    NetIndex::new(net).map_err(|e| {
        StorageError::corrupt(
            "net_versions.points",
            format!("stored net {} is invalid: {e}", net.id),
        )
    })
}
