//! The page's files, embedded in the binary at build time: nothing is fetched from
//! anywhere at run time and nothing needs a build step (plain ES modules and CSS).

use sha2::{Digest, Sha256};
use std::sync::LazyLock;

/// One embedded file.
#[derive(Debug)]
pub struct Asset {
    /// Path under `/app/`, e.g. `js/api.js`.
    pub path: &'static str,
    /// `Content-Type` to serve it with.
    pub content_type: &'static str,
    pub bytes: &'static [u8],
    /// Strong entity tag: the first 16 bytes of the content's sha-256, hex, quoted.
    pub etag: String,
}

const HTML: &str = "text/html; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";
// RFC 9239: the one registered media type for JavaScript; module scripts need it (or
// another JavaScript type) to run at all.
const JS: &str = "text/javascript; charset=utf-8";
const SVG: &str = "image/svg+xml";

macro_rules! asset {
    ($path:literal, $content_type:expr) => {
        (
            $path,
            $content_type,
            include_bytes!(concat!("static/", $path)),
        )
    };
}

/// Every file of the page, `index.html` first.
const FILES: &[(&str, &str, &[u8])] = &[
    asset!("index.html", HTML),
    asset!("style.css", CSS),
    asset!("icon.svg", SVG),
    asset!("js/main.js", JS),
    asset!("js/api.js", JS),
    asset!("js/dom.js", JS),
    asset!("js/format.js", JS),
    asset!("js/upload.js", JS),
    asset!("js/session.js", JS),
    asset!("js/views/signin.js", JS),
    asset!("js/views/campaigns.js", JS),
    asset!("js/views/campaign.js", JS),
    asset!("js/views/jobs.js", JS),
    asset!("js/views/evaluation.js", JS),
    asset!("js/views/tables.js", JS),
    asset!("js/views/plots.js", JS),
    asset!("js/views/navigation.js", JS),
    asset!("js/views/setup.js", JS),
    asset!("js/views/problem.js", JS),
];

static ASSETS: LazyLock<Vec<Asset>> = LazyLock::new(|| {
    FILES
        .iter()
        .map(|&(path, content_type, bytes)| Asset {
            path,
            content_type,
            bytes,
            etag: format!("\"{}\"", hex::encode(&Sha256::digest(bytes)[..16])),
        })
        .collect()
});

/// The asset at `path` (relative to `/app/`), if there is one.
pub fn find(path: &str) -> Option<&'static Asset> {
    ASSETS.iter().find(|a| a.path == path)
}

/// The page itself.
pub fn index() -> &'static Asset {
    &ASSETS[0]
}

/// All assets, for tests.
#[cfg(test)]
pub fn all() -> &'static [Asset] {
    &ASSETS
}
