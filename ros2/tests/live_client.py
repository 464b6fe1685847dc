"""A Foxglove WebSocket client (PyPI `websockets`, the protocol `foxglove.websocket.v1` as
Foxglove's ws-protocol spec defines it), for the live view's test:

    python3 live_client.py ws://ADDR OUT.json --seconds S

Connects (retrying for 90 s), reads `serverInfo` and `advertise`, sends a malformed message and
a subscription to a channel that does not exist (each must get a `status` error back and leave
the connection up), subscribes to every advertised channel, and decodes each binary message
(opcode 1, u32 subscription id, u64 ns timestamp, JSON) for S seconds; every `foxglove.*`
message is validated against the schema the channel advertised when jsonschema is there.
Writes per topic: messages decoded, first and last timestamp (Unix s), schema errors."""
import argparse
import asyncio
import json
import struct
import time

import websockets

try:
    import jsonschema
except ImportError:
    jsonschema = None


async def run(url, seconds):
    deadline = time.time() + 90  # the launcher may first bring the binaries up to date
    while True:
        try:
            ws = await websockets.connect(url, subprotocols=["foxglove.websocket.v1"], max_size=None)
            break
        except OSError:
            if time.time() > deadline:
                raise
            await asyncio.sleep(0.3)
    out = {"subprotocol": ws.subprotocol, "status": [], "topics": {}}
    info = json.loads(await ws.recv())
    adv = json.loads(await ws.recv())
    out["server"] = info.get("op"), info.get("name")
    channels = {c["id"]: c for c in adv["channels"]}
    await ws.send("{not json")
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 999, "channelId": 424242}]}))
    subs = {i + 1: c for i, c in enumerate(channels.values())}
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": s, "channelId": c["id"]} for s, c in subs.items()]}))
    validators = {}
    for s, c in subs.items():
        out["topics"][c["topic"]] = {"schema": c["schemaName"], "messages": 0, "first": None, "last": None, "schema_errors": 0}
        if jsonschema and c["schemaName"].startswith("foxglove."):
            validators[s] = jsonschema.Draft7Validator(json.loads(c["schema"]))
    end = time.time() + seconds
    while time.time() < end:
        try:
            m = await asyncio.wait_for(ws.recv(), timeout=max(0.05, end - time.time()))
        except asyncio.TimeoutError:
            break
        if isinstance(m, str):
            v = json.loads(m)
            if v.get("op") == "status":
                out["status"].append(v)
            continue
        op, sub, ts = struct.unpack_from("<BIQ", m, 0)
        assert op == 1, op
        msg = json.loads(m[13:])
        t = out["topics"][subs[sub]["topic"]]
        t["messages"] += 1
        t["first"] = t["first"] or ts * 1e-9
        t["last"] = ts * 1e-9
        if sub in validators and next(validators[sub].iter_errors(msg), None) is not None:
            t["schema_errors"] += 1
    await ws.close()
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("out")
    ap.add_argument("--seconds", type=float, default=5)
    a = ap.parse_args()
    out = asyncio.run(run(a.url, a.seconds))
    json.dump(out, open(a.out, "w"), indent=1)
    print(json.dumps({k: v["messages"] for k, v in out["topics"].items()}), len(out["status"]), "status messages")


if __name__ == "__main__":
    main()
