"""Scene assembly: the T1 of ``t1.xml`` + floor + K obstacle cylinders + goal marker.

The scene is built programmatically with :class:`mujoco.MjSpec` from the same ``t1.xml`` that
the standalone model uses, compiled once per ``(num_obstacles, mount, obstacle geometry,
standing height)`` and cached; every caller gets its own copy of the compiled ``MjModel`` (so a
backend may write run-time parameters such as actuator gains without affecting others).

Moving obstacles without recompiling: each obstacle is a **mocap body** holding one cylinder.
Its world position lives in ``data.mocap_pos`` (per-``MjData`` state, the model is never
touched), and MuJoCo's collision detection uses it at the next ``mj_forward``/``mj_step``. The
goal marker is a mocap body as well (visual geoms only). Obstacles are parked far away
(``PARK_XY``) until ``set_obstacles`` places them, so unused ones never touch the robot.

Mounts (how the robot is attached to the world; a locomotion backend picks one):

* ``"planar"`` (the ``base`` backend): the T1's free joint is replaced by a planar mount at
  standing height -- slide ``base_x`` (world x), slide ``base_y`` (world y), hinge
  ``base_yaw`` (world z through the Trunk origin) -- and three body-frame velocity servos
  ``base_vx``, ``base_vy``, ``base_wz`` act on the ``imu`` site (site transmission, gear along
  the site's x, y and z-rotation axes). The site transmission's moment arms on the slide joints
  are (cos psi, sin psi) and (-sin psi, cos psi), i.e. MuJoCo rotates the body-frame velocity
  command into world x/y inside every physics
  substep. Each servo is ``general`` with ``dyntype=filterexact`` (the first-order lag, time
  constant tau), fixed gain kv and affine bias -kv * velocity:

      act_dot = (u - act) / tau,     f = clamp(kv * (act - v), -f_max, f_max)

  where u is the (slew-limited) command and v the site velocity along the axis. The floor does
  not collide (the planar robot floats at standing height, its feet must not be pushed by the
  floor), the robot geoms never collide with each other, so the only contacts are
  robot-obstacle. The 23 hinge joints and their servos are removed: the limbs are animated
  kinematically by writing the limb bodies' ``body_quat`` in the backend's private model copy
  (a rigid multi-body whose shape changes per tick), so nq = nv = 3. Gravity is disabled (the
  planar joints are horizontal and the yaw axis is vertical, so gravity does no work on the
  base), as are frictionloss and limits (no joint has them) and sensors (pose and velocity are
  read from qpos/qvel).
* ``"free"`` (the ``legged`` backend, see ``raven_gym.robot.legged``): the free-floating
  23-DoF T1 (free joint kept, trunk at the home height) with full physics:

  - options: timestep 0.002 s, Euler integrator with Euler damping disabled, solver iterations
    :data:`FREE_SOLVER_ITERATIONS`, line-search iterations :data:`FREE_LS_ITERATIONS`;
  - joints: armature :data:`FREE_ARMATURE` kg m^2 and frictionloss :data:`FREE_FRICTIONLOSS`
    N m on all 23 hinges, damping :data:`FREE_JOINT_DAMPING` (N m s/rad: head, shoulders,
    elbows 2; waist, hips, knees, ankles 3);
  - actuators: position servos tau = kp (ctrl - q), kp = :data:`FREE_JOINT_KP` (N m/rad), no kv
    (the damping is the joint's), ctrlrange = joint range, force clamped to the joint's
    ``actuatorfrcrange`` (``constants.JOINT_FORCE_LIMITS``);
  - contacts: four foot spheres per foot (radius 0.01 m at (+-0.1015, +-0.04, -0.02) in the foot
    frame, :data:`FOOT_SPHERE_POS`) are the only geoms that touch the floor (plane, friction
    0.6, condim 3, priority 1 so its friction is used); every robot collision geom (trunk box,
    head sphere, arm / forearm / thigh / shank cylinders, foot boxes, foot spheres) collides
    with the obstacle cylinders; robot geoms never collide with one another. Bits: robot geoms
    contype 2 / conaffinity 1, foot spheres conaffinity 1 | 4, floor contype 4 / conaffinity 0,
    obstacles contype 1 / conaffinity 2 (a pair collides when ``ct_a & ca_b or ct_b & ca_a``);
  - sensors of ``t1.xml`` (framequat, gyro, accelerometer at ``imu``) plus a velocimeter
    ``local-linvel`` at ``imu`` (body-frame linear velocity).
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import mujoco
import numpy as np

from raven_gym._validation import require_choice, require_int, require_positive
from raven_gym.config import LocomotionConfig
from raven_gym.robot import constants as c

#: How the robot is attached to the world: ``"planar"`` (slide x, slide y, hinge yaw at
#: standing height) or ``"free"`` (the free joint of ``t1.xml``, colliding floor).
SCENE_MOUNTS = ("planar", "free")

_DEFAULTS = LocomotionConfig()
PARK_XY = (-100.0, 0.0)  # m; parked obstacle k sits at PARK_XY + (0, 3 k)
GOAL_DISC_RADIUS = 0.2  # m
GOAL_ARROW_LENGTH = 0.35  # m

# --- full physics of the "free" mount -------------------------------------------------------
FREE_SOLVER_ITERATIONS = 3  # the walking policy's training settings
FREE_LS_ITERATIONS = 5
FREE_ARMATURE = 0.005  # kg m^2, every hinge
FREE_FRICTIONLOSS = 0.1  # N m, every hinge
# Position-servo stiffness kp [N m/rad] and joint damping [N m s/rad], constants.JOINT_NAMES order.
FREE_JOINT_KP: tuple[float, ...] = (
    20.0, 20.0,
    20.0, 20.0, 20.0, 20.0,
    20.0, 20.0, 20.0, 20.0,
    50.0,
    30.0, 30.0, 30.0, 30.0, 10.0, 10.0,
    30.0, 30.0, 30.0, 30.0, 10.0, 10.0,
)  # fmt: skip
FREE_JOINT_DAMPING: tuple[float, ...] = (2.0,) * 10 + (3.0,) * 13
FOOT_SPHERE_RADIUS = 0.01  # m
# Foot-sphere centres in the foot-link frame [m] (bottoms at z = -0.03, the sole).
FOOT_SPHERE_POS: tuple[tuple[float, float, float], ...] = (
    (0.1015, 0.04, -0.02),
    (0.1015, -0.04, -0.02),
    (-0.1015, 0.04, -0.02),
    (-0.1015, -0.04, -0.02),
)
FLOOR_FRICTION = 0.6
FLOOR_CONTYPE = 4  # free mount: the floor only touches geoms with conaffinity bit 4
VELOCIMETER_SENSOR = "local-linvel"


def foot_sphere_name(foot: str, i: int) -> str:
    """Name of foot sphere ``i`` (0..3) on ``foot`` (``"left"`` or ``"right"``)."""
    return f"{foot}_foot_sphere_{i}"




@dataclasses.dataclass(frozen=True)
class SceneIds:
    """Integer ids and addresses resolved once from names (see ``constants``).

    Attributes:
        trunk_body: body id of ``Trunk``.
        imu_site: site id of ``imu``.
        joint_qpos: (23,) qpos addresses of the hinge joints in ``JOINT_NAMES`` order
            (legged; empty in the base scene, whose limbs have no joints).
        joint_dof: (23,) dof addresses of the same joints (legged; base: empty).
        joint_actuators: (23,) actuator ids of the joint position servos (legged; base: empty).
        joint_range: (23, 2) joint ranges [rad] (``constants.JOINT_RANGES``).
        joint_bodies: (23,) body id moved by each joint (``constants.JOINT_BODIES``).
        base_qpos: (3,) qpos addresses of ``base_x, base_y, base_yaw`` (base backend; else empty).
        base_dof: (3,) dof addresses of the planar joints (base backend; else empty).
        base_actuators: (3,) actuator ids of ``base_vx, base_vy, base_wz`` (base; else empty).
        root_qpos: qpos address of the free joint (legged backend; -1 otherwise).
        root_dof: dof address of the free joint (legged backend; -1 otherwise).
        obstacle_mocap: (K,) mocap indices of the obstacle bodies.
        obstacle_geoms: (K,) geom ids of the obstacle cylinders.
        goal_mocap: mocap index of the goal marker.
        robot_geoms: geom ids of the robot's collision geoms (contype != 0).
        floor_geom: geom id of the floor.
    """

    trunk_body: int
    imu_site: int
    joint_qpos: np.ndarray
    joint_dof: np.ndarray
    joint_actuators: np.ndarray
    joint_range: np.ndarray
    joint_bodies: np.ndarray
    base_qpos: np.ndarray
    base_dof: np.ndarray
    base_actuators: np.ndarray
    root_qpos: int
    root_dof: int
    obstacle_mocap: np.ndarray
    obstacle_geoms: np.ndarray
    goal_mocap: int
    robot_geoms: np.ndarray
    floor_geom: int


@dataclasses.dataclass(frozen=True)
class Scene:
    """A compiled scene (own ``MjModel`` copy) with its ids resolved.

    Attributes:
        model: the compiled model (a private copy; safe to modify run-time parameters).
        ids: resolved ids and addresses.
        num_obstacles: K.
        mount: ``"planar"`` or ``"free"``.
        obstacle_radius: cylinder radius [m].
        obstacle_height: cylinder height [m].
        standing_height: Trunk-origin height [m] (planar mount height, or initial height).
    """

    model: mujoco.MjModel
    ids: SceneIds
    num_obstacles: int
    mount: str
    obstacle_radius: float
    obstacle_height: float
    standing_height: float


def _check_scene_args(
    num_obstacles: int,
    mount: str,
    obstacle_radius: float,
    obstacle_height: float,
    standing_height: float,
) -> tuple[int, float, float, float]:
    """Validated ``(K, radius, height, standing height)`` of :func:`build_scene` arguments."""
    k = require_int("num_obstacles", num_obstacles, minimum=0)
    require_choice("mount", mount, SCENE_MOUNTS)
    return (
        k,
        require_positive("obstacle_radius", obstacle_radius),
        require_positive("obstacle_height", obstacle_height),
        require_positive("standing_height", standing_height),
    )


def build_scene(
    num_obstacles: int,
    mount: str = "planar",
    *,
    obstacle_radius: float = _DEFAULTS.obstacle_radius,
    obstacle_height: float = _DEFAULTS.obstacle_height,
    standing_height: float = _DEFAULTS.standing_height,
) -> Scene:
    """Return the scene for ``num_obstacles`` obstacles and ``mount`` (compiled once, cached).

    Defaults are those of :class:`~raven_gym.config.LocomotionConfig`.

    Args:
        num_obstacles: K >= 0 obstacle cylinders.
        mount: ``"planar"`` (planar mount) or ``"free"`` (free joint + colliding floor).
        obstacle_radius: physical cylinder radius [m] (> 0).
        obstacle_height: cylinder height [m] (> 0).
        standing_height: Trunk-origin height above the floor [m] (> 0).

    Returns:
        A :class:`Scene` holding a fresh copy of the cached compiled model.

    Raises:
        ValueError: on a bad argument (the message names it and shows the value).
    """
    k, radius, height, z0 = _check_scene_args(
        num_obstacles, mount, obstacle_radius, obstacle_height, standing_height
    )
    cached = _compiled(k, mount, radius, height, z0)
    model = copy.deepcopy(cached)
    return Scene(
        model=model,
        ids=resolve_ids(model, k),
        num_obstacles=k,
        mount=mount,
        obstacle_radius=radius,
        obstacle_height=height,
        standing_height=z0,
    )


def clear_scene_cache() -> None:
    """Drop the compiled-model cache (tests use it to count compilations)."""
    _compiled.cache_clear()


def scene_cache_info() -> functools._CacheInfo:
    """``functools.lru_cache`` statistics of the compiled-model cache."""
    return _compiled.cache_info()


def scene_spec(
    num_obstacles: int,
    mount: str = "planar",
    *,
    obstacle_radius: float = _DEFAULTS.obstacle_radius,
    obstacle_height: float = _DEFAULTS.obstacle_height,
    standing_height: float = _DEFAULTS.standing_height,
) -> mujoco.MjSpec:
    """Build (without compiling) the ``MjSpec`` of the scene; arguments as :func:`build_scene`."""
    k, radius, height, z0 = _check_scene_args(
        num_obstacles, mount, obstacle_radius, obstacle_height, standing_height
    )

    spec = mujoco.MjSpec.from_file(str(c.T1_XML))
    spec.modelname = f"t1_scene_{mount}_k{k}"
    _add_world(spec, mount)
    _add_obstacles(spec, k, radius, height)
    _add_goal(spec)
    if mount == "planar":
        _mount_planar(spec, z0)
    else:
        _mount_free(spec, z0)
    return spec


@functools.lru_cache(maxsize=32)
def _compiled(
    num_obstacles: int, mount: str, radius: float, height: float, z0: float
) -> mujoco.MjModel:
    return scene_spec(
        num_obstacles,
        mount,
        obstacle_radius=radius,
        obstacle_height=height,
        standing_height=z0,
    ).compile()


# ---------------------------------------------------------------------------------------------
# spec building blocks
# ---------------------------------------------------------------------------------------------


def _add_world(spec: mujoco.MjSpec, mount: str) -> None:
    """Floor with a checker texture, two lights, a soft headlight; no skybox."""
    spec.visual.headlight.ambient = [0.35, 0.35, 0.38]
    spec.visual.headlight.diffuse = [0.55, 0.55, 0.55]
    spec.visual.headlight.specular = [0.05, 0.05, 0.05]
    spec.add_texture(
        name="floor_grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        mark=mujoco.mjtMark.mjMARK_EDGE,
        rgb1=[0.30, 0.34, 0.38],
        rgb2=[0.24, 0.27, 0.31],
        markrgb=[0.55, 0.58, 0.62],
        width=300,
        height=300,
    )
    floor_mat = spec.add_material(name="floor", texrepeat=[1.0, 1.0], texuniform=True,
                                  reflectance=0.15)
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "floor_grid"
    spec.add_material(name="obstacle", rgba=[0.78, 0.30, 0.25, 1.0], specular=0.3,
                      shininess=0.3)
    spec.add_material(name="goal", rgba=[0.15, 0.75, 0.35, 0.7], emission=0.2)

    world = spec.worldbody
    floor = world.add_geom(
        name=c.FLOOR_GEOM,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],  # infinite plane; 0.05 m is the rendering grid spacing
        material="floor",
        # planar: the floor touches nothing (feet must not be pushed)
        contype=0,
        conaffinity=0,
        condim=3,
        friction=[FLOOR_FRICTION, 0.01, 0.005],
        group=0,
    )
    if mount == "free":
        # Only the foot spheres (conaffinity bit 4) touch the floor, as in the walking policy's
        # training; priority 1 makes the contact use the floor's friction, not the max.
        floor.contype = FLOOR_CONTYPE
        floor.priority = 1
    world.add_light(
        name="sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[0.0, 0.0, 6.0],
        dir=[0.3, 0.2, -1.0],
        diffuse=[0.6, 0.6, 0.6],
        specular=[0.2, 0.2, 0.2],
        castshadow=True,
    )
    world.add_light(
        name="fill",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[0.0, 0.0, 6.0],
        dir=[-0.4, -0.3, -1.0],
        diffuse=[0.25, 0.25, 0.28],
        specular=[0.0, 0.0, 0.0],
        castshadow=False,
    )


def _add_obstacles(spec: mujoco.MjSpec, k: int, radius: float, height: float) -> None:
    for i in range(k):
        body = spec.worldbody.add_body(
            name=c.obstacle_body_name(i),
            mocap=True,
            pos=[PARK_XY[0], PARK_XY[1] + 3.0 * i, 0.0],
        )
        body.add_geom(
            name=c.obstacle_geom_name(i),
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[radius, 0.5 * height, 0.0],
            pos=[0.0, 0.0, 0.5 * height],  # body origin on the floor, cylinder stands on it
            material="obstacle",
            contype=c.WORLD_CONTYPE,
            conaffinity=c.WORLD_CONAFFINITY,
            condim=3,
            group=0,
            density=0.0,  # mocap bodies are kinematic; no mass in the model totals
        )


def _add_goal(spec: mujoco.MjSpec) -> None:
    body = spec.worldbody.add_body(name=c.GOAL_BODY, mocap=True, pos=[0.0, 0.0, 0.0])
    visual = {"contype": 0, "conaffinity": 0, "group": 0, "material": "goal", "density": 0.0}
    body.add_geom(
        name="goal_disc",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[GOAL_DISC_RADIUS, 0.002, 0.0],
        pos=[0.0, 0.0, 0.003],
        **visual,
    )
    # Arrow along the goal heading (body +x): shaft box + head box rotated 45 deg.
    half = 0.5 * GOAL_ARROW_LENGTH
    body.add_geom(
        name="goal_arrow_shaft",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half, 0.02, 0.004],
        pos=[half, 0.0, 0.008],
        **visual,
    )
    body.add_geom(
        name="goal_arrow_head",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.05, 0.05, 0.004],
        pos=[GOAL_ARROW_LENGTH, 0.0, 0.008],
        quat=[np.cos(np.pi / 8), 0.0, 0.0, np.sin(np.pi / 8)],
        **visual,
    )


def _mount_planar(spec: mujoco.MjSpec, z0: float) -> None:
    """Replace Trunk's free joint by slide x, slide y, hinge yaw and add the base servos."""
    trunk = spec.body(c.ROOT_BODY)
    spec.delete(spec.joint(c.ROOT_JOINT))
    trunk.pos = [0.0, 0.0, z0]
    trunk.quat = [1.0, 0.0, 0.0, 0.0]
    # Joints are created in the Trunk frame, before the limb joints, so qpos/dof 0..2 are the base.
    axes = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    types = (mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_SLIDE, mujoco.mjtJoint.mjJNT_HINGE)
    for name, axis, jtype in zip(c.BASE_JOINT_NAMES, axes, types):
        joint = trunk.add_joint(name=name, type=jtype, axis=axis, pos=[0.0, 0.0, 0.0])
        joint.armature = 0.0
        joint.frictionloss = 0.0
        joint.damping = [0.0, 0.0, 0.0]
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE

    # The limbs are animated kinematically: the 23 hinge joints and their servos are removed, so
    # the robot is one rigid multi-body whose limb poses the backend writes into its private
    # model's body_quat every tick. The base servos then see the whole mass (31.6 kg, I_z of the
    # current pose) and the substep costs a 3-dof system instead of a 26-dof one.
    for act in list(spec.actuators):
        spec.delete(act)
    for name in c.JOINT_NAMES:
        spec.delete(spec.joint(name))

    gears = ([1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1])
    # Defaults of LocomotionConfig; BaseLocomotion writes its own config into its model copy.
    servos = zip(c.BASE_ACTUATOR_NAMES, gears, _DEFAULTS.tau, _DEFAULTS.kv, _DEFAULTS.force_max)
    for name, gear, tau, kv, fmax in servos:
        act = spec.add_actuator(
            name=name,
            trntype=mujoco.mjtTrn.mjTRN_SITE,
            target=c.IMU_SITE,
            gear=[float(g) for g in gear],
        )
        act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        act.dynprm = _prm(tau)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.gainprm = _prm(kv)
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        act.biasprm = _prm(0.0, 0.0, -kv)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-fmax, fmax]

    key = spec.key(c.HOME_KEYFRAME)
    key.qpos = [0.0, 0.0, 0.0]
    key.ctrl = [0.0, 0.0, 0.0]

    opt = spec.option
    opt.disableflags |= (
        mujoco.mjtDisableBit.mjDSBL_GRAVITY
        | mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS
        | mujoco.mjtDisableBit.mjDSBL_LIMIT
        | mujoco.mjtDisableBit.mjDSBL_SENSOR
    )


def _mount_free(spec: mujoco.MjSpec, z0: float) -> None:
    """Full physics of the free-floating T1: options, joints, servos, foot spheres, sensors."""
    trunk = spec.body(c.ROOT_BODY)
    trunk.pos = [0.0, 0.0, z0]
    key = spec.key(c.HOME_KEYFRAME)
    qpos = list(key.qpos)
    qpos[2] = z0
    key.qpos = qpos

    opt = spec.option
    opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    opt.iterations = FREE_SOLVER_ITERATIONS
    opt.ls_iterations = FREE_LS_ITERATIONS

    for name, kp, damping in zip(c.JOINT_NAMES, FREE_JOINT_KP, FREE_JOINT_DAMPING):
        joint = spec.joint(name)
        joint.armature = FREE_ARMATURE
        joint.frictionloss = FREE_FRICTIONLOSS
        joint.damping = [damping, 0.0, 0.0]
        act = spec.actuator(name)
        act.gainprm = _prm(kp)
        act.biasprm = _prm(0.0, -kp, 0.0)  # no kv: the servo's damping is the joint's

    for foot, body_name in zip(("left", "right"), c.FEET_BODIES):
        body = spec.body(body_name)
        for i, pos in enumerate(FOOT_SPHERE_POS):
            body.add_geom(
                name=foot_sphere_name(foot, i),
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[FOOT_SPHERE_RADIUS, 0.0, 0.0],
                pos=list(pos),
                contype=c.ROBOT_CONTYPE,
                conaffinity=c.ROBOT_CONAFFINITY | FLOOR_CONTYPE,
                condim=3,
                group=1,
                density=0.0,  # contact points only; the foot's inertial is unchanged
                material="t1_black",
            )

    spec.add_sensor(
        name=VELOCIMETER_SENSOR,
        type=mujoco.mjtSensor.mjSENS_VELOCIMETER,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        objname=c.IMU_SITE,
    )


def _prm(*values: float) -> list[float]:
    """Pad a parameter vector to MuJoCo's mjNGAIN/mjNBIAS/mjNDYN = 10 entries."""
    out = [0.0] * 10
    out[: len(values)] = [float(v) for v in values]
    return out


# ---------------------------------------------------------------------------------------------
# ids
# ---------------------------------------------------------------------------------------------


def resolve_ids(model: mujoco.MjModel, num_obstacles: int) -> SceneIds:
    """Resolve every name the backends use to integer ids/addresses (raises on a missing name)."""

    def _id(obj: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(model, obj, name)
        if i < 0:
            raise ValueError(f"scene model has no {obj.name} named {name!r}")
        return int(i)

    def _opt_id(obj: mujoco.mjtObj, name: str) -> int:
        return int(mujoco.mj_name2id(model, obj, name))

    jnt = mujoco.mjtObj.mjOBJ_JOINT
    body = mujoco.mjtObj.mjOBJ_BODY
    # The base scene has no hinge joints (limbs animated through body_quat); legged has all 23.
    joint_ids = np.array(
        [j for j in (_opt_id(jnt, n) for n in c.JOINT_NAMES) if j >= 0], dtype=np.intp
    )
    joint_bodies = np.array([_id(body, n) for n in c.JOINT_BODIES], dtype=np.intp)
    act = mujoco.mjtObj.mjOBJ_ACTUATOR
    joint_act = [_opt_id(act, n) for n in c.ACTUATOR_NAMES]
    # The base scene has no joint servos (limbs are kinematic); the legged scene has all 23.
    act_ids = np.array([a for a in joint_act if a >= 0], dtype=np.intp)
    base_j = [_opt_id(jnt, n) for n in c.BASE_JOINT_NAMES]
    if all(j >= 0 for j in base_j):
        base_qpos = np.array([model.jnt_qposadr[j] for j in base_j], dtype=np.intp)
        base_dof = np.array([model.jnt_dofadr[j] for j in base_j], dtype=np.intp)
        base_act = np.array(
            [_id(mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in c.BASE_ACTUATOR_NAMES], dtype=np.intp
        )
    else:
        base_qpos = base_dof = base_act = np.zeros(0, dtype=np.intp)
    root = _opt_id(jnt, c.ROOT_JOINT)

    obstacle_mocap = np.array(
        [model.body_mocapid[_id(body, c.obstacle_body_name(i))] for i in range(num_obstacles)],
        dtype=np.intp,
    )
    obstacle_geoms = np.array(
        [_id(mujoco.mjtObj.mjOBJ_GEOM, c.obstacle_geom_name(i)) for i in range(num_obstacles)],
        dtype=np.intp,
    )
    trunk = _id(body, c.ROOT_BODY)
    # Robot collision geoms: every colliding geom whose body lies in the Trunk subtree.
    in_robot = np.zeros(model.nbody, dtype=bool)
    for b in range(model.nbody):
        r = b
        while r > 0 and r != trunk:
            r = int(model.body_parentid[r])
        in_robot[b] = r == trunk
    colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    robot_geoms = np.flatnonzero(in_robot[model.geom_bodyid] & colliding).astype(np.intp)
    for arr in (joint_ids, act_ids, base_qpos, base_dof, base_act, obstacle_mocap, obstacle_geoms,
                robot_geoms, joint_bodies):
        arr.setflags(write=False)
    joint_range = np.array(c.JOINT_RANGES, dtype=np.float64)
    joint_range.setflags(write=False)
    joint_qpos = model.jnt_qposadr[joint_ids].astype(np.intp)
    joint_dof = model.jnt_dofadr[joint_ids].astype(np.intp)
    joint_qpos.setflags(write=False)
    joint_dof.setflags(write=False)
    return SceneIds(
        trunk_body=trunk,
        imu_site=_id(mujoco.mjtObj.mjOBJ_SITE, c.IMU_SITE),
        joint_qpos=joint_qpos,
        joint_dof=joint_dof,
        joint_actuators=act_ids,
        joint_range=joint_range,
        joint_bodies=joint_bodies,
        base_qpos=base_qpos,
        base_dof=base_dof,
        base_actuators=base_act,
        root_qpos=int(model.jnt_qposadr[root]) if root >= 0 else -1,
        root_dof=int(model.jnt_dofadr[root]) if root >= 0 else -1,
        obstacle_mocap=obstacle_mocap,
        obstacle_geoms=obstacle_geoms,
        goal_mocap=int(model.body_mocapid[_id(body, c.GOAL_BODY)]),
        robot_geoms=robot_geoms,
        floor_geom=_id(mujoco.mjtObj.mjOBJ_GEOM, c.FLOOR_GEOM),
    )


__all__ = [
    "FLOOR_CONTYPE",
    "FLOOR_FRICTION",
    "FOOT_SPHERE_POS",
    "FOOT_SPHERE_RADIUS",
    "FREE_ARMATURE",
    "FREE_FRICTIONLOSS",
    "FREE_JOINT_DAMPING",
    "FREE_JOINT_KP",
    "FREE_LS_ITERATIONS",
    "FREE_SOLVER_ITERATIONS",
    "PARK_XY",
    "SCENE_MOUNTS",
    "VELOCIMETER_SENSOR",
    "Scene",
    "SceneIds",
    "build_scene",
    "clear_scene_cache",
    "foot_sphere_name",
    "resolve_ids",
    "scene_cache_info",
    "scene_spec",
]
