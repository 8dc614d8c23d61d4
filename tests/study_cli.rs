//! `ringpack study` end to end at a tiny size: two cases of the diesel BOD2 sweep (8
//! cells, one cycle, in parallel) and the 110 mbar transient (6 cells, three cycles);
//! checks the per-case outputs and figures, the study table and the comparison figures,
//! `--list`, and the errors for an unknown study or case.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use common::{fresh_dir, repo_root, RINGPACK};
use ringpack::io::read_output::TimeSeries;

fn study(args: &[&str], out: &Path) -> Output {
    Command::new(RINGPACK)
        .arg("study")
        .args(args)
        .arg("--config-dir")
        .arg(repo_root().join("config"))
        .arg("--out")
        .arg(out)
        .output()
        .expect("run ringpack study")
}

fn png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > 20_000 && bytes.starts_with(b"\x89PNG"),
        "{}: {} bytes",
        path.display(),
        bytes.len()
    );
    let svg = path.with_extension("svg");
    assert!(svg.is_file(), "{}", svg.display());
}

#[test]
fn diesel_sweep_two_cases_writes_cases_table_and_comparisons() {
    let out = fresh_dir("study_bod2");
    let run = study(
        &[
            "diesel-bod2",
            "--cells",
            "8",
            "--cycles",
            "1",
            "--jobs",
            "2",
            "--case",
            "bod2_20um",
            "--case",
            "bod2_80um",
        ],
        &out,
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "study: {stderr}");
    let dir = out.join("diesel-bod2");
    for case in ["bod2_20um", "bod2_80um"] {
        let c = dir.join(case);
        for f in ["timeseries.csv", "profiles.csv", "summary.json"] {
            assert!(c.join(f).is_file(), "{}", c.join(f).display());
        }
        png(&c.join("figures/ring2_second_groove_film.png"));
        png(&c.join("figures/ring2_second_lift_twist.png"));
    }
    assert!(!dir.join("bod2_40um").exists(), "only the chosen cases run");

    let csv = std::fs::read_to_string(dir.join("study.csv")).expect("study.csv");
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    let header: Vec<&str> = lines[0].split(',').collect();
    assert!(
        header.contains(&"second_oil_accumulated_bod_mg"),
        "{}",
        lines[0]
    );
    assert!(
        lines[1].starts_with("bod2_20um,BOD2 = 20 µm,20,ok,1,8,"),
        "{}",
        lines[1]
    );
    assert!(
        lines[2].contains("rings.second.reservoirs.bod_m=80.0e-6"),
        "{}",
        lines[2]
    );

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).expect("json"))
            .expect("study.json parses");
    let cases = json["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 2);
    let bod = |k: usize| {
        cases[k]["oil_accumulated_mg"][1][3]
            .as_f64()
            .expect("number")
    };
    let blowby = cases[0]["blowby_l_per_min"].as_f64().expect("blowby");
    assert!(blowby > 0.0 && blowby.is_finite(), "{blowby}");
    // different oil supplies give different BOD2 oil flows
    assert!((bod(0) - bod(1)).abs() > 0.0, "{} {}", bod(0), bod(1));

    for f in [
        "compare_oil_accumulated",
        "compare_clearance_film",
        "compare_lift_twist",
        "compare_pressure_difference",
        "compare_oil_per_cycle",
        "compare_groove_film_45deg",
    ] {
        png(&dir.join(format!("figures/{f}.png")));
    }
    let svg =
        std::fs::read_to_string(dir.join("figures/compare_oil_accumulated.svg")).expect("svg");
    assert!(svg.contains("BOD2 = 80 µm"), "legend names the cases");
}

#[test]
fn transient_writes_groove_filling_and_pictures_by_cycle() {
    let out = fresh_dir("study_transient");
    let run = study(
        &["transient-110mbar", "--cells", "6", "--cycles", "3"],
        &out,
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "study: {stderr}");
    let c = out.join("transient-110mbar/filling");
    png(&c.join("figures/groove_filling.png"));
    png(&c.join("figures/ring1_top_groove_film_cycles_363deg.png"));
    // profiles at 363 deg of cycles 0, 1, 2 (the thesis' cycles 1, 2, 3)
    let prof = std::fs::read_to_string(c.join("profiles.csv")).expect("profiles");
    let mut cycles: Vec<&str> = prof
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').next())
        .collect();
    cycles.dedup();
    assert_eq!(cycles, vec!["0", "1", "2"]);
    let ts = std::fs::read_to_string(c.join("timeseries.csv")).expect("timeseries");
    let header: Vec<&str> = ts.lines().next().unwrap_or_default().split(',').collect();
    let k = header
        .iter()
        .position(|h| *h == "ring1_top_groove_oil_fill")
        .expect("groove_oil_fill column");
    let first: f64 = ts
        .lines()
        .nth(1)
        .and_then(|l| l.split(',').nth(k))
        .and_then(|v| v.parse().ok())
        .expect("value");
    // the run starts from the configured 10 % fill
    assert!((first - 0.1).abs() < 0.01, "{first}");
}

/// `-p` reaches every case: the 110 mbar transient with the top ring's inner reservoirs
/// fixed (the thesis' runs; the example files let them follow the groove oil), whose TID
/// and BID heights then stay at the configured 5 µm while the fill moves.
#[test]
fn overrides_apply_to_every_case() {
    let out = fresh_dir("study_override");
    let key = "rings.top.inner_reservoirs_follow_groove_oil=false";
    let run = study(
        &[
            "transient-110mbar",
            "--cells",
            "6",
            "--cycles",
            "1",
            "-p",
            key,
        ],
        &out,
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "study: {stderr}");
    let dir = out.join("transient-110mbar");
    let csv = std::fs::read_to_string(dir.join("study.csv")).expect("study.csv");
    assert!(csv.lines().nth(1).is_some_and(|l| l.contains(key)), "{csv}");
    let ts = TimeSeries::read(&dir.join("filling/timeseries.csv")).expect("timeseries");
    let col = |name: &str| ts.column(name).unwrap_or_else(|e| panic!("{e}"));
    let fill = col("ring1_top_groove_oil_fill");
    let tid = col("ring1_top_reservoir_tid_m");
    let bid = col("ring1_top_reservoir_bid_m");
    let tod = col("ring1_top_reservoir_tod_m");
    let moved = fill.iter().any(|f| (f - 0.1).abs() > 1e-3);
    assert!(moved, "the groove oil changes over a cycle");
    for k in 0..fill.len() {
        let want = 5e-6;
        assert!(
            (tid[k] - want).abs() <= 1e-9 * 5e-6,
            "{k}: {} vs {want}",
            tid[k]
        );
        assert!(
            (bid[k] - want).abs() <= 1e-9 * 5e-6,
            "{k}: {} vs {want}",
            bid[k]
        );
        assert_eq!(tod[k], 5e-6, "the outer reservoirs stay");
    }
    // a bad key names itself before any case runs
    let run = study(&["transient-110mbar", "-p", "rings.top.nope=1"], &out);
    assert_eq!(run.status.code(), Some(2));
    let e = String::from_utf8_lossy(&run.stderr);
    assert!(e.contains("rings.top.nope"), "{e}");
}

#[test]
fn list_and_errors() {
    let out = fresh_dir("study_errors");
    let run = Command::new(RINGPACK)
        .args(["study", "--list"])
        .output()
        .expect("run");
    assert!(run.status.success());
    let text = String::from_utf8_lossy(&run.stdout);
    for name in [
        "diesel-bod2",
        "diesel-tod2",
        "si-500mbar",
        "si-150mbar",
        "transient-110mbar",
        "draining-500mbar",
    ] {
        assert!(text.contains(name), "{name} in {text}");
    }
    assert!(
        text.contains("3.2.2") && text.contains("Table 4-6"),
        "{text}"
    );

    let run = study(&["nope"], &out);
    assert_eq!(run.status.code(), Some(2));
    let e = String::from_utf8_lossy(&run.stderr);
    assert!(
        e.contains("unknown study `nope`") && e.contains("si-500mbar"),
        "{e}"
    );

    let run = study(&["diesel-tod2", "--case", "bod2_20um"], &out);
    assert_eq!(run.status.code(), Some(2));
    let e = String::from_utf8_lossy(&run.stderr);
    assert!(
        e.contains("--case bod2_20um") && e.contains("tod2_20um"),
        "{e}"
    );
}
