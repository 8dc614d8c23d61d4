//! The node over real DDS (loopback-only participants, one `Context` per node): scripted
//! publisher + node + a subscriber in one process.
//!
//! - `lockstep_outputs_equal_a_direct_simulation`: every output once per input, stamps equal
//!   and in order, values equal to a `Simulation` fed the same samples (1e-9 relative).
//! - `namespaces_and_remaps`: `__ns:=/cyl1` and `__ns:=/cyl3` side by side, a topic remap.
//! - `reservoir_change_through_the_parameter_service`: `~/set_parameters` changes a
//!   reservoir height between two samples; a read-only key is refused.
//! - `bad_input_over_dds`: a rejected sample gets its `/diagnostics` entry and the next one
//!   is processed.
//!
//! Every test has a timeout and stops its node itself. Domain ids are unique per test.

mod common;

use std::time::Duration;

use futures::StreamExt;
use ringpack::physics::engine::EngineCycle;
use ringpack::ros::args::RosArgs;
use ringpack::ros::context::{
    make_loopback_context, publisher_matched, service_matched, subscription_matched,
};
use ringpack::ros::msgs::builtin_interfaces::Time;
use ringpack::ros::msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use ringpack::ros::msgs::{
    CylinderPressure, FlankProfiles, GasFlows, LandPressures, OilFlows, PistonForces,
    PistonKinematics, RingStates, RosMessage,
};
use ringpack::ros::node::{outputs, reliable_qos, run, NodeSetup, RunSummary};
use ringpack::ros::publisher::{self, messages, reference_sample, Pace, PublisherOptions};
use ringpack::run::offline::input_sample;
use ringpack::run::simulation::Simulation;
use ros2_client::parameters::ParameterValue;
use ros2_client::rcl_interfaces::{SetParametersRequest, SetParametersResponse};
use ros2_client::{
    Context, Name, Node, NodeName, NodeOptions, Publisher, ServiceMapping, ServiceTypeName,
    Subscription,
};

const RES: f64 = 20.0;
const TIMEOUT: Duration = Duration::from_secs(120);

fn ok<T, E: std::fmt::Debug>(what: &str, r: Result<T, E>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => panic!("{what}: {e:?}"),
    }
}

fn setup(extra: &[&str]) -> NodeSetup {
    let cfg = common::config_path();
    let mut a = vec![
        "--ros-args".to_string(),
        "--params-file".to_string(),
        cfg.display().to_string(),
        "-p".to_string(),
        "solver.cells_per_flank:=6".to_string(),
    ];
    a.extend(extra.iter().map(|s| s.to_string()));
    ok(
        "setup",
        NodeSetup::from_args(&ok("args", RosArgs::parse(a)), None),
    )
}

fn resolver(ns: &str) -> ringpack::ros::args::NameResolver {
    let a = if ns == "/" {
        vec![]
    } else {
        vec!["--ros-args".to_string(), "-r".into(), format!("__ns:={ns}")]
    };
    ok(
        "resolver",
        ok("args", RosArgs::parse(a)).resolver("engine_cycle_publisher", "/"),
    )
}

/// A listener node with subscriptions to named topics.
struct Listener {
    node: Node,
}

impl Listener {
    fn new(ctx: &Context, name: &str) -> Self {
        let node = ok(
            "listener",
            ctx.new_node(
                ok("name", NodeName::new("/test", name)),
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            ),
        );
        Self { node }
    }
    fn sub<M: RosMessage>(&mut self, topic: &str) -> Subscription<M> {
        let qos = reliable_qos(1000);
        let t = ok(
            topic,
            self.node
                .create_topic(&ok(topic, Name::parse(topic)), M::type_name(), &qos),
        );
        ok(topic, self.node.create_subscription::<M>(&t, Some(qos)))
    }
    fn publisher<M: RosMessage>(&mut self, topic: &str) -> Publisher<M> {
        let qos = reliable_qos(100);
        let t = ok(
            topic,
            self.node
                .create_topic(&ok(topic, Name::parse(topic)), M::type_name(), &qos),
        );
        ok(topic, self.node.create_publisher::<M>(&t, Some(qos)))
    }
}

/// Takes `n` messages from `sub`, or what came within `wait` after the last one.
async fn collect<M: serde::de::DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    n: usize,
    wait: Duration,
) -> Vec<M> {
    let mut got = Vec::new();
    let mut s = Box::pin(sub.async_stream());
    while got.len() < n {
        match tokio::time::timeout(wait, s.next()).await {
            Ok(Some(Ok((m, _)))) => got.push(m),
            Ok(Some(Err(e))) => panic!("receive: {e:?}"),
            _ => break,
        }
    }
    got
}

/// Outputs of a direct `Simulation` run on the publisher's samples.
fn reference(cycle: &EngineCycle, n: u64, profile_every: u64) -> Vec<outputs::Outputs> {
    let cfg = common::config();
    let mut sim = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
    (0..n)
        .map(|k| {
            let s = reference_sample(cycle, RES, k);
            let adv = ok("reference step", sim.advance_to(s));
            let (p, _) = messages(cycle, RES, publisher::DEFAULT_EPOCH_S, k);
            outputs::build(
                &sim,
                &adv.observation,
                &s,
                p.header.stamp,
                k % profile_every == 0,
            )
        })
        .collect()
}

fn assert_close<T: serde::Serialize + std::fmt::Debug>(what: &str, a: &T, b: &T) {
    match common::max_rel_diff(a, b) {
        Some(d) if d <= 1e-9 => {}
        Some(d) => panic!("{what}: max relative difference {d:e} > 1e-9"),
        None => panic!("{what}: different shape:\n{a:?}\n{b:?}"),
    }
}

#[tokio::test(flavor = "current_thread")]
async fn lockstep_outputs_equal_a_direct_simulation() {
    let domain = common::domain();
    let cfg = common::config();
    let cycle = common::cycle(&cfg);
    let n = publisher::sample_count(RES, 1) as usize; // 37
    let node_ctx = ok("ctx", make_loopback_context(domain));
    let pub_ctx = ok("ctx", make_loopback_context(domain));
    let sub_ctx = ok("ctx", make_loopback_context(domain));
    let setup = setup(&["-p", "node.profile_every_n:=5"]);

    let mut l = Listener::new(&sub_ctx, "e2e_listener");
    let rs = l.sub::<RingStates>("/ringpack/ring_states");
    let lp = l.sub::<LandPressures>("/ringpack/land_pressures");
    let gf = l.sub::<GasFlows>("/ringpack/blowby");
    let of = l.sub::<OilFlows>("/ringpack/oil_flows");
    let fp = l.sub::<FlankProfiles>("/ringpack/flank_profiles");
    let pf = l.sub::<PistonForces>("/ringpack/piston_forces");
    let spin = tokio::spawn(ok("spinner", l.node.spinner()).spin());

    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let node_fut = run(&node_ctx, setup, async {
        let _ = stop_rx.await;
    });
    let driver = async {
        // Our subscriptions must be matched before the first output.
        publisher_matched(&rs, &l.node).await;
        publisher_matched(&lp, &l.node).await;
        publisher_matched(&gf, &l.node).await;
        publisher_matched(&of, &l.node).await;
        publisher_matched(&fp, &l.node).await;
        publisher_matched(&pf, &l.node).await;
        let opts = PublisherOptions {
            resolution_deg: RES,
            cycles: 1,
            pace: Pace::Lockstep,
            ..Default::default()
        };
        let w = Duration::from_secs(10);
        let root_resolver = resolver("/");
        let (sent, a, b, c, d, e, f) = futures::join!(
            publisher::run(&pub_ctx, &root_resolver, &cycle, &opts),
            collect(&rs, n, w),
            collect(&lp, n, w),
            collect(&gf, n, w),
            collect(&of, n, w),
            collect(&fp, n.div_ceil(5), w),
            collect(&pf, n, w),
        );
        let _ = stop_tx.send(());
        (ok("publisher", sent), a, b, c, d, e, f)
    };
    let (summary, (sent, rs_m, lp_m, gf_m, of_m, fp_m, pf_m)) =
        match tokio::time::timeout(TIMEOUT, async { futures::join!(node_fut, driver) }).await {
            Ok(x) => x,
            Err(_) => panic!("end-to-end run did not finish within {TIMEOUT:?}"),
        };
    let summary: RunSummary = ok("node", summary);
    spin.abort();
    assert_eq!(sent.samples_sent as usize, n);
    assert_eq!(sent.lockstep_timeouts, 0);
    assert_eq!(summary.counters.processed as usize, n, "{summary}");
    assert_eq!(summary.counters.rejected, 0, "{summary}");
    assert_eq!(summary.publish_failures, 0);

    // Counts, stamps, order.
    let stamps: Vec<Time> = (0..n as u64)
        .map(|k| {
            messages(&cycle, RES, publisher::DEFAULT_EPOCH_S, k)
                .0
                .header
                .stamp
        })
        .collect();
    let st = |v: Vec<Time>| v;
    assert_eq!(st(rs_m.iter().map(|m| m.header.stamp).collect()), stamps);
    assert_eq!(st(lp_m.iter().map(|m| m.header.stamp).collect()), stamps);
    assert_eq!(st(gf_m.iter().map(|m| m.header.stamp).collect()), stamps);
    assert_eq!(st(of_m.iter().map(|m| m.header.stamp).collect()), stamps);
    assert_eq!(st(pf_m.iter().map(|m| m.header.stamp).collect()), stamps);
    let prof_stamps: Vec<Time> = stamps.iter().step_by(5).copied().collect();
    assert_eq!(
        st(fp_m.iter().map(|m| m.header.stamp).collect()),
        prof_stamps
    );

    // Values.
    let reference = reference(&cycle, n as u64, 5);
    for (k, r) in reference.iter().enumerate() {
        assert_close(&format!("ring_states {k}"), &rs_m[k], &r.ring_states);
        assert_close(&format!("land_pressures {k}"), &lp_m[k], &r.land_pressures);
        assert_close(&format!("blowby {k}"), &gf_m[k], &r.gas_flows);
        assert_close(&format!("oil_flows {k}"), &of_m[k], &r.oil_flows);
        assert_close(&format!("piston_forces {k}"), &pf_m[k], &r.piston_forces);
        if k % 5 == 0 {
            let want = r.flank_profiles.as_ref().expect("profile");
            assert_close(&format!("flank_profiles {k}"), &fp_m[k / 5], want);
        }
    }
    // Cylinder and crankcase are named regions.
    let names = &lp_m[0].region_names;
    assert_eq!(names.first().map(String::as_str), Some("cylinder"));
    assert_eq!(names.last().map(String::as_str), Some("crankcase"));

    // The node equals `ringpack simulate`'s own sampling (`run::offline::input_sample`,
    // the instants the publisher stamps) within 1e-9 relative.
    let mut sim = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
    let mut worst: f64 = 0.0;
    for (k, m) in rs_m.iter().enumerate() {
        let s = input_sample(&cycle, RES, k as u64);
        let adv = ok("simulate step", sim.advance_to(s));
        let o = outputs::build(&sim, &adv.observation, &s, m.header.stamp, false);
        if let Some(d) = common::max_rel_diff(&o.ring_states.rings, &m.rings) {
            worst = worst.max(d);
        }
    }
    assert!(
        worst <= 1e-9,
        "max relative difference of ring_states to simulate's sampling: {worst:e}"
    );
}

#[tokio::test(flavor = "current_thread")]
async fn namespaces_and_remaps() {
    let domain = common::domain();
    let cfg = common::config();
    let cycle = common::cycle(&cfg);
    let res = 60.0;
    let n = publisher::sample_count(res, 1) as usize; // 13
    let ctx1 = ok("ctx", make_loopback_context(domain));
    let ctx3 = ok("ctx", make_loopback_context(domain));
    let pctx = ok("ctx", make_loopback_context(domain));
    let pctx3 = ok("ctx", make_loopback_context(domain));
    let sctx = ok("ctx", make_loopback_context(domain));
    let s1 = setup(&["-r", "__ns:=/cyl1"]);
    let s3 = setup(&[
        "-r",
        "__ns:=/cyl3",
        "-r",
        "ringpack/blowby:=/bench/cyl3_blowby",
    ]);

    let mut l = Listener::new(&sctx, "ns_listener");
    let rs1 = l.sub::<RingStates>("/cyl1/ringpack/ring_states");
    let rs3 = l.sub::<RingStates>("/cyl3/ringpack/ring_states");
    let root = l.sub::<RingStates>("/ringpack/ring_states");
    let bb3 = l.sub::<GasFlows>("/bench/cyl3_blowby");
    let bb3_default = l.sub::<GasFlows>("/cyl3/ringpack/blowby");
    let spin = tokio::spawn(ok("spinner", l.node.spinner()).spin());

    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let stop = futures::future::FutureExt::shared(async {
        let _ = stop_rx.await;
    });
    let n1 = run(&ctx1, s1, stop.clone());
    let n3 = run(&ctx3, s3, stop.clone());
    let driver = async {
        publisher_matched(&rs1, &l.node).await;
        publisher_matched(&rs3, &l.node).await;
        publisher_matched(&bb3, &l.node).await;
        let opts = PublisherOptions {
            resolution_deg: res,
            cycles: 1,
            pace: Pace::Lockstep,
            // six participants in one process: discovery took over the default 30 s once
            // on a loaded CI machine
            discovery_timeout: Duration::from_secs(90),
            ..Default::default()
        };
        let opts1 = PublisherOptions {
            node_name: "pub1".into(),
            ..opts.clone()
        };
        let w = Duration::from_secs(10);
        let (res1, res3) = (resolver("/cyl1"), resolver("/cyl3"));
        let (p1, p3, a, b, c) = futures::join!(
            publisher::run(&pctx, &res1, &cycle, &opts1),
            publisher::run(&pctx3, &res3, &cycle, &opts),
            collect(&rs1, n, w),
            collect(&rs3, n, w),
            collect(&bb3, n, w),
        );
        // Nothing in the root namespace nor on the remapped-away name.
        let r = collect(&root, 1, Duration::from_millis(500)).await;
        let d = collect(&bb3_default, 1, Duration::from_millis(100)).await;
        let _ = stop_tx.send(());
        (ok("pub1", p1), ok("pub3", p3), a, b, c, r.len(), d.len())
    };
    let (r1, r3, (p1, p3, a, b, c, root_n, default_n)) =
        match tokio::time::timeout(TIMEOUT, async { futures::join!(n1, n3, driver) }).await {
            Ok(x) => x,
            Err(_) => panic!("namespaced run did not finish within {TIMEOUT:?}"),
        };
    spin.abort();
    let (r1, r3) = (ok("node 1", r1), ok("node 3", r3));
    assert_eq!(r1.node, "/cyl1/ringpack");
    assert_eq!(r3.node, "/cyl3/ringpack");
    assert_eq!(r1.counters.processed as usize, n);
    assert_eq!(r3.counters.processed as usize, n);
    assert_eq!((p1.lockstep_timeouts, p3.lockstep_timeouts), (0, 0));
    assert_eq!((a.len(), b.len(), c.len()), (n, n, n));
    assert_eq!(root_n, 0, "output leaked into the root namespace");
    assert_eq!(
        default_n, 0,
        "remapped topic also published under its default name"
    );
    // Same inputs, same model: the two cylinders agree.
    assert_eq!(a, b);
}

/// Sends sample `k` by hand and waits for its ring_states.
async fn step(
    p: &Publisher<CylinderPressure>,
    m: &Publisher<PistonKinematics>,
    rs: &mut std::pin::Pin<
        Box<
            impl futures::Stream<Item = ros2_client::ReadResult<(RingStates, ros2_client::MessageInfo)>>,
        >,
    >,
    msgs: (CylinderPressure, PistonKinematics),
) -> RingStates {
    let stamp = msgs.0.header.stamp;
    ok("publish", p.async_publish(msgs.0).await);
    ok("publish", m.async_publish(msgs.1).await);
    loop {
        match tokio::time::timeout(Duration::from_secs(10), rs.next()).await {
            Ok(Some(Ok((r, _)))) if r.header.stamp == stamp => return r,
            Ok(Some(Ok(_))) => {}
            other => panic!(
                "no ring_states for {stamp:?}: {:?}",
                other.map(|o| o.map(|r| r.map(|_| ())))
            ),
        }
    }
}

#[tokio::test(flavor = "current_thread")]
async fn reservoir_change_through_the_parameter_service() {
    let domain = common::domain();
    let cfg = common::config();
    let cycle = common::cycle(&cfg);
    let res = 10.0;
    let nctx = ok("ctx", make_loopback_context(domain));
    let tctx = ok("ctx", make_loopback_context(domain));
    let setup = setup(&["-r", "__ns:=/param_test"]);

    let mut l = Listener::new(&tctx, "param_client");
    let p = l.publisher::<CylinderPressure>("/param_test/engine/cylinder_pressure");
    let m = l.publisher::<PistonKinematics>("/param_test/engine/piston_kinematics");
    let rs = l.sub::<RingStates>("/param_test/ringpack/ring_states");
    let diag = l.sub::<DiagnosticArray>("/diagnostics");
    let oil = l.sub::<OilFlows>("/param_test/ringpack/oil_flows");
    let srv_qos = ros2_client::QosProfile::publisher_default()
        .history(ros2_client::qos::History::KeepLast { depth: 1 });
    let client = ok(
        "client",
        l.node
            .create_client::<SetParametersRequest, SetParametersResponse>(
                ServiceMapping::Enhanced,
                &ok("name", Name::parse("/param_test/ringpack/set_parameters")),
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                srv_qos.clone(),
                srv_qos,
            ),
    );
    let spin = tokio::spawn(ok("spinner", l.node.spinner()).spin());

    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let node_fut = run(&nctx, setup, async {
        let _ = stop_rx.await;
    });
    // BID: in these first samples oil flows in at the top ring's BID end, so its height
    // matters (at BOD the flow is outwards and the reservoir height has no effect)
    let new_bid = 60e-6;
    let driver = async {
        subscription_matched(&p, &l.node).await;
        subscription_matched(&m, &l.node).await;
        publisher_matched(&rs, &l.node).await;
        service_matched(&client, &l.node).await;
        tokio::time::sleep(Duration::from_millis(200)).await;
        let mut stream = Box::pin(rs.async_stream());
        let mut got = Vec::new();
        for k in 0..4 {
            got.push(step(&p, &m, &mut stream, messages(&cycle, res, 1000, k)).await);
        }
        let set = |name: &str, v: ParameterValue| SetParametersRequest {
            parameter: vec![ros2_client::parameters::raw::Parameter {
                name: name.into(),
                value: v.into(),
            }],
        };
        let ok_resp = ok(
            "set_parameters",
            client
                .async_call_service(set(
                    "rings.top.reservoirs.bid_m",
                    ParameterValue::Double(new_bid),
                ))
                .await,
        );
        let refused = ok(
            "set_parameters",
            client
                .async_call_service(set("solver.cells_per_flank", ParameterValue::Integer(8)))
                .await,
        );
        // The change is applied by the node loop; give it a moment before the next sample.
        tokio::time::sleep(Duration::from_millis(300)).await;
        for k in 4..8 {
            got.push(step(&p, &m, &mut stream, messages(&cycle, res, 1000, k)).await);
        }
        let diags = collect(&diag, 1000, Duration::from_millis(300)).await;
        let oil = collect(&oil, 8, Duration::from_secs(2)).await;
        let _ = stop_tx.send(());
        (got, ok_resp, refused, diags, oil)
    };
    let (summary, (got, ok_resp, refused, diags, oil)) =
        match tokio::time::timeout(TIMEOUT, async { futures::join!(node_fut, driver) }).await {
            Ok(x) => x,
            Err(_) => panic!("parameter test did not finish within {TIMEOUT:?}"),
        };
    spin.abort();
    ok("node", summary);
    assert!(ok_resp.results[0].successful, "{ok_resp:?}");
    assert!(!refused.results[0].successful, "{refused:?}");
    assert!(
        refused.results[0].reason.contains("read-only"),
        "{refused:?}"
    );
    assert!(
        diags
            .iter()
            .flat_map(|d| &d.status)
            .any(|s| s.level == DiagnosticStatus::OK
                && s.message.contains("parameter_change")
                && s.message.contains("rings.top.reservoirs.bid_m")),
        "{diags:#?}"
    );
    // Reference: the same samples with the reservoir changed after sample 3.
    assert_eq!(oil.len(), got.len());
    let mut sim = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
    let mut unchanged = Simulation::new(cfg.ring_pack.clone(), &cfg.solver);
    let mut differs = false;
    for (k, r) in got.iter().enumerate() {
        if k == 4 {
            sim.pack.reservoirs[0].bid_m = new_bid;
        }
        let s = reference_sample(&cycle, res, k as u64);
        let adv = ok("step", sim.advance_to(s));
        let o = outputs::build(&sim, &adv.observation, &s, r.header.stamp, false);
        assert_close(&format!("ring_states {k}"), r, &o.ring_states);
        assert_close(&format!("oil_flows {k}"), &oil[k], &o.oil_flows);
        let adv_u = ok("step", unchanged.advance_to(s));
        let u = outputs::build(&unchanged, &adv_u.observation, &s, r.header.stamp, false);
        if common::max_rel_diff(&oil[k], &u.oil_flows).is_some_and(|d| d > 1e-9) {
            differs = true;
            assert!(k >= 4, "sample {k} differs before the change");
        }
    }
    assert!(differs, "the reservoir change had no effect");
}

#[tokio::test(flavor = "current_thread")]
async fn bad_input_over_dds() {
    let domain = common::domain();
    let cfg = common::config();
    let cycle = common::cycle(&cfg);
    let nctx = ok("ctx", make_loopback_context(domain));
    let tctx = ok("ctx", make_loopback_context(domain));
    let setup = setup(&["-r", "__ns:=/bad_test"]);
    let mut l = Listener::new(&tctx, "bad_sender");
    let p = l.publisher::<CylinderPressure>("/bad_test/engine/cylinder_pressure");
    let m = l.publisher::<PistonKinematics>("/bad_test/engine/piston_kinematics");
    let rs = l.sub::<RingStates>("/bad_test/ringpack/ring_states");
    let diag = l.sub::<DiagnosticArray>("/diagnostics");
    let spin = tokio::spawn(ok("spinner", l.node.spinner()).spin());
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let node_fut = run(&nctx, setup, async {
        let _ = stop_rx.await;
    });
    let res = 10.0;
    let driver = async {
        subscription_matched(&p, &l.node).await;
        subscription_matched(&m, &l.node).await;
        publisher_matched(&rs, &l.node).await;
        tokio::time::sleep(Duration::from_millis(200)).await;
        let mut stream = Box::pin(rs.async_stream());
        step(&p, &m, &mut stream, messages(&cycle, res, 1000, 0)).await;
        let (mut bad, bad_k) = messages(&cycle, res, 1000, 1);
        bad.pressure = f64::NAN;
        let bad_stamp = bad.header.stamp;
        ok("publish", p.async_publish(bad).await);
        ok("publish", m.async_publish(bad_k).await);
        let after = step(&p, &m, &mut stream, messages(&cycle, res, 1000, 2)).await;
        let diags = collect(&diag, 1000, Duration::from_millis(300)).await;
        let _ = stop_tx.send(());
        (bad_stamp, after, diags)
    };
    let (summary, (bad_stamp, after, diags)) =
        match tokio::time::timeout(TIMEOUT, async { futures::join!(node_fut, driver) }).await {
            Ok(x) => x,
            Err(_) => panic!("bad-input test did not finish within {TIMEOUT:?}"),
        };
    spin.abort();
    let summary = ok("node", summary);
    assert_eq!(summary.counters.processed, 2);
    assert_eq!(summary.counters.rejected, 1);
    assert_eq!(
        after.header.stamp,
        messages(&cycle, res, 1000, 2).0.header.stamp
    );
    let hit = diags
        .iter()
        .filter(|d| d.header.stamp == bad_stamp)
        .flat_map(|d| &d.status)
        .find(|s| s.message.contains("not_finite"));
    let hit = hit.unwrap_or_else(|| panic!("no not_finite diagnostic in {diags:#?}"));
    assert_eq!(hit.level, DiagnosticStatus::ERROR);
    assert_eq!(hit.hardware_id, "/bad_test/ringpack");
}
