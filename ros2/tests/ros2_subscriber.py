"""A ROS 2 subscriber over rmw_zenoh without ROS, from independent parts: eclipse-zenoh 1.10
(the session, liveliness, the advanced subscriber rmw_zenoh uses for transient-local topics)
and PyPI rosbags (the Jazzy type store: RIHS01 hashes for the keys, CDR decoding).

    python3 ros2_subscriber.py ENDPOINT OUT.json --seconds S [--press-at A --release-at B]

Connects to ENDPOINT (the bridge's), waits for the bridge's node token, subscribes to
/master/joint_states, /slave/joint_states, /slave/wrench_true, /tf and (as a late joiner, with
history) /robot_description, publishes std_msgs/Bool on /clutch with rmw_zenoh's attachment at
A and B seconds after it starts (true, then false), and writes what it received to OUT.json:
each joint state's stamp (s, Unix) and sequence number, the attachments it could not decode,
the graph's tokens, the robot description's links, the clutch's Unix send times."""
import argparse
import json
import threading
import time
import xml.etree.ElementTree as ET

import zenoh
from rosbags.typesys import Stores, get_typestore
from zenoh.ext import HistoryConfig, Int64, declare_advanced_subscriber, z_deserialize, z_serialize

ts = get_typestore(Stores.ROS2_JAZZY)


def dds(t):
    pkg, kind, name = t.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def key(domain, topic, t):
    return f"{domain}/{topic.strip('/')}/{dds(t)}/{ts.hash_rihs01(t)}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("endpoint")
    ap.add_argument("out")
    ap.add_argument("--seconds", type=float, required=True)
    ap.add_argument("--press-at", type=float)
    ap.add_argument("--release-at", type=float)
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--mode", default="peer", help="peer (connect to the bridge) or client (of a router)")
    a = ap.parse_args()
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(a.mode))
    conf.insert_json5("connect/endpoints", json.dumps([a.endpoint]))
    if a.mode == "peer":
        conf.insert_json5("listen/endpoints", '["tcp/127.0.0.1:0"]')
    conf.insert_json5("scouting/multicast/enabled", "false")
    s = zenoh.open(conf)
    lock = threading.Lock()
    out = {"joint_states": {}, "bad_attachments": 0, "decode_errors": 0, "wrench_true": 0, "tf_children": set(),
           "tf_messages": 0}

    def on(topic, t):
        def cb(sample):
            att = sample.attachment
            try:
                seq, stamp_ns, gid = z_deserialize(tuple[Int64, Int64, bytes], att)
                assert len(gid) == 16
            except Exception:
                with lock:
                    out["bad_attachments"] += 1
                return
            try:
                m = ts.deserialize_cdr(bytes(sample.payload.to_bytes()), t)
            except Exception:
                with lock:
                    out["decode_errors"] += 1
                return
            with lock:
                if t == "sensor_msgs/msg/JointState":
                    rows = out["joint_states"].setdefault(topic, [])
                    rows.append([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, seq, len(m.position)])
                elif t == "tf2_msgs/msg/TFMessage":
                    out["tf_messages"] += 1
                    out["tf_children"].update(x.child_frame_id for x in m.transforms)
                else:
                    out["wrench_true"] += 1
        return cb

    # wait for the bridge in the graph: its node token
    tokens = []
    deadline = time.time() + 90  # the launcher may first bring the binaries up to date
    while time.time() < deadline and not any("/NN/" in k for k in tokens):
        tokens = [str(r.ok.key_expr) for r in s.liveliness().get("@ros2_lv/**", timeout=1.0) if r.ok]
        time.sleep(0.2)
    out["tokens"] = sorted(tokens)
    subs = [s.declare_subscriber(key(a.domain, tp, t), on(tp, t)) for tp, t in [
        ("/master/joint_states", "sensor_msgs/msg/JointState"),
        ("/slave/joint_states", "sensor_msgs/msg/JointState"),
        ("/slave/wrench_true", "geometry_msgs/msg/WrenchStamped"),
        ("/tf", "tf2_msgs/msg/TFMessage")]]
    out["subscribed_unix"] = time.time()
    desc = []
    adv = declare_advanced_subscriber(
        s, key(a.domain, "/robot_description", "std_msgs/msg/String"),
        lambda smp: desc.append(bytes(smp.payload.to_bytes())),
        history=HistoryConfig(detect_late_publishers=True))
    clutch_key = key(a.domain, "/clutch", "std_msgs/msg/Bool")
    pub = s.declare_publisher(clutch_key)
    gid = bytes(range(16))
    sent, seq = [], 0
    start = time.time()
    plan = [(a.press_at, True), (a.release_at, False)]
    while time.time() - start < a.seconds:
        now = time.time() - start
        for i, (at, v) in enumerate(plan):
            if at is not None and now >= at:
                seq += 1
                msg = ts.serialize_cdr(ts.types["std_msgs/msg/Bool"](data=v), "std_msgs/msg/Bool")
                pub.put(bytes(msg), attachment=z_serialize((Int64(seq), Int64(time.time_ns()), gid)))
                sent.append([time.time(), v])
                plan[i] = (None, v)
        time.sleep(0.01)
    out["clutch_sent"] = sent
    out["unsubscribed_unix"] = time.time()
    for sub in subs:
        sub.undeclare()
    out["tf_children"] = sorted(out["tf_children"])
    if desc:
        text = ts.deserialize_cdr(desc[0], "std_msgs/msg/String").data
        root = ET.fromstring(text)
        out["description_links"] = [l.get("name") for l in root.findall("link")]
        out["description_visual_links"] = sum(1 for l in root.findall("link") if l.find("visual") is not None)
    else:
        out["description_links"] = []
    del adv
    s.close()
    json.dump(out, open(a.out, "w"))
    print(json.dumps({k: (len(v) if isinstance(v, (list, dict)) else v) for k, v in out.items()}))


if __name__ == "__main__":
    main()
