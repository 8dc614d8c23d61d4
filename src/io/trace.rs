//! Reading engine-cycle traces from CSV, and building an [`EngineCycle`] from its config.
//!
//! # File format
//!
//! Plain comma-separated text. Blank lines and lines whose first non-blank character is
//! `#` are ignored anywhere. The first other line is the header; columns are found by
//! name (surrounding whitespace ignored, order free, extra columns ignored). Every later
//! line is one row.
//!
//! - Pressure trace: columns `crank_angle_deg`, `pressure_pa`.
//! - Kinematics trace: columns `crank_angle_deg`, `position_m`, `velocity_m_per_s`,
//!   `acceleration_m_per_s2`, in the crate's sign conventions (position from TDC positive
//!   towards the crank; velocity and acceleration positive towards the head).
//!
//! Crank angles must be strictly increasing and span at most 720 deg, in [0, 720) or any
//! 720-wide window; the trace is interpolated linearly and periodically (the segment from
//! the last row to the first row + 720 deg closes the cycle). At least 2 rows; every
//! value finite; pressures positive. Errors name the file, the 1-based line and the column.

use std::path::{Path, PathBuf};

use crate::physics::engine::{
    EngineCycle, EngineCycleConfig, EngineError, KinematicsSource, KinematicsSourceKind,
    KinematicsTrace, PressureSource, PressureSourceKind, PressureTrace,
};

/// Column name of the crank angle, deg.
pub const ANGLE_COLUMN: &str = "crank_angle_deg";
/// Column name of the cylinder pressure, Pa.
pub const PRESSURE_COLUMN: &str = "pressure_pa";
/// Column names of a kinematics trace (after the crank angle).
pub const KINEMATICS_COLUMNS: [&str; 3] =
    ["position_m", "velocity_m_per_s", "acceleration_m_per_s2"];

/// Errors reading a trace or building an engine cycle from config.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The file could not be read.
    #[error("{}: cannot read trace: {source}", path.display())]
    Read {
        /// File.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// No header row (the file has only blank or comment lines).
    #[error("{}: no header row", path.display())]
    MissingHeader {
        /// File.
        path: PathBuf,
    },
    /// A required column is not in the header.
    #[error("{}:{line}: header has no column `{column}`", path.display())]
    MissingColumn {
        /// File.
        path: PathBuf,
        /// 1-based line of the header.
        line: usize,
        /// Missing column name.
        column: &'static str,
    },
    /// A row is too short to hold a required column.
    #[error("{}:{line}: column `{column}`: no value", path.display())]
    MissingValue {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Column name.
        column: &'static str,
    },
    /// A value is not a number.
    #[error("{}:{line}: column `{column}`: cannot parse {text:?} as a number", path.display())]
    UnparsableNumber {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Column name.
        column: &'static str,
        /// Text found (trimmed).
        text: String,
    },
    /// A value is NaN or infinite.
    #[error("{}:{line}: column `{column}`: value {value} is not finite", path.display())]
    NonFinite {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Column name.
        column: &'static str,
        /// Value found.
        value: f64,
    },
    /// The crank angle does not increase strictly.
    #[error(
        "{}:{line}: column `{column}`: crank angle {angle_deg} deg does not exceed the \
         previous row's {previous_deg} deg",
        path.display()
    )]
    NonIncreasingAngle {
        /// File.
        path: PathBuf,
        /// 1-based line of the offending row.
        line: usize,
        /// Column name (`crank_angle_deg`).
        column: &'static str,
        /// Angle of the previous row, deg.
        previous_deg: f64,
        /// Angle of this row, deg.
        angle_deg: f64,
    },
    /// A pressure is zero or negative.
    #[error("{}:{line}: column `{column}`: pressure {pressure_pa} Pa is not positive", path.display())]
    NonPositivePressure {
        /// File.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// Column name (`pressure_pa`).
        column: &'static str,
        /// Value found, Pa.
        pressure_pa: f64,
    },
    /// Fewer than 2 data rows.
    #[error("{}: a trace needs at least 2 rows, got {rows}", path.display())]
    TooFewRows {
        /// File.
        path: PathBuf,
        /// Data rows found.
        rows: usize,
    },
    /// The crank angles span more than 720 deg.
    #[error(
        "{}:{line}: column `{column}`: angles span {span_deg} deg from the first row, more \
         than one 720-deg cycle",
        path.display()
    )]
    SpanTooLarge {
        /// File.
        path: PathBuf,
        /// 1-based line of the last row.
        line: usize,
        /// Column name (`crank_angle_deg`).
        column: &'static str,
        /// Last minus first angle, deg.
        span_deg: f64,
    },
    /// A source is `csv` but its `csv_path` is empty.
    #[error("{key}: source is csv but csv_path is empty")]
    EmptyCsvPath {
        /// Config key of the path, e.g. `cylinder_pressure.csv_path`.
        key: &'static str,
    },
    /// The trace data was rejected after reading (should not happen: the reader checks
    /// everything first), or the engine cycle could not be built.
    #[error("{}: {source}", path.display())]
    Data {
        /// File, or the base directory for errors not tied to a file.
        path: PathBuf,
        /// Underlying error.
        source: EngineError,
    },
}

/// Resolves a config `csv_path` against `base_dir` (absolute paths are kept).
pub fn resolve_path(base_dir: &Path, csv_path: &str) -> PathBuf {
    let p = Path::new(csv_path);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base_dir.join(p)
    }
}

/// Parsed numeric columns with the 1-based line number of every row.
struct Columns {
    lines: Vec<usize>,
    /// `values[c][row]`, in the order of the requested names.
    values: Vec<Vec<f64>>,
}

/// Reads the named columns of a CSV file, checking that every value is a finite number.
fn read_columns(path: &Path, names: &[&'static str]) -> Result<Columns, TraceError> {
    let text = std::fs::read_to_string(path).map_err(|source| TraceError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_start_matches('\u{feff}')))
        .filter(|(_, l)| {
            let t = l.trim();
            !t.is_empty() && !t.starts_with('#')
        });
    let (header_line, header) = lines.next().ok_or_else(|| TraceError::MissingHeader {
        path: path.to_path_buf(),
    })?;
    let header: Vec<&str> = header.split(',').map(str::trim).collect();
    let mut index = Vec::with_capacity(names.len());
    for &name in names {
        match header.iter().position(|h| *h == name) {
            Some(i) => index.push(i),
            None => {
                return Err(TraceError::MissingColumn {
                    path: path.to_path_buf(),
                    line: header_line,
                    column: name,
                })
            }
        }
    }
    let mut out = Columns {
        lines: Vec::new(),
        values: vec![Vec::new(); names.len()],
    };
    for (line, row) in lines {
        let fields: Vec<&str> = row.split(',').map(str::trim).collect();
        for (c, (&name, &i)) in names.iter().zip(&index).enumerate() {
            let text = fields.get(i).copied().unwrap_or("");
            if text.is_empty() {
                return Err(TraceError::MissingValue {
                    path: path.to_path_buf(),
                    line,
                    column: name,
                });
            }
            let value: f64 = text.parse().map_err(|_| TraceError::UnparsableNumber {
                path: path.to_path_buf(),
                line,
                column: name,
                text: text.to_string(),
            })?;
            if !value.is_finite() {
                return Err(TraceError::NonFinite {
                    path: path.to_path_buf(),
                    line,
                    column: name,
                    value,
                });
            }
            out.values[c].push(value);
        }
        out.lines.push(line);
    }
    Ok(out)
}

/// Checks row count, strictly increasing angles and the 720-deg span.
fn check_angles(path: &Path, cols: &Columns) -> Result<(), TraceError> {
    let angles = &cols.values[0];
    if angles.len() < 2 {
        return Err(TraceError::TooFewRows {
            path: path.to_path_buf(),
            rows: angles.len(),
        });
    }
    for (k, w) in angles.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(TraceError::NonIncreasingAngle {
                path: path.to_path_buf(),
                line: cols.lines[k + 1],
                column: ANGLE_COLUMN,
                previous_deg: w[0],
                angle_deg: w[1],
            });
        }
    }
    let last = angles.len() - 1;
    let span_deg = angles[last] - angles[0];
    if span_deg > 720.0 {
        return Err(TraceError::SpanTooLarge {
            path: path.to_path_buf(),
            line: cols.lines[last],
            column: ANGLE_COLUMN,
            span_deg,
        });
    }
    Ok(())
}

/// Reads a cylinder-pressure trace (columns `crank_angle_deg`, `pressure_pa`).
pub fn read_pressure_trace(path: &Path) -> Result<PressureTrace, TraceError> {
    let cols = read_columns(path, &[ANGLE_COLUMN, PRESSURE_COLUMN])?;
    check_angles(path, &cols)?;
    if let Some(k) = cols.values[1].iter().position(|&p| p <= 0.0) {
        return Err(TraceError::NonPositivePressure {
            path: path.to_path_buf(),
            line: cols.lines[k],
            column: PRESSURE_COLUMN,
            pressure_pa: cols.values[1][k],
        });
    }
    PressureTrace::new(&cols.values[0], &cols.values[1]).map_err(|source| TraceError::Data {
        path: path.to_path_buf(),
        source,
    })
}

/// Reads a piston-kinematics trace (columns `crank_angle_deg`, `position_m`,
/// `velocity_m_per_s`, `acceleration_m_per_s2`).
pub fn read_kinematics_trace(path: &Path) -> Result<KinematicsTrace, TraceError> {
    let [c1, c2, c3] = KINEMATICS_COLUMNS;
    let cols = read_columns(path, &[ANGLE_COLUMN, c1, c2, c3])?;
    check_angles(path, &cols)?;
    let v = &cols.values;
    KinematicsTrace::new(&v[0], &v[1], &v[2], &v[3]).map_err(|source| TraceError::Data {
        path: path.to_path_buf(),
        source,
    })
}

/// Builds the [`EngineCycle`] of a config: a synthetic pressure cycle, the 0-D cylinder
/// model's periodic cycle or a pressure trace,
/// and the slider crank or a kinematics trace, at `engine.speed_rpm`, crank angle 0 at
/// time 0. Relative `csv_path`s are resolved against `base_dir` (normally the config
/// file's directory). Range checks are `EngineCycleConfig::check`'s job; this only
/// reports what prevents building.
pub fn load_engine_cycle(
    cfg: &EngineCycleConfig,
    base_dir: &Path,
) -> Result<EngineCycle, TraceError> {
    let geometry = cfg.engine.slider_crank();
    let at_base = |source| TraceError::Data {
        path: base_dir.to_path_buf(),
        source,
    };
    let pressure = match cfg.cylinder_pressure.source {
        PressureSourceKind::Synthetic => {
            PressureSource::synthetic(&cfg.cylinder_pressure.synthetic, &geometry)
                .map_err(at_base)?
        }
        PressureSourceKind::Model => PressureSource::model(
            &cfg.cylinder_pressure.model,
            &geometry,
            cfg.engine.speed_rpm,
        )
        .map_err(at_base)?,
        PressureSourceKind::Csv => {
            let p = nonempty(
                &cfg.cylinder_pressure.csv_path,
                "cylinder_pressure.csv_path",
            )?;
            PressureSource::Trace(read_pressure_trace(&resolve_path(base_dir, p))?)
        }
    };
    let kinematics = match cfg.piston_kinematics.source {
        KinematicsSourceKind::SliderCrank => KinematicsSource::SliderCrank(geometry),
        KinematicsSourceKind::Csv => {
            let p = nonempty(
                &cfg.piston_kinematics.csv_path,
                "piston_kinematics.csv_path",
            )?;
            KinematicsSource::Trace(read_kinematics_trace(&resolve_path(base_dir, p))?)
        }
    };
    EngineCycle::new(pressure, kinematics, cfg.engine.speed_rpm).map_err(at_base)
}

fn nonempty<'a>(csv_path: &'a str, key: &'static str) -> Result<&'a str, TraceError> {
    if csv_path.trim().is_empty() {
        Err(TraceError::EmptyCsvPath { key })
    } else {
        Ok(csv_path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    static COUNTER: AtomicUsize = AtomicUsize::new(0);

    /// Writes `text` to a unique file under the temp dir; removed on drop.
    struct TempCsv(PathBuf);

    impl TempCsv {
        fn new(text: &str) -> Self {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let name = format!("ringpack_trace_test_{}_{n}.csv", std::process::id());
            let path = std::env::temp_dir().join(name);
            std::fs::write(&path, text).unwrap();
            Self(path)
        }
    }

    impl Drop for TempCsv {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    fn pressure_err(text: &str) -> (TraceError, PathBuf) {
        let f = TempCsv::new(text);
        let err = read_pressure_trace(&f.0).unwrap_err();
        (err, f.0.clone())
    }

    #[test]
    fn reads_good_pressure_trace() {
        let f = TempCsv::new(
            "# measured at 1800 rpm\n\
             \n\
             note, pressure_pa , crank_angle_deg\n\
             a, 1.0e5, 0\n\
             # comment inside\n\
             b, 2.0e5, 180\n\
             c, 6.0e6, 360\n\
             d, 3.0e5, 540\n",
        );
        let t = read_pressure_trace(&f.0).unwrap();
        assert_eq!(t.len(), 4);
        let at = |deg: f64| t.pressure_pa(deg.to_radians());
        assert!((at(90.0) - 1.5e5).abs() < 1e-6);
        assert!((at(630.0) - 2.0e5).abs() < 1e-6);
        assert!((at(-90.0) - 2.0e5).abs() < 1e-6);
    }

    #[test]
    fn reads_good_kinematics_trace_in_shifted_window() {
        let f = TempCsv::new(
            "crank_angle_deg,position_m,velocity_m_per_s,acceleration_m_per_s2\n\
             -360,0.0,0.0,-100\n\
             -180,0.1,0.0,50\n\
             0,0.0,0.0,-100\n\
             180,0.1,0.0,50\n",
        );
        let t = read_kinematics_trace(&f.0).unwrap();
        let s = t.piston(90f64.to_radians());
        assert!((s.position_m - 0.05).abs() < 1e-12);
        assert!((s.acceleration_m_per_s2 + 25.0).abs() < 1e-9);
        let s = t.piston(270f64.to_radians()); // wrap segment 180 -> 360 (= -360)
        assert!((s.position_m - 0.05).abs() < 1e-12);
    }

    #[test]
    fn bad_files_name_file_line_and_column() {
        let h = "crank_angle_deg,pressure_pa\n";
        let (e, p) = pressure_err("crank_angle_deg,pressure\n0,1\n1,1\n");
        assert!(
            matches!(&e, TraceError::MissingColumn { path, line: 1, column: "pressure_pa" } if *path == p),
            "{e:?}"
        );
        assert!(e.to_string().contains(&p.display().to_string()), "{e}");

        let (e, _) = pressure_err(&format!("# c\n{h}0,1e5\n1,abc\n"));
        assert!(
            matches!(&e, TraceError::UnparsableNumber { line: 4, column: "pressure_pa", text, .. } if text == "abc"),
            "{e:?}"
        );
        assert!(e.to_string().contains(":4:"), "{e}");

        let (e, _) = pressure_err(&format!("{h}0,1e5\n1\n"));
        assert!(
            matches!(
                e,
                TraceError::MissingValue {
                    line: 3,
                    column: "pressure_pa",
                    ..
                }
            ),
            "{e:?}"
        );

        let (e, _) = pressure_err(&format!("{h}0,1e5\nNaN,1e5\n"));
        assert!(
            matches!(e, TraceError::NonFinite { line: 3, column: "crank_angle_deg", value, .. } if value.is_nan()),
            "{e:?}"
        );
        let (e, _) = pressure_err(&format!("{h}0,1e5\n1,inf\n"));
        assert!(
            matches!(
                e,
                TraceError::NonFinite {
                    line: 3,
                    column: "pressure_pa",
                    ..
                }
            ),
            "{e:?}"
        );

        let (e, _) = pressure_err(&format!("{h}0,1e5\n10,1e5\n10,1e5\n"));
        assert!(
            matches!(
                e,
                TraceError::NonIncreasingAngle { line: 4, column: "crank_angle_deg", previous_deg, angle_deg, .. }
                    if previous_deg == 10.0 && angle_deg == 10.0
            ),
            "{e:?}"
        );

        let (e, _) = pressure_err(&format!("{h}0,1e5\n1,-2e5\n"));
        assert!(
            matches!(e, TraceError::NonPositivePressure { line: 3, column: "pressure_pa", pressure_pa, .. } if pressure_pa == -2e5),
            "{e:?}"
        );
        let (e, _) = pressure_err(&format!("{h}0,0\n1,1e5\n"));
        assert!(
            matches!(e, TraceError::NonPositivePressure { line: 2, .. }),
            "{e:?}"
        );

        let (e, _) = pressure_err(&format!("{h}0,1e5\n"));
        assert!(matches!(e, TraceError::TooFewRows { rows: 1, .. }), "{e:?}");

        let (e, _) = pressure_err(&format!("{h}0,1e5\n400,1e5\n720.5,1e5\n"));
        assert!(
            matches!(e, TraceError::SpanTooLarge { line: 4, column: "crank_angle_deg", span_deg, .. } if span_deg == 720.5),
            "{e:?}"
        );

        let (e, _) = pressure_err("# only a comment\n\n");
        assert!(matches!(e, TraceError::MissingHeader { .. }), "{e:?}");

        let missing = std::env::temp_dir().join("ringpack_trace_test_does_not_exist.csv");
        let e = read_pressure_trace(&missing).unwrap_err();
        assert!(matches!(e, TraceError::Read { .. }), "{e:?}");
    }

    #[test]
    fn kinematics_missing_column() {
        let f = TempCsv::new("crank_angle_deg,position_m,velocity_m_per_s\n0,0,0\n1,0,0\n");
        let e = read_kinematics_trace(&f.0).unwrap_err();
        assert!(
            matches!(
                e,
                TraceError::MissingColumn {
                    line: 1,
                    column: "acceleration_m_per_s2",
                    ..
                }
            ),
            "{e:?}"
        );
    }

    fn config(pressure_csv: &str, kin_csv: &str) -> EngineCycleConfig {
        let yaml = format!(
            "
engine: {{ bore_m: 0.137, stroke_m: 0.1778, rod_length_m: 0.28, pin_offset_m: 0.0, speed_rpm: 1800.0 }}
cylinder_pressure:
  source: csv
  csv_path: \"{pressure_csv}\"
  synthetic: {{ mode: motored, intake_pressure_pa: 1.0e5, exhaust_pressure_pa: 1.1e5,
               peak_pressure_pa: 4.0e6, compression_ratio: 16.5, combustion_start_deg: 0.0,
               combustion_duration_deg: 50.0, wiebe_a: 5.0, wiebe_m: 2.0,
               polytropic_exponent: 1.35 }}
  model: {model}
piston_kinematics:
  source: csv
  csv_path: \"{kin_csv}\"
",
            model = crate::physics::engine::cylinder::tests::HD_MODEL_FLOW
        );
        serde_yaml_ng::from_str(&yaml).unwrap()
    }

    #[test]
    fn load_engine_cycle_resolves_relative_paths() {
        let p = TempCsv::new("crank_angle_deg,pressure_pa\n0,1e5\n360,5e6\n");
        let k = TempCsv::new(
            "crank_angle_deg,position_m,velocity_m_per_s,acceleration_m_per_s2\n0,0,0,-1\n360,0,0,-1\n",
        );
        let base = p.0.parent().unwrap().to_path_buf();
        let name = |f: &TempCsv| f.0.file_name().unwrap().to_str().unwrap().to_string();
        let cfg = config(&name(&p), &name(&k));
        let cycle = load_engine_cycle(&cfg, &base).unwrap();
        let s = cycle.sample_at_angle(180f64.to_radians());
        assert!((s.cylinder_pressure_pa - 2.55e6).abs() < 1e-3);
        assert_eq!(s.piston.acceleration_m_per_s2, -1.0);

        // Wrong base directory: the read error names the resolved file.
        let other = base.join("ringpack_no_such_dir");
        let e = load_engine_cycle(&cfg, &other).unwrap_err();
        assert!(
            matches!(&e, TraceError::Read { path, .. } if path.starts_with(&other)),
            "{e:?}"
        );

        let e = load_engine_cycle(&config("", &name(&k)), &base).unwrap_err();
        assert!(
            matches!(
                e,
                TraceError::EmptyCsvPath {
                    key: "cylinder_pressure.csv_path"
                }
            ),
            "{e:?}"
        );

        // Synthetic pressure with the slider crank: no file needed.
        let mut cfg = config("", "");
        cfg.cylinder_pressure.source = PressureSourceKind::Synthetic;
        cfg.piston_kinematics.source = KinematicsSourceKind::SliderCrank;
        let cycle = load_engine_cycle(&cfg, &base).unwrap();
        let peak = cycle
            .sample_at_angle(2.0 * std::f64::consts::PI)
            .cylinder_pressure_pa;
        assert!((peak - 4.0e6).abs() < 4.0e3, "{peak}");
    }
}
