//! DDS smoke test over loopback: two ros2-client contexts in one process, 20 reliable
//! `CylinderPressure` messages, all received in order with equal values, within 20 s.
//!
//! Both participants are built loopback-only (`make_loopback_context`, i.e. RustDDS
//! `with_only_networks([127.0.0.1])`), whatever the environment says. The domain id is picked
//! from the process id (100..=199) so that parallel runs on one host do not see each other.

use std::time::Duration;

use futures::StreamExt;
use ringpack::ros::context::{make_loopback_context, subscription_matched};
use ringpack::ros::msgs::builtin_interfaces::Time;
use ringpack::ros::msgs::std_msgs::Header;
use ringpack::ros::msgs::{CylinderPressure, RosMessage};
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::{Name, NodeName, NodeOptions};

const TOPIC: &str = "/test/cylinder_pressure";
const COUNT: usize = 20;

fn sample(i: usize) -> CylinderPressure {
    CylinderPressure {
        header: Header::new(Time::new(100 + i as i32, 1000 * i as u32), "cyl"),
        crank_angle: 0.01 * i as f64,
        pressure: 1.0e5 + 1234.5 * i as f64,
    }
}

fn qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(500)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 32 })
}

fn ok<T, E: std::fmt::Debug>(what: &str, r: Result<T, E>) -> T {
    match r {
        Ok(v) => v,
        Err(e) => panic!("{what}: {e:?}"),
    }
}

async fn run(domain: u16) -> Vec<CylinderPressure> {
    let pub_ctx = ok("publisher context", make_loopback_context(domain));
    let sub_ctx = ok("subscriber context", make_loopback_context(domain));
    let name = ok("topic name", Name::parse(TOPIC));

    let mut sub_node = ok(
        "subscriber node",
        sub_ctx.new_node(
            ok("node name", NodeName::new("/test", "listener")),
            NodeOptions::new(),
        ),
    );
    let sub_topic = ok(
        "subscriber topic",
        sub_node.create_topic(&name, CylinderPressure::type_name(), &qos()),
    );
    let subscription = ok(
        "subscription",
        sub_node.create_subscription::<CylinderPressure>(&sub_topic, Some(qos())),
    );
    tokio::spawn(ok("subscriber spinner", sub_node.spinner()).spin());

    let mut pub_node = ok(
        "publisher node",
        pub_ctx.new_node(
            ok("node name", NodeName::new("/test", "talker")),
            NodeOptions::new(),
        ),
    );
    let pub_topic = ok(
        "publisher topic",
        pub_node.create_topic(&name, CylinderPressure::type_name(), &qos()),
    );
    let publisher = ok(
        "publisher",
        pub_node.create_publisher::<CylinderPressure>(&pub_topic, Some(qos())),
    );
    tokio::spawn(ok("publisher spinner", pub_node.spinner()).spin());

    // Publish only once the subscription is matched, so reliable delivery covers all 20.
    subscription_matched(&publisher, &pub_node).await;

    let send = async {
        for i in 0..COUNT {
            let mut tries = 0;
            loop {
                match publisher.async_publish(sample(i)).await {
                    Ok(()) => break,
                    Err(e) if tries < 20 => {
                        tries += 1;
                        eprintln!("publish {i} not accepted yet ({e:?}), retrying");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                    Err(e) => panic!("publish {i}: {e:?}"),
                }
            }
        }
    };
    let receive = async {
        let mut got = Vec::with_capacity(COUNT);
        let mut stream = Box::pin(subscription.async_stream());
        while got.len() < COUNT {
            match stream.next().await {
                Some(Ok((msg, _info))) => got.push(msg),
                Some(Err(e)) => panic!("receive after {} messages: {e:?}", got.len()),
                None => panic!("subscription stream ended after {} messages", got.len()),
            }
        }
        got
    };
    let ((), got) = futures::join!(send, receive);
    // Drop the nodes (and so the spinners' work) before the contexts.
    drop(publisher);
    drop(subscription);
    got
}

#[tokio::test(flavor = "current_thread")]
async fn twenty_reliable_messages_over_loopback_in_order() {
    let domain = 100 + (std::process::id() % 100) as u16;
    let got = match tokio::time::timeout(Duration::from_secs(20), run(domain)).await {
        Ok(got) => got,
        Err(_) => panic!("no {COUNT} messages on {TOPIC} (domain {domain}) within 20 s"),
    };
    let expected: Vec<CylinderPressure> = (0..COUNT).map(sample).collect();
    assert_eq!(got, expected);
}
