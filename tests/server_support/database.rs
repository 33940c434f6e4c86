//! The database of a test server: SQLite in its data directory (the default), or, when
//! `BEARING_TRANSFER_TEST_DATABASE_URL` names a PostgreSQL server, a database of its own on
//! that server, named after the data directory, so a test stays independent of the others
//! running beside it and a restart on the same data directory finds its database again.
//! With `BEARING_TRANSFER_POSTGRES_TEST=require` and no server named, the test fails.
//!
//! The blob store likewise: the data directory (the default), or, when
//! `BEARING_TRANSFER_TEST_BLOB_STORE` names a bucket of an S3-compatible server, a key
//! prefix of its own in that bucket, named after the data directory too, with the cache
//! in the data directory (`BEARING_TRANSFER_S3_TEST=require`: no bucket fails the test).

use bearing_transfer::service::blobs::testing as blob_testing;
use bearing_transfer::service::config::StorageConfig;
use bearing_transfer::service::storage::postgres::testing;
use sha2::{Digest, Sha256};
use std::path::Path;

/// The storage settings of a test server whose data directory is `dir`.
pub fn storage_config(dir: &Path) -> StorageConfig {
    let mut config = StorageConfig::in_dir(dir);
    match std::env::var(testing::DATABASE_URL_VAR) {
        Ok(server) if !server.is_empty() => {
            config.database_url = Some(testing::with_database(&server, &database_name(dir)));
        }
        _ => assert!(
            !testing::required(),
            "{}=require, but {} names no PostgreSQL server to test against",
            testing::REQUIRE_VAR,
            testing::DATABASE_URL_VAR
        ),
    }
    config.blob_store = blob_testing::store_url(&database_name(dir));
    config
}

/// The PostgreSQL database of the data directory `dir`: a hash of its path, which is new
/// for every test (a fresh temporary directory).
fn database_name(dir: &Path) -> String {
    let digest = Sha256::digest(dir.as_os_str().as_encoded_bytes());
    format!("bt_test_{}", &hex::encode(digest)[..24])
}

/// Creates the PostgreSQL database `config` names, if it names one on the test server and
/// it does not exist yet.
pub async fn prepare(config: &StorageConfig) {
    let Ok(server) = std::env::var(testing::DATABASE_URL_VAR) else {
        return;
    };
    let Some(url) = &config.database_url else {
        return;
    };
    if let Some(name) = url
        .strip_prefix(&testing::with_database(&server, ""))
        .filter(|name| !name.is_empty() && !name.contains(['/', '?']))
    {
        testing::ScratchDatabase::create_named(&server, name)
            .await
            .expect("a database for the test server on the PostgreSQL test server");
    }
}
