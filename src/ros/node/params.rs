//! The node's parameter services (`<node>/list_parameters`, `get_parameters`,
//! `get_parameter_types`, `set_parameters`, `set_parameters_atomically`,
//! `describe_parameters`), served by the node itself on top of ros2-client's parameter store,
//! so that clients see what rclcpp/rclpy nodes give them:
//!
//! - descriptors ([`Catalog`]): the type, `read_only` for every key the node refuses to change
//!   at run time, `floating_point_range` / `integer_range` from the configuration's range
//!   checks ([`Config::parameter_ranges`]) or the node's own run-time rule, and a description
//!   with the unit taken from the configuration reference (`docs/config.md`, for the
//!   configuration keys) or the node's parameter table (`docs/ros.md`, for `node.*`);
//! - `list_parameters` with rclpy's prefix and depth rules ([`list`]): a name matches a prefix
//!   when it is the prefix or starts with `prefix.`, and depth counts the separators after
//!   that `prefix.` (`[rings.top.reservoirs]`, depth 1: the four reservoir heights);
//! - `set_parameters_atomically`: every value is validated before any is set.
//!
//! Values, validation, the set action and `/parameter_events` stay ros2-client's
//! ([`Node::set_parameter`]).

use std::collections::BTreeMap;

use ros2_client::parameters::{raw, ParameterValue};
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, Node, RmwRequestId, Server, ServiceMapping, ServiceTypeName};

use crate::io::config::{Config, KeyRange};

/// The configuration reference, source of the configuration keys' descriptions and units.
const CONFIG_REFERENCE: &str = include_str!("../../../docs/config.md");
/// The ROS guide, source of the `node.*` parameters' descriptions.
const ROS_REFERENCE: &str = include_str!("../../../docs/ros.md");

/// ROS 2's parameter name separator.
const SEPARATOR: char = '.';

/// `list_parameters` as rclpy's `Node.list_parameters` answers it: with no prefixes, every
/// name with fewer than `depth` separators (all for depth 0); with prefixes, every name equal
/// to a prefix or starting with `prefix.` and with fewer than `depth` separators after that.
/// `prefixes` of the result: the part before the last separator of every listed name, once.
pub fn list<'a>(
    names: impl IntoIterator<Item = &'a str>,
    prefixes: &[String],
    depth: u64,
) -> ListParametersResult {
    let shallow = |s: &str| depth == 0 || (s.matches(SEPARATOR).count() as u64) < depth;
    let mut result = ListParametersResult {
        names: vec![],
        prefixes: vec![],
    };
    for name in names {
        let listed = if prefixes.is_empty() {
            shallow(name)
        } else {
            prefixes.iter().any(|p| {
                name == p
                    || name
                        .strip_prefix(p.as_str())
                        .and_then(|rest| rest.strip_prefix(SEPARATOR))
                        .is_some_and(shallow)
            })
        };
        if listed {
            result.names.push(name.to_string());
            if let Some((prefix, _)) = name.rsplit_once(SEPARATOR) {
                if !result.prefixes.iter().any(|p| p == prefix) {
                    result.prefixes.push(prefix.to_string());
                }
            }
        }
    }
    result
}

/// One row of a Markdown reference table: the key pattern and its description.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    /// `rings.<ring>.` rows are `R.key`, land rows `L.key`, others the full key.
    pattern: String,
    description: String,
}

/// The rows of the `| Key | Unit | Meaning | Allowed |` tables of `docs/config.md`.
fn config_rows(text: &str) -> Vec<Row> {
    let mut rows = Vec::new();
    for line in text.lines() {
        // A key described in prose: "`ring_names`: list of ring names, ...".
        if let Some((key, rest)) = line
            .strip_prefix('`')
            .and_then(|l| l.split_once("`: "))
            .filter(|(k, _)| !k.contains(' '))
        {
            rows.push(Row {
                pattern: key.to_string(),
                description: rest.trim().to_string(),
            });
            continue;
        }
        let cells: Vec<&str> = line.trim().trim_matches('|').split(" | ").collect();
        if !line.starts_with("| `") || cells.len() != 4 {
            continue;
        }
        let unit = cells[1].trim();
        let meaning = cells[2].trim();
        let allowed = cells[3].trim();
        let mut description = meaning.to_string();
        if !unit.is_empty() && unit != "-" {
            description.push_str(&format!(" ({unit})"));
        }
        if !allowed.is_empty() {
            description.push_str(&format!("; allowed: {allowed}"));
        }
        // `a.b.c`, `d`: `d` is a sibling of `c`.
        let mut parent = String::new();
        for key in cells[0].split(", ") {
            let key = key.trim().trim_matches('`');
            let full = if key.contains(SEPARATOR) || parent.is_empty() {
                key.to_string()
            } else {
                format!("{parent}{key}")
            };
            if let Some((p, _)) = full.rsplit_once(SEPARATOR) {
                parent = format!("{p}{SEPARATOR}");
            }
            for pattern in expand_braces(&full) {
                rows.push(Row {
                    pattern,
                    description: description.clone(),
                });
            }
        }
    }
    rows
}

/// `a.{b,c}.d` as `a.b.d` and `a.c.d` (every brace group of a documented key, the way
/// docs/config.md writes keys that share a row); a key without braces as itself.
fn expand_braces(key: &str) -> Vec<String> {
    let Some((head, rest)) = key.split_once('{') else {
        return vec![key.to_string()];
    };
    let Some((alternatives, tail)) = rest.split_once('}') else {
        return vec![key.to_string()];
    };
    alternatives
        .split(',')
        .flat_map(|alt| expand_braces(&format!("{head}{}{tail}", alt.trim())))
        .collect()
}

/// The rows of the `| `node.KEY` | default | meaning |` table of `docs/ros.md`.
fn node_rows(text: &str) -> Vec<Row> {
    text.lines()
        .filter(|l| l.starts_with("| `node."))
        .filter_map(|l| {
            let cells: Vec<&str> = l.trim().trim_matches('|').split(" | ").collect();
            (cells.len() == 3).then(|| Row {
                pattern: cells[0].trim().trim_matches('`').to_string(),
                description: format!(
                    "{} (default {})",
                    cells[2].trim().replace("\\|", "|"),
                    cells[1].trim()
                ),
            })
        })
        .collect()
}

/// The description of parameter `name` from `rows`: the row of its full key, or of its
/// ring (`R.`) or land (`L.`) pattern.
fn describe_from(rows: &[Row], name: &str) -> Option<String> {
    let mut candidates = vec![name.to_string()];
    if let Some(rest) = name.strip_prefix("top_land.") {
        candidates.push(format!("L.{rest}"));
    }
    if let Some(rest) = name.strip_prefix("rings.") {
        if let Some((_, key)) = rest.split_once(SEPARATOR) {
            match key.strip_prefix("land_below.") {
                Some(land_key) => candidates.push(format!("L.{land_key}")),
                None => {
                    candidates.push(format!("R.{key}"));
                    // `R.<cut>.length_m` for rings.<ring>.upper_id_cut.length_m and the like.
                    if let Some((cut, leaf)) = key.split_once(SEPARATOR) {
                        if cut.ends_with("_cut") {
                            candidates.push(format!("R.<cut>.{leaf}"));
                        }
                    }
                }
            }
        }
    }
    candidates
        .iter()
        .find_map(|c| rows.iter().find(|r| &r.pattern == c))
        .map(|r| r.description.clone())
}

/// How the node treats a parameter at run time.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    /// Whether a set is refused.
    pub read_only: bool,
    /// The allowed interval, inclusive ends (what a descriptor can say).
    pub range: Option<KeyRange>,
}

/// Every parameter's descriptor.
#[derive(Debug, Clone)]
pub struct Catalog {
    descriptors: BTreeMap<String, raw::ParameterDescriptor>,
}

fn type_code(v: &ParameterValue) -> u8 {
    ParameterValue::to_parameter_type_raw(v)
}

impl Catalog {
    /// Descriptors of `declared` (name, value). `rule(name)` gives the run-time rule of a
    /// name; the configuration's ranges fill in the rest.
    pub fn new(
        config: &Config,
        declared: &[(String, ParameterValue)],
        rule: impl Fn(&str) -> Option<Rule>,
    ) -> Self {
        let config_rows = config_rows(CONFIG_REFERENCE);
        let node_rows = node_rows(ROS_REFERENCE);
        let mut ranges: BTreeMap<String, KeyRange> = BTreeMap::new();
        for r in config.parameter_ranges() {
            ranges.entry(r.key.clone()).or_insert(r);
        }
        let mut descriptors = BTreeMap::new();
        for (name, value) in declared {
            let rule = rule(name).unwrap_or(Rule {
                read_only: true,
                range: None,
            });
            let range = rule.range.clone().or_else(|| ranges.get(name).cloned());
            let rows = if name.starts_with(super::settings::PREFIX) {
                &node_rows
            } else {
                &config_rows
            };
            let description = describe_from(rows, name).unwrap_or_default();
            let mut d = raw::ParameterDescriptor {
                name: name.clone(),
                r#type: type_code(value),
                description,
                additional_constraints: String::new(),
                read_only: rule.read_only,
                dynamic_typing: false,
                floating_point_range: vec![],
                integer_range: vec![],
            };
            if let Some(r) = range {
                let open = !r.lo.1 || !r.hi.1;
                match value {
                    ParameterValue::Integer(_) if r.integer => {
                        d.integer_range.push(raw::IntegerRange {
                            from_value: r.lo.0 as i64,
                            to_value: r.hi.0 as i64,
                            step: 1,
                        })
                    }
                    ParameterValue::Double(_) => {
                        d.floating_point_range.push(raw::FloatingPointRange {
                            from_value: r.lo.0,
                            to_value: r.hi.0,
                            step: 0.0,
                        })
                    }
                    _ => {}
                }
                if open {
                    // A descriptor's range includes both ends; say which are excluded.
                    let l = if r.lo.1 { '[' } else { '(' };
                    let h = if r.hi.1 { ']' } else { ')' };
                    let unit = if r.unit.is_empty() {
                        String::new()
                    } else {
                        format!(" {}", r.unit)
                    };
                    d.additional_constraints =
                        format!("must be in {l}{}, {}{h}{unit}", r.lo.0, r.hi.0);
                }
            }
            descriptors.insert(name.clone(), d);
        }
        Self { descriptors }
    }

    /// The descriptor of `name` (rcl's answer for an unknown name: the name, type NOT_SET).
    pub fn describe(&self, name: &str) -> raw::ParameterDescriptor {
        self.descriptors
            .get(name)
            .cloned()
            .unwrap_or(raw::ParameterDescriptor {
                name: name.to_string(),
                r#type: raw::ParameterType::NOT_SET,
                description: String::new(),
                additional_constraints: String::new(),
                read_only: false,
                dynamic_typing: false,
                floating_point_range: vec![],
                integer_range: vec![],
            })
    }

    /// Every described name, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.descriptors.keys().map(String::as_str)
    }
}

/// A request to one of the services.
pub enum Request {
    /// `list_parameters`.
    List(RmwRequestId, ListParametersRequest),
    /// `get_parameters`.
    Get(RmwRequestId, GetParametersRequest),
    /// `get_parameter_types`.
    GetTypes(RmwRequestId, GetParameterTypesRequest),
    /// `set_parameters`.
    Set(RmwRequestId, SetParametersRequest),
    /// `set_parameters_atomically` (same request shape as `set_parameters`).
    SetAtomically(RmwRequestId, SetParametersRequest),
    /// `describe_parameters`.
    Describe(RmwRequestId, DescribeParametersRequest),
    /// A request that could not be read.
    Failed(String),
}

/// The six parameter servers of a node.
pub struct Services {
    list: Server<ListParametersRequest, ListParametersResponse>,
    get: Server<GetParametersRequest, GetParametersResponse>,
    get_types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
}

fn server<Req, Resp>(node: &mut Node, service: &str, ty: &str) -> Result<Server<Req, Resp>, String>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    // rcl's services default profile: reliable, volatile, keep last 10.
    let qos = QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let name = Name::new(&node.fully_qualified_name(), service)
        .map_err(|e| format!("{service}: {e:?}"))?;
    node.create_server(
        ServiceMapping::Enhanced,
        &name,
        &ServiceTypeName::new("rcl_interfaces", ty),
        qos.clone(),
        qos,
    )
    .map_err(|e| format!("{service}: {e:?}"))
}

impl Services {
    /// Creates the six servers under the node's name (`/ns/node/list_parameters`, ...).
    pub fn new(node: &mut Node) -> Result<Self, String> {
        Ok(Self {
            list: server(node, "list_parameters", "ListParameters")?,
            get: server(node, "get_parameters", "GetParameters")?,
            get_types: server(node, "get_parameter_types", "GetParameterTypes")?,
            set: server(node, "set_parameters", "SetParameters")?,
            set_atomically: server(node, "set_parameters_atomically", "SetParametersAtomically")?,
            describe: server(node, "describe_parameters", "DescribeParameters")?,
        })
    }

    /// The next request to any of the servers.
    pub async fn next(&self) -> Request {
        let failed =
            |what: &str, e: &dyn std::fmt::Debug| Request::Failed(format!("{what}: {e:?}"));
        tokio::select! {
            r = self.list.async_receive_request() => match r {
                Ok((id, q)) => Request::List(id, q), Err(e) => failed("list_parameters", &e) },
            r = self.get.async_receive_request() => match r {
                Ok((id, q)) => Request::Get(id, q), Err(e) => failed("get_parameters", &e) },
            r = self.get_types.async_receive_request() => match r {
                Ok((id, q)) => Request::GetTypes(id, q), Err(e) => failed("get_parameter_types", &e) },
            r = self.set.async_receive_request() => match r {
                Ok((id, q)) => Request::Set(id, q), Err(e) => failed("set_parameters", &e) },
            r = self.set_atomically.async_receive_request() => match r {
                Ok((id, q)) => Request::SetAtomically(id, q), Err(e) => failed("set_parameters_atomically", &e) },
            r = self.describe.async_receive_request() => match r {
                Ok((id, q)) => Request::Describe(id, q), Err(e) => failed("describe_parameters", &e) },
        }
    }

    /// Answers `request`: values from and changes through `node` (its validator and set
    /// action, and its `/parameter_events`), descriptors and names from `catalog`;
    /// `validate` is the node's validator, run on every value of an atomic set before the
    /// first is set. Returns an error text when the response could not be sent.
    pub async fn answer(
        &self,
        node: &Node,
        catalog: &Catalog,
        validate: &(dyn Fn(&str, &ParameterValue) -> Result<(), String> + Send + Sync),
        request: Request,
    ) -> Result<(), String> {
        let value = |name: &str| node.get_parameter(name).unwrap_or(ParameterValue::NotSet);
        match request {
            Request::List(id, q) => {
                let result = list(catalog.names(), &q.prefixes, q.depth);
                self.list
                    .async_send_response(id, ListParametersResponse { result })
                    .await
                    .map_err(sent("list_parameters"))
            }
            Request::Get(id, q) => {
                let values = q.names.iter().map(|n| value(n).into()).collect();
                self.get
                    .async_send_response(id, GetParametersResponse { values })
                    .await
                    .map_err(sent("get_parameters"))
            }
            Request::GetTypes(id, q) => {
                let values = q.names.iter().map(|n| type_code(&value(n))).collect();
                self.get_types
                    .async_send_response(id, GetParameterTypesResponse { values })
                    .await
                    .map_err(sent("get_parameter_types"))
            }
            Request::Set(id, q) => {
                let results = q
                    .parameter
                    .into_iter()
                    .map(|p| set_result(node.set_parameter(&p.name, p.value.into())))
                    .collect();
                self.set
                    .async_send_response(id, SetParametersResponse { results })
                    .await
                    .map_err(sent("set_parameters"))
            }
            Request::SetAtomically(id, q) => {
                let params: Vec<(String, ParameterValue)> = q
                    .parameter
                    .into_iter()
                    .map(|p| (p.name, p.value.into()))
                    .collect();
                let checked = params.iter().try_for_each(|(n, v)| validate(n, v));
                let result = match checked {
                    Err(e) => set_result(Err(e)),
                    Ok(()) => set_result(
                        params
                            .iter()
                            .try_for_each(|(n, v)| node.set_parameter(n, v.clone())),
                    ),
                };
                self.set_atomically
                    .async_send_response(id, SetParametersAtomicallyResponse { result })
                    .await
                    .map_err(sent("set_parameters_atomically"))
            }
            Request::Describe(id, q) => {
                let values = q.names.iter().map(|n| catalog.describe(n)).collect();
                self.describe
                    .async_send_response(id, DescribeParametersResponse { values })
                    .await
                    .map_err(sent("describe_parameters"))
            }
            Request::Failed(e) => Err(e),
        }
    }
}

fn sent<E: std::fmt::Debug>(what: &'static str) -> impl FnOnce(E) -> String {
    move |e| format!("{what}: {e:?}")
}

fn set_result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(all: &[&str], prefixes: &[&str], depth: u64) -> Vec<String> {
        let p: Vec<String> = prefixes.iter().map(|s| s.to_string()).collect();
        list(all.iter().copied(), &p, depth).names
    }

    #[test]
    fn list_has_rclpy_prefix_and_depth_rules() {
        let all = [
            "rings.top.height_m",
            "rings.top.reservoirs.bid_m",
            "rings.top.reservoirs.bod_m",
            "rings.top.reservoirs.tid_m",
            "rings.top.reservoirs.tod_m",
            "rings.topx.height_m",
            "use_sim_time",
        ];
        assert_eq!(names(&all, &["rings.top.reservoirs"], 1), all[1..5]);
        assert_eq!(names(&all, &["rings.top"], 1), ["rings.top.height_m"]);
        assert_eq!(names(&all, &["rings.top"], 2), all[..5]);
        assert_eq!(names(&all, &["rings.top"], 0), all[..5]);
        assert_eq!(names(&all, &[], 1), ["use_sim_time"]);
        assert_eq!(names(&all, &[], 0), all);
        assert_eq!(names(&all, &["use_sim_time"], 1), ["use_sim_time"]);
        let r = list(all.iter().copied(), &["rings.top.reservoirs".into()], 1);
        assert_eq!(r.prefixes, ["rings.top.reservoirs"]);
    }

    #[test]
    fn brace_groups_of_a_documented_key_expand() {
        assert_eq!(
            expand_braces("m.{intake,exhaust}.{first,second}_a"),
            [
                "m.intake.first_a",
                "m.intake.second_a",
                "m.exhaust.first_a",
                "m.exhaust.second_a"
            ]
        );
        assert_eq!(expand_braces("plain.key"), ["plain.key"]);
    }

    #[test]
    fn every_configuration_key_has_a_description_with_its_unit() {
        let cfg = Config::load_layered(
            &[std::path::PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/config/hd_diesel_baseline.yaml"
            ))],
            &[],
            "ringpack",
        )
        .unwrap();
        let rows = config_rows(CONFIG_REFERENCE);
        let mut missing = Vec::new();
        for (name, _) in cfg.to_ros_parameters() {
            if describe_from(&rows, &name).is_none() {
                missing.push(name);
            }
        }
        assert!(
            missing.is_empty(),
            "no row in docs/config.md for {missing:?}"
        );
        let d = describe_from(&rows, "rings.second.reservoirs.bod_m").unwrap();
        assert!(d.contains("(m)"), "{d}");
        let d = describe_from(&rows, "rings.top.land_below.height_m").unwrap();
        assert!(d.starts_with("axial height") && d.contains("(m)"), "{d}");
        let d = describe_from(&rows, "rings.top.lower_od_cut.depth_m").unwrap();
        assert!(
            d.starts_with("extra axial clearance") && d.contains("(m)"),
            "{d}"
        );
        assert!(describe_from(&rows, "ring_names").is_some());
        let d = describe_from(&rows, "cylinder_pressure.synthetic.wiebe_m").unwrap();
        assert!(d.starts_with("Wiebe"), "{d}");
        let rows = node_rows(ROS_REFERENCE);
        for (name, _) in super::super::settings::NodeSettings::default().to_parameters() {
            assert!(
                describe_from(&rows, &name).is_some(),
                "no row in docs/ros.md for {name}"
            );
        }
    }

    #[test]
    fn descriptors_carry_read_only_and_ranges() {
        let cfg = Config::load_layered(
            &[std::path::PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/config/hd_diesel_baseline.yaml"
            ))],
            &[],
            "ringpack",
        )
        .unwrap();
        let declared = vec![
            (
                "solver.cells_per_flank".to_string(),
                ParameterValue::Integer(40),
            ),
            (
                "rings.top.height_m".to_string(),
                ParameterValue::Double(3e-3),
            ),
            (
                "rings.top.reservoirs.bod_m".to_string(),
                ParameterValue::Double(1e-5),
            ),
        ];
        let cat = Catalog::new(&cfg, &declared, |n| {
            n.ends_with("bod_m").then(|| Rule {
                read_only: false,
                range: Some(KeyRange {
                    key: n.into(),
                    lo: (0.0, true),
                    hi: (1e-3, true),
                    unit: "m".into(),
                    integer: false,
                }),
            })
        });
        let c = cat.describe("solver.cells_per_flank");
        assert!(c.read_only && c.r#type == raw::ParameterType::INTEGER);
        assert_eq!(
            (c.integer_range[0].from_value, c.integer_range[0].to_value),
            (4, 400)
        );
        let h = cat.describe("rings.top.height_m");
        assert!(h.read_only);
        assert_eq!(h.floating_point_range[0].to_value, 0.05);
        assert_eq!(h.additional_constraints, "must be in (0, 0.05] m");
        let b = cat.describe("rings.top.reservoirs.bod_m");
        assert!(!b.read_only && b.additional_constraints.is_empty());
        assert_eq!(b.floating_point_range[0].to_value, 1e-3);
        assert_eq!(cat.describe("nope").r#type, raw::ParameterType::NOT_SET);
    }
}
