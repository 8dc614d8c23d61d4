//! Comparison figures of a study table: table columns against the first factor, one
//! line per value of the second factor (when it has at most [`MAX_GROUPS`] values), drawn
//! with the `ringpack plot` machinery.
//!
//! The default figures are `compare_blowby` (blowby and reverse flow) and, per ring,
//! `compare_oil_<ring>` (the oil into the flank clearances at TOD, TID, BID and BOD over the
//! last cycle); a plan's `compare:` list of columns gives one more figure,
//! `compare_columns`. Values are shown in engineers' units (mg, µm, bar, mrad) chosen by the
//! column's unit suffix.

use super::table::Table;
use crate::cli::plot::{Figure, Kind, Panel, Series};

/// Most values of the second factor drawn as separate lines; more (e.g. a Latin
/// hypercube's) and the second factor is not used.
pub const MAX_GROUPS: usize = 8;

/// The display scale and unit of a column or key, from the unit suffix of its last dotted
/// segment that has one.
pub fn display_unit(name: &str) -> (f64, &'static str) {
    const UNITS: [(&str, f64, &str); 9] = [
        ("_kg_per_cycle", 1e6, "mg per cycle"),
        ("_kg", 1e6, "mg"),
        ("_l_per_min", 1.0, "L/min"),
        ("_m", 1e6, "µm"),
        ("_pa", 1e-5, "bar"),
        ("_rad", 1e3, "mrad"),
        ("_deg", 1.0, "deg"),
        ("_k", 1.0, "K"),
        ("_s", 1.0, "s"),
    ];
    // the last dotted segment with a unit suffix: `ring.top.oil_flow_accumulated_kg.bod`
    // is in kg
    name.rsplit('.')
        .find_map(|seg| UNITS.iter().find(|(s, _, _)| seg.ends_with(s)))
        .map_or((1.0, ""), |&(_, k, u)| (k, u))
}

/// `x` to 6 significant digits, without trailing zeros (`20.000000000000004` is `20`).
fn short(x: f64) -> String {
    format!("{x:.5e}").parse::<f64>().unwrap_or(x).to_string()
}

fn with_unit(name: &str) -> String {
    match display_unit(name) {
        (_, "") => name.to_string(),
        (_, u) => format!("{name} ({u})"),
    }
}

/// The figures of `t` (none without factors or ok rows); `compare`: extra columns for
/// `compare_columns`. A `compare` column the table does not have is an error naming it.
pub fn comparison_figures(t: &Table, compare: &[String], tag: &str) -> Result<Vec<Figure>, String> {
    let Some(xkey) = t.factors.first() else {
        return Ok(vec![]);
    };
    let ok: Vec<&Vec<String>> = t.ok_rows().collect();
    if ok.is_empty() {
        return Ok(vec![]);
    }
    for c in compare {
        if t.column(c).is_none() {
            return Err(format!(
                "compare: `{c}` is not a column of study.csv (its columns: {})",
                t.header.join(", ")
            ));
        }
    }
    let xi = t.column(xkey).ok_or("no factor column")?;
    // x: the first factor's values if all are numbers, else their level index
    let numeric = ok.iter().all(|r| r[xi].parse::<f64>().is_ok());
    let mut levels: Vec<String> = Vec::new();
    for r in &ok {
        if !levels.contains(&r[xi]) {
            levels.push(r[xi].clone());
        }
    }
    let (xs, _) = display_unit(xkey);
    let x_of = |r: &Vec<String>| -> f64 {
        if numeric {
            r[xi].parse::<f64>().unwrap_or(f64::NAN) * xs
        } else {
            levels.iter().position(|l| *l == r[xi]).unwrap_or(0) as f64
        }
    };
    let x_label = if numeric {
        with_unit(xkey)
    } else {
        format!("{xkey} (level: {})", levels.join(", "))
    };
    // lines: the second factor's values, if few
    let gkey = t.factors.get(1).and_then(|g| t.column(g).map(|i| (g, i)));
    let mut groups: Vec<Option<String>> = vec![None];
    if let Some((_, gi)) = gkey {
        let mut g: Vec<String> = Vec::new();
        for r in &ok {
            if !g.contains(&r[gi]) {
                g.push(r[gi].clone());
            }
        }
        if g.len() <= MAX_GROUPS {
            groups = g.into_iter().map(Some).collect();
        }
    }
    let panel = |col: &str| -> Option<Panel> {
        let yi = t.column(col)?;
        let (ys, _) = display_unit(col);
        let series = groups
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let mut points: Vec<(f64, f64)> = ok
                    .iter()
                    .filter(|r| match (g, gkey) {
                        (Some(v), Some((_, gi))) => r[gi] == *v,
                        _ => true,
                    })
                    .filter_map(|r| Some((x_of(r), r[yi].parse::<f64>().ok()? * ys)))
                    .collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                let label = match (g, gkey) {
                    (Some(v), Some((key, _))) => {
                        let (s, u) = display_unit(key);
                        match v.parse::<f64>() {
                            Ok(x) if !u.is_empty() => format!("{key} = {} {u}", short(x * s)),
                            _ => format!("{key} = {v}"),
                        }
                    }
                    _ => String::new(),
                };
                Series {
                    label,
                    points,
                    kind: Kind::Markers,
                    color: k,
                }
            })
            .collect();
        Some(Panel {
            title: col.to_string(),
            x_label: x_label.clone(),
            y_label: match display_unit(col) {
                (_, "") => "value".to_string(),
                (_, u) => u.to_string(),
            },
            series,
            log_y: false,
            x_range: None,
            y_zero: true,
        })
    };
    let figure = |name: String, title: String, cols: Vec<String>| -> Option<Figure> {
        let panels: Vec<Panel> = cols.iter().filter_map(|c| panel(c)).collect();
        let columns = if panels.len() > 2 { 2 } else { 1 };
        (!panels.is_empty()).then_some(Figure {
            name,
            title,
            columns,
            panels,
        })
    };
    let mut figs = Vec::new();
    figs.extend(figure(
        "compare_blowby".into(),
        format!("Blowby and reverse flow over the last cycle — {tag}"),
        vec![
            "blowby_l_per_min".into(),
            "reverse_flow_kg_per_cycle".into(),
        ],
    ));
    let mut rings: Vec<String> = Vec::new();
    for h in &t.header {
        if let Some(rest) = h.strip_prefix("ring.") {
            if let Some(name) = rest.strip_suffix(".oil_flow_accumulated_kg.tod") {
                rings.push(name.to_string());
            }
        }
    }
    for r in rings {
        figs.extend(figure(
            format!("compare_oil_{r}"),
            format!("{r} ring: oil into the flank clearances over the last cycle — {tag}"),
            ["tod", "tid", "bid", "bod"]
                .iter()
                .map(|e| format!("ring.{r}.oil_flow_accumulated_kg.{e}"))
                .collect(),
        ));
    }
    if !compare.is_empty() {
        figs.extend(figure(
            "compare_columns".into(),
            format!("Study table columns — {tag}"),
            compare.to_vec(),
        ));
    }
    Ok(figs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        let row = |a: &str, b: &str, y: &str, s: &str| {
            vec![
                "0".into(),
                s.into(),
                "1".into(),
                "1".into(),
                a.into(),
                b.into(),
                y.into(),
            ]
        };
        Table {
            header: [
                "case",
                "status",
                "wall_seconds",
                "cycles",
                "x_m",
                "g",
                "blowby_l_per_min",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            rows: vec![
                row("2e-5", "a", "1.0", "ok"),
                row("1e-5", "a", "2.0", "ok"),
                row("1e-5", "b", "3.0", "ok"),
                row("3e-5", "b", "", "failed"),
            ],
            factors: vec!["x_m".into(), "g".into()],
        }
    }

    #[test]
    fn one_line_per_value_of_the_second_factor_sorted_in_x() {
        let figs = comparison_figures(&table(), &[], "t").expect("figures");
        assert_eq!(figs.len(), 1);
        let p = &figs[0].panels[0];
        assert_eq!(p.series.len(), 2);
        assert_eq!(p.series[0].label, "g = a");
        let pts = &p.series[0].points;
        assert_eq!(pts.len(), 2);
        assert!((pts[0].0 - 10.0).abs() < 1e-9 && pts[0].1 == 2.0, "{pts:?}");
        assert!((pts[1].0 - 20.0).abs() < 1e-9 && pts[1].1 == 1.0, "{pts:?}");
        // the failed case is not drawn
        assert_eq!(p.series[1].points.len(), 1);
        assert_eq!(p.x_label, "x_m (µm)");
    }

    #[test]
    fn units_come_from_the_last_segment_with_a_suffix() {
        assert_eq!(
            display_unit("ring.top.oil_flow_accumulated_kg.bod"),
            (1e6, "mg")
        );
        assert_eq!(display_unit("rings.second.reservoirs.bod_m"), (1e6, "µm"));
        assert_eq!(
            display_unit("reverse_flow_kg_per_cycle"),
            (1e6, "mg per cycle")
        );
        assert_eq!(display_unit("region.land_2.pressure_max_pa"), (1e-5, "bar"));
        assert_eq!(display_unit("steps_per_cycle"), (1.0, ""));
    }

    #[test]
    fn unknown_compare_column_is_named() {
        let e = comparison_figures(&table(), &["nope".into()], "t").expect_err("unknown");
        assert!(e.contains("`nope`"), "{e}");
        let figs = comparison_figures(&table(), &["blowby_l_per_min".into()], "t").expect("ok");
        assert_eq!(
            figs.last().map(|f| f.name.as_str()),
            Some("compare_columns")
        );
    }
}
