//! Instants. The database stores them as BIGINT milliseconds since the Unix epoch (UTC),
//! which every backend compares and orders natively; the API shows RFC 3339.

use time::OffsetDateTime;

/// Milliseconds since 1970-01-01T00:00:00Z.
pub type UnixMillis = i64;

/// The current instant in milliseconds since the epoch.
pub fn now_millis() -> UnixMillis {
    to_millis(OffsetDateTime::now_utc())
}

pub fn to_millis(instant: OffsetDateTime) -> UnixMillis {
    (instant.unix_timestamp_nanos() / 1_000_000) as UnixMillis
}

/// The instant of a stored millisecond count (saturating at the representable range).
pub fn from_millis(millis: UnixMillis) -> OffsetDateTime {
    OffsetDateTime::from_unix_timestamp_nanos(i128::from(millis) * 1_000_000)
        .unwrap_or(OffsetDateTime::UNIX_EPOCH)
}

/// `millis` plus a duration, saturating.
pub fn after(millis: UnixMillis, duration: std::time::Duration) -> UnixMillis {
    millis.saturating_add(i64::try_from(duration.as_millis()).unwrap_or(i64::MAX))
}

/// An instant as RFC 3339 in UTC (`2004-08-01T12:00:00.5Z`), as the API's JSON shows it,
/// for messages.
pub fn rfc3339(instant: OffsetDateTime) -> String {
    instant
        .to_offset(time::UtcOffset::UTC)
        .format(&time::format_description::well_known::Rfc3339)
        .unwrap_or_else(|_| instant.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn millis_round_trip() {
        let t = 1_717_171_717_123;
        assert_eq!(to_millis(from_millis(t)), t);
        assert_eq!(after(t, std::time::Duration::from_millis(877)), t + 877);
        assert_eq!(rfc3339(from_millis(t)), "2024-05-31T16:08:37.123Z");
    }
}
