#!/usr/bin/env python3
"""`sim-mujoco`: a robot arm in MuJoCo that behaves like a ros2_control robot over rmw_zenoh.

It publishes `/joint_states` (positions, velocities and the servo's efforts) at the plan's
interface rate, applies `/<controller>/commands` (`std_msgs/Float64MultiArray`, one entry per
joint, as a `JointGroupPositionController` takes them: a command of another length is refused
and counted; the last good command stays, as the controller keeps it), and runs a position
servo `τ = Kq (q_cmd − q) − Kd q̇` within the joints' effort limits (MuJoCo's position actuator). The operator's hand is a
spring-damper on the tool, the object a MuJoCo body with MuJoCo's contact.

Its record is the arm's ground truth, read from MuJoCo: the same columns `sim-arm` writes
(`sim_arm::node::COLUMNS`), so that the launcher's analysis is the same, and a report with
`sim-arm`'s fields and a `mujoco` section (what the wire carried, MuJoCo's contact stiffness).

    python3 sim-mujoco/sim_mujoco.py --plan P.json --trace T.csv --report R.json \\
        --listen tcp/127.0.0.1:7001 --connect tcp/127.0.0.1:7000
"""
import argparse
import json
import os
import signal
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

COLUMNS = ["t", "hand_x", "hand_y", "hand_z", "contact_x", "contact_y", "contact_z", "tool_x", "tool_y", "tool_z",
           "held", "tool_vx", "tool_vy", "tool_vz", "stored", "hand_impulse_x", "hand_impulse_y", "hand_impulse_z",
           "grasp", "hand_work", "contact_work", "driven", "sp_stale", "sp_limited"]


def parse():
    a = argparse.ArgumentParser(prog="sim-mujoco", description=__doc__.split("\n\n")[0])
    a.add_argument("--plan", required=True, help="the arm's plan (JSON, written by the launcher)")
    a.add_argument("--trace", help="the arm's record, CSV (sim-arm's columns)")
    a.add_argument("--report", help="the run's report, JSON")
    a.add_argument("--listen", action="append", default=[])
    a.add_argument("--connect", action="append", default=[])
    a.add_argument("--die-with-parent", action="store_true")
    a.add_argument("--rt-priority", type=int, default=0, help="SCHED_FIFO priority of the loop (0: the normal scheduler)")
    return a.parse_known_args()[0]


def fail(msg):
    print(f"sim-mujoco: {msg}", file=sys.stderr)
    sys.exit(2)


class Commands:
    """The controller's command input: the newest good command, and what the wire carried."""

    def __init__(self, n, q0, decode):
        self.lock, self.decode = threading.Lock(), decode
        self.n, self.q_cmd, self.fresh = n, np.array(q0, dtype=float), False
        self.received = self.decoded = self.refused_length = self.undecodable = self.no_attachment = 0

    def on_sample(self, sample):
        with self.lock:
            self.received += 1
            if not self.decode.attachment_ok(sample):
                self.no_attachment += 1
                return
            try:
                data = np.asarray(self.decode.command(bytes(sample.payload.to_bytes())), dtype=float)
            except Exception:
                self.undecodable += 1
                return
            self.decoded += 1
            if len(data) != self.n or not np.all(np.isfinite(data)):
                self.refused_length += 1
                return
            self.q_cmd, self.fresh = data, True

    def take(self):
        with self.lock:
            fresh, self.fresh = self.fresh, False
            return self.q_cmd.copy(), fresh


def main():
    args = parse()
    try:
        import mujoco  # noqa: F401
        import zenoh
        import calibrate
        import ros
        from hand import Hand
        from model import Arm
    except ImportError as e:  # noqa: F841
        fail(f"{e}: needs python3 modules mujoco, eclipse-zenoh, rosbags, xxhash (deploy/install-test-tools.sh --python)")
    try:
        plan = json.load(open(args.plan))
    except (OSError, ValueError) as e:
        fail(f"plan {args.plan}: {e}")
    if args.die_with_parent:
        try:
            import ctypes
            ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except OSError:
            pass
    stop = threading.Event()

    def on_signal(*_):
        # the first signal ends the run (the record and the report are written); a second one
        # leaves at once
        if stop.is_set():
            os._exit(130)
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    arm = Arm(plan)
    n = len(arm.joints)
    q0 = np.array(plan["q0"], dtype=float)
    arm.set_q(q0)
    kq = np.array(plan["kq"], dtype=float)
    p0, r0, _, _ = arm.tool()
    hand = Hand(plan["hand"], p0, r0) if plan.get("hand") else None
    cmds = Commands(n, plan.get("setpoint0") or q0, ros)

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", json.dumps(args.listen))
    conf.insert_json5("connect/endpoints", json.dumps(args.connect))
    z = zenoh.open(conf)
    r = plan["ros"]
    states_topic = r["namespace"].rstrip("/") + "/joint_states"
    command_topic = f"{r['namespace'].rstrip('/')}/{r['controller']}/commands"
    graph = ros.Graph(z, r["domain"], r["namespace"], f"mujoco_{plan['side']}")
    states = ros.Publisher(z, graph, 1, states_topic, ros.JOINT_STATE)
    command_key = ros.data_key(r["domain"], command_topic, ros.COMMAND)
    graph.entity(2, "MS", command_topic, ros.COMMAND)
    _sub = z.declare_subscriber(command_key, cmds.on_sample)

    rt = 0
    if args.rt_priority > 0:
        # the loop's thread only (zenoh's threads started above keep the normal scheduler)
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.rt_priority))
            rt = args.rt_priority
        except (OSError, AttributeError) as e:
            print(f"sim-mujoco: --rt-priority {args.rt_priority}: SCHED_FIFO refused ({e}); the normal scheduler", file=sys.stderr)
    epoch, duration = plan["run"]["epoch_unix"], plan["run"]["duration_s"]
    dt, period = 1.0 / plan["physics_hz"], 1.0 / plan["interface_hz"]
    per = int(round(plan["physics_hz"] / plan["interface_hz"]))
    effort_on_wire = plan.get("publish_effort", True)
    trace = open(args.trace, "w") if args.trace else None
    if trace:
        trace.write(",".join(COLUMNS) + "\n")
    ts = 0.0
    impulse, hand_work, contact_work = np.zeros(3), 0.0, 0.0
    driven, samples, faults, applied, cycles = False, 0, 0, 0, 0
    jitter = []
    seen_station = []
    tau = np.zeros(n)
    q_cmd = cmds.q_cmd.copy()
    hand_f, hand_m = np.zeros(3), np.zeros(3)

    def publish(t):
        nonlocal samples
        samples += 1
        states.put(ros.joint_state(max(t, 0.0) + epoch, arm.joints, arm.q(), arm.qd(), tau if effort_on_wire else []))

    # before t = 0 the arm holds at its start and answers the station's start (its first
    # /joint_states maps the joints)
    while not stop.is_set() and time.time() - epoch < 0.0:
        publish(time.time() - epoch)
        time.sleep(period)
    next_t = period
    while not stop.is_set():
        now = time.time() - epoch
        if duration > 0 and now >= duration + 1.0:
            break
        if now < next_t:
            time.sleep(min(next_t - now, period))
            continue
        # how late this period's sample is taken (the arm's own timing, reported like sim-arm's)
        jitter.append((now - next_t) * 1e6)
        cycles += 1
        q_new, fresh = cmds.take()
        if fresh:
            q_cmd, driven = q_new, True
            applied += 1
        # the period's mean of the hand's and the contact's force (their impulse over the period):
        # the record is at the interface rate, the physics at 1 kHz, and an impact's few-ms spike
        # sampled once would alias
        f_c, f_c_sum, f_h_sum = np.zeros(3), np.zeros(3), np.zeros(3)
        for _ in range(per):
            arm.d.ctrl[:n] = q_cmd
            p, rot, v, w = arm.tool()
            arm.d.qfrc_applied[:] = 0.0
            if hand is not None:
                hand_f, hand_m = hand.wrench(ts, p, rot, v, w)
                rb, pb = arm.base_frame()
                mujoco_apply(arm, rb @ hand_f, rb @ hand_m)
            f_c, m_c, _ = arm.contact_wrench()
            f_c_sum += f_c
            f_h_sum += hand_f
            mujoco_step(arm)
            if not np.all(np.isfinite(arm.d.qpos)):
                faults += 1
                arm.set_q(q0)
            impulse += hand_f * dt
            hand_work += float(hand_f @ v + hand_m @ w) * dt
            contact_work += float(f_c @ v + m_c @ w) * dt
            ts += dt
        tau = arm.d.actuator_force[:n].copy()
        publish(ts)
        if trace:
            p, rot, v, w = arm.tool()
            spring = 0.5 * float(np.sum(kq * (q_cmd - arm.q()) ** 2))
            grasp = 0.0 if hand is not None and hand.released(ts) else 1.0
            row = [ts, *(f_h_sum / per), *(f_c_sum / per), *p, 0.0, *v, arm.kinetic() + spring, *impulse, grasp, hand_work, contact_work,
                   1.0 if driven else 0.0, 0.0, 0.0]
            trace.write(",".join(f"{x:.9g}" for x in row) + "\n")
            if samples % 50 == 0:
                trace.flush()
        if not seen_station and ts > 1.0:
            seen_station = graph.entities("MP", command_topic, ros.COMMAND)
        next_t += period
    if trace:
        trace.close()
    bench = calibrate.press(plan)
    want_hash = ros.TS.hash_rihs01(ros.COMMAND)
    report = {
        "samples": samples, "setpoints_received": cmds.received, "setpoints_rejected": cmds.undecodable + cmds.no_attachment,
        "setpoints_refused": cmds.refused_length, "physics_faults": faults, "interrupted": False,
        "watchdog_holds": 0, "setpoints_stale": 0, "setpoints_limited": 0, "rt_priority": rt,
        "timing": {"cycles": cycles, "period_jitter_us_p50": pct(jitter, 0.5), "period_jitter_us_p99": pct(jitter, 0.99),
                   "period_jitter_us_max": max(jitter, default=0.0)},
        "mujoco": {
            "mujoco_version": __import__("mujoco").__version__, "command_key": command_key,
            "commands_received": cmds.received, "commands_decoded": cmds.decoded, "commands_applied": applied,
            "commands_wrong_length": cmds.refused_length, "commands_undecodable": cmds.undecodable,
            "commands_without_attachment": cmds.no_attachment,
            "station_publishers_seen": [k for k, _ in seen_station],
            "station_publisher_hash_ok": bool(seen_station) and all(h == want_hash for _, h in seen_station),
            "contact_stiffness_n_per_m": bench["stiffness_n_per_m"] if bench else None, "contact_press": bench,
            "friction": plan["contact"]["friction"],
        },
    }
    if args.report:
        with open(args.report, "w") as f:
            json.dump(report, f, indent=1)
    # everything is written: leave without waiting on zenoh's threads (a close to peers that
    # are gone can wait on them)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def mujoco_apply(arm, f, m):
    import mujoco
    mujoco.mj_applyFT(arm.m, arm.d, f, m, arm.d.site_xpos[arm.site], arm.tip, arm.d.qfrc_applied)


def mujoco_step(arm):
    import mujoco
    mujoco.mj_step(arm.m, arm.d)


def pct(xs, p):
    if not xs:
        return 0.0
    s = sorted(xs)
    return float(s[int(round((len(s) - 1) * p))])


if __name__ == "__main__":
    main()
