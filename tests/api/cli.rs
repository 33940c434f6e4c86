//! The binary itself: `serve` prints the one-time admin token on a fresh database, and
//! `token create` prints a token alone on stdout.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

pub(crate) const BINARY: &str = env!("CARGO_BIN_EXE_bearing-transfer");

pub(crate) struct Server {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `serve` on a free port and collects stderr until it listens. Returns the
/// server, its base URL and the stderr lines up to then.
pub(crate) fn serve(data_dir: &std::path::Path) -> (Server, String, Vec<String>) {
    serve_with(data_dir, &[])
}

/// [`serve`] with more arguments.
pub(crate) fn serve_with(
    data_dir: &std::path::Path,
    args: &[&str],
) -> (Server, String, Vec<String>) {
    let mut child = Command::new(BINARY)
        .args(["serve", "--listen", "127.0.0.1:0", "--data-dir"])
        .arg(data_dir)
        .args(args)
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (sender, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if sender.send(line).is_err() {
                break;
            }
        }
    });
    let server = Server { child, lines };
    let mut seen = Vec::new();
    loop {
        let line = server
            .lines
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("serve did not start: {seen:#?}"));
        if let Some(at) = line.find("listening on http://") {
            let url = line[at + "listening on ".len()..]
                .split_whitespace()
                .next()
                .unwrap()
                .to_owned();
            seen.push(line);
            return (server, url, seen);
        }
        seen.push(line);
    }
}

fn token_create(data_dir: &std::path::Path, role: &str) -> String {
    let output = Command::new(BINARY)
        .args([
            "token",
            "create",
            "--role",
            role,
            "--name",
            "from the cli",
            "--data-dir",
        ])
        .arg(data_dir)
        .output()
        .unwrap();
    assert!(output.status.success(), "{output:?}");
    String::from_utf8(output.stdout).unwrap()
}

#[tokio::test]
async fn serve_prints_the_admin_token_once_and_token_create_prints_only_the_token() {
    let dir = tempfile::tempdir().unwrap();
    let client = reqwest::Client::new();

    let (server, url, stderr) = serve(dir.path());
    let admin: Vec<&String> = stderr
        .iter()
        .filter(|l| l.starts_with("admin token: "))
        .collect();
    assert_eq!(admin.len(), 1, "{stderr:#?}");
    let admin = admin[0].trim_start_matches("admin token: ").to_owned();
    let health = client.get(format!("{url}/healthz")).send().await.unwrap();
    assert_eq!(health.status(), 200);
    let tokens = client
        .get(format!("{url}/api/v1/tokens"))
        .bearer_auth(&admin)
        .send()
        .await
        .unwrap();
    assert_eq!(tokens.status(), 200);
    drop(server);

    let stdout = token_create(dir.path(), "reader");
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{stdout:?}");
    assert!(lines[0].starts_with("bt_"));

    // Not a first start any more: no admin token, and the CLI's token works.
    let (_server, url, stderr) = serve(dir.path());
    assert!(
        !stderr.iter().any(|l| l.contains("admin token")),
        "{stderr:#?}"
    );
    let campaigns = client
        .get(format!("{url}/api/v1/campaigns"))
        .bearer_auth(lines[0])
        .send()
        .await
        .unwrap();
    assert_eq!(campaigns.status(), 200);
}

#[test]
fn every_flag_in_the_readme_configuration_table_exists() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let table = &readme[readme.find("## Configuration").unwrap()..];
    let table = &table[..table.find("\n## ").unwrap_or(table.len())];
    let help = Command::new(BINARY)
        .args(["serve", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    let mut flags = 0;
    for row in table.lines().filter(|l| l.starts_with("| `--")) {
        for flag in row.split('`').filter(|f| f.starts_with("--")) {
            flags += 1;
            let documented = help.lines().map(str::trim_start).any(|l| {
                l == flag
                    || l.starts_with(&format!("{flag} "))
                    || l.starts_with(&format!("{flag}, "))
            });
            assert!(documented, "serve --help lacks {flag}");
        }
        for variable in row
            .split('`')
            .filter(|f| f.starts_with("BEARING_TRANSFER_") && !f.contains('…'))
        {
            assert!(
                help.contains(&format!("[env: {variable}=")),
                "serve --help lacks {variable}"
            );
        }
    }
    assert!(flags >= 15, "{flags} flags in the table");
    // And the other way round: every flag of `serve` is in the table.
    // Flag lines are indented by at most six spaces, their descriptions by more.
    for flag in help
        .lines()
        .filter(|l| l.len() - l.trim_start().len() <= 6)
        .map(str::trim_start)
        .filter(|l| l.starts_with('-'))
        .filter_map(|l| l.split([' ', ',']).find(|w| w.starts_with("--")))
        .filter(|f| !["--help", "--version"].contains(f))
    {
        let documented = table
            .lines()
            .filter(|l| l.starts_with("| `--"))
            .any(|row| row.split('`').any(|cell| cell == flag));
        assert!(documented, "the README's configuration table lacks {flag}");
    }
}

#[tokio::test]
async fn the_first_admin_token_can_go_to_a_file_only_its_owner_reads() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let token_file = dir.path().join("admin-token");
    let (_server, url, stderr) = serve_with(
        &dir.path().join("data"),
        &["--admin-token-file", token_file.to_str().unwrap()],
    );
    assert!(
        !stderr.iter().any(|l| l.contains("bt_")),
        "the secret is not on stderr: {stderr:#?}"
    );
    assert!(stderr.iter().any(|l| l.contains("admin token written to")));
    let mode = std::fs::metadata(&token_file).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o600);
    let token = std::fs::read_to_string(&token_file).unwrap();
    let tokens = reqwest::Client::new()
        .get(format!("{url}/api/v1/tokens"))
        .bearer_auth(token.trim())
        .send()
        .await
        .unwrap();
    assert_eq!(tokens.status(), 200);
}

#[test]
fn token_commands_refuse_a_missing_database_unless_asked_to_create_one() {
    let dir = tempfile::tempdir().unwrap();
    let elsewhere = dir.path().join("not-the-servers");
    let refused = Command::new(BINARY)
        .args(["token", "create", "--role", "admin", "--name", "me"])
        .arg("--data-dir")
        .arg(&elsewhere)
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(
        refused.stdout.is_empty(),
        "a token was printed: {refused:?}"
    );
    let message = String::from_utf8_lossy(&refused.stderr);
    assert!(
        message.contains("no database at") && message.contains("--create-database"),
        "{message}"
    );
    assert!(!elsewhere.join("bearing-transfer.sqlite3").exists());
    let listed = Command::new(BINARY)
        .args(["token", "list", "--data-dir"])
        .arg(&elsewhere)
        .output()
        .unwrap();
    assert!(!listed.status.success(), "{listed:?}");

    let created = Command::new(BINARY)
        .args([
            "token",
            "create",
            "--role",
            "admin",
            "--name",
            "me",
            "--create-database",
        ])
        .arg("--data-dir")
        .arg(&elsewhere)
        .output()
        .unwrap();
    assert!(created.status.success(), "{created:?}");
    assert!(String::from_utf8_lossy(&created.stdout).starts_with("bt_"));
    assert!(elsewhere.join("bearing-transfer.sqlite3").exists());
}

#[test]
fn token_list_into_a_closed_pipe_exits_quietly() {
    use std::process::Stdio;
    let dir = tempfile::tempdir().unwrap();
    for n in 0..3 {
        let created = Command::new(BINARY)
            .args(["token", "create", "--role", "reader", "--create-database"])
            .args(["--name", &format!("reader {n}")])
            .arg("--data-dir")
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(created.status.success(), "{created:?}");
    }
    // The reading end is closed before the command writes: every write meets EPIPE.
    let mut child = Command::new(BINARY)
        .args(["token", "list", "--data-dir"])
        .arg(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{:?}: {stderr}", output.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
}

#[tokio::test]
async fn every_request_gets_an_access_log_line_without_the_token() {
    let dir = tempfile::tempdir().unwrap();
    let (server, url, stderr) = serve(dir.path());
    let admin = stderr
        .iter()
        .find_map(|l| l.strip_prefix("admin token: "))
        .expect("a fresh database prints its admin token")
        .to_owned();
    let client = reqwest::Client::new();
    let response = client
        .get(format!("{url}/api/v1/campaigns"))
        .bearer_auth(&admin)
        .header("x-request-id", "access-log-test-1")
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200);
    let refused = client
        .get(format!("{url}/api/v1/campaigns"))
        .bearer_auth("bt_not-a-token")
        .send()
        .await
        .unwrap();
    assert_eq!(refused.status(), 401);

    let mut lines = Vec::new();
    let access = loop {
        let line = server
            .lines
            .recv_timeout(Duration::from_secs(30))
            .unwrap_or_else(|_| panic!("no access log line: {lines:#?}"));
        if line.contains("access-log-test-1") {
            break line;
        }
        lines.push(line);
    };
    for part in [
        "method=GET",
        "path=/api/v1/campaigns",
        "status=200",
        "latency_ms=",
        "request_id=access-log-test-1",
        "token=\"initial admin\"",
    ] {
        assert!(access.contains(part), "no {part} in {access}");
    }
    let failed = loop {
        let line = server
            .lines
            .recv_timeout(Duration::from_secs(30))
            .unwrap_or_else(|_| panic!("no line for the refused request: {lines:#?}"));
        if line.contains("status=401") {
            break line;
        }
        lines.push(line);
    };
    assert!(
        failed.contains("token=\"-\"") || failed.contains("token=-"),
        "{failed}"
    );
    for line in lines.iter().chain([&access, &failed]) {
        assert!(!line.contains(&admin), "the token is in the log: {line}");
        assert!(
            !line.contains("bt_not-a-token"),
            "a presented secret is in the log: {line}"
        );
    }
}
