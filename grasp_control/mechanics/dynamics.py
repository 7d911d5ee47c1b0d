"""Open-chain robot dynamics M(θ)θ̈ + C(θ, θ̇)θ̇ + N(θ, θ̇) = τ (Murray 1990, §3.2, eq. 3.3).

:class:`OpenChain` is a thin, validated wrapper around a Pinocchio model: Pinocchio computes
M (eq. 3.1, CRBA), the Coriolis matrix C of eq. 3.2 (for which Ṁ − 2C is skew, Theorem 3.1),
gravity, frame poses and world-aligned Jacobians. Models are built in code with Pinocchio or
read from an MJCF file with :meth:`OpenChain.from_mjcf`, which builds the Pinocchio model from
the compiled ``mujoco.MjModel`` so that masses, inertias and lengths come from one source.

Conventions: q is Pinocchio's configuration (for the hinge/slide chains read from MJCF it equals
MuJoCo's ``qpos`` of the chain's joints, ``ref`` included); twists (v, ω), linear part first;
Jacobians are ``LOCAL_WORLD_ALIGNED``: J v = (ṗ, ω) of the frame origin (or of a given point
rigidly attached to the frame) in world axes — the finger velocity used in eq. 2.18.
"""
from __future__ import annotations

import os
import numpy as np
import pinocchio as pin

from grasp_control.checks import vector

__all__ = ["OpenChain"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class OpenChain:
    """Dynamics and kinematics of a serial chain (§3.2, eqs. 3.1–3.3) backed by Pinocchio.

    Parameters
    ----------
    model : pinocchio.Model
        Copied; the chain never changes it. One ``pinocchio.Data`` is allocated here and reused
        by every call (so an ``OpenChain`` is not thread-safe; make one per thread).
    tip_frame : str, optional
        Default frame of :meth:`fk`, :meth:`jacobian`, :meth:`jacobian_dot`; if omitted, the
        last frame of the model.

    Attributes
    ----------
    nq, nv, joint_names, frame_names, tip_frame, model, gravity (3,)
    mj_qpos_adr, mj_dof_adr : index arrays into MuJoCo's ``qpos`` / ``qvel`` for the chain's
        joints when built by :meth:`from_mjcf` (``None`` for models built in code).
    """

    def __init__(self, model: pin.Model, tip_frame: str | None = None):
        if not isinstance(model, pin.Model):
            raise ValueError(f"OpenChain: model must be a pinocchio.Model, got {type(model)!r}")
        if model.nv < 1:
            raise ValueError("OpenChain: model has no degrees of freedom (nv = 0)")
        self.model = pin.Model(model)
        self.data = self.model.createData()
        self.nq, self.nv = int(self.model.nq), int(self.model.nv)
        self.joint_names = [str(n) for n in list(self.model.names)[1:]]
        self.frame_names = [str(f.name) for f in self.model.frames]
        self.gravity = np.array(self.model.gravity.linear)
        self._damping = np.array(self.model.damping, dtype=float)
        self._has_damping = bool(np.any(self._damping != 0.0))
        if tip_frame is None:
            tip_frame = self.frame_names[-1]
        self._frame_ids: dict[str, int] = {}
        self._tip_id = self._frame_id(tip_frame, "OpenChain")
        self.tip_frame = tip_frame
        self.mj_qpos_adr: np.ndarray | None = None
        self.mj_dof_adr: np.ndarray | None = None
        self._pj_key: tuple | None = None       # memo of placement_and_jacobian (last q)
        self._pj_val: tuple | None = None

    # ------------------------------------------------------------------ validation
    def _vec(self, x, n: int, fn: str, name: str) -> np.ndarray:
        return vector(x, n, f"OpenChain.{fn}", name)

    # ``check=False`` on the per-tick methods skips these when the caller has validated q and
    # v already (e.g. PlanarHand, which checks θ once at its own entry point).
    def _q(self, q, fn):
        return self._vec(q, self.nq, fn, "q")

    def _v(self, v, fn, name="v"):
        return self._vec(v, self.nv, fn, name)

    def _frame_id(self, frame, fn) -> int:
        if frame is None:
            return self._tip_id
        fid = self._frame_ids.get(frame) if isinstance(frame, str) else None
        if fid is None:
            if not isinstance(frame, str) or not self.model.existFrame(frame):
                raise ValueError(f"{fn}: unknown frame {frame!r}; known frames: {self.frame_names}")
            fid = self._frame_ids[frame] = int(self.model.getFrameId(frame))
        return fid

    # ------------------------------------------------------------------ dynamics
    def M(self, q, *, check: bool = True) -> np.ndarray:
        """Inertia matrix M(θ) (eq. 3.1), nv×nv, symmetric positive definite (Thm 3.1).

        ``pin.crba`` (includes ``model.armature`` on the diagonal), symmetrised."""
        if check:
            q = self._q(q, "M")
        M = np.array(pin.crba(self.model, self.data, q))
        M += M.T
        M *= 0.5
        return M

    def C(self, q, v, *, check: bool = True) -> np.ndarray:
        """Coriolis/centrifugal matrix C(θ, θ̇) of eq. 3.2 (``pin.computeCoriolisMatrix``);
        C θ̇ are the velocity terms of eq. 3.3 and Ṁ − 2C is skew-symmetric (Thm 3.1)."""
        if check:
            q, v = self._q(q, "C"), self._v(v, "C")
        return np.array(pin.computeCoriolisMatrix(self.model, self.data, q, v))

    def N(self, q, v=None, *, check: bool = True) -> np.ndarray:
        """N(θ, θ̇) of eq. 3.3: gravity ∂V/∂θ plus viscous joint damping ``model.damping ⊙ θ̇``.

        The damping term (MuJoCo's ``dof_damping``, i.e. −qfrc_damper) is added only when the
        model has nonzero damping and ``v`` is given; ``N(q)`` is gravity alone. Coulomb
        friction (``model.friction``, MuJoCo's frictionloss) is not part of N."""
        if check:
            q = self._q(q, "N")
        g = np.array(pin.computeGeneralizedGravity(self.model, self.data, q))
        if v is not None:
            if check:
                v = self._v(v, "N")
            if self._has_damping:
                g += self._damping * v
        return g

    def rnea(self, q, v, a) -> np.ndarray:
        """Inverse dynamics ``pin.rnea``: M a + C v + gravity (armature included, damping not)."""
        q, v, a = self._q(q, "rnea"), self._v(v, "rnea"), self._v(a, "rnea", "a")
        return np.array(pin.rnea(self.model, self.data, q, v, a))

    # ------------------------------------------------------------------ kinematics
    def fk(self, q, frame: str | None = None) -> np.ndarray:
        """Pose (4×4) of ``frame`` (default: the tip frame) in the world."""
        q = self._q(q, "fk")
        fid = self._frame_id(frame, "OpenChain.fk")
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[fid].homogeneous)

    def _point(self, point, fn):
        return None if point is None else self._vec(point, 3, fn, "point")

    def placement_and_jacobian(self, q, frame: str | None = None, *, check: bool = True
                               ) -> tuple[np.ndarray, np.ndarray]:
        """(p (3,), J (6×nv)): world position of the origin of ``frame`` (default: the tip
        frame) and its world-aligned Jacobian (ṗ, ω) = J v, from ONE ``pin.computeFrameJacobian``
        (which also places the frame). Memoised for the last (q, frame): a control tick asks for
        the contact point, J and J̇ at the same θ, and this is where those share their work.
        The returned arrays are read-only."""
        if check:
            q = self._q(q, "placement_and_jacobian")
        fid = self._frame_id(frame, "OpenChain.placement_and_jacobian")
        key = (fid, q.tobytes())
        if key != self._pj_key:
            J = np.array(pin.computeFrameJacobian(self.model, self.data, q, fid, _LWA))
            p = np.array(self.data.oMf[fid].translation)
            J.setflags(write=False)
            p.setflags(write=False)
            self._pj_key, self._pj_val = key, (p, J)
        return self._pj_val

    def jacobian(self, q, frame: str | None = None, point=None) -> np.ndarray:
        """World-aligned Jacobian (6×nv): J v = (ṗ, ω) of the origin of ``frame``, or of the
        point rigidly attached to the frame whose world position at q is ``point``
        (v_p = v_o + ω × (p − o), eq. 2.18)."""
        q = self._q(q, "jacobian")
        fid = self._frame_id(frame, "OpenChain.jacobian")
        p = self._point(point, "jacobian")
        J = np.array(pin.computeFrameJacobian(self.model, self.data, q, fid, _LWA))
        if p is not None:  # [[I, −S(r)], [0, I]] J, r = p − o (inputs already validated)
            J[:3] -= pin.skew(p - self.data.oMf[fid].translation) @ J[3:]
        return J

    def jacobian_dot(self, q, v, frame: str | None = None, point=None, *, check: bool = True) -> np.ndarray:
        """J̇(q, v) = d/dt J(q(t)) along q̇ = v for the same frame/point as :meth:`jacobian`
        (the point moves with the frame), so that the frame/point acceleration is J a + J̇ v."""
        if check:
            q, v = self._q(q, "jacobian_dot"), self._v(v, "jacobian_dot")
        fid = self._frame_id(frame, "OpenChain.jacobian_dot")
        p = self._point(point, "jacobian_dot")
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, v)
        pin.updateFramePlacement(self.model, self.data, fid)
        dJ = np.array(pin.getFrameJacobianTimeVariation(self.model, self.data, fid, _LWA))
        if p is None:
            return dJ
        # J_p = T(r) J with T(r) = [[I, −S(r)], [0, I]], r = p − o, ṙ = ω × r:
        # J̇_p = T(r) J̇ + [[0, −S(ṙ)], [0, 0]] J
        Jw = np.asarray(pin.getFrameJacobian(self.model, self.data, fid, _LWA))[3:]
        r = p - self.data.oMf[fid].translation
        rdot = pin.skew(Jw @ v) @ r
        dJ[:3] -= pin.skew(r) @ dJ[3:] + pin.skew(rdot) @ Jw
        return dJ

    # ------------------------------------------------------------------ MJCF
    @classmethod
    def from_mjcf(cls, path: str | os.PathLike, root_body: str, tip_site_or_body: str
                  ) -> "OpenChain":
        """Chain of the bodies from ``root_body`` down to ``tip_site_or_body`` in an MJCF file.

        See :meth:`from_mjmodel`."""
        import mujoco
        path = os.fspath(path)
        if not os.path.isfile(path):
            raise ValueError(f"OpenChain.from_mjcf: no such file {path!r}")
        return cls.from_mjmodel(mujoco.MjModel.from_xml_path(path), root_body, tip_site_or_body)

    @classmethod
    def from_mjmodel(cls, mj, root_body: str, tip_site_or_body: str) -> "OpenChain":
        """Build the Pinocchio model of one serial chain of a compiled ``mujoco.MjModel``.

        The chain is the path of bodies from ``root_body`` (its first moving body) to the body
        of ``tip_site_or_body`` (a site name is looked up first, then a body name). Masses,
        CoMs (``body_ipos``/``body_iquat``), principal inertias, body placements, joint
        anchors/axes/``ref`` (folded into the joint placement so q = MuJoCo qpos), ranges,
        ``dof_armature``, ``dof_damping`` and ``opt.gravity`` are copied from ``mj``. Several
        joints in one body (e.g. a planar box on slide-x, slide-y, hinge-z) become successive
        Pinocchio joints, applied in MuJoCo's order. Jointless (welded) bodies hanging off the
        path are lumped into their parent. One Pinocchio frame is added per chain body and per
        site on those bodies, named as in the MJCF.

        Raises ValueError if a name is unknown, the tip is not below ``root_body``, an
        ancestor of ``root_body`` has joints (the base must be welded to the world), a joint is
        not a hinge or slide, a joint has a spring (``stiffness`` ≠ 0), or a body hanging off
        the path has joints (the subtree would not be a serial chain). ``frictionloss`` and
        ``gravcomp`` are not represented.
        """
        import mujoco

        fn = "OpenChain.from_mjcf"
        if not isinstance(mj, mujoco.MjModel):
            raise ValueError(f"{fn}: expected a mujoco.MjModel, got {type(mj)!r}")

        def name_of(obj, i):
            return mujoco.mj_id2name(mj, obj, i)

        root = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, root_body)
        if root <= 0:
            raise ValueError(f"{fn}: unknown root_body {root_body!r} (or it is the world)")
        sid = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, tip_site_or_body)
        if sid >= 0:
            tip_body = int(mj.site_bodyid[sid])
        else:
            tip_body = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, tip_site_or_body)
            if tip_body < 0:
                raise ValueError(f"{fn}: unknown tip {tip_site_or_body!r} (neither a site nor "
                                 "a body)")
        b, path = tip_body, [tip_body]
        while b != root:
            if b == 0:
                raise ValueError(f"{fn}: tip {tip_site_or_body!r} is not in the subtree of "
                                 f"root_body {root_body!r}")
            b = int(mj.body_parentid[b])
            path.append(b)
        path.reverse()
        b = int(mj.body_parentid[root])
        while b != 0:
            if mj.body_jntnum[b] > 0:
                raise ValueError(f"{fn}: ancestor body {name_of(mujoco.mjtObj.mjOBJ_BODY, b)!r} "
                                 f"of root_body {root_body!r} has joints; the chain base must be "
                                 "welded to the world")
            b = int(mj.body_parentid[b])

        children: dict[int, list[int]] = {}
        for c in range(1, mj.nbody):
            children.setdefault(int(mj.body_parentid[c]), []).append(c)

        def quat_mat(quat):
            R = np.empty(9)
            mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
            return R.reshape(3, 3)

        def se3(quat, pos):
            return pin.SE3(quat_mat(quat), np.array(pos, dtype=float))

        # The base: the parent of root_body is welded to the world; its pose at qpos0.
        mjd = mujoco.MjData(mj)
        mujoco.mj_kinematics(mj, mjd)
        parent = int(mj.body_parentid[root])
        X = pin.SE3(mjd.xmat[parent].reshape(3, 3).copy(), mjd.xpos[parent].copy())

        model = pin.Model()
        model.name = f"{root_body}->{tip_site_or_body}"
        model.gravity = pin.Motion(np.array(mj.opt.gravity, dtype=float), np.zeros(3))
        qadr, dadr, armature, damping = [], [], [], []
        lower, upper = [], []

        def add_frame(name, jid, placement):
            if model.existFrame(name):
                raise ValueError(f"{fn}: duplicate frame name {name!r} (body and site names in "
                                 "the chain must be unique)")
            model.addFrame(pin.Frame(name, jid, placement, pin.FrameType.OP_FRAME))

        def add_body(b, jid, Xb, lump: bool):
            """Inertia, frame and sites of body b whose frame is Xb relative to joint jid."""
            if jid > 0:
                inertia = pin.Inertia(float(mj.body_mass[b]), np.zeros(3),
                                      np.diag(np.array(mj.body_inertia[b], dtype=float)))
                model.appendBodyToJoint(jid, inertia, Xb * se3(mj.body_iquat[b], mj.body_ipos[b]))
            add_frame(name_of(mujoco.mjtObj.mjOBJ_BODY, b), jid, Xb)
            for s in range(mj.nsite):
                if mj.site_bodyid[s] == b:
                    sname = name_of(mujoco.mjtObj.mjOBJ_SITE, s) or f"site{s}"
                    add_frame(sname, jid, Xb * se3(mj.site_quat[s], mj.site_pos[s]))
            if lump:
                for c in children.get(b, []):
                    add_welded(c, jid, Xb)

        def add_welded(c, jid, Xparent):
            stack = [c]
            while stack:
                s = stack.pop()
                if mj.body_jntnum[s] > 0:
                    raise ValueError(f"{fn}: body {name_of(mujoco.mjtObj.mjOBJ_BODY, s)!r} hangs "
                                     "off the root→tip path and has joints; the chain is not serial")
                stack.extend(children.get(s, []))
            add_body(c, jid, Xparent * se3(mj.body_quat[c], mj.body_pos[c]), lump=True)

        jid = 0
        on_path = set(path)
        for b in path:
            X = X * se3(mj.body_quat[b], mj.body_pos[b])
            bname = name_of(mujoco.mjtObj.mjOBJ_BODY, b)
            for k, j in enumerate(range(mj.body_jntadr[b], mj.body_jntadr[b] + mj.body_jntnum[b])):
                jtype = int(mj.jnt_type[j])
                jname = name_of(mujoco.mjtObj.mjOBJ_JOINT, j) or f"{bname}_joint{k}"
                if jtype not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                    raise ValueError(f"{fn}: joint {jname!r} is not a hinge or slide joint")
                if mj.jnt_stiffness[j] != 0.0:
                    raise ValueError(f"{fn}: joint {jname!r} has a spring (stiffness ≠ 0), which "
                                     "OpenChain does not model")
                a = np.array(mj.jnt_pos[j], dtype=float)
                e = np.array(mj.jnt_axis[j], dtype=float)
                e /= np.linalg.norm(e)
                ref = float(mj.qpos0[mj.jnt_qposadr[j]])
                hinge = jtype == int(mujoco.mjtJoint.mjJNT_HINGE)
                # MuJoCo: body ← body · T(a) · Motion(e, q − ref) · T(−a)
                shift = (pin.SE3(pin.exp3(-ref * e), np.zeros(3)) if hinge
                         else pin.SE3(np.eye(3), -ref * e))
                placement = X * pin.SE3(np.eye(3), a) * shift
                jid = model.addJoint(jid, _joint_model(e, hinge), placement, jname)
                X = pin.SE3(np.eye(3), -a)
                qadr.append(int(mj.jnt_qposadr[j]))
                dadr.append(int(mj.jnt_dofadr[j]))
                armature.append(float(mj.dof_armature[mj.jnt_dofadr[j]]))
                damping.append(float(mj.dof_damping[mj.jnt_dofadr[j]]))
                limited = bool(mj.jnt_limited[j])
                lower.append(float(mj.jnt_range[j][0]) if limited else -np.inf)
                upper.append(float(mj.jnt_range[j][1]) if limited else np.inf)
            add_body(b, jid, X, lump=False)
            for c in children.get(b, []):
                if c not in on_path:
                    add_welded(c, jid, X)
        if model.nv == 0:
            raise ValueError(f"{fn}: no joints between {root_body!r} and {tip_site_or_body!r}")
        model.armature = np.array(armature)
        model.damping = np.array(damping)
        model.lowerPositionLimit = np.array(lower)
        model.upperPositionLimit = np.array(upper)
        chain = cls(model, tip_frame=tip_site_or_body)
        chain.mj_qpos_adr = np.array(qadr, dtype=int)
        chain.mj_dof_adr = np.array(dadr, dtype=int)
        return chain


def _joint_model(e: np.ndarray, hinge: bool):
    """Pinocchio joint for unit axis e; the axis-aligned variants when e is exactly +x, +y or +z."""
    aligned = [pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ] if hinge else \
        [pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ]
    for i in range(3):
        if e[i] == 1.0 and np.all(np.delete(e, i) == 0.0):
            return aligned[i]()
    return (pin.JointModelRevoluteUnaligned(e) if hinge else pin.JointModelPrismaticUnaligned(e))
