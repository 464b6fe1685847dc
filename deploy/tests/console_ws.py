"""The operator console on the secured compose stack, driven over its WebSocket (the page's own
protocol; PyPI websockets), then checked against the run's trace (the arms' ground truth):

    python3 console_ws.py ADDR RUN_DIR

1. waits for the page's socket and for the slave station to be engaged;
2. ramps the hand target 2.5 mm every 0.1 s to 5 cm along x, then waits 3 s (5 mm every 0.1 s
   was judged a growing oscillation once: the step's settling, 3.5 mm then 0.56 and 0.21 mm);
3. picks tdpa_channel, which the console refuses with the reason (the pair runs the delay's
   local model, and the two were unstable together), then tdpa (its command crosses into the
   remote site through the link, under both sites' access control), and starts a recording;
   3 s later stops it;
4. waits for the run's folder (RUN_DIR/summary.json) and asserts: the master's real tool moved
   at least 4 cm and the slave's at least 3.5 cm; exactly that one refusal; both stations'
   pc_scheme was 0 before the pick and 1 from 1 s after it; the page showed both statuses' tdpa;
   the recording holds exactly the run's rows in its window."""
import asyncio
import csv
import json
import os
import sys
import time

import websockets


async def drive(addr):
    deadline = time.time() + 120
    while True:
        try:
            ws = await websockets.connect(f"ws://{addr}/ws")
            break
        except OSError:
            if time.time() > deadline:
                raise
            await asyncio.sleep(0.5)
    state = {}
    refused = []

    async def read(secs):
        end = time.time() + secs
        while time.time() < end:
            try:
                m = json.loads(await asyncio.wait_for(ws.recv(), timeout=max(end - time.time(), 1e-3)))
            except asyncio.TimeoutError:
                break
            if m["op"] == "state":
                state.update(m)
            elif m["op"] == "error":
                refused.append(m.get("message", ""))

    await read(1.0)
    while (state.get("modes") or {}).get("slave") != "engaged":
        if time.time() > deadline:
            raise SystemExit(f"the slave never engaged: {state.get('modes')}")
        await read(0.5)
    steps = {"target": state["t"]}
    for k in range(1, 21):
        await ws.send(json.dumps({"op": "target", "p": [0.0025 * k, 0, 0]}))
        await read(0.1)
    await read(3.0)
    steps["passivity"] = state["t"]
    await ws.send(json.dumps({"op": "passivity", "scheme": "tdpa_channel"}))
    await read(0.3)
    await ws.send(json.dumps({"op": "passivity", "scheme": "tdpa"}))
    await ws.send(json.dumps({"op": "record", "on": True}))
    await read(3.0)
    await ws.send(json.dumps({"op": "record", "on": False}))
    await read(1.0)
    await ws.close()
    assert len(refused) == 1 and "tdpa_channel cannot run with teleop.delay.strategy=mediated" in refused[0], refused
    print("refused:", refused[0])
    return steps, state


def columns(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    names = rows[0]
    return {n: [float(r[i]) for r in rows[1:]] for i, n in enumerate(names)}


def main():
    addr, run = sys.argv[1], sys.argv[2]
    steps, state = asyncio.run(drive(addr))
    print("steps (run time, s):", steps, "page:", state.get("passivity"))
    assert state["passivity"] == {"master": "tdpa", "slave": "tdpa"}, state.get("passivity")
    deadline = time.time() + 180
    while not os.path.exists(os.path.join(run, "summary.json")):
        assert time.time() < deadline, "the run's folder was never written"
        time.sleep(1)
    time.sleep(2)
    s = json.load(open(os.path.join(run, "summary.json")))
    assert s["driver"] == "compose" and s["stable"] is True, s["stability"]
    tr = columns(os.path.join(run, "trace.csv"))
    t = tr["t"]

    def at(col, when):
        return tr[col][next((i for i, x in enumerate(t) if x >= when), len(t) - 1)]

    t0, t1 = steps["target"] - 0.1, steps["passivity"]
    m = at("m_real_x", t1) - at("m_real_x", t0)
    sl = at("s_real_x", t1) - at("s_real_x", t0)
    print(f"target 5 cm in 2 s: master real tool {m * 1e3:.1f} mm, slave real tool {sl * 1e3:.1f} mm")
    assert m >= 0.04 and sl >= 0.035, (m, sl)
    for side in ("m", "s"):
        mode = tr[f"{side}_pc_scheme"]
        before = [v for x, v in zip(t, mode) if x < t1]
        after = [v for x, v in zip(t, mode) if x > t1 + 1.0]
        since = next((x - t1 for x, v in zip(t, mode) if x >= t1 and v == 1.0), None)
        print(f"tdpa across the sites: {side}_pc_scheme 1 from {since} s after the pick")
        assert before and all(v == 0.0 for v in before) and after and all(v == 1.0 for v in after), side
    (folder,) = os.listdir(os.path.join(run, "recordings"))
    rec = os.path.join(run, "recordings", folder)
    note = json.load(open(os.path.join(rec, "recording.json")))
    w = columns(os.path.join(rec, "trace.csv"))
    inside = [i for i, x in enumerate(t) if note["from_s"] <= x < note["to_s"]]
    print(f"recording {note['from_s']:.2f}..{note['to_s']:.2f} s: {len(w['t'])} rows, the run has {len(inside)}")
    assert len(w["t"]) == len(inside) and all(abs(w["m_real_x"][k] - tr["m_real_x"][i]) < 1e-9 for k, i in enumerate(inside))
    for f in ("summary.json", "run.mcap", "config.toml"):
        assert os.path.getsize(os.path.join(rec, f)) > 0, f


if __name__ == "__main__":
    main()
