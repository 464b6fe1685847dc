"""A ros2_control robot's side of rmw_zenoh (Jazzy), written from rmw_zenoh's design document
and sources, not from the station's code: the data key `<domain>/<topic>/<DDS type>/<RIHS01
hash>`, the 33-byte attachment (sequence, source time in ns, the GID), liveliness tokens for
the node and its entities; the CDR payloads from PyPI `rosbags` (its Jazzy type store), so the
station's encoder and decoder meet an implementation they share nothing with."""
import struct
import time

import xxhash
from rosbags.typesys import Stores, get_typestore

TS = get_typestore(Stores.ROS2_JAZZY)
JOINT_STATE = "sensor_msgs/msg/JointState"
COMMAND = "std_msgs/msg/Float64MultiArray"


def dds_name(ros):
    pkg, _, ty = ros.rpartition("/")
    return f"{pkg.replace('/', '::')}::dds_::{ty}_"


def data_key(domain, topic, ros_type):
    return f"{domain}/{topic.strip('/')}/{dds_name(ros_type)}/{TS.hash_rihs01(ros_type)}"


def mangle(name):
    return name.replace("/", "%")


# rmw_zenoh's QoS part of a token: reliable, volatile, keep last 10 (the defaults written empty)
QOS_DEFAULT = "::,10:,:,:,,"


class Graph:
    """The node's liveliness tokens (`ros2 node list`, `ros2 topic info`)."""

    def __init__(self, session, domain, namespace, node):
        self.session, self.domain = session, domain
        self.zid = str(session.info.zid())
        self.ns = "/" + namespace.strip("/") if namespace.strip("/") else "/"
        self.node = node
        self.tokens = [session.liveliness().declare_token(self.prefix(0, "NN"))]

    def prefix(self, eid, kind):
        return f"@ros2_lv/{self.domain}/{self.zid}/0/{eid}/{kind}/%/{mangle(self.ns)}/{self.node}"

    def entity(self, eid, kind, topic, ros_type):
        key = f"{self.prefix(eid, kind)}/{mangle(topic)}/{mangle(dds_name(ros_type))}/{TS.hash_rihs01(ros_type)}/{QOS_DEFAULT}"
        self.tokens.append(self.session.liveliness().declare_token(key))
        return key

    def entities(self, kind, topic, ros_type):
        """The graph's tokens of `kind` (MP, MS) on `topic` with `ros_type`'s name, whatever
        hash they carry: (token key, hash)."""
        found = []
        for reply in self.session.liveliness().get(f"@ros2_lv/{self.domain}/**", timeout=2.0):
            try:
                k = str(reply.ok.key_expr)
            except Exception:
                continue
            parts = k.split("/")
            if len(parts) > 11 and parts[5] == kind and parts[9] == mangle(topic) and parts[10] == mangle(dds_name(ros_type)):
                found.append((k, parts[11]))
        return found


def gid(token):
    h = xxhash.xxh3_128_intdigest(token.encode())
    return (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


class Publisher:
    def __init__(self, session, graph, eid, topic, ros_type):
        self.ros_type = ros_type
        self.key = data_key(graph.domain, topic, ros_type)
        self.pub = session.declare_publisher(self.key)
        self.gid = gid(graph.entity(eid, "MP", topic, ros_type))
        self.seq = 0

    def put(self, msg):
        self.seq += 1
        att = struct.pack("<qq", self.seq, time.time_ns()) + bytes([16]) + self.gid
        self.pub.put(bytes(TS.serialize_cdr(msg, self.ros_type)), attachment=att)


def attachment_ok(sample):
    """rmw_zenoh's subscriber drops a sample without its 33-byte attachment."""
    a = sample.attachment
    return a is not None and len(a.to_bytes()) == 33 and a.to_bytes()[16] == 16


def joint_state(stamp_s, names, q, qd, tau):
    T = TS.types
    import numpy as np

    sec = int(stamp_s // 1)
    header = T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int((stamp_s - sec) * 1e9)), frame_id=""
    )
    f64 = lambda v: np.asarray(v, dtype=np.float64)
    return T[JOINT_STATE](header=header, name=list(names), position=f64(q), velocity=f64(qd), effort=f64(tau))


def command(payload):
    """The command's data, or raises on a payload that is not a Float64MultiArray."""
    return TS.deserialize_cdr(payload, COMMAND).data
