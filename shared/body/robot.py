"""The MuJoCo model of the humanoid upper body with the Meka-A2-like LEFT arm.

``build_mjcf`` writes the MJCF from the facts in ``shared.arm`` (no number of the arm is copied
here); ``load_model`` compiles it. World frame = the chest (robot) frame: x forward, y left,
z up, gravity along -z. Units: metres, radians, kilograms, seconds, newton-metres.

Named elements (the Sim and the tests rely on them):
  joints     arm.JOINTS (7 hinges, limited; J5, J6 held at 0)
  actuators  ``pos_<joint>`` for J0..J4, then ``vel_<joint>`` for J0..J4, then ``pos_<joint>``
             for J5, J6: the ctrl vector is [q_cmd (5), qd_cmd (5), wrist (2)], so a command
             row [q_cmd, qd_cmd] maps onto ctrl[:10] as it is.
  sites      ``hand`` (end effector, arm.HAND_OFFSET in the last wrist body), ``head``
             (head camera frame, arm.head_rotation())
  camera     ``head_cam`` (looks along the head frame's +x)
  mocap      body ``target`` with a sphere marker
  obstacles  with a scene (``shared.body.scene``): static world geoms ``obstacle_<i>`` in request
             order, class ``obstacle``

Contacts: without a scene nothing collides and collision detection is off (as the kinematic
reaching task needs). With a scene, only arm-obstacle pairs collide: the arm's geoms have
contype 2 / conaffinity 0, the obstacles contype 0 / conaffinity 2, everything else 0 / 0, so
the arm never collides with itself, the torso or the floor, nor obstacles with each other.

What is not a fact of the arm and was chosen here (kinematics do not depend on it): link radii,
centres of mass (on the segments), joint damping and armature, torso and head shapes.
"""

from __future__ import annotations

import numpy as np

from functools import lru_cache

from reach.shared.body import arm
from reach.shared.body.scene import Box, Capsule, Scene, Sphere
from reach.shared.config import RobotConf

# Actuator order in ctrl (see the module docstring).
N_J = arm.N_ACTIVE
POS_ACT = tuple(f"pos_{j}" for j in arm.JOINTS[:N_J])
VEL_ACT = tuple(f"vel_{j}" for j in arm.JOINTS[:N_J])
WRIST_ACT = tuple(f"pos_{j}" for j in arm.JOINTS[N_J:])
ACTUATORS = POS_ACT + VEL_ACT + WRIST_ACT

# Chosen, not measured: reflected rotor inertia (kg m^2) and viscous friction (N m s/rad) per
# joint. Modest values: they steady the integration but leave tracking to the actuators.
ARMATURE = (0.05, 0.05, 0.02, 0.02, 0.005, 0.005, 0.005)
DAMPING = (0.5, 0.5, 0.3, 0.3, 0.05, 0.1, 0.1)
# Capsule radii of the segments (m), for looks and inertia only.
_R_UPPER, _R_FORE, _R_JOINT = 0.045, 0.035, 0.05
# The hand (palm and fingers as one box): its centre this far out from the wrist flange along the
# hand offset, its half sizes (m: across the palm's thickness, across its width, along the hand offset).
PALM_CENTRE_M = 0.0624  # H2R3 payload centre of mass 0.0624 m out from the flange [E]
PALM_HALF_M = (0.02, 0.045, 0.05)
LINK_RADII_M = (_R_UPPER, _R_FORE)  # the upper arm's and the forearm's largest capsule radius
FLOOR_Z = -1.0  # m below the chest frame origin
# Names of the arm's geoms (the links J0..J6 and the hand payload), in body order.
ARM_GEOMS = ("shoulder_g", "upper_arm_g", "upper_arm_roll_g", "forearm_g", "forearm_roll_g", "wrist_pitch_g",
             "wrist_yaw_g", "palm_g")
# contype/conaffinity bits of the scene's collision filter (see the module docstring).
_ARM_BIT = 2


def _v(x: np.ndarray | tuple | list) -> str:
    """Vector -> MJCF attribute text, with enough digits to keep kinematics exact to ~1e-12."""
    return " ".join(f"{float(c):.12g}" for c in np.asarray(x, dtype=float).ravel())


def _fromto(a: np.ndarray, b: np.ndarray) -> str:
    return _v(np.concatenate([np.asarray(a, float), np.asarray(b, float)]))


def _arm_bodies(forearm_scale: float = 1.0) -> str:
    """The nested bodies of the left arm, J0 outermost. Each body's frame is its joint's frame.

    Geometry follows the chain: the upper arm spans J1 -> J2 (J2 sits at elbow height), the
    forearm spans J3 -> J4 (J4 sits at the wrist; ``forearm_scale`` lengthens it, robot.forearm_scale).
    The roll links' masses (J2, J4 children: the motor housings) sit on their roll axis, up the
    segment, so the mass stays where it is.
    """
    o, ax, m = arm.origins(forearm_scale), arm.AXES, arm.MASSES
    z0 = np.zeros(3)
    upper_mid = -0.5 * np.array([0.0, 0.0, o[2][2]])  # half way up the upper arm, on J2's axis
    fore_mid = -0.5 * np.array([0.0, 0.0, o[4][2]])  # half way up the forearm, on J4's axis
    hand_dir = arm.HAND_OFFSET / np.linalg.norm(arm.HAND_OFFSET)
    palm_c = PALM_CENTRE_M * hand_dir
    # (geom xml, per body); each body: name, joint index.
    geoms = [
        f'<geom name="shoulder_g" type="sphere" size="{_R_JOINT}" mass="{m[0]}" class="arm"/>',
        f'<geom name="upper_arm_g" type="capsule" fromto="{_fromto(z0, o[2])}" size="{_v(_R_UPPER * 0.8)}" '
        f'mass="{m[1]}" class="arm"/>',
        f'<geom name="upper_arm_roll_g" type="capsule" fromto="{_fromto(upper_mid, z0)}" size="{_R_UPPER}" '
        f'mass="{m[2]}" class="arm"/>',
        f'<geom name="forearm_g" type="capsule" fromto="{_fromto(z0, o[4])}" size="{_v(_R_FORE * 0.8)}" '
        f'mass="{m[3]}" class="arm"/>',
        f'<geom name="forearm_roll_g" type="capsule" fromto="{_fromto(fore_mid, z0)}" size="{_R_FORE}" '
        f'mass="{m[4]}" class="arm"/>',
        f'<geom name="wrist_pitch_g" type="sphere" size="0.03" mass="{m[5]}" class="arm"/>',
        f'<geom name="wrist_yaw_g" type="sphere" size="0.028" mass="{m[6]}" class="arm"/>',
    ]
    names = ("shoulder_pitch_link", "shoulder_roll_link", "upper_arm_roll_link", "elbow_link",
             "forearm_roll_link", "wrist_pitch_link", "wrist_yaw_link")
    lo, hi = arm.LIMITS[:, 0], arm.LIMITS[:, 1]
    opened: list[str] = []
    for i, name in enumerate(names):
        joint = (f'<joint name="{arm.JOINTS[i]}" type="hinge" axis="{_v(ax[i])}" limited="true" '
                 f'range="{lo[i]:.12g} {hi[i]:.12g}" damping="{DAMPING[i]}" armature="{ARMATURE[i]}" '
                 f'actuatorfrcrange="{-arm.EFFORT[i]:.12g} {arm.EFFORT[i]:.12g}" actuatorgravcomp="true"/>')
        # gravcomp=1: the real Meka arms run with gravity compensation in the controller; with
        # actuatorgravcomp the compensating torque counts against the joint's effort limit.
        opened.append(f'<body name="{name}" pos="{_v(o[i])}" gravcomp="1">{joint}{geoms[i]}')
    # Last wrist body: the hand site and the hand (palm + fingers) as one payload body.
    opened.append(
        f'<site name="hand" pos="{_v(arm.HAND_OFFSET)}" size="0.012" rgba="1 0.3 0.1 1"/>'
        f'<body name="palm" gravcomp="1">'
        f'<geom name="palm_g" type="box" pos="{_v(palm_c)}" size="{_v(np.asarray(PALM_HALF_M))}" '
        f'zaxis="{_v(hand_dir)}" mass="{arm.HAND_MASS}" class="arm"/></body>')
    return "".join(opened) + "</body>" * len(names)


def _right_arm(forearm_scale: float = 1.0) -> str:
    """A static right arm (no joints) hanging at q = 0: the left arm's chain mirrored in y (grown alike)."""
    mirror = np.array([1.0, -1.0, 1.0])
    o = arm.origins(forearm_scale) * mirror
    shoulder = o[0]
    elbow = shoulder + o[1] + o[2] + o[3]
    wrist = elbow + o[4]
    hand = wrist + o[5] + o[6] + arm.HAND_OFFSET * mirror
    return (
        '<body name="right_arm">'
        f'<geom type="sphere" pos="{_v(shoulder)}" size="{_R_JOINT}" class="static"/>'
        f'<geom type="capsule" fromto="{_fromto(shoulder, elbow)}" size="{_R_UPPER}" class="static"/>'
        f'<geom type="capsule" fromto="{_fromto(elbow, wrist)}" size="{_R_FORE}" class="static"/>'
        f'<geom type="capsule" fromto="{_fromto(wrist, hand)}" size="0.03" class="static"/>'
        '</body>'
    )


def _head() -> str:
    """Head body in the head camera frame (x optical axis, y left, z up-ish), site and camera.

    A MuJoCo camera looks along its own -z with +y up in the image: so camera x = -head y
    (image right), camera y = head z, camera -z = head x.
    """
    R = arm.head_rotation()  # columns: head x, y, z in the chest frame
    return (
        f'<body name="head" pos="{_v(arm.HEAD_POS)}" xyaxes="{_v(R[:, 0])} {_v(R[:, 1])}">'
        '<site name="head" size="0.01" rgba="0 0.6 1 1"/>'
        '<camera name="head_cam" xyaxes="0 -1 0 0 0 1" fovy="70"/>'
        '<geom type="ellipsoid" pos="-0.06 0 0.02" size="0.09 0.08 0.1" class="static"/>'
        '</body>'
    )


def _obstacle_geoms(scene: Scene) -> str:
    """Static world geoms ``obstacle_<i>`` for the scene's obstacles (chest frame = world frame)."""
    out = []
    for i, o in enumerate(scene.obstacles):
        name = f'name="obstacle_{i}" class="obstacle"'
        if isinstance(o, Box):
            out.append(f'<geom {name} type="box" pos="{_v(o.centre)}" size="{_v(o.half_size)}"/>')
        elif isinstance(o, Sphere):
            out.append(f'<geom {name} type="sphere" pos="{_v(o.centre)}" size="{_v(o.radius)}"/>')
        elif isinstance(o, Capsule):
            if np.allclose(o.start, o.end):  # MuJoCo refuses a zero-length fromto: it is a sphere
                out.append(f'<geom {name} type="sphere" pos="{_v(o.start)}" size="{_v(o.radius)}"/>')
            else:
                out.append(f'<geom {name} type="capsule" fromto="{_fromto(o.start, o.end)}" size="{_v(o.radius)}"/>')
        else:  # pragma: no cover (Scene only holds the three kinds)
            raise TypeError(f"unknown obstacle {o!r}")
    return "".join(out)


def build_mjcf(robot: RobotConf, scene: Scene | None = None) -> str:
    """MJCF text of the whole scene for the given physics step and gains, with the scene's
    obstacles (None or an empty scene: exactly the text of the arm alone)."""
    if len(robot.kp) != N_J or len(robot.kv) != N_J:
        raise ValueError(f"robot.kp and robot.kv need {N_J} gains each")
    shoulder_l = arm.ORIGINS[0]
    neck_top = arm.HEAD_POS - np.array([0.06, 0.0, 0.08])
    actuators = []
    for i in range(N_J):
        fr = f'forcerange="{-arm.EFFORT[i]:.12g} {arm.EFFORT[i]:.12g}"'
        actuators.append(f'<position name="{POS_ACT[i]}" joint="{arm.JOINTS[i]}" kp="{robot.kp[i]:.12g}" {fr}/>')
    for i in range(N_J):
        fr = f'forcerange="{-arm.EFFORT[i]:.12g} {arm.EFFORT[i]:.12g}"'
        actuators.append(f'<velocity name="{VEL_ACT[i]}" joint="{arm.JOINTS[i]}" kv="{robot.kv[i]:.12g}" {fr}/>')
    for k, i in enumerate(range(N_J, len(arm.JOINTS))):
        fr = f'forcerange="{-arm.EFFORT[i]:.12g} {arm.EFFORT[i]:.12g}"'
        # The wrist is held at 0 by a stiff position servo (damped by its joint damping).
        actuators.append(f'<position name="{WRIST_ACT[k]}" joint="{arm.JOINTS[i]}" kp="{robot.wrist_kp:.12g}" '
                         f'kv="{0.1 * robot.wrist_kp:.12g}" {fr}/>')
    if scene:
        flags = "    <!-- Obstacles: arm-obstacle pairs collide, nothing else (see the module docstring). -->"
        arm_bits = f' contype="{_ARM_BIT}" conaffinity="0"'
        obstacle_class = (f'\n    <default class="obstacle"><geom contype="0" conaffinity="{_ARM_BIT}" '
                          'rgba="0.85 0.3 0.25 0.7"/></default>')
        obstacles = _obstacle_geoms(scene) + "\n    "
    else:
        flags = """    <!-- No geom collides (contype/conaffinity 0), so skip collision detection altogether:
         about 11 % faster a step. A scene with obstacles re-enables it. -->
    <flag contact="disable"/>"""
        arm_bits = obstacle_class = obstacles = ""
    return f"""<mujoco model="reach_meka_left_arm">
  <compiler angle="radian" autolimits="true" inertiafromgeom="true"/>
  <option timestep="{robot.timestep:.12g}" integrator="implicitfast" gravity="0 0 -9.81">
{flags}
  </option>
  <visual><global offwidth="640" offheight="480"/></visual>
  <default>
    <!-- Kinematic reaching: nothing collides (arm vs. torso, arm vs. itself). -->
    <geom contype="0" conaffinity="0"/>
    <default class="arm"><geom rgba="0.75 0.75 0.8 1"{arm_bits}/></default>
    <default class="static"><geom rgba="0.45 0.47 0.5 1" mass="0"/></default>{obstacle_class}
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.3 0.35 0.4" rgb2="0.25 0.28 0.32" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0.5 0.5 1.5" dir="-0.3 -0.3 -1" directional="true"/>
    <geom name="floor" type="plane" pos="0 0 {FLOOR_Z}" size="2 2 0.05" material="grid"/>
    <body name="torso">
      <geom name="chest" type="box" pos="-0.03 0 0.1" size="0.1 {abs(shoulder_l[1]) - 0.04:.6g} 0.17" class="static"/>
      <geom name="abdomen" type="capsule" fromto="-0.03 0 -0.07 -0.03 0 -0.25" size="0.09" class="static"/>
      <geom name="pelvis" type="box" pos="-0.03 0 -0.32" size="0.09 0.15 0.07" class="static"/>
      <geom name="neck" type="capsule" fromto="-0.03 0 0.27 {_v(neck_top)}" size="0.035" class="static"/>
      {_head()}
      {_right_arm(robot.forearm_scale)}
      <!-- The left arm. gravcomp="1" on its bodies: the real Meka arms run with gravity
           compensation in their controller; actuatorgravcomp routes it through the actuators,
           so it counts against each joint's effort limit (actuatorfrcrange). -->
      {_arm_bodies(robot.forearm_scale)}
    </body>
    {obstacles}<body name="target" mocap="true" pos="0.4 0.2 0.1">
      <geom name="target_g" type="sphere" size="0.015" rgba="0.1 0.9 0.2 0.6" class="static"/>
    </body>
  </worldbody>
  <actuator>
    {chr(10).join('    ' + a for a in actuators).strip()}
  </actuator>
</mujoco>
"""


def load_model(robot: RobotConf, scene: Scene | None = None) -> "mujoco.MjModel":  # noqa: F821
    """Compile ``build_mjcf(robot, scene)`` into a new MjModel (the caller may change it)."""
    import mujoco  # lazy: keep it out of import paths that do not simulate

    return mujoco.MjModel.from_xml_string(build_mjcf(robot, scene))


@lru_cache(maxsize=32)
def _compiled(xml: str) -> "mujoco.MjModel":  # noqa: F821
    import mujoco

    return mujoco.MjModel.from_xml_string(xml)


def shared_model(robot: RobotConf, scene: Scene | None = None) -> "mujoco.MjModel":  # noqa: F821
    """The compiled model of (robot, scene), cached by its MJCF text: a repeated scene costs no
    compile (~18 ms each otherwise). Shared between callers: read it, never change it."""
    return _compiled(build_mjcf(robot, scene))
