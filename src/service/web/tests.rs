use super::*;
use axum::body::{Body, to_bytes};
use axum::http::Request;
use sha2::{Digest, Sha256};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use tower::ServiceExt;

async fn get(path: &str, headers: &[(&str, &str)]) -> Response {
    let mut request = Request::get(path);
    for (name, value) in headers {
        request = request.header(*name, *value);
    }
    router::<()>()
        .oneshot(request.body(Body::empty()).unwrap())
        .await
        .unwrap()
}

async fn body_text(response: Response) -> String {
    String::from_utf8(
        to_bytes(response.into_body(), 1 << 24)
            .await
            .unwrap()
            .to_vec(),
    )
    .unwrap()
}

fn header(response: &Response, name: header::HeaderName) -> &str {
    response
        .headers()
        .get(&name)
        .unwrap_or_else(|| panic!("no {name} header"))
        .to_str()
        .unwrap()
}

#[tokio::test]
async fn the_page_is_served_at_the_root_with_its_security_headers() {
    let response = get("/", &[]).await;
    assert_eq!(response.status(), StatusCode::OK);
    assert_eq!(
        header(&response, header::CONTENT_TYPE),
        "text/html; charset=utf-8"
    );
    assert_eq!(
        header(&response, header::CONTENT_SECURITY_POLICY),
        CONTENT_SECURITY_POLICY
    );
    assert_eq!(header(&response, header::X_FRAME_OPTIONS), "DENY");
    assert_eq!(header(&response, header::X_CONTENT_TYPE_OPTIONS), "nosniff");
    assert_eq!(header(&response, header::REFERRER_POLICY), "no-referrer");
    assert_eq!(header(&response, header::CACHE_CONTROL), "no-cache");
    let html = body_text(response).await;
    assert!(html.starts_with("<!doctype html>"));
    assert!(html.contains(r#"<script type="module" src="/app/js/main.js">"#));
}

#[tokio::test]
async fn every_asset_is_served_with_its_content_type_and_entity_tag() {
    for asset in assets::all() {
        let response = get(&format!("/app/{}", asset.path), &[]).await;
        assert_eq!(response.status(), StatusCode::OK, "{}", asset.path);
        let expected = match Path::new(asset.path).extension().unwrap().to_str().unwrap() {
            "html" => "text/html; charset=utf-8",
            "css" => "text/css; charset=utf-8",
            "js" => "text/javascript; charset=utf-8",
            "svg" => "image/svg+xml",
            other => panic!("{}: no content type expected for .{other}", asset.path),
        };
        assert_eq!(header(&response, header::CONTENT_TYPE), expected);
        assert_eq!(header(&response, header::ETAG), asset.etag);
        assert_eq!(header(&response, header::CACHE_CONTROL), "no-cache");
        assert_eq!(header(&response, header::X_CONTENT_TYPE_OPTIONS), "nosniff");
        let bytes = to_bytes(response.into_body(), 1 << 24).await.unwrap();
        assert_eq!(&bytes[..], asset.bytes, "{}", asset.path);
    }
}

#[tokio::test]
async fn a_matching_if_none_match_gets_304_without_a_body() {
    let etag = assets::find("style.css").unwrap().etag.clone();
    for value in [
        etag.clone(),
        format!("W/{etag}"),
        format!("\"0000\", {etag}"),
        "*".to_owned(),
    ] {
        let response = get("/app/style.css", &[("if-none-match", &value)]).await;
        assert_eq!(response.status(), StatusCode::NOT_MODIFIED, "{value}");
        assert_eq!(header(&response, header::ETAG), etag);
        assert!(body_text(response).await.is_empty());
    }
    let response = get("/app/style.css", &[("if-none-match", "\"stale\"")]).await;
    assert_eq!(response.status(), StatusCode::OK);
}

#[test]
fn entity_tags_differ_between_files_and_follow_the_content() {
    let tags: BTreeSet<&str> = assets::all().iter().map(|a| a.etag.as_str()).collect();
    assert_eq!(tags.len(), assets::all().len());
    let css = assets::find("style.css").unwrap();
    let expected = format!("\"{}\"", hex::encode(&Sha256::digest(css.bytes)[..16]));
    assert_eq!(css.etag, expected);
}

#[tokio::test]
async fn an_unknown_file_is_a_404_problem() {
    for path in ["/app/nope.js", "/app/../Cargo.toml", "/app/js/"] {
        let response = get(path, &[]).await;
        assert_eq!(response.status(), StatusCode::NOT_FOUND, "{path}");
        assert_eq!(
            header(&response, header::CONTENT_TYPE),
            "application/problem+json"
        );
        let problem: serde_json::Value = serde_json::from_str(&body_text(response).await).unwrap();
        assert_eq!(problem["status"], 404);
        assert_eq!(problem["type"], "urn:bearing-transfer:problem:not-found");
    }
}

fn static_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src/service/web/static")
}

fn files_under(dir: &Path, base: &Path, out: &mut BTreeSet<String>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files_under(&path, base, out);
        } else {
            let relative = path.strip_prefix(base).unwrap().to_str().unwrap();
            out.insert(relative.replace('\\', "/"));
        }
    }
}

#[test]
fn every_file_of_the_page_is_embedded() {
    let mut on_disk = BTreeSet::new();
    files_under(&static_dir(), &static_dir(), &mut on_disk);
    let embedded: BTreeSet<String> = assets::all().iter().map(|a| a.path.to_owned()).collect();
    assert_eq!(on_disk, embedded);
}

/// The specifiers of an ES module's static imports (`… from './x.js'`, `import './x.js'`).
fn imports(source: &str) -> Vec<&str> {
    ["from '", "import '"]
        .iter()
        .flat_map(|keyword| {
            source.match_indices(keyword).map(move |(i, _)| {
                let rest = &source[i + keyword.len()..];
                &rest[..rest.find('\'').expect("an unterminated import specifier")]
            })
        })
        .collect()
}

fn resolve(from: &str, specifier: &str) -> String {
    let mut parts: Vec<&str> = from.split('/').collect();
    parts.pop();
    for segment in specifier.split('/') {
        match segment {
            "." => {}
            ".." => {
                parts.pop().expect("an import leaves the page's directory");
            }
            s => parts.push(s),
        }
    }
    parts.join("/")
}

#[test]
fn every_module_import_resolves_to_an_embedded_file() {
    let mut checked = 0;
    for asset in assets::all().iter().filter(|a| a.path.ends_with(".js")) {
        let source = std::str::from_utf8(asset.bytes).unwrap();
        for specifier in imports(source) {
            assert!(
                specifier.starts_with("./") || specifier.starts_with("../"),
                "{}: import {specifier:?} is not a relative path to the page's own files",
                asset.path
            );
            let target = resolve(asset.path, specifier);
            assert!(
                assets::find(&target).is_some(),
                "{}: imports {specifier:?}, which is not embedded ({target})",
                asset.path
            );
            checked += 1;
        }
    }
    assert!(
        checked > 20,
        "only {checked} imports found: is the parser broken?"
    );
}

#[test]
fn the_page_refers_only_to_its_own_files() {
    let html = std::str::from_utf8(assets::index().bytes).unwrap();
    let mut referenced = 0;
    for attribute in ["src=\"", "href=\""] {
        for (i, _) in html.match_indices(attribute) {
            let rest = &html[i + attribute.len()..];
            let target = &rest[..rest.find('"').unwrap()];
            if let Some(path) = target.strip_prefix("/app/") {
                assert!(
                    assets::find(path).is_some(),
                    "index.html refers to {target}"
                );
                referenced += 1;
            } else {
                assert!(
                    ["#/", "#/jobs", "/docs", "/openapi.json"].contains(&target),
                    "index.html refers to {target}, which is neither the page's nor the API's"
                );
            }
        }
    }
    assert!(referenced >= 3);
}

#[test]
fn nothing_is_loaded_from_the_internet() {
    for asset in assets::all() {
        let text = std::str::from_utf8(asset.bytes).unwrap();
        for scheme in ["http://", "https://", "//cdn", "@import"] {
            for (i, _) in text.match_indices(scheme) {
                // The SVG namespace is a name, not something fetched.
                let is_namespace = text[..i].ends_with("xmlns=\"")
                    && text[i..].starts_with("http://www.w3.org/2000/svg\"");
                assert!(
                    is_namespace,
                    "{} mentions {scheme} at byte {i}: {:?}",
                    asset.path,
                    &text[i.saturating_sub(40)..(i + 60).min(text.len())]
                );
            }
        }
    }
}
