//! Reading the outputs of `ringpack simulate` back: `timeseries.csv`, `profiles.csv`
//! and `summary.json` (formats in [`crate::io::output`]).
//!
//! Columns are found by their header name, never by position, so the reader keeps
//! working when columns are added. Every error names the file and, where it applies, the
//! line (1-based, the header is line 1) and the column.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A failed read of a `simulate` output file.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// The file has no header row.
    #[error("{}: empty file (no header row)", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// A required column is not in the header.
    #[error("{}: line 1: missing column `{column}`", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column name.
        column: String,
    },
    /// A row has a different number of fields than the header.
    #[error("{}: line {line}: {found} fields, the header has {expected}", path.display())]
    FieldCount {
        /// The file.
        path: PathBuf,
        /// Line number, 1-based.
        line: usize,
        /// Fields in the header.
        expected: usize,
        /// Fields in the row.
        found: usize,
    },
    /// A field that should be a number is not.
    #[error("{}: line {line}, column `{column}`: `{value}` is not a number", path.display())]
    Number {
        /// The file.
        path: PathBuf,
        /// Line number, 1-based.
        line: usize,
        /// The column name.
        column: String,
        /// The field as written.
        value: String,
    },
    /// The file holds no data rows.
    #[error("{}: no data rows", path.display())]
    NoRows {
        /// The file.
        path: PathBuf,
    },
    /// `summary.json` is not valid JSON or lacks a field.
    #[error("{}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

fn read_text(path: &Path) -> Result<String, ReadError> {
    std::fs::read_to_string(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A CSV file read into memory: the header and the rows as strings.
#[derive(Debug, Clone)]
struct RawCsv {
    path: PathBuf,
    header: Vec<String>,
    index: HashMap<String, usize>,
    /// (line number, fields)
    rows: Vec<(usize, Vec<String>)>,
}

impl RawCsv {
    fn read(path: &Path) -> Result<Self, ReadError> {
        let text = read_text(path)?;
        let mut lines = text.lines().enumerate();
        let header: Vec<String> = match lines.next() {
            Some((_, h)) if !h.trim().is_empty() => {
                h.split(',').map(|s| s.trim().to_string()).collect()
            }
            _ => {
                return Err(ReadError::Empty {
                    path: path.to_path_buf(),
                })
            }
        };
        let index = header
            .iter()
            .enumerate()
            .map(|(i, h)| (h.clone(), i))
            .collect();
        let mut rows = Vec::new();
        for (i, l) in lines {
            if l.trim().is_empty() {
                continue;
            }
            let fields: Vec<String> = l.split(',').map(|s| s.trim().to_string()).collect();
            if fields.len() != header.len() {
                return Err(ReadError::FieldCount {
                    path: path.to_path_buf(),
                    line: i + 1,
                    expected: header.len(),
                    found: fields.len(),
                });
            }
            rows.push((i + 1, fields));
        }
        Ok(Self {
            path: path.to_path_buf(),
            header,
            index,
            rows,
        })
    }

    fn col(&self, name: &str) -> Result<usize, ReadError> {
        self.index
            .get(name)
            .copied()
            .ok_or_else(|| ReadError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
            })
    }

    fn number(&self, row: usize, col: usize) -> Result<f64, ReadError> {
        let (line, fields) = &self.rows[row];
        let v = &fields[col];
        v.parse::<f64>().map_err(|_| ReadError::Number {
            path: self.path.clone(),
            line: *line,
            column: self.header[col].clone(),
            value: v.clone(),
        })
    }
}

/// `timeseries.csv`, every column as numbers.
#[derive(Debug, Clone)]
pub struct TimeSeries {
    /// The file read.
    pub path: PathBuf,
    /// Column names in file order.
    pub header: Vec<String>,
    index: HashMap<String, usize>,
    /// Values by column, then row.
    columns: Vec<Vec<f64>>,
}

impl TimeSeries {
    /// Read `path`; every field must be a number.
    pub fn read(path: &Path) -> Result<Self, ReadError> {
        let raw = RawCsv::read(path)?;
        if raw.rows.is_empty() {
            return Err(ReadError::NoRows {
                path: path.to_path_buf(),
            });
        }
        let mut columns = vec![Vec::with_capacity(raw.rows.len()); raw.header.len()];
        for r in 0..raw.rows.len() {
            for (c, col) in columns.iter_mut().enumerate() {
                col.push(raw.number(r, c)?);
            }
        }
        Ok(Self {
            path: raw.path,
            header: raw.header,
            index: raw.index,
            columns,
        })
    }

    /// A time series from named columns of equal length (e.g. built from a recording);
    /// `path` names the source in errors. Unequal lengths or a repeated name are an error.
    pub fn from_columns(path: &Path, named: Vec<(String, Vec<f64>)>) -> Result<Self, ReadError> {
        let rows = named.first().map_or(0, |(_, c)| c.len());
        if rows == 0 {
            return Err(ReadError::NoRows {
                path: path.to_path_buf(),
            });
        }
        let mut header = Vec::with_capacity(named.len());
        let mut index = HashMap::new();
        let mut columns = Vec::with_capacity(named.len());
        for (i, (name, col)) in named.into_iter().enumerate() {
            if col.len() != rows {
                return Err(ReadError::FieldCount {
                    path: path.to_path_buf(),
                    line: i + 1,
                    expected: rows,
                    found: col.len(),
                });
            }
            if index.insert(name.clone(), i).is_some() {
                return Err(ReadError::Json {
                    path: path.to_path_buf(),
                    message: format!("column `{name}` twice"),
                });
            }
            header.push(name);
            columns.push(col);
        }
        Ok(Self {
            path: path.to_path_buf(),
            header,
            index,
            columns,
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// True if there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True if the column exists.
    pub fn has(&self, name: &str) -> bool {
        self.index.contains_key(name)
    }

    /// The column `name`, or an error naming the file and the column.
    pub fn column(&self, name: &str) -> Result<&[f64], ReadError> {
        self.index
            .get(name)
            .map(|&i| self.columns[i].as_slice())
            .ok_or_else(|| ReadError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
            })
    }

    /// Column prefixes of the rings, `ring<i>_<name>_`, in pack order, with the ring
    /// names (found from the `..._lift_m` columns).
    pub fn rings(&self) -> Vec<(String, String)> {
        let mut v: Vec<(usize, String, String)> = self
            .header
            .iter()
            .filter_map(|h| {
                let rest = h.strip_prefix("ring")?;
                let stem = h.strip_suffix("_lift_m")?;
                let (num, name) = rest.strip_suffix("_lift_m")?.split_once('_')?;
                let n: usize = num.parse().ok()?;
                Some((n, format!("{stem}_"), name.to_string()))
            })
            .collect();
        v.sort_by_key(|(n, _, _)| *n);
        v.into_iter().map(|(_, p, n)| (p, n)).collect()
    }

    /// Names of the unknown gas regions (`groove_1`, `land_2`, ...) in file order, found
    /// from the `<region>_pressure_pa` columns (the cylinder is not among them).
    pub fn regions(&self) -> Vec<String> {
        self.header
            .iter()
            .filter(|h| !h.starts_with("ring") && h.as_str() != "cylinder_pressure_pa")
            .filter_map(|h| h.strip_suffix("_pressure_pa").map(str::to_string))
            .collect()
    }

    /// Row indices of cycle `cycle` (from the `cycle` column).
    pub fn cycle_rows(&self, cycle: i64) -> Result<Vec<usize>, ReadError> {
        let c = self.column("cycle")?;
        Ok((0..c.len())
            .filter(|&i| c[i].round() as i64 == cycle)
            .collect())
    }

    /// The cycles present, ascending.
    pub fn cycles(&self) -> Result<Vec<i64>, ReadError> {
        let mut v: Vec<i64> = self
            .column("cycle")?
            .iter()
            .map(|c| c.round() as i64)
            .collect();
        v.sort_unstable();
        v.dedup();
        Ok(v)
    }
}

/// One row of `profiles.csv`: one control volume of one flank at one crank angle.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileCell {
    /// Cycle (0-based).
    pub cycle: i64,
    /// Unwrapped crank angle of the sample, deg.
    pub crank_angle_deg: f64,
    /// Crank angle within the cycle, deg.
    pub cycle_angle_deg: f64,
    /// Ring name.
    pub ring: String,
    /// `upper` or `lower`.
    pub flank: String,
    /// Cell index, 0 at the ID.
    pub cell: usize,
    /// Radial position from the ring's mid-width, m.
    pub x_m: f64,
    /// Clearance, m.
    pub clearance_m: f64,
    /// Oil volume fraction.
    pub oil_fraction: f64,
    /// Oil film thickness, m.
    pub oil_film_m: f64,
    /// Pressure, Pa.
    pub pressure_pa: f64,
}

/// Read `profiles.csv` (it may hold no rows: profiles are optional).
pub fn read_profiles(path: &Path) -> Result<Vec<ProfileCell>, ReadError> {
    let raw = RawCsv::read(path)?;
    let c = |n: &str| raw.col(n);
    let (cy, ca, cca, ring, flank, cell) = (
        c("cycle")?,
        c("crank_angle_deg")?,
        c("cycle_angle_deg")?,
        c("ring")?,
        c("flank")?,
        c("cell")?,
    );
    let (x, h, f, film, p) = (
        c("x_m")?,
        c("clearance_m")?,
        c("oil_fraction")?,
        c("oil_film_m")?,
        c("pressure_pa")?,
    );
    (0..raw.rows.len())
        .map(|r| {
            Ok(ProfileCell {
                cycle: raw.number(r, cy)?.round() as i64,
                crank_angle_deg: raw.number(r, ca)?,
                cycle_angle_deg: raw.number(r, cca)?,
                ring: raw.rows[r].1[ring].clone(),
                flank: raw.rows[r].1[flank].clone(),
                cell: raw.number(r, cell)?.max(0.0) as usize,
                x_m: raw.number(r, x)?,
                clearance_m: raw.number(r, h)?,
                oil_fraction: raw.number(r, f)?,
                oil_film_m: raw.number(r, film)?,
                pressure_pa: raw.number(r, p)?,
            })
        })
        .collect()
}

/// The parts of `summary.json` the figures use.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryInfo {
    /// Cycles simulated.
    pub cycles: u64,
    /// Engine speed, rpm.
    pub engine_speed_rpm: f64,
    /// Mean blowby of the last cycle, L/min (0 °C, 1 atm).
    pub blowby_l_per_min: f64,
    /// Ring names, pack order.
    pub ring_names: Vec<String>,
}

/// Read `summary.json`.
pub fn read_summary(path: &Path) -> Result<SummaryInfo, ReadError> {
    let text = read_text(path)?;
    let json_err = |message: String| ReadError::Json {
        path: path.to_path_buf(),
        message,
    };
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| json_err(format!("invalid JSON: {e}")))?;
    let num = |k: &str| {
        v.get(k)
            .and_then(serde_json::Value::as_f64)
            .ok_or_else(|| json_err(format!("missing number `{k}`")))
    };
    let ring_names = v
        .get("rings")
        .and_then(serde_json::Value::as_array)
        .ok_or_else(|| json_err("missing array `rings`".into()))?
        .iter()
        .enumerate()
        .map(|(i, r)| {
            r.get("name")
                .and_then(serde_json::Value::as_str)
                .map(str::to_string)
                .ok_or_else(|| json_err(format!("rings[{i}]: missing string `name`")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(SummaryInfo {
        cycles: num("cycles")?.max(0.0) as u64,
        engine_speed_rpm: num("engine_speed_rpm")?,
        blowby_l_per_min: num("blowby_l_per_min")?,
        ring_names,
    })
}

/// Everything a `simulate` output directory holds.
#[derive(Debug, Clone)]
pub struct SimulateOutput {
    /// `timeseries.csv`.
    pub timeseries: TimeSeries,
    /// `profiles.csv`.
    pub profiles: Vec<ProfileCell>,
    /// `summary.json`.
    pub summary: SummaryInfo,
}

/// Read `timeseries.csv`, `profiles.csv` and `summary.json` from `dir`.
pub fn read_simulate_output(dir: &Path) -> Result<SimulateOutput, ReadError> {
    Ok(SimulateOutput {
        summary: read_summary(&dir.join("summary.json"))?,
        timeseries: TimeSeries::read(&dir.join("timeseries.csv"))?,
        profiles: read_profiles(&dir.join("profiles.csv"))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ringpack_read_{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let p = dir.join(name);
        let _ = std::fs::write(&p, text);
        p
    }

    #[test]
    fn timeseries_by_header_and_errors_name_line_and_column() {
        let p = tmp(
            "ts_ok.csv",
            "crank_angle_deg,cycle,ring1_top_lift_m,groove_1_pressure_pa,cylinder_pressure_pa\n\
             0,0,1e-6,1e5,2e5\n0.5,0,2e-6,1.1e5,2e5\n",
        );
        let ts = TimeSeries::read(&p).expect("reads");
        assert_eq!(ts.len(), 2);
        assert_eq!(ts.column("ring1_top_lift_m").ok(), Some(&[1e-6, 2e-6][..]));
        assert_eq!(ts.rings(), vec![("ring1_top_".into(), "top".into())]);
        assert_eq!(ts.regions(), vec!["groove_1".to_string()]);
        let e = ts
            .column("nope")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("ts_ok.csv") && e.contains("`nope`"), "{e}");

        let p = tmp("ts_bad.csv", "a,b\n1,2\n3,x\n");
        let e = TimeSeries::read(&p)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            e.contains("ts_bad.csv") && e.contains("line 3") && e.contains("`b`"),
            "{e}"
        );

        let p = tmp("ts_short.csv", "a,b\n1\n");
        let e = TimeSeries::read(&p)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("line 2") && e.contains("1 fields"), "{e}");
    }
}
