"""rmw_zenoh's sample attachment and entity GID from independent implementations: the
attachment by eclipse-zenoh's own serialiser (`zenoh.ext.z_serialize`, the format rmw_zenoh's
`AttachmentData::serialize_to_zbytes` writes: i64 sequence, i64 timestamp, 16-byte GID array),
the GID by PyPI `xxhash` (XXH3-128 of the token, low 64 bits then high, little-endian).
`write` writes ros2/tests/golden/{attachment,gid}.hex, `check` (CI) re-derives and compares.
Skips with a message where eclipse-zenoh or xxhash is absent."""
import pathlib
import sys

try:
    import xxhash
    from zenoh.ext import Int64, z_serialize
except ImportError as e:
    print(f"skipped: {e} (pip install eclipse-zenoh==1.10.2 xxhash)")
    sys.exit(0)

HERE = pathlib.Path(__file__).parent / "golden"
TOKEN = ("@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/3/MP/%/%/teleop_bridge/%master%joint_states/"
         "sensor_msgs::msg::dds_::JointState_/"
         "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e/::,10:,:,:,,")


def gid(token):
    h = xxhash.xxh3_128_intdigest(token.encode())
    return (h & (2**64 - 1)).to_bytes(8, "little") + (h >> 64).to_bytes(8, "little")


def cases():
    g = gid(TOKEN)
    att = z_serialize((Int64(42), Int64(1_700_000_000_123_456_789), g)).to_bytes()
    return {"gid": g.hex(), "attachment": att.hex()}


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else "check"
    bad = 0
    for name, data in cases().items():
        path = HERE / f"{name}.hex"
        if mode == "write":
            path.write_text(data + "\n")
        elif path.read_text().strip() != data:
            print(f"{path}: differs from {'xxhash' if name == 'gid' else 'zenoh.ext.z_serialize'}: {data}")
            bad += 1
    if bad:
        sys.exit(1)
    print(f"{mode}: the attachment and the GID agree with zenoh.ext and xxhash")


if __name__ == "__main__":
    main()
