//! Survey computations: nets, measurement protocols, direction-set reduction, the
//! transfer (7.2)–(7.6), screening, error budgets, the gyro comparison, and the campaign
//! evaluation result.
//!
//! # Entry point
//!
//! ```text
//! survey::evaluate(&Net, &Protocol, Option<&HeadingInput>, &EvaluationParams)
//!     -> Result<Evaluation, EvaluationError>
//! ```
//!
//! - [`Net`]: one net version (points with id, `e_m`, `n_m`, optional `h_m` and standard
//!   deviations). Results name the version they used (`net_id`).
//! - [`Protocol`]: stations and far targets at head and foot, raw direction set
//!   measurements and/or angles reduced elsewhere (each with its `source`), the runs with
//!   their travel windows and protocol exclusions.
//! - [`HeadingInput`]: heading changes per travel (e.g. from the navigation engine) or an
//!   attitude table (KINGSPAD ATT). Optional: runs may carry `heading_change_deg` in the
//!   protocol, or their angles as ΔΨ that already contain Ψ.
//! - [`EvaluationParams`]: screening limits, the outlier test, the budget terms of
//!   Tables 7.3 and 7.11 and the comparison settings; `Default` gives the seed's values.
//! - [`Evaluation`]: the result, serde with units in the field names; [`report_csv`]
//!   renders its per-run table and its summary.
//! - [`EvaluationError`]: names the item at fault (point id, run, set measurement, set,
//!   target, face, field); [`EvaluationError::code`] gives a stable kind for HTTP problem
//!   types. Every such error is the client's (a 4xx).
//!
//! All public serde types derive `utoipa::ToSchema` for the service's OpenAPI document.
//!
//! Leica GSI-8/GSI-16 import and export of direction sets are in [`gsi`], a station's
//! whole session in one GSI file in [`gsi_session`], and the campaign set-up that gives the
//! instrument's point names their roles in [`setup`]; the seed's
//! campaigns and net versions, as JSON fixtures, in [`seed_data`]; the survey simulator
//! (a net and a protocol with raw direction sets from the plate's attitude at every stop,
//! with their known answer) in [`simulation`].
//!
//! # Sign conventions
//!
//! Theodolite readings and headings both run clockwise; angles are "to − from"
//! (β = r_anchor − r_far target, α = r_reflector − r_anchor). The re-seat correction of
//! (7.2) is applied as Ψ_auf^korr = Ψ_auf + (r_o^i − r_o^{i+1}); see [`transfer`] for the
//! derivation and why the seed's printed sign is not used.

pub mod budget;
pub mod comparison;
pub mod error;
mod evaluate;
pub mod gsi;
pub mod gsi_session;
pub mod headings;
pub mod net;
pub mod params;
pub mod protocol;
pub mod reduction;
pub mod report_csv;
pub mod result;
pub mod screening;
pub mod seed_data;
pub mod set_parts;
pub mod setup;
pub mod simulation;
pub mod stats;
pub mod transfer;

pub use error::EvaluationError;
pub use evaluate::{budget_totals, evaluate};
pub use headings::{AttitudeRecord, HeadingInput, TravelHeading, parse_attitude_table};
pub use net::{Net, NetPoint};
pub use params::EvaluationParams;
pub use protocol::Protocol;
pub use result::Evaluation;

#[cfg(test)]
mod schema_tests {
    use super::*;
    use utoipa::OpenApi;

    #[derive(OpenApi)]
    #[openapi(components(schemas(Net, Protocol, HeadingInput, EvaluationParams, Evaluation)))]
    struct Doc;

    /// The public serde types publish a JSON schema with their unit-carrying field names.
    #[test]
    fn schemas_name_the_fields_with_units() {
        let json = serde_json::to_string(&Doc::openapi()).unwrap();
        for name in [
            "delta_psi_gon",
            "deviation_mgon",
            "sd_mean_mgon",
            "duration_s",
            "hz_gon",
            "heading_change_deg",
            "heading_sd_arcsec",
            "e_m",
        ] {
            assert!(json.contains(name), "schema lacks {name}");
        }
    }
}
