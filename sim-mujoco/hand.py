"""The operator's hand on a MuJoCo arm: a spring-damper pulling the tool toward a scripted
target, as the scenario's script says (`sim-arm`'s `HandMotion`: circles, hold, a constant
force, or a live target held at its offset), with the release windows in which the hand lets go
and the regrasp from where the tool rests. Written from the script's definition (docs/method.md,
the plan's `hand` table); the arm's simulator is MuJoCo here, not `sim-arm`."""
import math

import mujoco
import numpy as np

REGRASP_S = 4.0


def smoothstep(x, span):
    if span <= 0.0:
        return 1.0 if x >= 0.0 else 0.0
    s = min(max(x / span, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def rotation_vector(r):
    """The rotation vector (axis times angle, the angle in [0, pi]) of a 3x3 rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=float).reshape(9))
    if q[0] < 0.0:
        q = -q
    n = np.linalg.norm(q[1:])
    if n < 1e-12:
        return 2.0 * q[1:]
    return q[1:] / n * 2.0 * math.atan2(n, q[0])


class Hand:
    def __init__(self, spec, anchor_p, anchor_r):
        g = spec["grasp"]
        self.k_lin, self.d_lin, self.k_rot, self.d_rot = g["k_lin"], g["d_lin"], g["k_rot"], g["d_rot"]
        self.motion = spec["motion"]
        self.releases = [tuple(w) for w in spec.get("releases", [])]
        self.regrasped = [None] * len(self.releases)
        self.anchor_p = np.array(anchor_p, dtype=float)
        self.anchor_r = np.array(anchor_r, dtype=float)

    def position(self, t):
        m = self.motion
        kind = m["kind"]
        if kind == "circles":
            rho = m["radius"] * smoothstep(t, m["ramp_s"])
            ph = 2.0 * math.pi * t / m["period_s"]
            c = np.array(m["shift"]) * smoothstep(t - m["shift_at_s"], m["shift_ramp_s"])
            return self.anchor_p + c + np.array([rho * math.cos(ph), rho * math.sin(ph), 0.0])
        if kind in ("hold", "live"):
            return self.anchor_p + np.array(m["offset"])
        return self.anchor_p.copy()

    def released(self, t):
        return any(off <= t < on for off, on in self.releases)

    def target(self, t):
        script = self.position(t)
        for i in range(len(self.releases) - 1, -1, -1):
            off, on = self.releases[i]
            if t >= off:
                p = self.regrasped[i]
                return script if p is None else p + (script - p) * smoothstep(t - on, REGRASP_S)
        return script

    def wrench(self, t, p, r, v, w):
        """Force and moment on the tool (base frame) at time t, tool at p with rotation r,
        moving at v (linear) and w (angular)."""
        if self.released(t):
            return np.zeros(3), np.zeros(3)
        for i in range(len(self.releases) - 1, -1, -1):
            if t >= self.releases[i][1]:
                if self.regrasped[i] is None:
                    self.regrasped[i] = p.copy()
                break
        m = self.motion
        if m["kind"] == "force":
            return np.array(m["force"]) * smoothstep(t, m["ramp_s"]), np.zeros(3)
        h = 1e-4
        target = self.target(t)
        v_target = (self.target(t + h) - self.target(t - h)) / (2.0 * h)
        f = (target - p) * self.k_lin + (v_target - v) * self.d_lin
        mo = rotation_vector(self.anchor_r @ r.T) * self.k_rot - w * self.d_rot
        return f, mo
