//! `ringpack study NAME`: the thesis' case studies (Ke Jia, MIT 2009, chapters 3 and 4).
//!
//! A study is a set of cases; each case is a shipped configuration (`config/*.yaml`)
//! with `-p`-style key overrides (the study's, the case's, then those given with `-p`).
//! Every case is run like `ringpack simulate` into
//! `<out>/<study>/<case>/` (timeseries.csv, profiles.csv, summary.json) and drawn like
//! `ringpack plot` into `<out>/<study>/<case>/figures/`. Independent cases run in
//! parallel (`--jobs`, default: the available cores). The study then writes
//! `<out>/<study>/study.csv` and `study.json` (one row per case: blowby, reverse flow,
//! accumulated oil at every reservoir of every ring over the last cycle, groove fill at
//! the start and end, ring lift ranges, conservation errors, cost) and comparison figures
//! across the cases into `<out>/<study>/figures/`.
//!
//! `ringpack study --list` prints the studies with their thesis sections.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use super::StudyArgs;
use crate::cli::plot::{
    build_figures, groove_figure, register_font, write_figure, Figure, GrooveSample, Kind, Panel,
    Series, BLACK_INDEX,
};
use crate::cli::simulate::{run_to_dir, RunLength, RunProgress};
use crate::cli::{load_model, samples_per_cycle, CliError};
use crate::io::config::parse_override;
use crate::io::read_output::{read_simulate_output, SimulateOutput, TimeSeries};

/// One case of a study: a configuration and its overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// Directory name and key in the study table.
    pub name: String,
    /// Legend text (e.g. `BOD2 = 40 µm`).
    pub label: String,
    /// The swept value (x of the comparison figures), in the study's `sweep_label` unit.
    pub value: f64,
    /// `key=value` overrides on top of the study's.
    pub overrides: Vec<String>,
}

/// A thesis case study.
#[derive(Debug, Clone, PartialEq)]
pub struct Study {
    /// Name on the command line.
    pub name: &'static str,
    /// Thesis section(s) and figures.
    pub section: &'static str,
    /// One-line description.
    pub about: &'static str,
    /// Configuration file name in the config directory.
    pub config: &'static str,
    /// Default number of cycles per case.
    pub cycles: u32,
    /// Overrides common to every case.
    pub overrides: Vec<String>,
    /// Cycles (0-based) whose flank profiles are written besides the last one.
    pub profile_cycles: Vec<u32>,
    /// The ring the comparison figures show (0-based pack index).
    pub focus_ring: usize,
    /// The reservoirs of the focus ring the comparison figures show (`tod`, `tid`,
    /// `bid`, `bod`).
    pub focus_reservoirs: [&'static str; 2],
    /// The flank of the focus ring drawn in the comparison groove pictures.
    pub focus_flank: &'static str,
    /// Axis label of the swept value.
    pub sweep_label: &'static str,
    /// The cases.
    pub cases: Vec<Case>,
}

/// Reservoir names in output order.
pub const RESERVOIRS: [&str; 4] = ["tod", "tid", "bid", "bod"];

fn sweep(ring: &str, reservoir: &str, tag: &str) -> Vec<Case> {
    [20.0, 40.0, 60.0, 80.0]
        .iter()
        .map(|&um| Case {
            name: format!("{}_{um:.0}um", tag.to_lowercase()),
            label: format!("{tag} = {um:.0} µm"),
            value: um,
            overrides: vec![format!("rings.{ring}.reservoirs.{reservoir}_m={um:.1}e-6")],
        })
        .collect()
}

/// The SI steady cases of thesis Tables 4-2 ... 4-7: top-ring reservoirs TOD1-TID1-BID1-BOD1
/// (µm) and the initial groove fill IOFG1.
pub const SI_TABLES: [(&str, &str, [f64; 4], f64); 6] = [
    ("t4_2_starved", "Table 4-2", [10.0, 10.0, 10.0, 10.0], 0.1),
    (
        "t4_3_lower_filling",
        "Table 4-3",
        [10.0, 10.0, 10.0, 40.0],
        0.1,
    ),
    (
        "t4_4_lower_flooded",
        "Table 4-4",
        [10.0, 10.0, 40.0, 40.0],
        0.1,
    ),
    (
        "t4_5_inside_filled",
        "Table 4-5",
        [10.0, 10.0, 40.0, 40.0],
        0.9,
    ),
    (
        "t4_6_upper_filling",
        "Table 4-6",
        [10.0, 40.0, 40.0, 40.0],
        0.9,
    ),
    ("t4_7_flooded", "Table 4-7", [40.0, 40.0, 40.0, 40.0], 0.9),
];

fn si_tables() -> Vec<Case> {
    SI_TABLES
        .iter()
        .enumerate()
        .map(|(k, (name, table, r, fill))| {
            let mut overrides: Vec<String> = RESERVOIRS
                .iter()
                .zip(r)
                .map(|(e, um)| format!("rings.top.reservoirs.{e}_m={um:.1}e-6"))
                .collect();
            overrides.push(format!("rings.top.initial_groove_oil_fill={fill}"));
            Case {
                name: name.to_string(),
                label: format!(
                    "{table}: {:.0}-{:.0}-{:.0}-{:.0} µm, {:.0} %",
                    r[0],
                    r[1],
                    r[2],
                    r[3],
                    fill * 100.0
                ),
                value: 2.0 + k as f64,
                overrides,
            }
        })
        .collect()
}

/// Cycles (0-based) of the transient studies whose profiles are written: the thesis'
/// cycles 1, 2, 3, 5, 10 and 100 (Fig. 4-36, 1-based) and the last.
pub const TRANSIENT_PROFILE_CYCLES: [u32; 6] = [0, 1, 2, 4, 9, 99];

/// Every study.
pub fn studies() -> Vec<Study> {
    let transient_overrides = vec![
        "output.output_interval_deg=5.0".to_string(),
        "output.profile_crank_angles_deg=[363.0]".to_string(),
    ];
    vec![
        Study {
            name: "diesel-bod2",
            section: "3.2.2 (Fig. 3-16 ... 3-58)",
            about: "HD diesel, oil supply at the 2nd ring's BOD2 = 20, 40, 60, 80 µm",
            config: "hd_diesel_baseline.yaml",
            cycles: 3,
            overrides: vec![
                "output.profile_crank_angles_deg=[45.0, 110.0, 180.0, 345.0, 395.0, 540.0]".into(),
            ],
            profile_cycles: vec![],
            focus_ring: 1,
            focus_reservoirs: ["bod", "bid"],
            focus_flank: "lower",
            sweep_label: "BOD2 (µm)",
            cases: sweep("second", "bod", "BOD2"),
        },
        Study {
            name: "diesel-tod2",
            section: "3.2.3 (Fig. 3-59 ... 3-92)",
            about: "HD diesel, oil supply at the 2nd ring's TOD2 = 20, 40, 60, 80 µm",
            config: "hd_diesel_baseline.yaml",
            cycles: 3,
            overrides: vec![
                "output.profile_crank_angles_deg=[95.0, 180.0, 250.0, 300.0, 360.0, 445.0]".into(),
            ],
            profile_cycles: vec![],
            focus_ring: 1,
            focus_reservoirs: ["tod", "tid"],
            focus_flank: "upper",
            sweep_label: "TOD2 (µm)",
            cases: sweep("second", "tod", "TOD2"),
        },
        Study {
            name: "si-500mbar",
            section: "4.1, Tables 4-2 ... 4-7 (Fig. 4-4 ... 4-21)",
            about:
                "SI engine firing at 500 mbar intake, top-ring oil supply from starved to flooded",
            config: "si_500mbar_firing.yaml",
            cycles: 3,
            overrides: vec![],
            profile_cycles: vec![],
            focus_ring: 0,
            focus_reservoirs: ["tod", "bod"],
            focus_flank: "lower",
            sweep_label: "thesis table (4.x)",
            cases: si_tables(),
        },
        Study {
            name: "si-150mbar",
            section: "4.2, the cases of Tables 4-2 ... 4-7 (Fig. 4-23 ... 4-33)",
            about: "SI engine motored at 150 mbar intake, the same oil supplies as si-500mbar",
            config: "si_150mbar_motored.yaml",
            cycles: 3,
            overrides: vec![],
            profile_cycles: vec![],
            focus_ring: 0,
            focus_reservoirs: ["tod", "bod"],
            focus_flank: "lower",
            sweep_label: "thesis table (4.x)",
            cases: si_tables(),
        },
        Study {
            name: "transient-110mbar",
            section: "4.3, Table 4-8 (Fig. 4-36, 4-37)",
            about: "SI engine motored at 110 mbar: top groove filling from 10 % over 125 cycles",
            config: "si_110mbar_motored.yaml",
            cycles: 125,
            overrides: transient_overrides.clone(),
            profile_cycles: TRANSIENT_PROFILE_CYCLES.to_vec(),
            focus_ring: 0,
            focus_reservoirs: ["tod", "bod"],
            focus_flank: "lower",
            sweep_label: "case",
            cases: vec![Case {
                name: "filling".into(),
                label: "Table 4-8: 5-5-5-40 µm, from 10 %".into(),
                value: 1.0,
                overrides: vec![],
            }],
        },
        Study {
            name: "draining-500mbar",
            section: "4.3, Table 4-3 from 90 % fill (Fig. 4-38)",
            about:
                "SI engine firing at 500 mbar: top groove draining from 90 % fill over 125 cycles",
            config: "si_500mbar_firing.yaml",
            cycles: 125,
            overrides: transient_overrides,
            profile_cycles: TRANSIENT_PROFILE_CYCLES.to_vec(),
            focus_ring: 0,
            focus_reservoirs: ["tod", "bod"],
            focus_flank: "lower",
            sweep_label: "case",
            cases: vec![Case {
                name: "draining".into(),
                label: "Table 4-3: 10-10-10-40 µm, from 90 %".into(),
                value: 1.0,
                overrides: vec!["rings.top.initial_groove_oil_fill=0.9".into()],
            }],
        },
    ]
}

/// The study named `name`, or an error listing the names.
pub fn find_study(name: &str) -> Result<Study, CliError> {
    let all = studies();
    all.iter().find(|s| s.name == name).cloned().ok_or_else(|| {
        CliError::Usage(format!(
            "unknown study `{name}`: the studies are {}",
            all.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
        ))
    })
}

/// The `--list` text.
pub fn list_text() -> String {
    let mut s = String::new();
    for st in studies() {
        s.push_str(&format!(
            "{:<18} thesis {}\n{:<18} {}; {} cycles per case, config/{}\n",
            st.name, st.section, "", st.about, st.cycles, st.config
        ));
        if !st.overrides.is_empty() {
            s.push_str(&format!(
                "{:<18} every case: -p {}\n",
                "",
                st.overrides.join(" -p ")
            ));
        }
        for c in &st.cases {
            s.push_str(&format!("{:<18}   {:<20} {}\n", "", c.name, c.label));
            if !c.overrides.is_empty() {
                s.push_str(&format!(
                    "{:<18}   {:<20} -p {}\n",
                    "",
                    "",
                    c.overrides.join(" -p ")
                ));
            }
        }
    }
    s
}

/// One row of the study table: the last cycle of one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseRow {
    /// Case name.
    pub case: String,
    /// Legend text.
    pub label: String,
    /// The swept value.
    pub value: f64,
    /// `ok`, or `failed: <why>`.
    pub status: String,
    /// Cycles run.
    pub cycles: u32,
    /// Control volumes per flank.
    pub cells_per_flank: usize,
    /// The overrides of the case (study's and case's), `;`-separated.
    pub overrides: String,
    /// Blowby, L/min at 0 °C and 1 atm, last cycle.
    pub blowby_l_per_min: f64,
    /// Gas back into the cylinder, kg per cycle, last cycle.
    pub reverse_flow_kg_per_cycle: f64,
    /// Per ring, oil into the flank clearances at TOD, TID, BID, BOD over the last
    /// cycle, mg (negative: out).
    pub oil_accumulated_mg: Vec<[f64; 4]>,
    /// Per ring, groove oil fill (fraction of the groove-back volume) at the first
    /// and the last time-series row.
    pub groove_fill_start_end: Vec<[f64; 2]>,
    /// Per ring, lift range over the last cycle, µm.
    pub lift_range_um: Vec<[f64; 2]>,
    /// Relative gas mass-balance error of the whole run.
    pub gas_mass_balance_rel_error: f64,
    /// Relative oil mass-balance error of the whole run.
    pub oil_mass_balance_rel_error: f64,
    /// Wall seconds per cycle.
    pub wall_seconds_per_cycle: f64,
    /// Steps per cycle, last cycle.
    pub steps_per_cycle: u64,
    /// Whether the last cycle passed the periodic test (`ringpack simulate
    /// --until-periodic`; reported for a fixed cycle count too).
    pub periodic: bool,
}

impl CaseRow {
    fn failed(case: &Case, overrides: String, cycles: u32, why: String) -> Self {
        Self {
            case: case.name.clone(),
            label: case.label.clone(),
            value: case.value,
            status: format!("failed: {why}"),
            cycles,
            cells_per_flank: 0,
            overrides,
            blowby_l_per_min: f64::NAN,
            reverse_flow_kg_per_cycle: f64::NAN,
            oil_accumulated_mg: vec![],
            groove_fill_start_end: vec![],
            lift_range_um: vec![],
            gas_mass_balance_rel_error: f64::NAN,
            oil_mass_balance_rel_error: f64::NAN,
            wall_seconds_per_cycle: f64::NAN,
            steps_per_cycle: 0,
            periodic: false,
        }
    }
}

/// The whole study table, as written to `study.json`.
#[derive(Debug, Clone, Serialize)]
pub struct StudyTable {
    /// Study name.
    pub study: String,
    /// Thesis section.
    pub section: String,
    /// Base configuration.
    pub config: String,
    /// Ring names, pack order (index of the per-ring arrays).
    pub ring_names: Vec<String>,
    /// Wall seconds of the whole study.
    pub wall_seconds: f64,
    /// One row per case.
    pub cases: Vec<CaseRow>,
}

/// Run `ringpack study`.
pub fn run(args: &StudyArgs) -> Result<(), CliError> {
    if args.list {
        print!("{}", list_text());
        return Ok(());
    }
    let name = args
        .name
        .as_deref()
        .ok_or_else(|| CliError::Usage("give a study name (see --list)".into()))?;
    let study = find_study(name)?;
    let cases: Vec<Case> = if args.cases.is_empty() {
        study.cases.clone()
    } else {
        args.cases
            .iter()
            .map(|n| {
                study
                    .cases
                    .iter()
                    .find(|c| &c.name == n)
                    .cloned()
                    .ok_or_else(|| {
                        CliError::Usage(format!(
                            "--case {n}: not a case of {}: {}",
                            study.name,
                            study
                                .cases
                                .iter()
                                .map(|c| c.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ))
                    })
            })
            .collect::<Result<_, _>>()?
    };
    let cycles = args.cycles.unwrap_or(study.cycles);
    if cycles == 0 {
        return Err(CliError::Usage("--cycles must be at least 1".into()));
    }
    let length = if args.until_periodic {
        if cycles < 2 {
            return Err(CliError::Usage(
                "--until-periodic needs --cycles of at least 2".into(),
            ));
        }
        RunLength::UntilPeriodic {
            max_cycles: cycles,
            tolerance: args.periodic_tolerance,
        }
    } else {
        RunLength::Cycles(cycles)
    };
    let jobs = match args.jobs {
        Some(0) => return Err(CliError::Usage("--jobs must be at least 1".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    }
    .min(cases.len().max(1));
    let config = args.config_dir.join(study.config);
    // load every case first: configuration errors before any run
    let mut models = Vec::new();
    for c in &cases {
        let all: Vec<String> = study
            .overrides
            .iter()
            .chain(&c.overrides)
            .chain(&args.overrides)
            .cloned()
            .collect();
        let parsed = all
            .iter()
            .map(|o| parse_override(o))
            .collect::<Result<Vec<_>, _>>()?;
        let model = load_model(&config, &parsed, args.cells)?;
        models.push((all.join(";"), model));
    }
    register_font()?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("studies/"))
        .join(study.name);
    std::fs::create_dir_all(dir.join("figures")).map_err(|source| CliError::OutputDir {
        path: dir.join("figures"),
        source,
    })?;

    let total: u64 = models
        .iter()
        .map(|(_, m)| samples_per_cycle(m.config.output.input_interval_deg) * cycles as u64 + 1)
        .sum();
    let terminal = std::io::stderr().is_terminal();
    let bar = terminal.then(|| {
        let pb = ProgressBar::new(total);
        if let Ok(style) = ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {percent:>3}% {msg} (eta {eta})",
        ) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_message(format!("0/{} cases", cases.len()));
        pb
    });
    eprintln!(
        "study {}: {} case(s), {cycles} cycle(s) each, {jobs} at a time -> {}",
        study.name,
        cases.len(),
        dir.display()
    );
    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<CaseRow>>> = Mutex::new(vec![None; cases.len()]);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(case) = cases.get(k) else { break };
                let (overrides, model) = &models[k];
                let progress = RunProgress {
                    bar: bar.clone(),
                    cycle_message: false,
                    cycle_lines: !terminal,
                    label: format!("{}: ", case.name),
                };
                let t = Instant::now();
                let row = run_case(case, overrides, model, length, &study, &dir, &progress);
                let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                let line = format!(
                    "case {} ({n}/{}): {} in {:.1} s",
                    case.name,
                    cases.len(),
                    row.status,
                    t.elapsed().as_secs_f64()
                );
                match &bar {
                    Some(pb) => {
                        pb.println(line);
                        pb.set_message(format!("{n}/{} cases", cases.len()));
                    }
                    None => eprintln!("{line}"),
                }
                if let Ok(mut r) = rows.lock() {
                    r[k] = Some(row);
                }
            });
        }
    });
    if let Some(pb) = &bar {
        pb.finish_and_clear();
    }
    let rows: Vec<CaseRow> = rows
        .into_inner()
        .map_err(|_| CliError::Plot("a study worker panicked".into()))?
        .into_iter()
        .zip(&cases)
        .map(|(r, c)| {
            r.unwrap_or_else(|| CaseRow::failed(c, String::new(), cycles, "not run".into()))
        })
        .collect();
    let ring_names = models
        .first()
        .map(|(_, m)| m.config.ring_pack.ring_names.clone())
        .unwrap_or_default();
    let table = StudyTable {
        study: study.name.to_string(),
        section: study.section.to_string(),
        config: config.display().to_string(),
        ring_names,
        wall_seconds: started.elapsed().as_secs_f64(),
        cases: rows,
    };
    write_table(&dir, &table)?;
    println!("{}", dir.join("study.csv").display());
    println!("{}", dir.join("study.json").display());
    let ok: Vec<(&Case, PathBuf)> = cases
        .iter()
        .zip(&table.cases)
        .filter(|(_, r)| r.status == "ok")
        .map(|(c, _)| (c, dir.join(&c.name)))
        .collect();
    for f in comparison_figures(&study, &ok)? {
        for p in write_figure(&f, &dir.join("figures"))? {
            println!("{}", p.display());
        }
    }
    println!(
        "study {}: {} of {} case(s) ok in {:.1} s wall",
        study.name,
        ok.len(),
        cases.len(),
        table.wall_seconds
    );
    let failed: Vec<String> = table
        .cases
        .iter()
        .filter(|r| r.status != "ok")
        .map(|r| format!("{} ({})", r.case, r.status))
        .collect();
    if failed.is_empty() {
        Ok(())
    } else {
        Err(CliError::Usage(format!(
            "study {}: case(s) failed: {}",
            study.name,
            failed.join("; ")
        )))
    }
}

/// Run one case into `<dir>/<case>/`, draw its figures, and return its table row (a
/// failed row, with the reason, if anything went wrong).
fn run_case(
    case: &Case,
    overrides: &str,
    model: &crate::cli::Model,
    length: RunLength,
    study: &Study,
    dir: &Path,
    progress: &RunProgress,
) -> CaseRow {
    let out = dir.join(&case.name);
    let result = (|| -> Result<CaseRow, CliError> {
        let outcome = run_to_dir(model, length, &out, &study.profile_cycles, progress)?;
        let data = read_simulate_output(&out)?;
        let figs = out.join("figures");
        std::fs::create_dir_all(&figs).map_err(|source| CliError::OutputDir {
            path: figs.clone(),
            source,
        })?;
        for f in build_figures(&data, None)? {
            write_figure(&f, &figs)?;
        }
        let s = &outcome.summary;
        let ts = &data.timeseries;
        let mut fill = Vec::new();
        for (prefix, _) in ts.rings() {
            let v = ts.column(&format!("{prefix}groove_oil_fill"))?;
            fill.push([v[0], v[v.len() - 1]]);
        }
        Ok(CaseRow {
            case: case.name.clone(),
            label: case.label.clone(),
            value: case.value,
            status: "ok".into(),
            cycles: s.cycles,
            cells_per_flank: s.cells_per_flank,
            overrides: overrides.to_string(),
            blowby_l_per_min: s.blowby_l_per_min,
            reverse_flow_kg_per_cycle: s.reverse_flow_kg_per_cycle,
            oil_accumulated_mg: s
                .rings
                .iter()
                .map(|r| {
                    let o = &r.oil_flow_accumulated_kg;
                    [o.tod * 1e6, o.tid * 1e6, o.bid * 1e6, o.bod * 1e6]
                })
                .collect(),
            groove_fill_start_end: fill,
            lift_range_um: s
                .rings
                .iter()
                .map(|r| [r.lift_min_m * 1e6, r.lift_max_m * 1e6])
                .collect(),
            gas_mass_balance_rel_error: s.gas_mass_balance_rel_error,
            oil_mass_balance_rel_error: s.oil_mass_balance_rel_error,
            wall_seconds_per_cycle: s.wall_seconds_per_cycle,
            steps_per_cycle: s.steps_per_cycle,
            periodic: s.periodic.as_ref().is_some_and(|p| p.periodic),
        })
    })();
    result.unwrap_or_else(|e| {
        CaseRow::failed(
            case,
            overrides.to_string(),
            length.max_cycles(),
            e.to_string(),
        )
    })
}

/// The CSV header of `study.csv` for `ring_names`.
pub fn table_header(ring_names: &[String]) -> Vec<String> {
    let mut h: Vec<String> = [
        "case",
        "label",
        "value",
        "status",
        "cycles",
        "cells_per_flank",
        "blowby_l_per_min",
        "reverse_flow_kg_per_cycle",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for r in ring_names {
        for e in RESERVOIRS {
            h.push(format!("{r}_oil_accumulated_{e}_mg"));
        }
        h.push(format!("{r}_groove_fill_start"));
        h.push(format!("{r}_groove_fill_end"));
        h.push(format!("{r}_lift_min_um"));
        h.push(format!("{r}_lift_max_um"));
    }
    for s in [
        "gas_mass_balance_rel_error",
        "oil_mass_balance_rel_error",
        "wall_seconds_per_cycle",
        "steps_per_cycle",
        "periodic",
        "overrides",
    ] {
        h.push(s.to_string());
    }
    h
}

/// A CSV field: quoted if it holds a comma, a quote or a newline.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `study.csv` as text.
pub fn table_csv(t: &StudyTable) -> String {
    let mut out = table_header(&t.ring_names).join(",");
    out.push('\n');
    for r in &t.cases {
        let mut f: Vec<String> = vec![
            csv_field(&r.case),
            csv_field(&r.label),
            r.value.to_string(),
            csv_field(&r.status),
            r.cycles.to_string(),
            r.cells_per_flank.to_string(),
            r.blowby_l_per_min.to_string(),
            r.reverse_flow_kg_per_cycle.to_string(),
        ];
        for i in 0..t.ring_names.len() {
            let acc = r
                .oil_accumulated_mg
                .get(i)
                .copied()
                .unwrap_or([f64::NAN; 4]);
            f.extend(acc.iter().map(f64::to_string));
            let fill = r
                .groove_fill_start_end
                .get(i)
                .copied()
                .unwrap_or([f64::NAN; 2]);
            f.extend(fill.iter().map(f64::to_string));
            let lift = r.lift_range_um.get(i).copied().unwrap_or([f64::NAN; 2]);
            f.extend(lift.iter().map(f64::to_string));
        }
        f.push(r.gas_mass_balance_rel_error.to_string());
        f.push(r.oil_mass_balance_rel_error.to_string());
        f.push(r.wall_seconds_per_cycle.to_string());
        f.push(r.steps_per_cycle.to_string());
        f.push(r.periodic.to_string());
        f.push(csv_field(&r.overrides));
        out.push_str(&f.join(","));
        out.push('\n');
    }
    out
}

fn write_table(dir: &Path, t: &StudyTable) -> Result<(), CliError> {
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text)
            .map_err(|e| CliError::Plot(format!("{}: cannot write: {e}", p.display())))
    };
    write("study.csv", table_csv(t))?;
    // NaN (failed cases) is not JSON: serde_json writes null for it
    let json = serde_json::to_string_pretty(t)
        .map_err(|e| CliError::Plot(format!("study.json: cannot serialise: {e}")))?;
    write("study.json", json + "\n")
}

/// Rows of the last complete cycle of a time series (as `ringpack plot` picks it).
fn last_cycle_rows(ts: &TimeSeries) -> Result<Vec<usize>, CliError> {
    let cycles = ts.cycles()?;
    let rows: Vec<Vec<usize>> = cycles
        .iter()
        .map(|&c| ts.cycle_rows(c))
        .collect::<Result<_, _>>()?;
    let full = rows.iter().map(Vec::len).max().unwrap_or(0);
    Ok(rows
        .into_iter()
        .rev()
        .find(|r| r.len() * 10 >= full * 9)
        .unwrap_or_default())
}

fn upper(s: &str) -> String {
    s.to_uppercase()
}

/// The comparison figures of a study across its cases (`cases`: the case and its
/// output directory). Needs at least two cases; fewer give none.
pub fn comparison_figures(
    study: &Study,
    cases: &[(&Case, PathBuf)],
) -> Result<Vec<Figure>, CliError> {
    if cases.len() < 2 {
        return Ok(vec![]);
    }
    let data: Vec<SimulateOutput> = cases
        .iter()
        .map(|(_, d)| read_simulate_output(d))
        .collect::<Result<_, _>>()?;
    let ts0 = &data[0].timeseries;
    let rings = ts0.rings();
    let (prefix, ring) = rings.get(study.focus_ring).cloned().ok_or_else(|| {
        CliError::Plot(format!(
            "{}: no ring {} in the output",
            ts0.path.display(),
            study.focus_ring + 1
        ))
    })?;
    let n = study.focus_ring + 1;
    let tag = format!("study {}, thesis {}", study.name, study.section);
    let crank = |title: String, y: &str, series: Vec<Series>| Panel {
        title,
        x_label: "crank angle (deg)".into(),
        y_label: y.to_string(),
        series,
        log_y: false,
        x_range: Some((0.0, 720.0)),
        y_zero: true,
    };
    // series of one column over the last cycle of every case
    let per_case = |column: &str, scale: f64| -> Result<Vec<Series>, CliError> {
        let mut v = Vec::new();
        for (k, ((c, _), d)) in cases.iter().zip(&data).enumerate() {
            let ts = &d.timeseries;
            let rows = last_cycle_rows(ts)?;
            let a = ts.column("cycle_angle_deg")?;
            let y = ts.column(column)?;
            v.push(Series {
                label: c.label.clone(),
                points: rows.iter().map(|&i| (a[i], scale * y[i])).collect(),
                kind: Kind::Line,
                color: k,
            });
        }
        Ok(v)
    };
    let diff_case = |a: &str, b: &str| -> Result<Vec<Series>, CliError> {
        let mut v = Vec::new();
        for (k, ((c, _), d)) in cases.iter().zip(&data).enumerate() {
            let ts = &d.timeseries;
            let rows = last_cycle_rows(ts)?;
            let ang = ts.column("cycle_angle_deg")?;
            let (ya, yb) = (ts.column(a)?, ts.column(b)?);
            v.push(Series {
                label: c.label.clone(),
                points: rows
                    .iter()
                    .map(|&i| (ang[i], (ya[i] - yb[i]) * 1e-5))
                    .collect(),
                kind: Kind::Line,
                color: k,
            });
        }
        Ok(v)
    };
    let mut figs = Vec::new();
    let [e1, e2] = study.focus_reservoirs;

    // accumulated oil at the focus reservoirs (Fig. 3-58, 3-92, 4-7, 4-10, 4-13, ...)
    figs.push(Figure {
        name: "compare_oil_accumulated".into(),
        title: format!(
            "{ring} ring: oil accumulated at {}{n} and {}{n} — {tag}",
            upper(e1),
            upper(e2)
        ),
        columns: 1,
        panels: [e1, e2]
            .iter()
            .map(|e| {
                Ok(crank(
                    format!(
                        "{}{n}: into the flank clearance since the cycle start (negative: out)",
                        upper(e)
                    ),
                    "accumulated oil (mg)",
                    per_case(&format!("{prefix}oil_accumulated_{e}_kg"), 1e6)?,
                ))
            })
            .collect::<Result<_, CliError>>()?,
    });

    // clearance and oil film at the focus reservoirs (Fig. 3-16 ... 3-19, 3-59 ... 3-62)
    let mut panels = Vec::new();
    for what in ["clearance", "oil_film"] {
        for e in [e1, e2] {
            panels.push(crank(
                format!(
                    "{} at {}{n}",
                    if what == "clearance" {
                        "clearance"
                    } else {
                        "oil film"
                    },
                    upper(e)
                ),
                "thickness (µm)",
                per_case(&format!("{prefix}{what}_{e}_m"), 1e6)?,
            ));
        }
    }
    figs.push(Figure {
        name: "compare_clearance_film".into(),
        title: format!("{ring} ring: clearance and oil film — {tag}"),
        columns: 2,
        panels,
    });

    // lift and twist of the focus ring
    figs.push(Figure {
        name: "compare_lift_twist".into(),
        title: format!("{ring} ring: lift and twist — {tag}"),
        columns: 1,
        panels: vec![
            crank(
                "lower-flank clearance at mid-flank (follows the lift; differs from it by \
                 the flank's shape and the twist)"
                    .into(),
                "clearance (µm)",
                per_case(&format!("{prefix}mid_clearance_lower_m"), 1e6)?,
            ),
            Panel {
                y_zero: false,
                ..crank(
                    "twist (positive: OD edge up)".into(),
                    "twist (mrad)",
                    per_case(&format!("{prefix}twist_rad"), 1e3)?,
                )
            },
        ],
    });

    // the focus groove's pressure against the regions above and below (Fig. 4-20, 4-21)
    let above = if n == 1 {
        "cylinder_pressure_pa".to_string()
    } else {
        format!("land_{n}_pressure_pa")
    };
    let below = format!("land_{}_pressure_pa", n + 1);
    let groove = format!("groove_{n}_pressure_pa");
    let mut panels = vec![crank(
        format!(
            "groove {n} minus {}",
            above.trim_end_matches("_pressure_pa")
        ),
        "pressure difference (bar)",
        diff_case(&groove, &above)?,
    )];
    if ts0.has(&below) {
        panels.push(crank(
            format!(
                "groove {n} minus {}",
                below.trim_end_matches("_pressure_pa")
            ),
            "pressure difference (bar)",
            diff_case(&groove, &below)?,
        ));
    }
    figs.push(Figure {
        name: "compare_pressure_difference".into(),
        title: format!("Pressure differences across the {ring} ring — {tag}"),
        columns: 1,
        panels,
    });

    // net oil over the last cycle at every reservoir against the swept value
    let mut series = Vec::new();
    for (k, e) in RESERVOIRS.iter().enumerate() {
        let mut pts = Vec::new();
        for ((c, _), d) in cases.iter().zip(&data) {
            let ts = &d.timeseries;
            let rows = last_cycle_rows(ts)?;
            let y = ts.column(&format!("{prefix}oil_accumulated_{e}_kg"))?;
            if let Some(&i) = rows.last() {
                pts.push((c.value, y[i] * 1e6));
            }
        }
        series.push(Series {
            label: format!("{}{n}", upper(e)),
            points: pts,
            kind: Kind::Line,
            color: k,
        });
    }
    series.push(Series {
        label: String::new(),
        points: cases.iter().map(|(c, _)| (c.value, 0.0)).collect(),
        kind: Kind::Dashed,
        color: BLACK_INDEX,
    });
    figs.push(Figure {
        name: "compare_oil_per_cycle".into(),
        title: format!("{ring} ring: net oil into the flanks over the last cycle — {tag}"),
        columns: 1,
        panels: vec![Panel {
            title: "per reservoir (positive: into the flank clearance)".into(),
            x_label: study.sweep_label.to_string(),
            y_label: "oil per cycle (mg)".into(),
            series,
            log_y: false,
            x_range: None,
            y_zero: true,
        }],
    });

    // the focus ring in its groove at every profile angle, one panel per case
    // (Fig. 3-20 ... 3-57, 3-63 ... 3-91)
    let cells0 = &data[0].profiles;
    let last = cells0.iter().map(|c| c.cycle).max();
    if let Some(cy) = last {
        let mut angles: Vec<i64> = cells0
            .iter()
            .filter(|c| c.cycle == cy && c.ring == ring)
            .map(|c| (c.cycle_angle_deg * 1e6).round() as i64)
            .collect();
        angles.sort_unstable();
        angles.dedup();
        for a in angles {
            let deg = a as f64 * 1e-6;
            let samples: Vec<GrooveSample> = cases
                .iter()
                .zip(&data)
                .map(|((c, _), d)| GrooveSample {
                    timeseries: &d.timeseries,
                    profiles: &d.profiles,
                    cycle: d.profiles.iter().map(|c| c.cycle).max().unwrap_or(cy),
                    cycle_angle_deg: deg,
                    label: &c.label,
                })
                .collect();
            figs.extend(groove_figure(
                &samples,
                &ring,
                &prefix,
                Some(study.focus_flank),
                &format!("compare_groove_film_{deg:.0}deg"),
                &format!("{ring} ring, {} flank, at {deg} deg", study.focus_flank),
            )?);
        }
    }
    Ok(figs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_study_has_unique_names_and_valid_overrides() {
        let all = studies();
        let mut names: Vec<&str> = all.iter().map(|s| s.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all.len());
        for s in &all {
            assert!(!s.cases.is_empty(), "{}", s.name);
            let mut cases: Vec<&str> = s.cases.iter().map(|c| c.name.as_str()).collect();
            cases.sort_unstable();
            cases.dedup();
            assert_eq!(cases.len(), s.cases.len(), "{}", s.name);
            for o in s
                .overrides
                .iter()
                .chain(s.cases.iter().flat_map(|c| &c.overrides))
            {
                assert!(parse_override(o).is_ok(), "{}: {o}", s.name);
            }
            assert!(list_text().contains(s.name));
            for c in &s.cases {
                for o in &c.overrides {
                    assert!(list_text().contains(o.as_str()), "{o} not listed");
                }
            }
        }
        assert!(find_study("nope").is_err());
    }

    #[test]
    fn si_tables_match_the_thesis() {
        // Table 4-6: TOD1 10, TID1 40, BID1 40, BOD1 40 µm, IOFG1 90 %
        let c = &si_tables()[4];
        assert!(c
            .overrides
            .contains(&"rings.top.reservoirs.tid_m=40.0e-6".to_string()));
        assert!(c
            .overrides
            .contains(&"rings.top.reservoirs.tod_m=10.0e-6".to_string()));
        assert!(c
            .overrides
            .contains(&"rings.top.initial_groove_oil_fill=0.9".to_string()));
        assert_eq!(c.value, 6.0);
    }

    #[test]
    fn table_csv_has_one_field_per_header_column() {
        let case = Case {
            name: "a".into(),
            label: "x, y".into(),
            value: 1.0,
            overrides: vec![],
        };
        let t = StudyTable {
            study: "s".into(),
            section: "1".into(),
            config: "c".into(),
            ring_names: vec!["top".into(), "second".into()],
            wall_seconds: 0.0,
            cases: vec![CaseRow::failed(&case, "k=1;j=2".into(), 1, "boom".into())],
        };
        let text = table_csv(&t);
        let mut lines = text.lines();
        let header = lines.next().unwrap_or_default();
        let row = lines.next().unwrap_or_default();
        assert_eq!(header.split(',').count(), table_header(&t.ring_names).len());
        // the label's comma is quoted
        assert!(row.starts_with("a,\"x, y\",1,failed: boom,"), "{row}");
    }
}
