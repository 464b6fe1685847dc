//! Foxglove's JSON messages for what the recording and the live view carry (pure): times,
//! `foxglove.FrameTransforms` from the scene's frames, `foxglove.PoseInFrame`,
//! `foxglove.Vector3`, and the object as a `foxglove.SceneUpdate`; and Foxglove's own JSON
//! Schemas for them (`ros2/foxglove-schemas/`, from foxglove/schemas, MIT), embedded. Values
//! are rounded to 1e-6 ([`micro`]): for viewing; the traces keep every digit.

use crate::scene::Frame;
use serde_json::{json, Value};

/// Foxglove's JSON Schema of `name` (`foxglove.PoseInFrame`, ...), or `None` for another name.
pub fn schema(name: &str) -> Option<&'static str> {
    Some(match name {
        "foxglove.PoseInFrame" => include_str!("../foxglove-schemas/PoseInFrame.json"),
        "foxglove.Vector3" => include_str!("../foxglove-schemas/Vector3.json"),
        "foxglove.FrameTransforms" => include_str!("../foxglove-schemas/FrameTransforms.json"),
        "foxglove.SceneUpdate" => include_str!("../foxglove-schemas/SceneUpdate.json"),
        _ => return None,
    })
}

/// A value rounded to 1e-6 (µm, µrad, µN, 1e-6 of a quaternion); the shorter decimals compress
/// twice as well. Non-finite values pass unchanged.
pub fn micro(x: f64) -> f64 {
    if x.is_finite() {
        (x * 1e6).round() / 1e6
    } else {
        x
    }
}

/// A Foxglove time `{sec, nsec}` from seconds (negative clamps to 0).
pub fn time(t: f64) -> Value {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Frames as a `foxglove.FrameTransforms` message.
pub fn frame_transforms(t: f64, frames: &[Frame]) -> Value {
    let transforms: Vec<Value> = frames
        .iter()
        .map(|f| {
            let [x, y, z] = f.translation.map(micro);
            let [qx, qy, qz, qw] = f.rotation.map(micro);
            json!({"timestamp": time(t), "parent_frame_id": f.parent, "child_frame_id": f.child,
                "translation": {"x": x, "y": y, "z": z}, "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}})
        })
        .collect();
    json!({ "transforms": transforms })
}

/// A `foxglove.PoseInFrame`: position and quaternion `[x, y, z, w]` in `frame`.
pub fn pose_in_frame(t: f64, frame: &str, p: [f64; 3], q: [f64; 4]) -> Value {
    let (p, q) = (p.map(micro), q.map(micro));
    json!({"timestamp": time(t), "frame_id": frame, "pose": {
        "position": {"x": p[0], "y": p[1], "z": p[2]},
        "orientation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}}})
}

/// A `foxglove.Vector3`.
pub fn vector3(v: [f64; 3]) -> Value {
    let v = v.map(micro);
    json!({"x": v[0], "y": v[1], "z": v[2]})
}

/// A plane object (`point` on its face, `normal` out of it) as a `foxglove.SceneUpdate` in
/// `frame`: a 0.4 m × 0.4 m slab, 2 cm thick, its face on the plane, its body behind it.
pub fn object_update(t: f64, frame: &str, point: [f64; 3], normal: [f64; 3], stiffness: f64) -> Value {
    use nalgebra::{UnitQuaternion, Vector3};
    let n = Vector3::from(normal).try_normalize(1e-12).unwrap_or_else(Vector3::z);
    let thick = 0.02;
    let c = Vector3::from(point) - n * (thick / 2.0);
    // the cube's z axis along the normal
    let r = UnitQuaternion::rotation_between(&Vector3::z(), &n)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let cube = json!({
        "pose": {"position": {"x": c.x, "y": c.y, "z": c.z}, "orientation": {"x": r.i, "y": r.j, "z": r.k, "w": r.w}},
        "size": {"x": 0.4, "y": 0.4, "z": thick},
        "color": {"r": 0.55, "g": 0.6, "b": 0.55, "a": 0.8}
    });
    let entity = json!({
        "timestamp": time(t), "frame_id": frame, "id": "object",
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": true,
        "metadata": [{"key": "stiffness_n_per_m", "value": stiffness.to_string()}],
        "arrows": [], "cubes": [cube], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": []
    });
    json!({"deletions": [], "entities": [entity]})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_foxglove_s_and_values_round() {
        for name in ["foxglove.PoseInFrame", "foxglove.Vector3", "foxglove.FrameTransforms", "foxglove.SceneUpdate"] {
            let v: Value = serde_json::from_str(schema(name).unwrap()).unwrap();
            assert_eq!(v["title"], name);
        }
        assert!(schema("teleop.LoopStatus").is_none());
        assert_eq!(micro(0.123_456_789), 0.123_457);
        assert_eq!(time(1.5), json!({"sec": 1, "nsec": 500_000_000}));
        let o = object_update(0.0, "slave/torso_lift_link", [0.6, -0.2, 0.0], [-1.0, 0.0, 0.0], 1000.0);
        let c = &o["entities"][0]["cubes"][0]["pose"]["position"];
        assert!((c["x"].as_f64().unwrap() - 0.61).abs() < 1e-12, "the body behind the face: {c}");
    }
}
