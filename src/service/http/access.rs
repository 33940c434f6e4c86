//! One access-log line per request at the default level, and the request metrics.
//!
//! The line names method, path (without the query), status, latency to the answer's head,
//! request id and the name of the token that authenticated, never the token itself. The
//! route template (for metrics) and the token's name are learnt inside the router; they
//! reach the outer layer through a [`RequestContext`] in the request's extensions.

use super::state::AppState;
use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// What the inner layers learn about a request for its log line and metrics.
#[derive(Debug, Default)]
pub struct RequestContext {
    route: Mutex<Option<String>>,
    token_name: Mutex<Option<String>>,
}

impl RequestContext {
    /// Records the name of the token that authenticated the request.
    pub fn set_token_name(&self, name: &str) {
        if let Ok(mut slot) = self.token_name.lock() {
            *slot = Some(name.to_owned());
        }
    }

    fn get(slot: &Mutex<Option<String>>) -> Option<String> {
        slot.lock().ok().and_then(|s| s.clone())
    }
}

/// Inside the router (a route layer): records the matched route's template.
pub async fn record_route(request: Request, next: Next) -> Response {
    if let (Some(context), Some(route)) = (
        request.extensions().get::<Arc<RequestContext>>(),
        request.extensions().get::<MatchedPath>(),
    ) && let Ok(mut slot) = context.route.lock()
    {
        *slot = Some(route.as_str().to_owned());
    }
    next.run(request).await
}

/// Around the router: logs the request and counts it.
pub async fn access_log(
    State(state): State<AppState>,
    mut request: Request,
    next: Next,
) -> Response {
    let started = Instant::now();
    let context = Arc::new(RequestContext::default());
    request.extensions_mut().insert(context.clone());
    let method = request.method().clone();
    let path = request.uri().path().to_owned();
    let request_id = request
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-")
        .to_owned();
    let response = next.run(request).await;
    let latency = started.elapsed();
    let status = response.status().as_u16();
    let route = RequestContext::get(&context.route).unwrap_or_else(|| "unmatched".to_owned());
    let token = RequestContext::get(&context.token_name);
    tracing::info!(
        target: "access",
        method = %method,
        path = %path,
        status,
        latency_ms = (latency.as_secs_f64() * 1e6).round() / 1e3,
        request_id = %request_id,
        token = token.as_deref().unwrap_or("-"),
        "request"
    );
    state
        .metrics
        .request(method.as_str(), &route, status, latency);
    response
}
