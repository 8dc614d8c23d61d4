//! `ringpack simulate`: run whole cycles offline and write the outputs of
//! [`crate::io::output`] into a directory.
//!
//! The engine cycle is sampled every `output.input_interval_deg`; every
//! `output.output_interval_deg` a time-series row is written. Flank profiles are written
//! for the last cycle only, at the first input sample at or after each angle of
//! `output.profile_crank_angles_deg`. The summary describes the last cycle.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use super::{samples_per_cycle, CliError, Model, ModelArgs};
use crate::io::output::{
    write_summary_json, OutputError, ProfileWriter, TimeSeriesRow, TimeSeriesWriter,
};
use crate::run::offline::run_samples;
use crate::run::simulation::Simulation;
use crate::run::summary::{
    cycle_angle_deg, cycle_index, groove_oil_excursion_cause, CycleStats, CycleSummary, RunSummary,
};

/// Options of `ringpack simulate`.
#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    /// The model.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Number of engine cycles (720 deg each).
    #[arg(long, value_name = "N", default_value_t = 3)]
    pub cycles: u32,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR", default_value = "out/")]
    pub out: PathBuf,
}

/// Sample offsets within a cycle at which profiles are taken: the first sample at or
/// after each angle, sorted, without duplicates.
pub fn profile_offsets(angles_deg: &[f64], interval_deg: f64, per_cycle: u64) -> Vec<u64> {
    let mut v: Vec<u64> = angles_deg
        .iter()
        .map(|a| ((a / interval_deg - 1e-9).ceil().max(0.0) as u64).min(per_cycle))
        .collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// What [`run_to_dir`] reports while it runs.
#[derive(Debug, Clone, Default)]
pub struct RunProgress {
    /// Advanced by one per input sample, if set.
    pub bar: Option<ProgressBar>,
    /// Set the bar's message to `<cycle>/<cycles>` at every cycle start.
    pub cycle_message: bool,
    /// Print one line per finished cycle to stderr (wall time, steps, blowby).
    pub cycle_lines: bool,
    /// Prefix of those lines (e.g. a case name).
    pub label: String,
}

/// The result of [`run_to_dir`].
#[derive(Debug)]
pub struct RunOutcome {
    /// What was written to `summary.json`.
    pub summary: RunSummary,
    /// The simulation after the last sample.
    pub simulation: Simulation,
}

/// Run `model` for `cycles` cycles and write `timeseries.csv`, `profiles.csv` and
/// `summary.json` into `out` (created if missing). Profiles are written for the last
/// cycle and for every cycle (0-based) in `profile_cycles`.
pub fn run_to_dir(
    model: &Model,
    cycles: u32,
    out: &Path,
    profile_cycles: &[u32],
    progress: &RunProgress,
) -> Result<RunOutcome, CliError> {
    if cycles == 0 {
        return Err(CliError::Usage("--cycles must be at least 1".into()));
    }
    let Model { config, cycle } = model;
    std::fs::create_dir_all(out).map_err(|source| CliError::OutputDir {
        path: out.to_path_buf(),
        source,
    })?;
    let interval = config.output.input_interval_deg;
    let per_cycle = samples_per_cycle(interval);
    let every = ((config.output.output_interval_deg / interval).round() as u64).max(1);
    let total = per_cycle * cycles as u64;
    let offsets = profile_offsets(&config.output.profile_crank_angles_deg, interval, per_cycle);
    let mut profile_starts: Vec<u64> = profile_cycles
        .iter()
        .filter(|&&c| c < cycles)
        .chain(std::iter::once(&(cycles - 1)))
        .map(|&c| c as u64 * per_cycle)
        .collect();
    profile_starts.sort_unstable();
    profile_starts.dedup();

    let mut sim = Simulation::new(config.ring_pack.clone(), &config.solver);
    let mut series = TimeSeriesWriter::create(&out.join("timeseries.csv"), &sim.pack)?;
    let mut profiles = ProfileWriter::create(&out.join("profiles.csv"))?;

    let mut stats: Option<CycleStats> = None;
    let mut last: Option<CycleSummary> = None;
    let mut cycle_start_totals = sim.totals.clone();
    let mut wall = Vec::with_capacity(cycles as usize);
    let mut timer = Instant::now();
    let mut write_error: Option<OutputError> = None;

    let result = run_samples(&mut sim, cycle, interval, 0..total + 1, |k, s, adv, sim| {
        if write_error.is_some() {
            return;
        }
        let obs = &adv.observation;
        if k % per_cycle == 0 {
            if let Some(mut st) = stats.take() {
                st.add(s, obs);
                let summary = st.finish(sim);
                let secs = timer.elapsed().as_secs_f64();
                timer = Instant::now();
                wall.push(secs);
                let done = wall.len();
                if progress.cycle_lines {
                    eprintln!(
                        "{}cycle {done}/{cycles}: {secs:.2} s wall, {} steps ({} rejected), \
                             blowby {:.3} L/min",
                        progress.label,
                        summary.steps,
                        summary.rejected_steps,
                        summary.blowby_l_per_min
                    );
                }
                last = Some(summary);
            }
            cycle_start_totals = sim.totals.clone();
            if k < total {
                stats = Some(CycleStats::start(sim, s, obs));
            }
        } else if let Some(st) = stats.as_mut() {
            st.add(s, obs);
        }
        if k % every == 0 {
            let acc = sim.totals.since(&cycle_start_totals);
            let row = TimeSeriesRow {
                sample: s,
                cycle: cycle_index(s.crank_angle_rad),
                cycle_angle_deg: cycle_angle_deg(s.crank_angle_rad),
                observation: obs,
                cycle_totals: &acc,
            };
            if let Err(e) = series.write_row(&row) {
                write_error = Some(e);
                return;
            }
        }
        let start = (k / per_cycle) * per_cycle;
        // the end sample of the last cycle belongs to it (offset per_cycle)
        let (start, j) = if k == total && k > 0 {
            (k - per_cycle, per_cycle)
        } else {
            (start, k - start)
        };
        if profile_starts.binary_search(&start).is_ok() && offsets.binary_search(&j).is_ok() {
            if let Err(e) = profiles.write_profiles(
                &sim.pack,
                &sim.state,
                s,
                (start / per_cycle) as i64,
                j as f64 * interval,
            ) {
                write_error = Some(e);
                return;
            }
        }
        if let Some(pb) = &progress.bar {
            pb.inc(1);
        }
    });
    if let Err(source) = result {
        let crank_angle_deg = sim
            .last_sample()
            .map_or(0.0, |s| s.crank_angle_rad.to_degrees() + interval);
        return Err(CliError::Simulation {
            crank_angle_deg,
            source,
        });
    }
    if let Some(e) = write_error {
        return Err(e.into());
    }
    series.finish()?;
    profiles.finish()?;
    let last = last.ok_or_else(|| CliError::Usage("no complete cycle was run".into()))?;
    let stats = cycle
        .pressure_source()
        .cycle_stats(&config.engine_cycle.engine.slider_crank());
    let summary = RunSummary::new(&sim, cycle.speed_rpm(), cycles, &wall, &last, stats);
    write_summary_json(&out.join("summary.json"), &summary)?;
    Ok(RunOutcome {
        summary,
        simulation: sim,
    })
}

/// Run `ringpack simulate`.
pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    if args.cycles == 0 {
        return Err(CliError::Usage("--cycles must be at least 1".into()));
    }
    let model = args.model.load()?;
    let per_cycle = samples_per_cycle(model.config.output.input_interval_deg);
    let total = per_cycle * args.cycles as u64;
    let bar = std::io::stderr().is_terminal().then(|| {
        let pb = ProgressBar::new(total + 1);
        if let Ok(style) = ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {percent:>3}% cycle {msg} (eta {eta})",
        ) {
            pb.set_style(style.progress_chars("=> "));
        }
        pb.set_message(format!("1/{}", args.cycles));
        pb
    });
    let progress = RunProgress {
        cycle_message: true,
        cycle_lines: bar.is_none(),
        bar,
        label: String::new(),
    };
    let result = run_to_dir(&model, args.cycles, &args.out, &[], &progress);
    if let Some(pb) = &progress.bar {
        pb.finish_and_clear();
    }
    let outcome = result?;
    print_summary(args, &outcome.summary, &outcome.simulation);
    Ok(())
}

/// Print the human summary of a run to stdout.
fn print_summary(args: &SimulateArgs, s: &RunSummary, sim: &Simulation) {
    println!(
        "ringpack simulate: {} cycle(s) of {} at {} rpm, {} cells per flank -> {}",
        s.cycles,
        args.model.config.display(),
        s.engine_speed_rpm,
        s.cells_per_flank,
        args.out.display()
    );
    println!("last cycle:");
    println!(
        "  blowby          {:.3} L/min at 0 °C, 1 atm ({:.4e} kg/cycle); reverse flow {:.4e} kg/cycle",
        s.blowby_l_per_min, s.blowby_kg_per_cycle, s.reverse_flow_kg_per_cycle
    );
    let c = &s.cylinder_pressure;
    println!(
        "  cylinder input  peak {:.2} bar at {:.2} deg, IMEP net {:.2} bar (gross {:.2}), \
         steepest fall {:.3} bar/deg at {:.1} deg{}",
        c.peak_pressure_pa / 1e5,
        c.peak_crank_angle_deg,
        c.imep_net_pa / 1e5,
        c.imep_gross_pa / 1e5,
        c.max_pressure_fall_pa_per_deg / 1e5,
        c.max_pressure_fall_crank_angle_deg,
        match (
            c.exhaust_valve_opening_deg,
            c.pressure_at_exhaust_valve_opening_pa
        ) {
            (Some(d), Some(p)) => format!(
                ", {:.2} bar at exhaust opening ({d} deg), blowdown {:.3} bar/deg",
                p / 1e5,
                c.max_blowdown_rate_pa_per_deg.unwrap_or(f64::NAN) / 1e5
            ),
            _ => String::new(),
        }
    );
    println!("  peak pressure");
    for r in &s.regions {
        println!(
            "    {:<12} {:>9.3} bar at {:>6.2} deg (min {:.3} bar)",
            r.name,
            r.pressure_max_pa / 1e5,
            r.pressure_max_crank_angle_deg,
            r.pressure_min_pa / 1e5
        );
    }
    println!("  ring lift (of axial clearance), mid-flank lower clearance, twist");
    for (r, g) in s.rings.iter().zip(&sim.pack.rings) {
        println!(
            "    {:<12} {:>7.2} .. {:>7.2} µm (of {:.1} µm); lower {:.2} .. {:.2} µm; twist {:.3e} .. {:.3e} rad",
            r.name,
            r.lift_min_m * 1e6,
            r.lift_max_m * 1e6,
            g.axial_clearance_m * 1e6,
            r.lower_clearance_min_m * 1e6,
            r.lower_clearance_max_m * 1e6,
            r.twist_min_rad,
            r.twist_max_rad
        );
    }
    println!("  groove oil (of the groove-back volume)");
    for r in &s.rings {
        println!(
            "    {:<12} {:>7.1} .. {:>7.1} %",
            r.name,
            r.groove_oil_fill_min * 100.0,
            r.groove_oil_fill_max * 100.0
        );
    }
    for (r, p) in s.rings.iter().zip(&sim.pack.params.rings) {
        let cause =
            |fill| groove_oil_excursion_cause(&r.name, fill, p.inner_reservoirs_follow_groove_oil);
        if r.groove_oil_fill_min < 0.0 {
            println!(
                "  warning: the {} groove's oil went below 0 in the last cycle ({:.1} %): {}",
                r.name,
                r.groove_oil_fill_min * 100.0,
                cause(r.groove_oil_fill_min).unwrap_or_default()
            );
        }
        if r.groove_oil_fill_max > 1.0 {
            println!(
                "  warning: the {} groove's oil went above its groove-back volume in the last \
                 cycle ({:.1} %): {}",
                r.name,
                r.groove_oil_fill_max * 100.0,
                cause(r.groove_oil_fill_max).unwrap_or_default()
            );
        }
    }
    println!(
        "  mass balance    gas {:.2e}, oil {:.2e} (relative error, whole run)",
        s.gas_mass_balance_rel_error, s.oil_mass_balance_rel_error
    );
    println!(
        "  wall time       {:.3} s per cycle (last {:.3} s); {} steps per cycle ({} rejected), {:.2} Newton iterations per step",
        s.wall_seconds_per_cycle,
        s.wall_seconds_last_cycle,
        s.steps_per_cycle,
        s.rejected_steps_per_cycle,
        s.newton_iterations_per_step
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_offsets_take_the_first_sample_at_or_after() {
        let v = profile_offsets(&[0.0, 180.0, 363.1, 363.0, 719.9], 0.25, 2880);
        assert_eq!(v, vec![0, 720, 1452, 1453, 2880]);
    }
}
