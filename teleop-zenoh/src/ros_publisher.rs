//! A ROS 2 publisher over Zenoh as rmw_zenoh declares one: its liveliness token, its data key,
//! the attachment on every sample (sequence from 1, the source's Unix time in ns, the GID of
//! its token). A transient-local topic is an advanced publisher with a cache of its depth and
//! publisher detection, which a late-joining subscriber queries for history.

use anyhow::{anyhow, Result};
use teleop_ros2::msgs::RosMessage;
use teleop_ros2::rmw::{gid, Attachment, Kind, Node, Topic};
use zenoh::Wait;
use zenoh_ext::{AdvancedPublisherBuilderExt, CacheConfig};

enum Sink {
    Volatile(zenoh::pubsub::Publisher<'static>),
    Cached(zenoh_ext::AdvancedPublisher<'static>),
}

pub struct RosPublisher {
    pub topic: String,
    key: String,
    sink: Sink,
    _token: zenoh::liveliness::LivelinessToken,
    gid: [u8; 16],
    seq: i64,
    pub sent: u64,
}

pub fn unix_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as i64)
}

impl RosPublisher {
    /// Declare entity `eid` of `node` publishing `M` on `name` with `qos`.
    pub fn declare<M: RosMessage>(
        z: &zenoh::Session,
        node: &Node,
        eid: u32,
        name: &str,
        qos: teleop_ros2::rmw::Qos,
    ) -> Result<Self> {
        let topic = Topic::of::<M>(name, qos);
        let key = teleop_ros2::keys::data_key::<M>(node.domain, name);
        let token_key = node.entity_token(eid, Kind::Publisher, &topic);
        let err = |what: &str, e: zenoh::Error| anyhow!("declaring the {what} of {name} ({key}): {e}");
        let sink = if qos.transient_local {
            let p = z
                .declare_publisher(key.clone())
                .cache(CacheConfig::default().max_samples(qos.depth.max(1) as usize))
                .publisher_detection()
                .wait()
                .map_err(|e| err("cached publisher", e))?;
            Sink::Cached(p)
        } else {
            let p = z
                .declare_publisher(key.clone())
                .congestion_control(zenoh::qos::CongestionControl::Drop)
                .wait()
                .map_err(|e| err("publisher", e))?;
            Sink::Volatile(p)
        };
        let token = z.liveliness().declare_token(token_key.clone()).wait().map_err(|e| err("liveliness token", e))?;
        Ok(Self { topic: name.into(), key, sink, _token: token, gid: gid(&token_key), seq: 0, sent: 0 })
    }

    pub fn put<M: RosMessage>(&mut self, msg: &M) -> Result<()> {
        self.seq += 1;
        let att = Attachment { seq: self.seq, timestamp_ns: unix_ns(), gid: self.gid }.encode().to_vec();
        let payload = msg.to_cdr();
        let r = match &self.sink {
            Sink::Volatile(p) => p.put(payload).attachment(att).wait(),
            Sink::Cached(p) => p.put(payload).attachment(att).wait(),
        };
        r.map_err(|e| anyhow!("put on {} ({}): {e}", self.topic, self.key))?;
        self.sent += 1;
        Ok(())
    }
}
