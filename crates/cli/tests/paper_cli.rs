//! End-to-end tests of `tremor-mpc paper`: the results section of `report.md` (sections, a
//! verdict per claim and per target, numbers that are this run's and never NaN) and
//! `estimators.csv`. The paper run (all built-ins, the sweep, two mass-scale runs and the
//! estimators) is made once and shared by the tests.

mod common;

use common::{cli, fail, succeed, temp_path};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The folder of one `paper --out` run, made on first use.
fn paper_out() -> &'static Path {
    static OUT: OnceLock<PathBuf> = OnceLock::new();
    OUT.get_or_init(|| {
        let out = temp_path("paper-report");
        succeed(cli().args(["paper", "--out"]).arg(&out));
        out
    })
}

fn report() -> String {
    std::fs::read_to_string(paper_out().join("report.md")).unwrap()
}

/// The text of section `heading` (a whole line) up to the next heading of the same or a higher
/// level.
fn section<'a>(report: &'a str, heading: &str) -> &'a str {
    let level = heading.chars().take_while(|c| *c == '#').count();
    let start = report
        .find(&format!("{heading}\n"))
        .unwrap_or_else(|| panic!("no section `{heading}`"));
    let body = &report[start + heading.len()..];
    let end = body
        .lines()
        .scan(0, |at, line| {
            let here = *at;
            *at += line.len() + 1;
            Some((here, line))
        })
        .skip(1)
        .find(|(_, l)| {
            let n = l.chars().take_while(|c| *c == '#').count();
            n > 0 && n <= level && l.chars().nth(n) == Some(' ')
        })
        .map_or(body.len(), |(at, _)| at);
    &body[..end]
}

#[test]
fn report_has_every_section_and_a_verdict_per_claim() {
    let r = report();
    for h in [
        "## Settings",
        "## The paper's claims",
        "## Targets of this project",
        "## Effort against suppression: the fronts (tawe-tremor sweep)",
        "## Estimator accuracy on recorded tremor",
        "## Where we differ from the paper",
        "## For scale",
    ] {
        assert!(!section(&r, h).trim().is_empty(), "empty section `{h}`");
    }
    let settings = section(&r, "## Settings");
    for want in [
        "horizon N = 20",
        "dt = 0.002 s",
        "Q = diag([200.0, 1000.0, 0.1, 0.1])",
        "R = diag([0.4, 0.4])",
        "2026",
        "first 1 s",
        "3-6 Hz",
        "Our `passive` is the exoskeleton holding the pose against gravity with no feedback",
        "the paper's \"passive suppression\" is our `mpc`",
    ] {
        assert!(
            settings.contains(want),
            "Settings lack `{want}`:\n{settings}"
        );
    }
    let claims = section(&r, "## The paper's claims");
    for claim in ["### (a)", "### (b)", "### (c)", "### (d)"] {
        let at = claims
            .find(claim)
            .unwrap_or_else(|| panic!("no claim {claim}"));
        let body = &claims[at..];
        let body = &body[..body[4..].find("### ").map_or(body.len(), |e| e + 4)];
        let verdicts = body.matches("**Verdict: ").count();
        assert_eq!(verdicts, 1, "{claim}: {verdicts} verdicts\n{body}");
        assert!(body.contains(".png)"), "{claim} links no figure");
    }
    assert!(claims.contains("0.07 rad") && claims.contains("sweep/sweep.png"));
    let fronts = section(
        &r,
        "## Effort against suppression: the fronts (tawe-tremor sweep)",
    );
    assert!(fronts.contains("**RUD**") && fronts.contains("**FE**") && fronts.contains("lowest"));
    let scale = section(&r, "## For scale");
    assert!(scale.contains("Zhou et al. 2022") && scale.contains("simulation figures"));
    // The detailed tables the earlier report had stay.
    assert!(r.contains("### tawe-tremor\n") && r.contains("kp=100"));
}

#[test]
fn every_target_has_a_verdict_from_this_run() {
    let r = report();
    let targets = section(&r, "## Targets of this project");
    let rows: Vec<&str> = targets.lines().filter(|l| l.starts_with("| T")).collect();
    assert_eq!(rows.len(), 10, "{targets}");
    let mut met = 0;
    for (i, row) in rows.iter().enumerate() {
        assert!(row.starts_with(&format!("| T{} |", i + 1)), "{row}");
        let verdict = row
            .trim_end()
            .trim_end_matches('|')
            .rsplit('|')
            .next()
            .unwrap()
            .trim();
        assert!(verdict == "met" || verdict == "not met", "{row}");
        met += usize::from(verdict == "met");
    }
    assert!(
        targets.contains(&format!("{met} of 10 targets met.")),
        "{targets}"
    );
    assert!(targets.contains("nominal-mass"), "{targets}");
    // T1's measured value is this run's summary.json, not a typed-in number.
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(paper_out().join("tawe-tremor-active/summary.json")).unwrap(),
    )
    .unwrap();
    let red = &summary["controllers"]["mpc_active"]["tremor_band_power_reduction"];
    let want: Vec<String> = (0..2)
        .map(|a| format!("{:.2} %", 100.0 * red[a].as_f64().unwrap()))
        .collect();
    assert!(
        rows[0].contains(&format!("{} / {}", want[0], want[1])),
        "{} vs {want:?}",
        rows[0]
    );
    let ok = (0..2).all(|a| red[a].as_f64().unwrap() >= 0.99);
    assert_eq!(rows[0].ends_with("| met |"), ok, "{}", rows[0]);
    let builtins = sim::Scenario::builtins().into_iter().map(|s| s.name);
    for dir in builtins.chain([
        "tawe-tremor-active-mass-0.7".into(),
        "tawe-tremor-active-mass-1.3".into(),
    ]) {
        assert!(
            paper_out().join(&dir).join("summary.json").exists(),
            "{dir}"
        );
    }
    for file in [
        "sweep/sweep.csv",
        "sweep/sweep.png",
        "tracking.png",
        "tracking.svg",
    ] {
        assert!(paper_out().join(file).exists(), "{file}");
    }
}

#[test]
fn estimators_csv_parses_and_matches_the_report() {
    let csv = std::fs::read_to_string(paper_out().join("estimators.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (est, horizon, acc, post) = (
        col("estimator"),
        col("horizon_s"),
        col("accuracy"),
        col("posterior"),
    );
    let mut names = std::collections::BTreeSet::new();
    let mut n = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), header.len(), "{line}");
        for c in [acc, post] {
            let v: f64 = f[c].parse().unwrap_or_else(|_| panic!("{line}"));
            assert!(!v.is_nan() && v <= 1.0, "{line}");
        }
        let h: f64 = f[horizon].parse().unwrap();
        assert!(h == 0.01 || h == 0.04, "{line}");
        names.insert(f[est].to_string());
        n += 1;
    }
    for want in ["BMFLC (LMS)", "WFLC", "Kalman BMFLC"] {
        assert!(names.contains(want), "{names:?}");
    }
    // The embedded chfig7's two F/E channels, each estimator, two horizons.
    assert_eq!(n, 2 * names.len() * 2);
    let r = report();
    let table = section(&r, "## Estimator accuracy on recorded tremor");
    assert_eq!(
        table.lines().filter(|l| l.starts_with("| chfig7:")).count(),
        n / 2
    );
    assert!(table.contains("tremor reference") && table.contains("90-98 %"));
}

#[test]
fn no_number_in_the_report_is_nan() {
    let r = report();
    for word in r.split(|c: char| !c.is_ascii_alphanumeric()) {
        let w = word.to_ascii_lowercase();
        assert!(
            w != "nan" && w != "inf" && w != "infinity",
            "`{word}` in the report"
        );
    }
}

#[test]
fn missing_recordings_fail_before_simulating() {
    let dir = temp_path("no-recordings");
    std::fs::create_dir_all(&dir).unwrap();
    let out = temp_path("paper-no-recordings");
    let err = fail(
        cli()
            .args(["paper", "--out"])
            .arg(&out)
            .arg("--recordings")
            .arg(&dir),
    );
    assert!(err.contains("chfig3.csv"), "{err}");
    assert!(!out.join("tawe-tremor").exists());
}
