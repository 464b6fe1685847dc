//! rmw_zenoh's graph and sample metadata, as its sources define them (ros2/rmw_zenoh at
//! 3411fde, `liveliness_utils.cpp`, `qos.cpp`, `attachment_helpers.cpp`; the Jazzy 0.2 line
//! and later):
//! - a **liveliness token** per node and per publisher or subscription:
//!   `@ros2_lv/<domain>/<zid>/<nid>/<eid>/<NN|MP|MS>/<enclave>/<namespace>/<node>` and, for
//!   a publisher or subscription, `/<topic>/<type>/<hash>/<qos>`, each name with its `/`
//!   written `%` (an empty namespace is `/`, so `%`);
//! - the **QoS** part: reliability, durability, history with depth, deadline, lifespan and
//!   liveliness, each field empty where it is rmw_zenoh's default (RELIABLE, VOLATILE,
//!   KEEP_LAST 42, infinite durations, AUTOMATIC): `::,10:,:,:,,` is a reliable volatile
//!   keep-last-10 topic;
//! - an entity's **GID**: the XXH3 128-bit hash of its token, low 64 bits then high, each
//!   little-endian;
//! - the **attachment** on every sample: zenoh-ext serialisation of the sequence number (i64),
//!   the source timestamp (i64, ns since the Unix epoch) and the GID (a 16-byte array: its
//!   LEB128 length 16, then the bytes): 33 bytes. A subscriber drops a sample without one.

/// The admin space of the graph's tokens.
pub const ADMIN_SPACE: &str = "@ros2_lv";

/// A QoS profile, as far as the bridge uses it (durations are infinite, liveliness automatic).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    pub reliable: bool,
    pub transient_local: bool,
    /// KEEP_LAST with this depth (0: KEEP_ALL).
    pub depth: u32,
}

impl Qos {
    /// `rclcpp`'s default for a topic: reliable, volatile, keep last 10.
    pub const DEFAULT: Qos = Qos { reliable: true, transient_local: false, depth: 10 };
    /// A latched topic (`/robot_description`): reliable, transient local, keep last 1.
    pub const LATCHED: Qos = Qos { reliable: true, transient_local: true, depth: 1 };

    /// The token's QoS part: `rel:dur:hist,depth:deadline:lifespan:liveliness`, defaults empty.
    pub fn keyexpr(&self) -> String {
        // rmw's enums: RELIABLE 1, BEST_EFFORT 2; TRANSIENT_LOCAL 1, VOLATILE 2; KEEP_LAST 1, KEEP_ALL 2
        let rel = if self.reliable { String::new() } else { "2".into() };
        let dur = if self.transient_local { "1".into() } else { String::new() };
        let (hist, depth) = match self.depth {
            0 => ("2".to_string(), String::new()),
            42 => (String::new(), String::new()),
            d => (String::new(), d.to_string()),
        };
        format!("{rel}:{dur}:{hist},{depth}:,:,:,,")
    }
}

/// `/` written as `%`, as in every name of a token.
pub fn mangle(name: &str) -> String {
    name.replace('/', "%")
}

/// What an entity is, and its two letters in a token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Node,
    Publisher,
    Subscription,
}

impl Kind {
    fn letters(self) -> &'static str {
        match self {
            Kind::Node => "NN",
            Kind::Publisher => "MP",
            Kind::Subscription => "MS",
        }
    }
}

/// A node of the graph: its domain, zenoh session id (as zenoh prints it), node id in the
/// session, enclave, namespace and name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    pub domain: u32,
    pub zid: String,
    pub nid: u32,
    pub enclave: String,
    pub namespace: String,
    pub name: String,
}

/// A publisher's or subscription's topic: its name, DDS type name, type hash and QoS.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topic {
    pub name: String,
    pub dds_type: String,
    pub hash: String,
    pub qos: Qos,
}

impl Topic {
    /// The topic of `M` named `name`, with `qos`.
    pub fn of<M: crate::msgs::RosMessage>(name: &str, qos: Qos) -> Self {
        Topic { name: name.into(), dds_type: M::dds_name(), hash: M::HASH.into(), qos }
    }
}

impl Node {
    /// A node in the default enclave and the root namespace.
    pub fn new(domain: u32, zid: &str, nid: u32, name: &str) -> Self {
        Node { domain, zid: zid.into(), nid, enclave: "/".into(), namespace: "/".into(), name: name.into() }
    }

    /// The token of the node itself (its entity id is the node id, as rmw_zenoh gives it).
    pub fn token(&self) -> String {
        self.prefix(self.nid, Kind::Node)
    }

    /// The token of entity `eid` of this node, a publisher or subscription on `topic`.
    pub fn entity_token(&self, eid: u32, kind: Kind, topic: &Topic) -> String {
        format!(
            "{}/{}/{}/{}/{}",
            self.prefix(eid, kind),
            mangle(&topic.name),
            mangle(&topic.dds_type),
            mangle(&topic.hash),
            topic.qos.keyexpr()
        )
    }

    fn prefix(&self, eid: u32, kind: Kind) -> String {
        format!(
            "{ADMIN_SPACE}/{}/{}/{}/{eid}/{}/{}/{}/{}",
            self.domain,
            self.zid,
            self.nid,
            kind.letters(),
            mangle(&self.enclave),
            mangle(&self.namespace),
            mangle(&self.name)
        )
    }
}

/// The GID rmw_zenoh gives the entity of `token`.
pub fn gid(token: &str) -> [u8; 16] {
    let h = xxhash_rust::xxh3::xxh3_128(token.as_bytes());
    let mut g = [0u8; 16];
    g[..8].copy_from_slice(&(h as u64).to_le_bytes());
    g[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
    g
}

/// A sample's attachment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub seq: i64,
    /// Source timestamp, ns since the Unix epoch.
    pub timestamp_ns: i64,
    pub gid: [u8; 16],
}

/// An attachment that is not the 33 bytes of one.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("attachment of {0} bytes: rmw_zenoh's is 33 (i64 sequence, i64 timestamp, 16-byte GID)")]
pub struct BadAttachment(pub usize);

impl Attachment {
    pub const LEN: usize = 33;

    pub fn encode(&self) -> [u8; Self::LEN] {
        let mut b = [0u8; Self::LEN];
        b[..8].copy_from_slice(&self.seq.to_le_bytes());
        b[8..16].copy_from_slice(&self.timestamp_ns.to_le_bytes());
        b[16] = 16; // the array's length, LEB128
        b[17..].copy_from_slice(&self.gid);
        b
    }

    pub fn decode(b: &[u8]) -> Result<Self, BadAttachment> {
        if b.len() != Self::LEN || b[16] != 16 {
            return Err(BadAttachment(b.len()));
        }
        let i64_at = |i: usize| i64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&b[17..]);
        Ok(Attachment { seq: i64_at(0), timestamp_ns: i64_at(8), gid })
    }
}

#[cfg(test)]
mod tests;
