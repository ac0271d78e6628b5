//! `hilbench run --html` end to end: the page a run writes, rendered by headless Chromium into
//! a PNG, as a person would open it.
//!
//! Needs Debian's `chromium` at /usr/bin/chromium (`apt-get install -y chromium`). Without it
//! the test fails and says so, unless `HILBENCH_SKIP_BROWSER=1`, which skips the browser step
//! (the page is still written and checked).

mod common;
use common::*;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";

/// Runs `cmd` to its end, killing it after `limit`; returns whether it exited successfully.
fn run_with_timeout(cmd: &mut Command, limit: Duration) -> bool {
    let mut child = cmd.spawn().expect("chromium starts");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait for chromium") {
            return status.success();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn the_html_report_renders_in_headless_chromium() {
    let dir = scratch("triangle");
    let html = dir.join("triangle.html");
    let out = Command::new(env!("CARGO_BIN_EXE_hilbench"))
        .args([
            "run",
            "scenarios/servo/triangle.toml",
            "--trials",
            "1",
            "--quiet",
        ])
        .arg("--html")
        .arg(&html)
        .current_dir(repo())
        .output()
        .expect("the hilbench binary runs");
    // 0 (pass) or 3 (a graded failure) both write the page; 1 or 2 would be a fault.
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "{:?}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let page = std::fs::read_to_string(&html).expect("the page is written");
    assert!(page.starts_with("<!DOCTYPE html>"));
    assert!(page.trim_end().ends_with("</html>"));
    assert!(page.contains("servo-triangle"));
    assert!(page.contains("003 Table 10"));
    // The three cases overlaid, then each case's whole trial, command, drive and bus load (no
    // step plots: a triangle is not a step).
    assert_eq!(page.matches("<svg").count(), 1 + 3 * 4);
    assert_eq!(page.matches("</svg>").count(), 1 + 3 * 4);
    assert!(!page.contains("data-plot=\"step\""));
    assert!(page.contains("Command sent by the controller (servo_write"));
    assert!(page.contains("Motor drive applied by the amplifier (duty"));

    if !Path::new(CHROMIUM).exists() {
        if std::env::var("HILBENCH_SKIP_BROWSER").as_deref() == Ok("1") {
            println!("SKIP: {CHROMIUM} not found (HILBENCH_SKIP_BROWSER=1); the page was checked");
            return;
        }
        panic!(
            "{CHROMIUM} not found: apt-get install -y chromium \
             (or set HILBENCH_SKIP_BROWSER=1 to skip the browser step)"
        );
    }
    let png = dir.join("triangle.png");
    let profile = dir.join("chromium-profile");
    std::fs::create_dir_all(&profile).expect("profile dir");
    let ok = run_with_timeout(
        Command::new(CHROMIUM)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--hide-scrollbars",
                "--window-size=1400,3000",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--screenshot={}", png.display()))
            .arg(format!(
                "file://{}",
                html.canonicalize().expect("absolute path").display()
            ))
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
        Duration::from_secs(120),
    );
    assert!(ok, "chromium failed");
    let bytes = std::fs::read(&png).expect("chromium wrote the screenshot");
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "not a PNG: {}",
        png.display()
    );
    // The IHDR chunk: width and height as asked.
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    assert_eq!((be(16), be(20)), (1400, 3000));
    // A blank or error page compresses to a few KB; the report's plots are far more.
    assert!(bytes.len() > 50_000, "{} bytes only", bytes.len());
    println!("screenshot: {} ({} bytes)", png.display(), bytes.len());
    let _ = std::fs::remove_dir_all(&profile);
}
