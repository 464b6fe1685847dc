//! The shipped profiles' dynamics against pinocchio (PyPI `pin`), an independent rigid-body
//! library: the mass matrix `M(q)` and the bias forces `C(q, q̇) q̇ + g(q)` at 5 configurations,
//! within 1e-9 relative. Pinocchio reads the same URDF; the joints off the chain (the Panda's
//! fingers) are locked at zero, as the arm model merges them. Needs python3 with numpy and pinocchio
//! (`pip install numpy pin`); skips, naming them, without.

use itasc::dynamics::Dynamics;
use itasc::profile::Profile;
use nalgebra::{DMatrix, DVector, Vector3};
use std::process::Command;

const SCRIPT: &str = r#"
import json, sys
import numpy as np
import pinocchio as pin
urdf, tip, cases = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
full = pin.buildModelFromXML(open(urdf).read())
# the chain's joints: the tip's frame's ancestors; every other joint is locked at its zero
chain = set(full.supports[full.frames[full.getFrameId(tip)].parentJoint])
lock = [j for j in range(1, full.njoints) if j not in chain]
q_ref = pin.neutral(full)
model = pin.buildReducedModel(full, lock, q_ref) if lock else full
model.gravity.linear = np.array([0.0, 0.0, -9.81])
data = model.createData()
out = []
for q, v in cases:
    qp, k = [], 0
    for j in model.joints[1:]:
        if j.nq == 2:  # continuous: (cos, sin)
            qp += [np.cos(q[k]), np.sin(q[k])]
        else:
            qp += [q[k]]
        k += 1
    qp, v = np.array(qp), np.array(v)
    M = pin.crba(model, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    b = pin.nonLinearEffects(model, data, qp, v)
    out.append({"M": M.tolist(), "b": b.tolist(), "names": [model.names[i] for i in range(1, model.njoints)]})
print(json.dumps(out))
"#;

fn compare(name: &str) {
    test_needs::need!(test_needs::python(&["numpy", "pinocchio"]));
    let p = Profile::load(name).unwrap();
    let n = p.model.dof();
    let dir = std::env::temp_dir().join(format!("itasc-pinocchio-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("arm.urdf");
    std::fs::write(&urdf, &p.urdf).unwrap();
    // 5 configurations: the rest pose and 4 spread inside the limits, with joint speeds
    let cases: Vec<(Vec<f64>, Vec<f64>)> = (0..5)
        .map(|k| {
            let q = p
                .model
                .joints
                .iter()
                .enumerate()
                .map(|(i, j)| {
                    if k == 0 {
                        return p.rest[i];
                    }
                    let (lo, hi) = (j.lower.max(-3.0), j.upper.min(3.0));
                    let s = ((k * 7 + i * 3) % 10) as f64 / 10.0 * 0.8 + 0.1;
                    lo + (hi - lo) * s
                })
                .collect();
            let v = (0..n).map(|i| ((k + i) % 5) as f64 * 0.3 - 0.6).collect();
            (q, v)
        })
        .collect();
    let run = Command::new("python3")
        .args(["-c", SCRIPT])
        .arg(&urdf)
        .arg(&p.model.tip)
        .arg(serde_json::to_string(&cases).unwrap())
        .output();
    std::fs::remove_dir_all(&dir).ok();
    let out = match run {
        Ok(o) if o.status.success() => o.stdout,
        Ok(o) => panic!("pinocchio failed: {}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => panic!("python3 ran a moment ago and now does not: {e}"),
    };
    let got: Vec<serde_json::Value> = serde_json::from_slice(&out).unwrap();
    let dyns = Dynamics::new(&p.model, Vector3::new(0.0, 0.0, -9.81));
    let mut worst: f64 = 0.0;
    for ((q, v), g) in cases.iter().zip(&got) {
        let names: Vec<String> = serde_json::from_value(g["names"].clone()).unwrap();
        assert_eq!(names, p.model.joint_names(), "{name}: pinocchio's chain is the profile's");
        let m_ref = DMatrix::from_row_iterator(
            n,
            n,
            g["M"].as_array().unwrap().iter().flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap())),
        );
        let b_ref = DVector::from_iterator(n, g["b"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()));
        let (q, v) = (DVector::from_column_slice(q), DVector::from_column_slice(v));
        let m = dyns.mass_matrix(&q);
        let b = dyns.rnea(&q, &v, &DVector::zeros(n), true);
        let (em, eb) = ((&m - &m_ref).norm() / m_ref.norm(), (&b - &b_ref).norm() / b_ref.norm());
        worst = worst.max(em).max(eb);
        assert!(em < 1e-9 && eb < 1e-9, "{name} at q = {q:?}: M off by {em:e}, bias by {eb:e} relative");
    }
    eprintln!("{name}: M(q) and the bias forces agree with pinocchio to {worst:.1e} relative at 5 configurations");
}

#[test]
fn the_panda_against_pinocchio() {
    compare("panda");
}

#[test]
fn the_pr2_right_arm_against_pinocchio() {
    compare("pr2-right");
}
