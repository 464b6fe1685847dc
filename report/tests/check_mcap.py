"""run.mcap against what Foxglove and ROS tools expect, with independent readers (PyPI mcap and
zstandard for the file, jsonschema for the messages, the standard library's XML parser):

    python3 check_mcap.py RUN.mcap [--max-bytes N]

- every message of a `foxglove.*` channel validates against Foxglove's JSON schema
  (ros2/foxglove-schemas/, from foxglove/schemas), made strict: every property the schema lists is
  required and no other is allowed, so a misspelt or missing field fails;
- the chunks are zstd-compressed and the file is at most N bytes;
- /robot_description parses as a URDF whose joints join existing links, every link but
  `world` drawn;
- /tf names every link of the description but `world` as a child in every second of the run,
  and each teleoperation frame the tool poses are in.
Prints one line of figures; exits 1 with the reason on a failure, 0 with "skipped:" when a
package is missing."""
import argparse
import json
import pathlib
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict

try:
    import jsonschema
    import zstandard  # noqa: F401 (the reader's zstd)
    from mcap.reader import make_reader
    from mcap.decoder import DecoderFactory  # noqa: F401
except ImportError as e:
    print(f"skipped: {e} (pip install mcap zstandard jsonschema)")
    sys.exit(0)

SCHEMAS = pathlib.Path(__file__).resolve().parent.parent.parent / "ros2" / "foxglove-schemas"


def strict(s):
    if isinstance(s, dict):
        s = {k: strict(v) for k, v in s.items()}
        if s.get("type") == "object" and "properties" in s:
            s["required"] = list(s["properties"])
            s["additionalProperties"] = False
    elif isinstance(s, list):
        s = [strict(v) for v in s]
    return s


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file")
    ap.add_argument("--max-bytes", type=int)
    a = ap.parse_args()
    path = pathlib.Path(a.file)
    size = path.stat().st_size
    if a.max_bytes and size > a.max_bytes:
        fail(f"{size} bytes, over {a.max_bytes}")
    validators = {}
    for f in SCHEMAS.glob("*.json"):
        schema = json.loads(f.read_text())
        validators[schema["title"]] = jsonschema.Draft7Validator(strict(schema))
    counts = defaultdict(int)
    tf_seconds = defaultdict(set)
    description = None
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        kinds = {c.compression for c in summary.chunk_indexes}
        if kinds != {"zstd"}:
            fail(f"chunk compression {kinds}, expected zstd")
        end = 0.0
        for schema, channel, msg in reader.iter_messages():
            v = json.loads(msg.data)
            t = msg.log_time * 1e-9
            end = max(end, t)
            if schema.name in validators:
                errors = list(validators[schema.name].iter_errors(v))
                if errors:
                    fail(f"{channel.topic} at {t:.3f} s against {schema.name}: {errors[0].message} at {list(errors[0].path)}")
            counts[schema.name] += 1
            if channel.topic == "/tf":
                for tr in v["transforms"]:
                    tf_seconds[int(t)].add(tr["child_frame_id"])
            if channel.topic == "/robot_description":
                description = v["data"]
    if description is None:
        fail("no /robot_description")
    root = ET.fromstring(description)
    links = [l.get("name") for l in root.findall("link")]
    for j in root.findall("joint"):
        for end_ in ("parent", "child"):
            if j.find(end_).get("link") not in links:
                fail(f"joint {j.get('name')}: {end_} link not in the description")
    drawn = [l.get("name") for l in root.findall("link") if l.find("visual") is not None]
    want = set(links) - {"world"}
    if set(drawn) != want:
        fail(f"links without a visual: {sorted(want - set(drawn))}")
    want |= {"master/teleop", "slave/teleop"}
    seconds = range(int(end))
    for s in seconds:
        missing = want - tf_seconds.get(s, set())
        if missing:
            fail(f"/tf in second {s}: missing {sorted(missing)[:5]}")
    figures = {"bytes": size, "seconds": len(seconds), "links": len(want), "messages": dict(counts), "validated_against_foxglove": sum(n for k, n in counts.items() if k in validators)}
    print("run.mcap ok: " + json.dumps(figures))


if __name__ == "__main__":
    main()
