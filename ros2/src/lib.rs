//! What a ROS 2 node on rmw_zenoh (Jazzy) expects on the wire, without ROS: [`cdr`] (XCDR1
//! little-endian with its 4-byte encapsulation header), [`msgs`] (the standard messages the
//! bridge publishes, each with its DDS type name and RIHS01 type hash), [`keys`] (rmw_zenoh's
//! data key of a topic). Pure: bytes and strings out, no I/O. The CDR bytes and the hashes are
//! checked against PyPI `rosbags` (`ros2/tests/golden.py`), an independent implementation.

pub mod cdr;
pub mod control;
pub mod foxglove;
pub mod keys;
pub mod msgs;
pub mod rmw;
pub mod scene;
