"""A robot profile's arm in MuJoCo, from the plan the launcher writes: the URDF (loaded by
MuJoCo's own importer, fixed links kept), a site at the profile's tool frame with a small
sphere for contact, the object as a static MuJoCo box with MuJoCo's contact (friction on), one
motor per joint of the chain that the position servo drives, and gravity as the profile says:
`off` (the PR2's counterbalance) sets MuJoCo's gravity to zero; `compensated` keeps it and
compensates every link exactly with MuJoCo's `gravcomp`. The servo is MuJoCo's position
actuator with the profile's `Kq` and `Kd`: the arm's `ctrl` is the commanded joints."""
import os
import re

import mujoco
import numpy as np

# the tool's contact sphere, m: small, so the contact point is close to the tool point
TOOL_RADIUS = 0.01
# the hold of a joint outside the chain: N/m or N·m/rad, and its damping
HOLD_KP, HOLD_KV = 2000.0, 50.0


def rpy_quat(rpy):
    """URDF roll-pitch-yaw (fixed axes x, y, z) as a MuJoCo quaternion (w, x, y, z)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r / 2), np.sin(r / 2), np.cos(p / 2), np.sin(p / 2), np.cos(y / 2), np.sin(y / 2)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])


def frame_quat(x_axis):
    """A rotation whose x axis is `x_axis` (unit)."""
    x = np.asarray(x_axis, dtype=float) / np.linalg.norm(x_axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(x[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    y = np.cross(helper, x)
    y /= np.linalg.norm(y)
    z = np.cross(x, y)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, y, z]).reshape(9))
    return q


def package_share(urdf):
    """Where the `package://` paths of a URDF are: the `share/` of an installed package that
    has them (PyPI `example-robot-data` installs under `cmeel.prefix/share`)."""
    import site
    import sys

    first = re.search(r'package://([^"\']+)', urdf).group(1)
    for base in site.getsitepackages() + sys.path:
        for share in (os.path.join(base, "cmeel.prefix", "share"), os.path.join(base, "share")):
            if os.path.exists(os.path.join(share, first)):
                return share
    raise SystemExit(f"sim-mujoco: the URDF names package://{first}, found in no installed package (pip install example-robot-data)")


class Arm:
    """The compiled model and the indices the loop uses."""

    def __init__(self, plan):
        urdf = open(plan["urdf"]).read()
        # MuJoCo's URDF options: keep the fixed links (the tool frame is one), no visuals
        opts = '<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="true" strippath="false"/></mujoco>'
        urdf = re.sub(r"(<robot\b[^>]*>)", r"\1" + opts, urdf, count=1)
        if "package://" in urdf:
            urdf = urdf.replace("package://", package_share(urdf) + "/")
        spec = mujoco.MjSpec.from_string(urdf)
        spec.option.timestep = 1.0 / plan["physics_hz"]
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        compensated = plan["gravity"] == "compensated"
        spec.option.gravity = [0.0, 0.0, -9.81] if compensated else [0.0, 0.0, 0.0]
        for b in spec.bodies:
            if b.name != "world" and compensated:
                b.gravcomp = 1.0
        # the robot's own geoms touch the object, not each other
        for g in spec.geoms:
            g.contype, g.conaffinity = 1, 0
        tip = spec.body(plan["tip_link"])
        if tip is None:
            raise SystemExit(f"sim-mujoco: the URDF has no link '{plan['tip_link']}' (the profile's tip_link)")
        tool = plan["tool"]
        tip.add_site(name="tool", pos=tool["xyz"], quat=rpy_quat(tool["rpy"]))
        tip.add_geom(
            name="tool_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[TOOL_RADIUS, 0, 0], pos=tool["xyz"],
            contype=1, conaffinity=0, mass=1e-6, friction=[plan["contact"]["friction"], 0.005, 0.0001],
        )
        self.object = plan.get("object")
        if self.object:
            o = self.object
            n = np.asarray(o["normal"], dtype=float)
            n /= np.linalg.norm(n)
            half = 0.2
            # the face at the plane, less the sphere's radius: the tool point touches where the
            # half-space would have begun
            centre = np.asarray(o["point"]) - n * (TOOL_RADIUS + half)
            base = spec.body(plan["base_link"])
            body = (base or spec.worldbody).add_body(name="object", pos=centre, quat=frame_quat(n))
            # a block, its face `face` wide and high (m) about the contact point: what a tool meets
            # on a table, not a wall an arm's wrist runs into first (the Panda's at its rest pose is
            # 3.4 cm nearer the object than its tool)
            w, h = plan["contact"]["face_m"]
            body.add_geom(
                name="object_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, w / 2, h / 2],
                contype=0, conaffinity=1, friction=[plan["contact"]["friction"], 0.005, 0.0001],
                solref=plan["contact"]["solref"], solimp=plan["contact"]["solimp"],
            )
        self.joints = plan["joints"]
        # the position servo as MuJoCo's own position actuator, τ = Kq (ctrl − q) − Kd q̇ within the
        # effort limits: its velocity term is integrated implicitly (implicitfast), as sim-arm's D
        # term is; computed outside the integrator, Kd = 15 on the Panda's wrist rang at 500 Hz
        for k, j in enumerate(self.joints):
            kq, kd, e = plan["kq"][k], plan["kd"][k], plan["effort_limit"][k]
            spec.add_actuator(
                name=f"servo_{j}", target=j, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                gainprm=[kq] + [0] * 9, biasprm=[0.0, -kq, -kd] + [0] * 7, biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                forcelimited=True, forcerange=[-e, e],
            )
        # the joints outside the chain (the Panda's fingers) held where they start, stiffly, as
        # their own controller (the gripper's) would hold them
        chain = set(self.joints)
        for j in spec.joints:
            if j.name and j.name not in chain:
                spec.add_actuator(
                    name=f"hold_{j.name}", target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                    gainprm=[HOLD_KP] + [0] * 9, biasprm=[0.0, -HOLD_KP, -HOLD_KV] + [0] * 7,
                    biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                )
        self.m = spec.compile()
        self.d = mujoco.MjData(self.m)
        m = self.m
        self.qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in self.joints])
        self.vadr = np.array([m.jnt_dofadr[m.joint(j).id] for j in self.joints])
        self.site = m.site("tool").id
        self.tip = m.body(plan["tip_link"]).id
        self.base = m.body(plan["base_link"]).id if plan["base_link"] in [m.body(i).name for i in range(m.nbody)] else 0
        self.tool_geom = m.geom("tool_geom").id
        self.object_geom = m.geom("object_geom").id if self.object else -1
        self.robot_geoms = {i for i in range(m.ngeom) if i != self.object_geom}

    def gap(self):
        """The smallest signed distance from any of the robot's geoms to the object's (m), and
        the robot geom that has it."""
        if self.object_geom < 0:
            return None, None
        best = (np.inf, None)
        for g in self.robot_geoms:
            dist = mujoco.mj_geomDistance(self.m, self.d, g, self.object_geom, 1.0, None)
            best = min(best, (dist, g), key=lambda x: x[0])
        return best

    def set_q(self, q):
        self.d.qpos[self.qadr] = q
        self.d.qvel[:] = 0.0
        mujoco.mj_forward(self.m, self.d)

    def q(self):
        return self.d.qpos[self.qadr].copy()

    def qd(self):
        return self.d.qvel[self.vadr].copy()

    def base_frame(self):
        """The base link's rotation and position in MuJoCo's world."""
        return self.d.xmat[self.base].reshape(3, 3), self.d.xpos[self.base]

    def tool(self):
        """The tool's position, rotation, linear and angular velocity, in the base frame."""
        rb, pb = self.base_frame()
        p = rb.T @ (self.d.site_xpos[self.site] - pb)
        r = rb.T @ self.d.site_xmat[self.site].reshape(3, 3)
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.m, self.d, mujoco.mjtObj.mjOBJ_SITE, self.site, vel, 0)
        return p, r, rb.T @ vel[3:], rb.T @ vel[:3]

    def contact_wrench(self):
        """The object's force and moment on the robot about the tool point (base frame), and the
        largest penetration (m), from MuJoCo's contacts."""
        f_tot, m_tot, depth = np.zeros(3), np.zeros(3), 0.0
        rb, pb = self.base_frame()
        p_tool = self.d.site_xpos[self.site]
        f6 = np.zeros(6)
        for i in range(self.d.ncon):
            c = self.d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if self.object_geom not in (g1, g2):
                continue
            mujoco.mj_contactForce(self.m, self.d, i, f6)
            frame = c.frame.reshape(3, 3)
            # the force geom1 exerts on geom2, along the normal from geom1 to geom2
            f = frame.T @ f6[:3]
            f_on_robot = f if g2 != self.object_geom else -f
            f_tot += f_on_robot
            m_tot += np.cross(c.pos - p_tool, f_on_robot)
            depth = max(depth, -c.dist)
        return rb.T @ f_tot, rb.T @ m_tot, depth

    def kinetic(self):
        res = np.zeros(self.m.nv)
        mujoco.mj_mulM(self.m, self.d, res, self.d.qvel)
        return 0.5 * float(self.d.qvel @ res)
