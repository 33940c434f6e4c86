//! The documents the service keeps, parsed and checked without HTTP or storage: JSON
//! protocols, campaign set-ups, GSI parts (one set measurement per file), GSI sessions (a
//! station's whole session per file), attitude tables, net versions (a
//! new one from JSON, a CSV table or LandXML, checked before it is published; a stored one
//! as the survey library reads it, and its points as CSV and LandXML), JSON bodies in
//! general, and the names and descriptions in them.
//!
//! Every check fails with one error type, [`DocumentError`]: a message and the locations
//! of the faults (JSON pointer, line, column, byte offset, record). The HTTP layer turns it
//! into a problem in one place (`http::problem`); a worker into its job's error message.
//! A new document type gets a file here with its parser and its [`Inspection`], and its
//! upload kind in `service::content`.

mod attitude;
mod error;
mod gsi;
mod json;
mod net;
mod protocol;
mod setup;
mod text;

pub use attitude::{inspect_attitude, parse_attitude};
pub use error::{DocumentError, Fault, Location};
pub use gsi::{GsiParams, GsiPart, read_gsi_part, stored_set_measurement};
pub use json::parse_json;
pub use net::{
    CreateNetVersion, LandXmlHeader, NetVersionDocument, PointColumns, check_net_version, index_of,
    net_of, parse_gama_adjustment, parse_landxml_points, parse_net_version, parse_points_csv,
    points_sha256, write_landxml_points, write_points_csv,
};
pub use protocol::{
    check_points, is_json_protocol, parse_protocol, protocol_heading_sha256, protocol_inspection,
    sha256_hex,
};
pub use setup::{
    check_setup, is_setup, parse_setup, read_session_file, session_inspection, setup_inspection,
};
pub use text::{is_bidi_control, multiline_text_fault, text_fault};

use crate::service::storage::{AnalysisState, FileAnalysis, FileFormat};

/// What the inspection of an upload found, recorded with the file.
#[derive(Debug, Clone)]
pub struct Inspection {
    pub detected_format: Option<FileFormat>,
    pub analysis_state: AnalysisState,
    pub analysis: Option<FileAnalysis>,
}
