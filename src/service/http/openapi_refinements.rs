//! What the OpenAPI derive macros cannot say, added to the generated document: query
//! parameters whose valid combinations are alternatives (an upload's kind decides which
//! labels it may carry; a CSV, LandXML or Gama net names exactly one of lineage and
//! supersedes), and the links from the responses that create resources to the operations
//! that use their ids, so that a client (or a fuzzer's stateful phase) can follow them.
//!
//! Alternatives are one exploded `form` object parameter with `oneOf`: on the wire it is
//! the same flat query (`?kind=imu&format=imr`) that the handlers read.

use super::extract::{DESCRIPTION_PATTERN, NAME_PATTERN};
use super::files::FILENAME_PATTERN;
use serde_json::{Value, json};
use utoipa::Modify;
use utoipa::openapi::OpenApi;

/// The IMU formats `format` may name, as the decoders spell them.
const IMU_FORMATS: [&str; 6] = ["imr", "ixcom", "psins", "kf-gins", "csv", "xio"];

pub struct Refinements;

impl Modify for Refinements {
    fn modify(&self, openapi: &mut OpenApi) {
        let mut document = serde_json::to_value(&*openapi).expect("the document is JSON");
        for method in ["post", "put"] {
            replace_query(
                &mut document,
                "/api/v1/campaigns/{id}/files",
                method,
                upload_query(),
            );
        }
        replace_query(&mut document, "/api/v1/nets/csv", "post", net_query(true));
        for path in ["/api/v1/nets/landxml", "/api/v1/nets/gama"] {
            replace_query(&mut document, path, "post", net_query(false));
        }
        add_property_constraints(&mut document);
        add_links(&mut document);
        *openapi = serde_json::from_value(document).expect("the refined document reads back");
    }
}

/// `(schema, property, keywords)`: the server's rules on request bodies that the derive
/// macros cannot take (they accept only literal patterns): names and descriptions as
/// [`text_fault`](super::extract::text_fault) checks them, the net's plausible coordinate
/// ranges (`survey::net`, metres), the ride limits (positive), the plate offsets (E, N).
fn property_constraints() -> Vec<(&'static str, &'static str, Value)> {
    let name = json!({"minLength": 1, "pattern": NAME_PATTERN});
    let description = json!({"pattern": DESCRIPTION_PATTERN});
    let within = |limit_m: f64| json!({"minimum": -limit_m, "maximum": limit_m});
    let sd = json!({"minimum": 0.0, "maximum": 1e3});
    let positive = json!({"exclusiveMinimum": 0.0});
    vec![
        ("CreateCampaign", "name", name.clone()),
        ("CreateCampaign", "site", name.clone()),
        ("CreateCampaign", "description", description.clone()),
        ("CreateToken", "name", name.clone()),
        ("FirstNetVersion", "name", name.clone()),
        ("FirstNetVersion", "lineage", name.clone()),
        ("FirstNetVersion", "description", description.clone()),
        ("NetRevision", "name", name.clone()),
        ("NetRevision", "description", description),
        ("NetPoint", "id", name),
        ("NetPoint", "e_m", within(1e8)),
        ("NetPoint", "n_m", within(1e8)),
        ("NetPoint", "h_m", within(1e5)),
        ("NetPoint", "sd_e_m", sd.clone()),
        ("NetPoint", "sd_n_m", sd.clone()),
        ("NetPoint", "sd_h_m", sd),
        ("RideLimits", "people_speed_mps", positive.clone()),
        ("RideLimits", "goods_speed_mps", positive.clone()),
        ("RideLimits", "acceleration_mps2", positive.clone()),
        ("RideLimits", "jerk_mps3", positive),
        // `[f64; 2]`: exactly E and N.
        (
            "PositionTransferParams",
            "plate_offset_head_m",
            json!({"minItems": 2, "maxItems": 2}),
        ),
        (
            "PositionTransferParams",
            "plate_offset_foot_m",
            json!({"minItems": 2, "maxItems": 2}),
        ),
    ]
}

fn add_property_constraints(document: &mut Value) {
    for (schema, property, keywords) in property_constraints() {
        let target = &mut document["components"]["schemas"][schema]["properties"][property];
        assert!(
            target.is_object(),
            "schema {schema} has a property {property}"
        );
        for (keyword, value) in keywords.as_object().expect("keywords are an object") {
            target[keyword] = value.clone();
        }
    }
}

/// Drops an operation's query parameters and puts `parameter` in their place.
fn replace_query(document: &mut Value, path: &str, method: &str, parameter: Value) {
    let operation = &mut document["paths"][path][method];
    let parameters = operation["parameters"]
        .as_array_mut()
        .unwrap_or_else(|| panic!("{method} {path} has parameters"));
    parameters.retain(|p| p["in"] != "query");
    parameters.push(parameter);
}

fn exploded_object(name: &str, description: &str, alternatives: Vec<Value>) -> Value {
    json!({
        "name": name,
        "in": "query",
        "required": true,
        "style": "form",
        "explode": true,
        "description": description,
        "schema": {"oneOf": alternatives},
    })
}

fn name(description: &str) -> Value {
    json!({"type": "string", "minLength": 1, "pattern": NAME_PATTERN, "description": description})
}

fn filename() -> Value {
    json!({
        "type": "string",
        "minLength": 1,
        // Characters, each at most 4 bytes: within the server's 255-byte limit.
        "maxLength": 63,
        "pattern": FILENAME_PATTERN,
        "description": "The file's name, kept for downloads (a multipart part's own filename wins).",
    })
}

fn upload_query() -> Value {
    exploded_object(
        "upload",
        "What the file is (`kind`) and the labels that kind takes, as flat query parameters.",
        vec![
            json!({
                "title": "IMU recording",
                "type": "object",
                "additionalProperties": false,
                "required": ["kind"],
                "properties": {
                    "kind": {"type": "string", "enum": ["imu"]},
                    "filename": filename(),
                    "format": {
                        "type": "string",
                        "enum": IMU_FORMATS,
                        "description": "Decode as this format instead of recognising it from the first bytes.",
                    },
                },
            }),
            json!({
                "title": "GSI session",
                "description": "A Leica GSI-8/16 file of a station's whole session, split into sets with the campaign's set-up.",
                "type": "object",
                "additionalProperties": false,
                "required": ["kind", "station"],
                "properties": {
                    "kind": {"type": "string", "enum": ["protocol"]},
                    "filename": filename(),
                    "station": name("The set-up's head or foot station."),
                },
            }),
            json!({
                "title": "JSON protocol, set-up or attitude table",
                "type": "object",
                "additionalProperties": false,
                "required": ["kind"],
                "properties": {
                    "kind": {"type": "string", "enum": ["protocol", "attitude"]},
                    "filename": filename(),
                },
            }),
            json!({
                "title": "GSI set measurement",
                "description": "A Leica GSI-8/16 file of one set measurement at one station.",
                "type": "object",
                "additionalProperties": false,
                "required": ["kind", "set_id", "station"],
                "properties": {
                    "kind": {"type": "string", "enum": ["protocol"]},
                    "filename": filename(),
                    "set_id": name("The id of the set measurement, as the JSON protocol's runs reference it."),
                    "station": name("The station's point id."),
                    "time_s": {
                        "type": "number",
                        "description": "Time of the measurement, seconds on the campaign's time scale.",
                    },
                    "single_face": {
                        "type": "boolean",
                        "description": "The whole measurement is single-face.",
                    },
                    "single_face_targets": {
                        "type": "string",
                        "pattern": NAME_PATTERN,
                        "description": "Comma-separated GSI names of targets measured in one face only (`AM`, `PM`, `GAP1`, `GAP1U` or a point id).",
                    },
                },
            }),
        ],
    )
}

/// The query of a CSV (`columns`), LandXML or Gama net: its name and placement, and for CSV the
/// columns the upload names.
fn net_query(columns: bool) -> Value {
    let column = |what: &str| {
        name(&format!(
            "The column of the {what}: a header of the file (case-insensitive) or a 1-based column number."
        ))
    };
    let alternative = |title: &str, placement: &str, schema: Value| {
        let mut properties = json!({
            "name": name("Name of the version, unique in its lineage."),
            "description": {"type": "string", "pattern": DESCRIPTION_PATTERN},
            placement: schema,
        });
        if columns {
            properties["id_column"] = column("point ids");
            properties["east_column"] = column("eastings (`Y` in the Swiss convention)");
            properties["north_column"] = column("northings (`X` in the Swiss convention)");
            properties["height_column"] = column("heights");
        }
        json!({
            "title": title,
            "type": "object",
            "additionalProperties": false,
            "required": ["name", placement],
            "properties": properties,
        })
    };
    let description = if columns {
        "The version's name, exactly one of `lineage` and `supersedes`, and optionally the columns that hold the point ids, eastings, northings and heights (needed where the headers are `X` and `Y` and the coordinates are not LV95 or LV03 sized, or the file has no header line), as flat query parameters."
    } else {
        "The version's name, and exactly one of `lineage` and `supersedes`, as flat query parameters."
    };
    exploded_object(
        "net",
        description,
        vec![
            alternative(
                "First version of a new lineage",
                "lineage",
                name("Name of the new lineage."),
            ),
            alternative(
                "Revision",
                "supersedes",
                json!({"type": "string", "format": "uuid",
                       "description": "Id of the superseded version, the newest of its lineage."}),
            ),
        ],
    )
}

/// `(operation, status, link name, target operation id, parameter → runtime expression)`.
type Link = (
    (&'static str, &'static str),
    &'static str,
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

const LINKS: &[Link] = &[
    (
        ("/api/v1/nets", "post"),
        "201",
        "GetNetVersion",
        "get_net_version",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/nets", "post"),
        "201",
        "GetLineage",
        "get_lineage",
        &[("id", "$response.body#/lineage_id")],
    ),
    (
        ("/api/v1/nets/csv", "post"),
        "201",
        "GetNetVersion",
        "get_net_version",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/nets/landxml", "post"),
        "201",
        "GetNetVersion",
        "get_net_version",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/nets/gama", "post"),
        "201",
        "GetNetVersion",
        "get_net_version",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/lineages", "get"),
        "200",
        "GetHeadVersion",
        "get_net_version",
        &[("id", "$response.body#/0/head_version_id")],
    ),
    (
        ("/api/v1/lineages", "get"),
        "200",
        "HeadVersionBearing",
        "net_bearing",
        &[("id", "$response.body#/0/head_version_id")],
    ),
    (
        ("/api/v1/campaigns", "post"),
        "201",
        "GetCampaign",
        "get_campaign",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns", "post"),
        "201",
        "UploadFile",
        "upload_file",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns", "post"),
        "201",
        "ListFiles",
        "list_campaign_files",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns", "post"),
        "201",
        "TriggerEvaluation",
        "trigger_evaluation",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns", "post"),
        "201",
        "ListNavigations",
        "list_campaign_navigations",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/navigations", "get"),
        "200",
        "GetNavigation",
        "get_navigation",
        &[("id", "$response.body#/0/id")],
    ),
    (
        ("/api/v1/campaigns", "post"),
        "201",
        "ListEvaluations",
        "list_evaluations",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/files", "post"),
        "201",
        "GetFile",
        "get_file",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/files", "post"),
        "201",
        "DownloadFile",
        "download_file",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/files", "put"),
        "201",
        "GetFile",
        "get_file",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns", "post"),
        "201",
        "ArchiveCampaign",
        "archive_campaign",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}", "delete"),
        "200",
        "RestoreCampaign",
        "restore_campaign",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/files", "post"),
        "201",
        "RetireFile",
        "retire_file",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/evaluations", "post"),
        "202",
        "GetJob",
        "get_job",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/evaluations", "post"),
        "202",
        "CancelJob",
        "cancel_job",
        &[("id", "$response.body#/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/evaluations", "get"),
        "200",
        "GetEvaluation",
        "get_evaluation",
        &[("id", "$response.body#/0/id")],
    ),
    (
        ("/api/v1/campaigns/{id}/evaluations", "get"),
        "200",
        "ListPlots",
        "list_evaluation_plots",
        &[("id", "$response.body#/0/id")],
    ),
    (
        ("/api/v1/evaluations/{id}", "get"),
        "200",
        "GetNavigation",
        "get_navigation",
        &[("id", "$response.body#/provenance/navigation/navigation_id")],
    ),
    (
        ("/api/v1/jobs", "get"),
        "200",
        "GetJob",
        "get_job",
        &[("id", "$response.body#/0/id")],
    ),
    (
        ("/api/v1/tokens", "post"),
        "201",
        "RevokeToken",
        "revoke_token",
        &[("id", "$response.body#/id")],
    ),
];

fn add_links(document: &mut Value) {
    for ((path, method), status, link, target, parameters) in LINKS {
        let response = &mut document["paths"][*path][*method]["responses"][*status];
        assert!(
            response.is_object(),
            "{method} {path} documents {status} for its link {link}"
        );
        let parameters: serde_json::Map<String, Value> = parameters
            .iter()
            .map(|(name, expression)| ((*name).to_owned(), json!(expression)))
            .collect();
        response["links"][*link] = json!({"operationId": target, "parameters": parameters});
    }
}
