//! Access control: bearer tokens, stored as hashes, each with a role.

mod cache;
mod failures;
mod role;
mod token;

pub use cache::TokenCache;
pub use failures::AuthFailures;
pub use role::Role;
pub use token::{IssuedToken, ensure_initial_admin, issue_token, secret_hash};
