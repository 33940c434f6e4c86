//! The HTTP API (axum): routes, extractors, problem details, and the OpenAPI document.

mod access;
mod campaigns;
mod conditional;
mod evaluations;
mod extract;
mod files;
mod health;
mod jobs;
mod navigations;
mod negotiation;
mod nets;
mod openapi;
mod openapi_refinements;
mod pagination;
mod plots;
mod problem;
mod representation;
mod responses;
mod state;
mod tokens;

pub use extract::{ApiJson, Caller, parse_json};
pub use openapi::ApiDoc;
pub use problem::{ApiError, PROBLEM_JSON, Problem, ProblemLocation};
pub use state::{AppInner, AppState};

use axum::Router;
use axum::extract::{DefaultBodyLimit, State};
use axum::http::{HeaderValue, Method, Request, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use futures::StreamExt;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::TraceLayer;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;
use utoipa_swagger_ui::SwaggerUi;

/// The routes with their OpenAPI operations, before the state is attached.
fn api() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(health::healthz))
        .routes(routes!(health::readyz))
        .routes(routes!(health::metrics))
        .routes(routes!(nets::create_net_version, nets::list_net_versions))
        .routes(routes!(nets::create_net_version_csv))
        .routes(routes!(nets::create_net_version_landxml))
        .routes(routes!(nets::create_net_version_gama))
        .routes(routes!(nets::get_net_version))
        .routes(routes!(nets::net_bearing))
        .routes(routes!(nets::list_lineages))
        .routes(routes!(nets::get_lineage))
        .routes(routes!(tokens::create_token, tokens::list_tokens))
        .routes(routes!(tokens::revoke_token))
        .routes(routes!(
            campaigns::create_campaign,
            campaigns::list_campaigns
        ))
        .routes(routes!(
            campaigns::get_campaign,
            campaigns::update_campaign,
            campaigns::archive_campaign
        ))
        .routes(routes!(
            files::upload_file,
            files::put_file,
            files::list_campaign_files
        ))
        .routes(routes!(campaigns::restore_campaign))
        .routes(routes!(files::get_file, files::retire_file))
        .routes(routes!(files::download_file))
        .routes(routes!(
            evaluations::trigger_evaluation,
            evaluations::list_evaluations
        ))
        .routes(routes!(evaluations::get_evaluation))
        .routes(routes!(evaluations::get_evaluation_assembly))
        .routes(routes!(plots::list_evaluation_plots))
        .routes(routes!(plots::get_evaluation_plot))
        .routes(routes!(navigations::get_navigation))
        .routes(routes!(navigations::list_campaign_navigations))
        .routes(routes!(jobs::list_jobs))
        .routes(routes!(jobs::get_job))
        .routes(routes!(jobs::cancel_job))
}

/// The OpenAPI document the running service serves at `/openapi.json`.
pub fn openapi_document() -> utoipa::openapi::OpenApi {
    let mut openapi = api().into_openapi();
    openapi::finish(&mut openapi);
    openapi
}

/// The Content-Security-Policy of the documentation page: its own scripts only (Swagger
/// UI has no inline script), its inline styles and data: icons, never framed.
const DOCS_CONTENT_SECURITY_POLICY: &str = "default-src 'self'; script-src 'self'; \
    style-src 'self' 'unsafe-inline'; img-src 'self' data:; connect-src 'self'; \
    base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// Headers every response gets unless its handler set them: no content sniffing anywhere;
/// API answers (authenticated data, downloads) are not stored by caches; the
/// documentation page has its CSP and is never framed (the surveyors' page sets its own).
async fn security_headers(request: Request<axum::body::Body>, next: Next) -> Response {
    let path = request.uri().path().to_owned();
    let mut response = next.run(request).await;
    let headers = response.headers_mut();
    headers
        .entry(header::X_CONTENT_TYPE_OPTIONS)
        .or_insert(HeaderValue::from_static("nosniff"));
    if path.starts_with("/api/") {
        headers
            .entry(header::CACHE_CONTROL)
            .or_insert(HeaderValue::from_static("no-store"));
    }
    if path == "/docs" || path.starts_with("/docs/") {
        headers
            .entry(header::CONTENT_SECURITY_POLICY)
            .or_insert(HeaderValue::from_static(DOCS_CONTENT_SECURITY_POLICY));
        headers
            .entry(header::X_FRAME_OPTIONS)
            .or_insert(HeaderValue::from_static("DENY"));
    }
    response
}

/// Answers `Connection: close` when the handler answered without reading the whole
/// request body (a 413, 403 or 507 before an upload's bytes, a 408 on a stalled one): the
/// server closes such a connection after the answer, and a client that returned it to its
/// pool would send its next request into a closed socket.
async fn close_if_body_unread(request: Request<axum::body::Body>, next: Next) -> Response {
    let headers = request.headers();
    let announced = headers.contains_key(header::TRANSFER_ENCODING)
        || headers
            .get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.parse::<u64>().ok())
            .is_some_and(|length| length > 0);
    if !announced {
        return next.run(request).await;
    }
    let finished = Arc::new(AtomicBool::new(false));
    let flag = finished.clone();
    let (parts, body) = request.into_parts();
    let end = futures::stream::poll_fn(move |_| {
        flag.store(true, Ordering::Relaxed);
        std::task::Poll::Ready(None)
    });
    let body = axum::body::Body::from_stream(body.into_data_stream().chain(end));
    let mut response = next.run(Request::from_parts(parts, body)).await;
    if !finished.load(Ordering::Relaxed) {
        response
            .headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
    }
    response
}

/// Whether a request is an upload, whose time is governed by its pace (see
/// `files::Pace`) rather than by the request deadline: a large recording over a slow
/// line takes as long as it takes while it keeps arriving.
fn is_upload(request: &Request<axum::body::Body>) -> bool {
    matches!(*request.method(), Method::POST | Method::PUT)
        && request
            .uri()
            .path()
            .strip_prefix("/api/v1/campaigns/")
            .and_then(|rest| rest.strip_suffix("/files"))
            .is_some_and(|id| !id.is_empty() && !id.contains('/'))
}

/// Answers 408 when a request other than an upload is not answered within the request
/// timeout (its body read included).
async fn request_deadline(
    State(state): State<AppState>,
    request: Request<axum::body::Body>,
    next: Next,
) -> Response {
    if is_upload(&request) {
        return next.run(request).await;
    }
    let limit = state.http.request_timeout();
    match tokio::time::timeout(limit, next.run(request)).await {
        Ok(response) => response,
        Err(_) => ApiError::RequestTimeout(format!(
            "the request was not answered within {} s (its body included); nothing was \
             changed by it",
            limit.as_secs_f64()
        ))
        .into_response(),
    }
}

/// The whole application: API, `/openapi.json`, the documentation page at `/docs`, and
/// problem details for unknown paths and methods.
pub fn router(state: AppState) -> Router {
    let (api, mut openapi) = api().split_for_parts();
    openapi::finish(&mut openapi);
    let request_id = header::HeaderName::from_static("x-request-id");
    api.layer(middleware::from_fn(negotiation::refuse_unacceptable))
        .merge(SwaggerUi::new("/docs").url("/openapi.json", openapi))
        // The browser page at / and /app/…: public, it carries no data (web module).
        .merge(crate::service::web::router())
        // Every route so far records its template for the access log and the metrics.
        .route_layer(middleware::from_fn(access::record_route))
        .fallback(|| async {
            ApiError::not_found("path", "(no such endpoint; see /docs or /openapi.json)")
        })
        .method_not_allowed_fallback(|| async {
            ApiError::MethodNotAllowed(
                "this endpoint does not take that method; see /openapi.json".to_owned(),
            )
        })
        // Bodies are limited per endpoint (JSON, uploads), not globally.
        .layer(DefaultBodyLimit::disable())
        .layer(middleware::from_fn_with_state(
            state.clone(),
            request_deadline,
        ))
        .layer(middleware::from_fn(security_headers))
        .layer(middleware::from_fn(close_if_body_unread))
        .layer(PropagateRequestIdLayer::new(request_id.clone()))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            access::access_log,
        ))
        .layer(
            TraceLayer::new_for_http().make_span_with(|request: &Request<_>| {
                let id = request
                    .headers()
                    .get("x-request-id")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("-");
                tracing::info_span!("request", method = %request.method(), uri = %request.uri(), id)
            }),
        )
        .layer(SetRequestIdLayer::new(request_id, MakeRequestUuid))
        .with_state(state)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uploads_are_told_from_other_requests() {
        let request = |method: Method, path: &str| {
            Request::builder()
                .method(method)
                .uri(path)
                .body(axum::body::Body::empty())
                .unwrap()
        };
        assert!(is_upload(&request(
            Method::POST,
            "/api/v1/campaigns/abc/files"
        )));
        assert!(is_upload(&request(
            Method::PUT,
            "/api/v1/campaigns/abc/files?kind=imu"
        )));
        assert!(!is_upload(&request(
            Method::GET,
            "/api/v1/campaigns/abc/files"
        )));
        assert!(!is_upload(&request(Method::POST, "/api/v1/campaigns")));
        assert!(!is_upload(&request(
            Method::POST,
            "/api/v1/campaigns/a/b/files"
        )));
    }
}
