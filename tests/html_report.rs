//! report.html through the binary and in a real browser: written by `run`
//! for the paper's PUMA and two real data sets, self-contained (no address
//! of any kind), small, every section present with at least 5 SVG plots,
//! the truth column only for a simulation, `robocal report` giving the same
//! bytes from report.json and residuals.csv, and each page rendered by
//! headless Chromium without console messages into a screenshot that is
//! not blank.
//!
//! Chromium is /usr/bin/chromium (or $CHROMIUM). Without it the browser
//! check is skipped with a note, unless ROBOCAL_REQUIRE_BROWSER=1 (set by
//! .ci/run, which installs it) makes it a failure.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

mod support;
use std::path::{Path, PathBuf};
use std::process::Command;
#[path = "support/binary.rs"]
mod binary;
use binary::{robocal, stderr};

const SECTIONS: [&str; 7] = [
    "summary",
    "errors",
    "distribution",
    "parameters",
    "identifiability",
    "cross-validation",
    "compensation",
];

fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if path.is_file() {
        return Some(path);
    }
    assert!(
        std::env::var("ROBOCAL_REQUIRE_BROWSER").as_deref() != Ok("1"),
        "ROBOCAL_REQUIRE_BROWSER=1 but no Chromium at {}",
        path.display()
    );
    eprintln!(
        "note: no Chromium at {}: the browser check is skipped",
        path.display()
    );
    None
}

/// Chromium with the flags this machine's closed network needs.
fn browser(chromium: &Path, profile: &Path) -> Command {
    let mut c = Command::new(chromium);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// The page's DOM after loading, and the console lines Chromium logged.
fn render(chromium: &Path, page: &Path, shot: &Path) -> (String, Vec<String>) {
    let profile = tempfile::tempdir().unwrap();
    let url = format!("file://{}", page.display());
    let o = browser(chromium, profile.path())
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    assert!(o.status.success(), "chromium --dump-dom: {}", stderr(&o));
    let console: Vec<String> = String::from_utf8_lossy(&o.stderr)
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught") || l.contains("net::ERR"))
        .map(str::to_string)
        .collect();
    let profile = tempfile::tempdir().unwrap();
    let s = browser(chromium, profile.path())
        .arg("--window-size=1200,2400")
        .arg(format!("--screenshot={}", shot.display()))
        .arg(&url)
        .output()
        .unwrap();
    assert!(s.status.success(), "chromium --screenshot: {}", stderr(&s));
    (String::from_utf8_lossy(&o.stdout).into_owned(), console)
}

/// The fraction of a PNG's pixels that are not (near) white.
fn ink(png_path: &Path) -> f64 {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let pixels = buf[..info.buffer_size()].chunks(channels);
    let total = (info.width * info.height) as f64;
    let inked = pixels
        .filter(|p| p.iter().take(3).any(|&c| c < 230))
        .count() as f64;
    inked / total
}

fn page_of(config: &str, out: &Path) -> String {
    binary::run_into(config, out);
    std::fs::read_to_string(out.join("report.html")).unwrap()
}

#[test]
fn report_pages_are_complete_self_contained_and_render() {
    let dir = tempfile::tempdir().unwrap();
    let browser = chromium();
    for (config, simulated) in [
        ("configs/puma.yaml", true),
        ("configs/ur10-mocap.yaml", false),
        ("configs/tiago-mocap-3markers.yaml", false),
    ] {
        let out = dir.path().join(config.replace('/', "_"));
        let page = page_of(config, &out);
        for banned in ["http://", "https://", "//"] {
            assert!(
                !page.contains(banned),
                "{config}: the page holds '{banned}'"
            );
        }
        for tag in ["<script", "<img", "<link", "@import", "url("] {
            assert!(!page.contains(tag), "{config}: the page holds {tag}");
        }
        assert!(
            page.len() < 2 * 1024 * 1024,
            "{config}: {} bytes",
            page.len()
        );
        assert!(
            page.matches("<svg").count() >= 5,
            "{config}: {} plots",
            page.matches("<svg").count()
        );
        for id in SECTIONS {
            assert!(
                page.contains(&format!("<section id=\"{id}\">")),
                "{config}: no section {id}"
            );
        }
        assert_eq!(
            page.contains("truth (equivalent)"),
            simulated,
            "{config}: truth column"
        );
        // The same page again from the saved report and residuals.
        let again = out.join("again.html");
        let o = robocal(&[
            "report",
            out.join("report.json").to_str().unwrap(),
            "-o",
            again.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            std::fs::read_to_string(&again).unwrap() == page,
            "{config}: robocal report differs"
        );
        if let Some(chromium) = &browser {
            let shot = out.join("shot.png");
            let (dom, console) = render(chromium, &out.join("report.html"), &shot);
            assert!(console.is_empty(), "{config}: console: {console:?}");
            for id in SECTIONS {
                assert!(
                    dom.contains(&format!("id=\"{id}\"")),
                    "{config}: rendered without {id}"
                );
            }
            assert!(dom.matches("<svg").count() >= 5, "{config}: rendered plots");
            let ink = ink(&shot);
            assert!(
                ink > 0.02,
                "{config}: the screenshot is blank ({ink:.4} of its pixels inked)"
            );
        }
    }
}

/// `robocal report`'s bad inputs: exit 2, the file named, nothing written.
#[test]
fn report_bad_inputs_fail_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("bad.json"), "{\"robot\": 3}").unwrap();
    std::fs::create_dir(d.join("run")).unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![d.join("none.json").display().to_string()], "none.json"),
        (
            vec![d.join("bad.json").display().to_string()],
            "not a robocal report.json",
        ),
        (vec![d.join("run").display().to_string()], "run"),
    ];
    for (args, words) in cases {
        let mut all = vec!["report".to_string()];
        all.extend(args);
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        let o = robocal(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(words), "{all:?}: {}", stderr(&o));
    }
    // Not over the run's own outputs, and only as .html.
    let run = d.join("own");
    page_of("configs/puma.yaml", &run);
    for (target, words) in [
        ("report.json", "one of the run's own outputs"),
        ("page.txt", "a .html file"),
    ] {
        let before = std::fs::read(run.join("report.json")).unwrap();
        let o = robocal(&[
            "report",
            run.join("report.json").to_str().unwrap(),
            "-o",
            run.join(target).to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{target}: {}", stderr(&o));
        assert!(stderr(&o).contains(words), "{target}: {}", stderr(&o));
        assert_eq!(std::fs::read(run.join("report.json")).unwrap(), before);
    }
    // Another run's residuals.
    let other = d.join("other");
    page_of("configs/ur5e-sim.yaml", &other);
    std::fs::copy(other.join("residuals.csv"), run.join("residuals.csv")).unwrap();
    let o = robocal(&[
        "report",
        run.join("report.json").to_str().unwrap(),
        "-o",
        d.join("y.html").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not from the same run"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("y.html").exists());
    // A report whose residuals.csv is gone.
    let out = d.join("ok");
    page_of("configs/puma.yaml", &out);
    std::fs::remove_file(out.join("residuals.csv")).unwrap();
    let o = robocal(&[
        "report",
        out.join("report.json").to_str().unwrap(),
        "-o",
        d.join("x.html").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("residuals.csv"), "{}", stderr(&o));
    assert!(!d.join("x.html").exists());
}
