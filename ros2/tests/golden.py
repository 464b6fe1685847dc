"""The ROS 2 bridge's golden CDR bytes, from an independent implementation (PyPI `rosbags`, its
Jazzy type store): `python3 ros2/tests/golden.py write` writes ros2/tests/golden/*.hex (the
Rust tests compare their encoder with them); `python3 ros2/tests/golden.py check` (in CI)
serialises the same values again and fails if a file differs, and checks the RIHS01 hashes
the Rust crate carries. Skips with a message when rosbags is absent."""
import pathlib
import re
import sys

try:
    import numpy as np
    from rosbags.typesys import Stores, get_typestore
except ImportError as e:
    print(f"skipped: {e} (pip install rosbags)")
    sys.exit(0)

HERE = pathlib.Path(__file__).parent
ts = get_typestore(Stores.ROS2_JAZZY)
T = ts.types


def header(frame):
    return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=12, nanosec=345678901), frame_id=frame)


def vec3(x, y, z):
    return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def pose():
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.62, y=-0.188, z=-0.1),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.7071067811865476, z=0.0, w=0.7071067811865476),
    )


JOINTS = ["r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint", "r_elbow_flex_joint",
          "r_forearm_roll_joint", "r_wrist_flex_joint", "r_wrist_roll_joint"]

CASES = {
    "joint_state": ("sensor_msgs/msg/JointState", T["sensor_msgs/msg/JointState"](
        header=header("slave/base_link"),
        name=JOINTS,
        position=np.array([0.1 * i - 0.3 for i in range(7)], dtype=np.float64),
        velocity=np.array([0.01 * i for i in range(7)], dtype=np.float64),
        effort=np.array([], dtype=np.float64),
    )),
    "pose_stamped": ("geometry_msgs/msg/PoseStamped", T["geometry_msgs/msg/PoseStamped"](header=header("master/teleop_frame"), pose=pose())),
    "wrench_stamped": ("geometry_msgs/msg/WrenchStamped", T["geometry_msgs/msg/WrenchStamped"](
        header=header("slave/r_gripper_tool_frame"),
        wrench=T["geometry_msgs/msg/Wrench"](force=vec3(1.5, -2.25, 0.125), torque=vec3(0.0, 0.01, -0.02)),
    )),
    "tf_message": ("tf2_msgs/msg/TFMessage", T["tf2_msgs/msg/TFMessage"](transforms=[
        T["geometry_msgs/msg/TransformStamped"](
            header=header("world"), child_frame_id="master/base_link",
            transform=T["geometry_msgs/msg/Transform"](
                translation=vec3(0.0, 0.188, 0.0),
                rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))),
        T["geometry_msgs/msg/TransformStamped"](
            header=header("master/base_link"), child_frame_id="master/r_shoulder_pan_link",
            transform=T["geometry_msgs/msg/Transform"](
                translation=vec3(0.0, -0.188, 0.0),
                rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.247403959254523, w=0.968912421710645))),
    ])),
    "string": ("std_msgs/msg/String", T["std_msgs/msg/String"](data='<robot name="pr2_arm"/>')),
    "bool": ("std_msgs/msg/Bool", T["std_msgs/msg/Bool"](data=True)),
    # a JointGroupPositionController's command as a client sends it (empty layout), and one
    # with a labelled dimension (the station reads past it)
    "float64_multi_array": ("std_msgs/msg/Float64MultiArray", T["std_msgs/msg/Float64MultiArray"](
        layout=T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0),
        data=np.array([0.1 * i - 0.3 for i in range(7)], dtype=np.float64),
    )),
    "float64_multi_array_dim": ("std_msgs/msg/Float64MultiArray", T["std_msgs/msg/Float64MultiArray"](
        layout=T["std_msgs/msg/MultiArrayLayout"](
            dim=[T["std_msgs/msg/MultiArrayDimension"](label="joints", size=7, stride=7)], data_offset=0),
        data=np.array([0.1 * i - 0.3 for i in range(7)], dtype=np.float64),
    )),
    "joint_state_effort": ("sensor_msgs/msg/JointState", T["sensor_msgs/msg/JointState"](
        header=header("torso_lift_link"),
        name=list(reversed(JOINTS)) + ["r_gripper_joint"],
        position=np.array([0.1 * i - 0.3 for i in range(8)], dtype=np.float64),
        velocity=np.array([0.01 * i for i in range(8)], dtype=np.float64),
        effort=np.array([1.5 * i - 4.0 for i in range(8)], dtype=np.float64),
    )),
}


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else "check"
    bad = 0
    for name, (typ, msg) in CASES.items():
        data = bytes(ts.serialize_cdr(msg, typ)).hex()
        path = HERE / "golden" / f"{name}.hex"
        if mode == "write":
            path.write_text(data + "\n")
        elif path.read_text().strip() != data:
            print(f"{path}: differs from rosbags' serialisation of {typ}")
            bad += 1
    hashes = (HERE.parent / "src" / "msgs.rs").read_text()
    for name, (typ, _) in CASES.items():
        want = ts.hash_rihs01(typ)
        m = re.search(r'"' + re.escape(typ) + r'",\s*"(RIHS01_[0-9a-f]{64})"', hashes)
        if not m or m.group(1) != want:
            print(f"{typ}: msgs.rs carries {m.group(1) if m else 'no hash'}, rosbags computes {want}")
            bad += 1
    if bad:
        sys.exit(1)
    print(f"{len(CASES)} CDR payloads and type hashes agree with rosbags (Jazzy)")


if __name__ == "__main__":
    main()
