//! The OpenAPI 3.1 document: the operations come from the routes themselves (utoipa-axum
//! registers each handler with its `#[utoipa::path]`), the rest is declared here. The
//! committed copy is `openapi/openapi.json`; a test fails when it differs from this.

use super::responses;
use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};
use utoipa::{Modify, OpenApi};

#[derive(OpenApi)]
#[openapi(
    info(
        title = "bearing-transfer",
        description = "Transfers a grid bearing down a shaft by a strapdown IMU and theodolite \
            autocollimation. Nets are versioned with lineages; campaigns follow a lineage or pin a \
            version; uploaded protocols and IMU recordings are evaluated by durable jobs into \
            evaluations that record their full provenance and are never overwritten.\n\n\
            Every endpoint under /api/v1 needs `Authorization: Bearer <token>`. Roles are ordered \
            reader < surveyor < net-admin < admin; each may do what the ones before it may. \
            Errors are RFC 9457 problem details (application/problem+json).",
        license(name = "MIT OR Apache-2.0"),
    ),
    modifiers(&BearerAuth),
    components(schemas(super::Problem, super::ProblemLocation, crate::service::reports::CsvTable,
        crate::pipeline::figures::Figure, crate::service::reports::NavigationCsvTable,
        crate::service::jobs::DecodeJob,
        crate::service::jobs::NavigateJob, crate::service::jobs::EvaluateJob,
        crate::survey::setup::CampaignSetup), responses(
        responses::BadRequest,
        responses::Unauthenticated,
        responses::Forbidden,
        responses::NotFound,
        responses::NotAcceptable,
        responses::Conflict,
        responses::PayloadTooLarge,
        responses::UnsupportedMediaType,
        responses::Unprocessable,
        responses::RequestTimeout,
        responses::RangeNotSatisfiable,
        responses::TooManyRequests,
        responses::Unavailable,
        responses::InsufficientStorage,
        responses::Internal,
    )),
    tags(
        (name = "nets", description = "Net versions and their lineages. A version is immutable; a revision supersedes the newest version of its lineage and re-evaluates every campaign that follows the lineage."),
        (name = "campaigns", description = "Measurement campaigns at a shaft."),
        (name = "files", description = "Uploaded protocols, attitude tables and IMU recordings, stored by content (sha-256)."),
        (name = "evaluations", description = "Evaluations of campaigns, with provenance; JSON or CSV."),
        (name = "jobs", description = "The durable job queue: state, attempts, progress, errors, cancellation. An IMU upload runs decode, then navigate (the solution is cached by file hash, parameters and software version), then evaluate; a protocol uploaded after the recording starts navigate and evaluate. The payloads are DecodeJob, NavigateJob and EvaluateJob."),
        (name = "tokens", description = "API tokens (admin)."),
        (name = "operations", description = "Liveness, readiness; open without a token."),
    )
)]
pub struct ApiDoc;

struct BearerAuth;

impl Modify for BearerAuth {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(
                HttpBuilder::new()
                    .scheme(HttpAuthScheme::Bearer)
                    .description(Some(
                        "A token from `bearing-transfer token create` or POST /api/v1/tokens.",
                    ))
                    .build(),
            ),
        );
    }
}

/// The answers every operation of a kind may give, added to each in one place: 408 (the
/// request deadline) everywhere, 429 (failed authentications) to every operation that
/// needs a token, 507 (full storage) to every operation that writes. Applied to the
/// document once the routes have added their operations.
pub(super) struct CommonResponses;

impl Modify for CommonResponses {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        use utoipa::openapi::{Ref, RefOr};
        let reference = |name: &str| RefOr::Ref(Ref::new(format!("#/components/responses/{name}")));
        for item in openapi.paths.paths.values_mut() {
            let operations = [
                (false, &mut item.get),
                (true, &mut item.post),
                (true, &mut item.put),
                (true, &mut item.delete),
            ];
            for (writes, operation) in operations {
                let Some(operation) = operation.as_mut() else {
                    continue;
                };
                let responses = &mut operation.responses.responses;
                responses
                    .entry("408".to_owned())
                    .or_insert_with(|| reference("RequestTimeout"));
                if operation.security.is_some() {
                    responses
                        .entry("429".to_owned())
                        .or_insert_with(|| reference("TooManyRequests"));
                }
                if writes {
                    responses
                        .entry("507".to_owned())
                        .or_insert_with(|| reference("InsufficientStorage"));
                }
            }
        }
    }
}

/// Completes the document once the routes have added their operations: the common error
/// responses, then what the derive macros cannot say
/// ([`Refinements`](super::openapi_refinements::Refinements)).
pub fn finish(openapi: &mut utoipa::openapi::OpenApi) {
    CommonResponses.modify(openapi);
    super::openapi_refinements::Refinements.modify(openapi);
}
