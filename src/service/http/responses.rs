//! The error responses of the API as reusable OpenAPI components, one per [`ApiError`]
//! status, each a [`Problem`] document.
//!
//! [`ApiError`]: super::problem::ApiError

use super::problem::PROBLEM_JSON;
use utoipa::ToResponse;
use utoipa::openapi::{ContentBuilder, Ref, RefOr, Response, ResponseBuilder};

fn problem_response(description: &str) -> RefOr<Response> {
    ResponseBuilder::new()
        .description(description)
        .content(
            PROBLEM_JSON,
            ContentBuilder::new()
                .schema(Some(Ref::from_schema_name("Problem")))
                .build(),
        )
        .build()
        .into()
}

macro_rules! problem_responses {
    ($($name:ident => $description:literal;)*) => {
        $(
            #[doc = $description]
            pub struct $name;

            impl<'r> ToResponse<'r> for $name {
                fn response() -> (&'r str, RefOr<Response>) {
                    (stringify!($name), problem_response($description))
                }
            }
        )*
    };
}

problem_responses! {
    BadRequest => "The request is malformed: unparseable JSON or CSV (with line and column), or a bad parameter.";
    Unauthenticated => "No bearer token, or an unknown or revoked one.";
    Forbidden => "The token's role does not allow this operation (the detail names the role needed).";
    NotFound => "A resource named in the path or body does not exist.";
    NotAcceptable => "None of the media types in Accept can be produced.";
    Conflict => "The request contradicts what is stored (a duplicate name, a revision of a superseded version, a finished job).";
    PayloadTooLarge => "The body exceeds the configured size limit; nothing was stored.";
    UnsupportedMediaType => "The body's Content-Type is not one this endpoint takes; nothing was stored.";
    Unprocessable => "The body is well-formed but invalid (an unknown point, a value out of range, a protocol that does not fit the net); `errors` locate each fault. Nothing was stored.";
    RangeNotSatisfiable => "The requested range lies outside the file; `Content-Range: bytes */LENGTH` gives its length.";
    RequestTimeout => "The request, or an upload's body, did not arrive in time (see the service's timeouts); nothing was stored.";
    TooManyRequests => "Too many failed authentications from this client address; `Retry-After` gives the seconds to wait.";
    Unavailable => "The database does not answer.";
    InsufficientStorage => "The service's storage is full; nothing was stored.";
    Internal => "An internal error; it was logged under the id in `instance`.";
}
