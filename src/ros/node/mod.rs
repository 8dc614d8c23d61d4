//! The ROS 2 co-simulation node (`ringpack-node`): subscribes to the engine-cycle inputs,
//! steps the ring-pack model on every paired sample and publishes the outputs.
//!
//! - [`core`]: pairing, checks, bookkeeping and stepping, without DDS (unit-tested).
//! - [`outputs`]: the output messages built from the model's observation.
//! - [`settings`]: the node's own `node.*` parameters.
//! - [`NodeSetup`] and [`run`]: configuration from the ROS command line, and the DDS loop.
//!
//! Topics (relative names resolve against the node namespace, so `-r __ns:=/cyl3` moves them
//! all; `/diagnostics` is absolute, as the diagnostic aggregator expects, and can be moved with
//! `-r /diagnostics:=/cyl3/diagnostics`): see [`crate::ros::topics`] and `docs/ros.md`.
//!
//! Parameters: every leaf of the model configuration (the same YAML as `ringpack simulate`,
//! from `--params-file`, with `-p` overrides) is declared as a ROS parameter with its dotted
//! name, plus the `node.*` settings. All are served by ros2-client's parameter services
//! (`~/get_parameters`, `~/set_parameters`, `~/list_parameters`, ...). Only the reservoir
//! heights `rings.<ring>.reservoirs.{tod,tid,bid,bod}_m` may be changed at run time; they take
//! effect at the next sample. Every other change is refused with a reason.

pub mod core;
pub mod outputs;
pub mod settings;

use std::collections::HashMap;
use std::future::Future;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use futures::StreamExt;
use ros2_client::parameters::ParameterValue;
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::{Context, Name, Node, NodeName, NodeOptions, Publisher};
use serde::Serialize;

use crate::io::config::Config;
use crate::ros::args::{yaml_to_parameter_value, NameResolver, RosArgs};
use crate::ros::msgs::builtin_interfaces::Time;
use crate::ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use crate::ros::msgs::std_msgs::Header;
use crate::ros::msgs::{
    CylinderPressure, FlankProfiles, GasFlows, LandPressures, OilFlows, PistonForces,
    PistonKinematics, RingStates, RosMessage,
};
use crate::ros::topics;

use self::core::{Diagnostic, Event, NodeCore, Reason};
use self::settings::NodeSettings;

/// The node's default name (and the YAML block its parameters are read from).
pub const DEFAULT_NODE_NAME: &str = "ringpack";

/// How long a reliable publisher may block on a full history before the write fails.
pub const RELIABLE_BLOCKING: Duration = Duration::from_secs(1);

/// The QoS of every input and output topic: reliable (writers wait up to
/// [`RELIABLE_BLOCKING`] when the history is full), volatile, keep last `depth`.
pub fn reliable_qos(depth: i64) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(RELIABLE_BLOCKING))
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: depth.clamp(1, 1 << 20) as usize,
        })
}

/// Errors that stop the node before or while it runs.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The ROS command line.
    #[error(transparent)]
    Args(#[from] crate::ros::args::ArgsError),
    /// The configuration.
    #[error(transparent)]
    Config(#[from] crate::io::config::ConfigError),
    /// A `node.*` parameter.
    #[error("{0}")]
    Settings(String),
    /// DDS or ros2-client.
    #[error("DDS: {0}")]
    Dds(String),
}

fn dds<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> NodeError + '_ {
    move |e| NodeError::Dds(format!("{what}: {e:?}"))
}

/// Everything the node needs before it touches DDS.
#[derive(Debug, Clone)]
pub struct NodeSetup {
    /// The model configuration.
    pub config: Config,
    /// The node's own settings.
    pub settings: NodeSettings,
    /// Node name, namespace and remaps.
    pub resolver: NameResolver,
    /// The parameter files used.
    pub config_files: Vec<PathBuf>,
}

impl NodeSetup {
    /// From a parsed command line: the `--params-file` files (or `default_config` when there
    /// are none), `-p` overrides (`node.*` ones are the node's settings), `__ns`/`__node`.
    pub fn from_args(args: &RosArgs, default_config: Option<&Path>) -> Result<Self, NodeError> {
        let resolver = args.resolver(DEFAULT_NODE_NAME, "/")?;
        let mut files = args.params_files().to_vec();
        if files.is_empty() {
            if let Some(d) = default_config {
                files.push(d.to_path_buf());
            }
        }
        let overrides = args.param_overrides(resolver.node_name());
        let (settings, rest) =
            NodeSettings::from_overrides(&overrides).map_err(NodeError::Settings)?;
        let config = Config::load_layered(&files, &rest, resolver.node_name())?;
        Ok(Self {
            config,
            settings,
            resolver,
            config_files: files,
        })
    }
}

/// What a run did, printed on exit.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunSummary {
    /// Fully qualified node name.
    pub node: String,
    /// Counters of the core.
    pub counters: core::Counters,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Gas into the crankcase since the start, kg.
    pub blowby_total_kg: f64,
    /// Simulated time covered (sum of the processed intervals), s.
    pub simulated_s: f64,
    /// Mean blowby over the simulated time, L/min at 0 degC, 1 atm.
    pub blowby_mean_l_per_min: f64,
    /// Publishes that failed.
    pub publish_failures: u64,
}

impl std::fmt::Display for RunSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let c = &self.counters;
        writeln!(f, "ringpack-node {} summary:", self.node)?;
        writeln!(
            f,
            "  received        {} cylinder_pressure, {} piston_kinematics",
            c.pressure_received, c.kinematics_received
        )?;
        writeln!(
            f,
            "  samples         {} processed, {} rejected, {} warnings, {} restarts",
            c.processed, c.rejected, c.warnings, c.restarts
        )?;
        writeln!(f, "  model steps     {}", c.model_steps)?;
        writeln!(
            f,
            "  wall time       {:.3} s (simulated {:.6} s)",
            self.wall_time_s, self.simulated_s
        )?;
        writeln!(
            f,
            "  blowby          {:.6e} kg total, mean {:.3} L/min (0 degC, 1 atm)",
            self.blowby_total_kg, self.blowby_mean_l_per_min
        )?;
        write!(f, "  publish errors  {}", self.publish_failures)
    }
}

struct Outputs {
    ring_states: Publisher<RingStates>,
    land_pressures: Publisher<LandPressures>,
    blowby: Publisher<GasFlows>,
    oil_flows: Publisher<OilFlows>,
    flank_profiles: Publisher<FlankProfiles>,
    piston_forces: Publisher<PistonForces>,
    diagnostics: Publisher<DiagnosticArray>,
    failures: u64,
}

fn topic_name(resolver: &NameResolver, relative: &str) -> Result<Name, NodeError> {
    let full = resolver
        .try_resolve_topic(relative)
        .map_err(NodeError::Args)?;
    Name::parse(&full).map_err(dds(&full))
}

fn make_publisher<M: RosMessage + Serialize>(
    node: &mut Node,
    resolver: &NameResolver,
    relative: &str,
    qos: &QosProfile,
) -> Result<Publisher<M>, NodeError> {
    let name = topic_name(resolver, relative)?;
    let topic = node
        .create_topic(&name, M::type_name(), qos)
        .map_err(dds(relative))?;
    node.create_publisher::<M>(&topic, Some(qos.clone()))
        .map_err(dds(relative))
}

async fn send<M: Serialize + std::fmt::Debug>(p: &Publisher<M>, m: M, failures: &mut u64) {
    if let Err(e) = p.async_publish(m).await {
        *failures += 1;
        if *failures <= 5 {
            eprintln!("ringpack-node: publish failed: {e:?}");
        }
    }
}

fn status(d: &Diagnostic, hardware_id: &str) -> DiagnosticStatus {
    DiagnosticStatus {
        level: d.level,
        name: format!("ringpack: {}", d.source),
        message: d.message.clone(),
        hardware_id: hardware_id.to_string(),
        values: vec![
            KeyValue {
                key: "reason".into(),
                value: d.reason.code().into(),
            },
            KeyValue {
                key: "stamp".into(),
                value: format!("{}.{:09}", d.stamp.sec, d.stamp.nanosec),
            },
            KeyValue {
                key: "rejected".into(),
                value: d.rejected.to_string(),
            },
        ],
    }
}

impl Outputs {
    async fn publish(&mut self, events: Vec<Event>, hardware_id: &str) {
        let mut f = self.failures;
        for e in events {
            match e {
                Event::Outputs(o) => {
                    let o = *o;
                    send(&self.ring_states, o.ring_states, &mut f).await;
                    send(&self.land_pressures, o.land_pressures, &mut f).await;
                    send(&self.blowby, o.gas_flows, &mut f).await;
                    send(&self.oil_flows, o.oil_flows, &mut f).await;
                    if let Some(p) = o.flank_profiles {
                        send(&self.flank_profiles, p, &mut f).await;
                    }
                    send(&self.piston_forces, o.piston_forces, &mut f).await;
                }
                Event::Diagnostic(d) => {
                    if d.level != DiagnosticStatus::OK {
                        eprintln!("ringpack-node: {}", d.message);
                    }
                    let arr = DiagnosticArray {
                        header: Header::new(d.stamp, ""),
                        status: vec![status(&d, hardware_id)],
                    };
                    send(&self.diagnostics, arr, &mut f).await;
                }
            }
        }
        self.failures = f;
    }
}

/// The parameter validator: reservoir heights accept any finite double in [0, 1 mm]; every
/// other parameter accepts only its initial value (so that declaring it succeeds) and refuses
/// changes.
fn validator(
    initial: HashMap<String, ParameterValue>,
) -> impl Fn(&str, &ParameterValue) -> Result<(), String> + Send + Sync {
    move |name, value| {
        if core::parse_reservoir_name(name).is_some() {
            return match value {
                ParameterValue::Double(v) if v.is_finite() && (0.0..=1e-3).contains(v) => Ok(()),
                _ => Err(format!(
                    "{name} must be a double in [0, 1e-3] m, got {value:?}"
                )),
            };
        }
        match initial.get(name) {
            Some(v) if v == value => Ok(()),
            Some(_) => Err(format!(
                "{name} is read-only at run time; only rings.<ring>.reservoirs.<end>_m can be \
                 changed (restart the node with -p {name}:=... for the others)"
            )),
            None => Err(format!("{name} is not a parameter of this node")),
        }
    }
}

/// Runs the node on `ctx` until `shutdown` completes (or an input stream ends), then returns
/// the run summary. Prints every non-OK diagnostic on stderr.
pub async fn run(
    ctx: &Context,
    setup: NodeSetup,
    shutdown: impl Future<Output = ()>,
) -> Result<RunSummary, NodeError> {
    let started = Instant::now();
    let NodeSetup {
        config,
        settings,
        resolver,
        ..
    } = setup;

    // Parameters: the configuration's leaves plus node.*.
    let mut declared: Vec<(String, ParameterValue)> = Vec::new();
    for (name, v) in config
        .to_ros_parameters()
        .into_iter()
        .chain(settings.to_parameters())
    {
        match yaml_to_parameter_value(&v) {
            Ok(p) => declared.push((name, p)),
            Err(e) => eprintln!("ringpack-node: parameter {name} not served: {e}"),
        }
    }
    let initial: HashMap<String, ParameterValue> = declared.iter().cloned().collect();
    let (param_tx, mut param_rx) = tokio::sync::mpsc::unbounded_channel::<(String, f64)>();
    let mut options = NodeOptions::new()
        .enable_rosout(false)
        .start_parameter_services(true)
        .parameter_validator(Box::new(validator(initial)))
        .parameter_set_action(Box::new(move |name: &str, value: &ParameterValue| {
            if let (Some(_), ParameterValue::Double(v)) = (core::parse_reservoir_name(name), value)
            {
                // The receiver lives as long as the node loop; a send after it ended is moot.
                let _ = param_tx.send((name.to_string(), *v));
            }
            Ok(())
        }));
    for (name, v) in &declared {
        options = options.declare_parameter(name, v.clone());
    }
    let node_name =
        NodeName::new(resolver.namespace(), resolver.node_name()).map_err(dds("node name"))?;
    let mut node = ctx.new_node(node_name, options).map_err(dds("node"))?;
    let fqn = node.fully_qualified_name();

    let qos = reliable_qos(settings.history_depth);
    let p_topic = node
        .create_topic(
            &topic_name(&resolver, topics::CYLINDER_PRESSURE)?,
            CylinderPressure::type_name(),
            &qos,
        )
        .map_err(dds("cylinder_pressure topic"))?;
    let k_topic = node
        .create_topic(
            &topic_name(&resolver, topics::PISTON_KINEMATICS)?,
            PistonKinematics::type_name(),
            &qos,
        )
        .map_err(dds("piston_kinematics topic"))?;
    let p_sub = node
        .create_subscription::<CylinderPressure>(&p_topic, Some(qos.clone()))
        .map_err(dds("cylinder_pressure subscription"))?;
    let k_sub = node
        .create_subscription::<PistonKinematics>(&k_topic, Some(qos.clone()))
        .map_err(dds("piston_kinematics subscription"))?;
    let mut out = Outputs {
        ring_states: make_publisher(&mut node, &resolver, topics::RING_STATES, &qos)?,
        land_pressures: make_publisher(&mut node, &resolver, topics::LAND_PRESSURES, &qos)?,
        blowby: make_publisher(&mut node, &resolver, topics::BLOWBY, &qos)?,
        oil_flows: make_publisher(&mut node, &resolver, topics::OIL_FLOWS, &qos)?,
        flank_profiles: make_publisher(&mut node, &resolver, topics::FLANK_PROFILES, &qos)?,
        piston_forces: make_publisher(&mut node, &resolver, topics::PISTON_FORCES, &qos)?,
        diagnostics: make_publisher(&mut node, &resolver, topics::DIAGNOSTICS, &qos)?,
        failures: 0,
    };
    let spinner = node.spinner().map_err(dds("spinner"))?;
    let spin = tokio::spawn(spinner.spin());

    let mut core = NodeCore::new(config.ring_pack.clone(), &config.solver, settings);
    // The set action also ran for the declared (initial) values: drop those.
    while param_rx.try_recv().is_ok() {}

    let mut p_stream = Box::pin(p_sub.async_stream());
    let mut k_stream = Box::pin(k_sub.async_stream());
    let mut heartbeat = tokio::time::interval(Duration::from_secs(1));
    let mut last_stamp = Time::default();
    tokio::pin!(shutdown);
    loop {
        let events = tokio::select! {
            _ = &mut shutdown => break,
            m = p_stream.next() => match m {
                Some(Ok((msg, _))) => core.on_pressure(msg),
                Some(Err(e)) => { eprintln!("ringpack-node: cylinder_pressure receive: {e:?}"); Vec::new() }
                None => break,
            },
            m = k_stream.next() => match m {
                Some(Ok((msg, _))) => core.on_kinematics(msg),
                Some(Err(e)) => { eprintln!("ringpack-node: piston_kinematics receive: {e:?}"); Vec::new() }
                None => break,
            },
            Some((name, v)) = param_rx.recv() => {
                match core.set_reservoir(&name, v) {
                    Ok(true) => vec![Event::Diagnostic(Diagnostic {
                        level: DiagnosticStatus::OK,
                        reason: Reason::ParameterChange,
                        stamp: last_stamp,
                        source: "parameter",
                        message: format!("{}: {name} = {v} m from the next sample on", Reason::ParameterChange.code()),
                        rejected: false,
                    })],
                    Ok(false) => Vec::new(),
                    Err(e) => { eprintln!("ringpack-node: {e}"); Vec::new() }
                }
            },
            _ = heartbeat.tick() => {
                let c = &core.counters;
                let d = Diagnostic {
                    level: DiagnosticStatus::OK,
                    reason: Reason::ParameterChange,
                    stamp: last_stamp,
                    source: "node",
                    message: format!("running: {} samples processed, {} rejected, {} restarts", c.processed, c.rejected, c.restarts),
                    rejected: false,
                };
                let mut st = status(&d, &fqn);
                st.values.retain(|kv| kv.key != "reason" && kv.key != "rejected");
                let arr = DiagnosticArray { header: Header::new(last_stamp, ""), status: vec![st] };
                let mut f = out.failures;
                send(&out.diagnostics, arr, &mut f).await;
                out.failures = f;
                Vec::new()
            }
        };
        for e in &events {
            if let Event::Outputs(o) = e {
                last_stamp = o.ring_states.header.stamp;
            }
        }
        out.publish(events, &fqn).await;
    }
    let leftovers = core.finish();
    out.publish(leftovers, &fqn).await;

    let totals = &core.sim.totals;
    let simulated_s = core.sim.last_sample().map_or(0.0, |s| s.time_s).max(0.0);
    let gas_r = core.sim.pack.params.gas.gas_constant_j_per_kg_k;
    let summary = RunSummary {
        node: fqn,
        counters: core.counters.clone(),
        wall_time_s: started.elapsed().as_secs_f64(),
        blowby_total_kg: totals.blowby_kg,
        simulated_s,
        blowby_mean_l_per_min: if simulated_s > 0.0 {
            outputs::normal_l_per_min(totals.blowby_kg / simulated_s, gas_r)
        } else {
            0.0
        },
        publish_failures: out.failures,
    };
    drop(p_stream);
    drop(k_stream);
    drop(out);
    drop(p_sub);
    drop(k_sub);
    drop(node);
    spin.abort();
    Ok(summary)
}
