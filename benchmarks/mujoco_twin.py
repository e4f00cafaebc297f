"""An MJCF twin of an arm under saturated PD with desired gravity compensation (benchmarks).

The twin is built from the arm's Pinocchio model (bodies at the joint placements, the joint
frames' inertias, the payload folded into its body as Pinocchio folds it), with one
``general`` actuator per joint that *is* the saturated law at a constant set point:
force = kp ctrl + (b0 - kp q - kv q̇), ctrl = q_d, b0 = Φ_g(q_d) θ + G0(q_d), clipped to
``forcerange`` ±U. ``biastype="affine"`` is needed: without it MuJoCo ignores ``biasprm``.
Contacts and constraints are off; the integrator is MuJoCo's RK4.

Only diagonal gains and a constant set point have such a twin (a moving reference or an
estimate that changes is not an affine actuator).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from adaptive.laws import ControlLaw
from adaptive.trajectory import SetPoint
from robot import Arm

_AXES = {"RX": (1, 0, 0), "RY": (0, 1, 0), "RZ": (0, 0, 1)}


def _axis(joint: object) -> np.ndarray:
    name = joint.shortname().removeprefix("JointModel")
    if name in _AXES:
        return np.array(_AXES[name], dtype=float)
    if name == "RevoluteUnaligned":
        return np.asarray(joint.extract().axis, dtype=float)
    raise ValueError(f"no MJCF twin for a {joint.shortname()} joint (revolute joints only)")


def _f(values: object) -> str:
    return " ".join(f"{x:.17g}" for x in np.ravel(values))


def twin_xml(arm: Arm, law: ControlLaw, qd: np.ndarray, payload: float, timestep: float) -> str:
    """The MJCF text of the twin (constant set point ``qd``)."""
    bound = law.bind(arm, SetPoint(np.asarray(qd, dtype=float)))
    form = bound.form()
    if form is None or form.kind != "gravity" or "phi" not in form.matrices:
        raise ValueError("the twin needs a law of adaptive.laws at a constant set point")
    gains, phig, g0 = form.matrices, form.matrices["phi"], form.matrices["g0"]
    kp, kv = np.diag(gains["kp"]), np.diag(gains["kv"])
    if not (np.allclose(gains["kp"], np.diag(kp)) and np.allclose(gains["kv"], np.diag(kv))):
        raise ValueError("the twin needs diagonal gains")
    adaptive = bool(form.numbers.get("adaptive", 0.0))
    theta = form.numbers.get("guess", 0.0) if not adaptive else float(np.ravel(bound.z0)[0])
    if adaptive and np.any(phig):
        raise ValueError("an adaptive law whose estimate moves (g != 0) has no affine twin")
    b0 = phig[:, 0] * theta + g0
    model = arm.model
    inertias = [model.inertias[j] for j in range(model.njoints)]
    inertias[arm.payload_joint_id] = arm.payload_body_inertia(payload)
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(int(model.parents[j]), []).append(j)

    def body(j: int, indent: str) -> str:
        placement = model.jointPlacements[j]
        quat = pin.Quaternion(placement.rotation)
        inertia = inertias[j]
        full = np.asarray(inertia.inertia)
        moments = [full[0, 0], full[1, 1], full[2, 2], full[0, 1], full[0, 2], full[1, 2]]
        lines = [
            f'{indent}<body name="b{j}" pos="{_f(placement.translation)}" '
            f'quat="{_f([quat.w, quat.x, quat.y, quat.z])}">',
            f'{indent}  <joint name="j{j}" type="hinge" axis="{_f(_axis(model.joints[j]))}" '
            f'armature="{model.armature[model.joints[j].idx_v]:.17g}" damping="0"/>',
            f'{indent}  <inertial pos="{_f(inertia.lever)}" mass="{inertia.mass:.17g}" '
            f'fullinertia="{_f(moments)}"/>',
        ]
        lines += [body(c, indent + "  ") for c in children.get(j, [])]
        lines.append(f"{indent}</body>")
        return "\n".join(lines)

    actuators = "\n".join(
        f'    <general joint="j{j}" gainprm="{kp[i]:.17g}" biastype="affine" '
        f'biasprm="{b0[i]:.17g} {-kp[i]:.17g} {-kv[i]:.17g}" forcelimited="true" '
        f'forcerange="{-arm.effort_limit[i]:.17g} {arm.effort_limit[i]:.17g}"/>'
        for i, j in enumerate(range(1, model.njoints))
    )
    tree = "\n".join(body(c, "    ") for c in children.get(0, []))
    return f"""<mujoco model="{arm.name}-twin">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{timestep:.17g}" integrator="RK4" gravity="{_f(model.gravity.linear)}">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
{tree}
  </worldbody>
  <actuator>
{actuators}
  </actuator>
</mujoco>
"""


class Twin:
    """The twin as a MuJoCo model, its rollout and the check of its accelerations."""

    def __init__(self, arm: Arm, law: ControlLaw, qd: np.ndarray, payload: float, timestep: float):
        import mujoco

        self.mujoco = mujoco
        self.arm, self.law, self.qd, self.payload = arm, law, np.asarray(qd, float), payload
        self.model = mujoco.MjModel.from_xml_string(twin_xml(arm, law, qd, payload, timestep))
        self.data = mujoco.MjData(self.model)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS

    def acceleration_error(self, samples: int = 200, seed: int = 0) -> float:
        """max |q̈_MuJoCo - q̈_Pinocchio| (rad/s^2) over random states, the saturated
        demand applied to the Pinocchio model with the payload (pin.aba)."""
        mujoco, m, d = self.mujoco, self.model, self.data
        arm = self.arm
        bound = self.law.bind(arm, SetPoint(self.qd))
        c, K = bound.affine()
        pmodel = arm.model_with_payload(self.payload)
        pdata = pmodel.createData()
        rng = np.random.default_rng(seed)
        worst = 0.0
        for _ in range(samples):
            q = self.qd + rng.uniform(-1.5, 1.5, arm.nv)
            v = rng.uniform(-3.0, 3.0, arm.nv)
            x = np.concatenate((q, v, bound.z0))
            tau = np.clip(c + K @ x, -arm.effort_limit, arm.effort_limit)
            d.qpos[:], d.qvel[:], d.ctrl[:] = q, v, self.qd
            mujoco.mj_forward(m, d)
            a_pin = pin.aba(pmodel, pdata, q, v, tau)
            worst = max(worst, float(np.abs(d.qacc - a_pin).max()))
        return worst

    def initial_state(self, q0: np.ndarray) -> np.ndarray:
        mujoco, m, d = self.mujoco, self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q0
        d.qvel[:] = 0.0
        state = np.empty(mujoco.mj_stateSize(m, self.spec))
        mujoco.mj_getState(m, d, state, self.spec)
        return state

    def rollout(self, q0: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
        """(t, q) of a rollout from rest at q0, one row per MuJoCo step after t = 0."""
        from mujoco import rollout

        nstep = round(duration / self.model.opt.timestep)
        control = np.broadcast_to(self.qd, (1, nstep, self.arm.nv))
        state, _ = rollout.rollout(
            self.model, self.data, self.initial_state(q0), control, nstep=nstep
        )
        nq = self.model.nq
        return state[0, :, 0], state[0, :, 1 : 1 + nq]
