//! The access control a site's router enforces, written from the protocol's keys: deny by
//! default; each identity (a certificate's common name, known on mutual-TLS links) may put only
//! on its own keys and declare only its own liveliness tokens; the other site's router may bring
//! in only the other station's keys and the other site's tokens, never an arm's keys. Everyone
//! known may subscribe and receive (egress) under `teleop/`; an unknown identity gets nothing.
//!
//! | identity | may put on |
//! |---|---|
//! | `master-station` | `teleop/*/master/**`, `teleop/*/<master arm>/setpoint` |
//! | `sim-arm-left` | `teleop/*/<master arm>/measurement`, `teleop/*/<master arm>/truth` |
//! | `slave-station`, `sim-arm-right` | the same on the slave's side |
//! | the other site's router | the other station's `teleop/*/<role>/**` only; into the remote site, also the clutch |
//! | `operator-console` (operator site only) | `teleop/*/cmd/clutch`, `teleop/*/cmd/channel`, `teleop/*/cmd/passivity`: the operator's clutch, channel setting and passivity scheme, to both stations; `teleop/*/<master arm>/hand`: the operator's hand target |

use protocol::{keys, Role};
use serde_json::{json, Value};

/// One site: its station's role, its arm's key name, and the names (certificate common names)
/// of its processes and router.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    pub role: Role,
    pub arm: String,
}

impl Site {
    pub fn station(&self) -> &'static str {
        match self.role {
            Role::Master => "master-station",
            Role::Slave => "slave-station",
        }
    }
    pub fn arm_process(&self) -> &'static str {
        match self.role {
            Role::Master => "sim-arm-left",
            Role::Slave => "sim-arm-right",
        }
    }
    pub fn router(&self) -> &'static str {
        router_name(self.role)
    }
}

/// The router of the site whose station has `role`.
/// The operator's identity: it may press the clutch (`teleop/*/cmd/clutch`) at the operator site.
pub const CONSOLE: &str = "operator-console";

pub fn router_name(role: Role) -> &'static str {
    match role {
        Role::Master => "router-operator",
        Role::Slave => "router-remote",
    }
}

fn other(role: Role) -> Role {
    match role {
        Role::Master => Role::Slave,
        Role::Slave => Role::Master,
    }
}

/// The liveliness tokens a process named `name` declares (any session).
fn tokens(name: &str) -> Vec<String> {
    vec![
        keys::alive("*", name),
        format!("{}/{}/clock/{name}/*", keys::ROOT, "*"),
        format!("{}/*/epoch/*/{name}", keys::ROOT),
    ]
}

fn role_keys(role: Role) -> String {
    format!("{}/*/{}/**", keys::ROOT, role.name())
}

fn rule(id: &str, messages: &[&str], flows: &[&str], keys: Vec<String>) -> Value {
    json!({ "id": id, "messages": messages, "flows": flows, "permission": "allow", "key_exprs": keys })
}

/// The `access_control` section for the router of `site`, whose peer site's station has the
/// other role and whose arm is `other_arm`.
pub fn policy(site: &Site, other_arm: &str) -> Value {
    let all = format!("{}/**", keys::ROOT);
    let peer = Site { role: other(site.role), arm: other_arm.to_string() };
    let declare = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "query"];
    let everything = [
        "put",
        "delete",
        "declare_subscriber",
        "query",
        "reply",
        "declare_queryable",
        "liveliness_token",
        "declare_liveliness_subscriber",
        "liveliness_query",
    ];
    let mut rules = vec![
        rule("declare", &declare, &["ingress"], vec![all.clone()]),
        rule("receive", &everything, &["egress"], vec![all.clone()]),
        rule("put-station", &["put"], &["ingress"], vec![role_keys(site.role), keys::setpoint("*", &site.arm)]),
        rule("put-arm", &["put"], &["ingress"], vec![keys::measurement("*", &site.arm), keys::truth("*", &site.arm)]),
        rule("put-peer-station", &["put"], &["ingress"], vec![role_keys(peer.role)]),
        rule("put-clutch", &["put"], &["ingress"], vec![keys::clutch("*"), keys::channel("*"), keys::passivity("*")]),
        rule("put-hand", &["put"], &["ingress"], vec![keys::hand("*", &site.arm)]),
    ];
    let names = [site.station(), site.arm_process(), peer.station(), peer.arm_process()];
    for n in names {
        rules.push(rule(&format!("tokens-{n}"), &["liveliness_token", "reply"], &["ingress"], tokens(n)));
    }
    let operator = site.role == Role::Master;
    let mut names = vec![site.station(), site.arm_process(), peer.router()];
    if operator {
        names.push(CONSOLE);
    }
    let subjects: Vec<Value> = names.iter().map(|n| json!({ "id": n, "cert_common_names": [n] })).collect();
    // the clutch comes from the operator's console; the remote site takes it from the operator
    // site's router only
    let mut from_peer = vec![
        json!("declare"),
        json!("receive"),
        json!("put-peer-station"),
        json!(format!("tokens-{}", peer.station())),
        json!(format!("tokens-{}", peer.arm_process())),
    ];
    if !operator {
        from_peer.push(json!("put-clutch"));
    }
    let mut policies = vec![
        json!({ "rules": ["declare", "receive", "put-station", format!("tokens-{}", site.station())], "subjects": [site.station()] }),
        json!({ "rules": ["declare", "receive", "put-arm", format!("tokens-{}", site.arm_process())], "subjects": [site.arm_process()] }),
        json!({ "rules": from_peer, "subjects": [peer.router()] }),
    ];
    if operator {
        policies.push(json!({ "rules": ["declare", "receive", "put-clutch", "put-hand"], "subjects": [CONSOLE] }));
    }
    json!({ "enabled": true, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_station_may_put_only_its_own_keys() {
        let p = policy(&Site { role: Role::Slave, arm: "right".into() }, "left");
        assert_eq!(p["default_permission"], "deny");
        let rules = p["rules"].as_array().unwrap();
        let keys_of = |id: &str| rules.iter().find(|r| r["id"] == id).unwrap()["key_exprs"].clone();
        assert_eq!(keys_of("put-station"), json!(["teleop/*/slave/**", "teleop/*/right/setpoint"]));
        assert_eq!(keys_of("put-arm"), json!(["teleop/*/right/measurement", "teleop/*/right/truth"]));
        // the master's poses come in only from the operator site's router
        assert_eq!(keys_of("put-peer-station"), json!(["teleop/*/master/**"]));
        let pol = p["policies"].as_array().unwrap();
        let of = |s: &str| pol.iter().find(|x| x["subjects"] == json!([s])).unwrap()["rules"].clone();
        assert!(of("router-operator").as_array().unwrap().contains(&json!("put-peer-station")));
        assert!(!of("sim-arm-right").as_array().unwrap().contains(&json!("put-station")));
        assert!(
            !of("router-operator").as_array().unwrap().contains(&json!("put-arm")),
            "no arm keys from the other site"
        );
        // the clutch crosses from the operator site; no console at the remote site
        assert!(of("router-operator").as_array().unwrap().contains(&json!("put-clutch")));
        assert!(pol.iter().all(|x| x["subjects"] != json!([CONSOLE])));
        assert_eq!(
            keys_of("put-clutch"),
            json!(["teleop/*/cmd/clutch", "teleop/*/cmd/channel", "teleop/*/cmd/passivity"])
        );
    }

    #[test]
    fn only_the_console_may_press_the_clutch_at_the_operator_site() {
        let p = policy(&Site { role: Role::Master, arm: "left".into() }, "right");
        let pol = p["policies"].as_array().unwrap();
        let with_clutch: Vec<&Value> =
            pol.iter().filter(|x| x["rules"].as_array().unwrap().contains(&json!("put-clutch"))).collect();
        assert_eq!(with_clutch.len(), 1, "{with_clutch:?}");
        assert_eq!(with_clutch[0]["subjects"], json!([CONSOLE]));
        let subjects = p["subjects"].as_array().unwrap();
        assert!(subjects.contains(&json!({ "id": CONSOLE, "cert_common_names": [CONSOLE] })));
    }
}
