//! Lists in pages. A list takes `limit` (1 to 1000, default 100) and `cursor`; when more
//! items follow, the answer carries `Link: <…>; rel="next"` (RFC 8288) with the URL of
//! the next page, whose `cursor` is the id of the last item of this one (a cursor naming
//! no item of the list is 404). The body stays a JSON array. Items are never deleted, so a cursor stays valid; items added meanwhile
//! appear on later pages of an oldest-first list.

use super::problem::{ApiError, ProblemLocation};
use axum::Json;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use utoipa::IntoParams;
use uuid::Uuid;

/// Items per page unless `limit` says otherwise.
pub const DEFAULT_LIMIT: i64 = 100;
/// The most items a page holds.
pub const MAX_LIMIT: i64 = 1000;

#[derive(Debug, Default, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct PageQuery {
    /// At most this many items (1 to 1000, default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// Continue after this item: the `cursor` in the previous page's `Link: rel="next"`.
    pub cursor: Option<Uuid>,
}

/// `limit` checked, or the default.
pub fn checked_limit(limit: Option<i64>) -> Result<i64, ApiError> {
    match limit {
        None => Ok(DEFAULT_LIMIT),
        Some(n) if (1..=MAX_LIMIT).contains(&n) => Ok(n),
        Some(n) => Err(ApiError::unprocessable(
            format!("limit must be between 1 and {MAX_LIMIT}, not {n}"),
            vec![ProblemLocation::at_pointer(
                format!("{n} is outside 1..={MAX_LIMIT}"),
                "limit",
            )],
        )),
    }
}

/// A cursor that names no item of the list: 404, like any id that names nothing.
pub fn unknown_cursor(cursor: Uuid) -> ApiError {
    ApiError::not_found(
        "list item (cursor)",
        format!("{cursor}; take the cursor from a Link: rel=\"next\""),
    )
}

/// One page of a list, answered as a JSON array with a `Link` to the next page.
pub struct Page<T> {
    pub items: Vec<T>,
    /// The next page's URL, if more items follow.
    pub next: Option<String>,
}

impl<T: Serialize> IntoResponse for Page<T> {
    fn into_response(self) -> Response {
        let mut response = Json(self.items).into_response();
        if let Some(next) = self.next
            && let Ok(value) = HeaderValue::from_str(&format!("<{next}>; rel=\"next\""))
        {
            response.headers_mut().insert(header::LINK, value);
        }
        response
    }
}

/// The URL of the page after `last`: `base` (a path, with its own query parameters if
/// any, already encoded) with `limit` and `cursor`.
pub fn next_url(base: &str, limit: i64, last: Uuid) -> String {
    let separator = if base.contains('?') { '&' } else { '?' };
    format!("{base}{separator}limit={limit}&cursor={last}")
}

/// The page of `all` (in the list's order) that `query` asks for.
pub fn page_of<T>(
    all: Vec<T>,
    id: impl Fn(&T) -> Uuid,
    query: &PageQuery,
    base: &str,
) -> Result<Page<T>, ApiError> {
    let limit = checked_limit(query.limit)?;
    let start = match query.cursor {
        None => 0,
        Some(cursor) => {
            all.iter()
                .position(|item| id(item) == cursor)
                .ok_or_else(|| unknown_cursor(cursor))?
                + 1
        }
    };
    let size = usize::try_from(limit).unwrap_or(usize::MAX);
    let more = all.len().saturating_sub(start) > size;
    let items: Vec<T> = all.into_iter().skip(start).take(size).collect();
    let next = if more {
        items.last().map(|last| next_url(base, limit, id(last)))
    } else {
        None
    };
    Ok(Page { items, next })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids(n: usize) -> Vec<Uuid> {
        (0..n).map(|_| Uuid::now_v7()).collect()
    }

    #[test]
    fn pages_follow_each_other_to_the_end_and_bad_cursors_and_limits_are_refused() {
        let all = ids(5);
        let query = |limit, cursor| PageQuery {
            limit: Some(limit),
            cursor,
        };
        let first = page_of(all.clone(), |u| *u, &query(2, None), "/x?a=1").unwrap();
        assert_eq!(first.items, all[..2]);
        assert_eq!(
            first.next.as_deref(),
            Some(format!("/x?a=1&limit=2&cursor={}", all[1]).as_str())
        );
        let second = page_of(all.clone(), |u| *u, &query(2, Some(all[1])), "/x").unwrap();
        assert_eq!(second.items, all[2..4]);
        let last = page_of(all.clone(), |u| *u, &query(2, Some(all[3])), "/x").unwrap();
        assert_eq!(last.items, all[4..]);
        assert!(last.next.is_none());
        let exact = page_of(all.clone(), |u| *u, &query(5, None), "/x").unwrap();
        assert!(exact.next.is_none(), "no link to an empty page");
        assert!(page_of(all.clone(), |u| *u, &query(2, Some(Uuid::now_v7())), "/x").is_err());
        assert!(page_of(all.clone(), |u| *u, &query(0, None), "/x").is_err());
        assert!(page_of(all, |u| *u, &query(1001, None), "/x").is_err());
    }
}
