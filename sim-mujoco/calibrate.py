"""MuJoCo's contact stiffness, measured the way one would on a bench: the arm held at its start
by its own servo, the object moved so that its face passes through the tool, and the tool
pressed into it with 2, 4, 6 and 8 N (at the tool point, the object's face first placed where it
meets the robot's geometry: the tool's sphere, or a mesh ahead of it) along the object's normal, 1.5 s each; the slope of the
contact's normal force (from MuJoCo's contact forces) over the penetration (from MuJoCo's
contact distance), least squares. MuJoCo's soft contact is not a linear spring: the fit's R² and
the secant at each force are reported with it."""
import copy

import mujoco
import numpy as np

from model import Arm

FORCES_N = (2.0, 4.0, 6.0, 8.0)


def press(plan):
    if not plan.get("object"):
        return None
    p = copy.deepcopy(plan)
    q0 = np.array(p["q0"], dtype=float)
    arm0 = Arm({**p, "object": None})
    arm0.set_q(q0)
    tool0, _, _, _ = arm0.tool()
    n = np.asarray(p["object"]["normal"], dtype=float)
    n /= np.linalg.norm(n)
    # the face 5 cm out along the normal, then moved to where it first meets the robot's
    # geometry (the tool's sphere, or an arm's mesh that is ahead of it: the Panda's hand)
    p["object"] = {**p["object"], "point": list(tool0 - 0.05 * n)}
    arm = Arm(p)
    arm.set_q(q0)
    gap, geom = arm.gap()
    p["object"]["point"] = list(tool0 - (0.05 - gap) * n)
    arm = Arm(p)
    arm.set_q(q0)
    first = arm.m.geom(geom).name or f"geom {geom}"
    steps = int(1.5 * p["physics_hz"])
    points = []
    for f in FORCES_N:
        for _ in range(steps):
            arm.d.ctrl[: len(q0)] = q0
            arm.d.qfrc_applied[:] = 0.0
            rb, _ = arm.base_frame()
            mujoco.mj_applyFT(arm.m, arm.d, rb @ (-f * n), np.zeros(3), arm.d.site_xpos[arm.site], arm.tip, arm.d.qfrc_applied)
            mujoco.mj_step(arm.m, arm.d)
        fc, _, depth = arm.contact_wrench()
        points.append((depth, float(fc @ n)))
    d = np.array([x for x, _ in points])
    fn = np.array([y for _, y in points])
    if np.ptp(d) <= 0.0:
        return None
    k, b = np.polyfit(d, fn, 1)
    r2 = 1.0 - np.sum((fn - (k * d + b)) ** 2) / np.sum((fn - fn.mean()) ** 2)
    return {
        "stiffness_n_per_m": float(k), "r2": float(r2), "first_touch": first,
        "pressed_n": list(FORCES_N), "contact_force_n": fn.tolist(), "depth_m": d.tolist(),
        "secant_n_per_m": (fn / np.maximum(d, 1e-12)).tolist(),
    }
