"""The MuJoCo model of the work cell: a Baxter with a suction cup on its right hand, and the
scene's table, zones, blocks and cameras. Built with MjSpec from the robosuite Baxter MJCF.

Changes to the robot file, and why:
* its torque motors become position servos (force-limited to the original torque ranges) and
  every robot body gets gravity compensation, so an IK joint target is simply tracked;
* the robot is painted grey, so no part of it looks like a coloured block to the camera;
* the torso's collision mesh is replaced by a narrow box: MuJoCo collides with the mesh's convex
  hull, which swallows the space the right elbow sweeps through and stalls the arm;
* the tucked left arm may not collide with the torso or head (it rests against them);
* a suction cup (a colliding lip and a site at its face) and a wrist camera are added to the right
  hand; each block gets an inactive weld to the cup, switched on to hold it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from demoplan.robots.assets import baxter_xml
from demoplan.scene.model import COLOURS, Block, Camera, Scene, Shape

RIGHT_JOINTS = ("right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2")
LEFT_JOINTS = tuple(j.replace("right_", "left_") for j in RIGHT_JOINTS)
#: Servo stiffness (N·m/rad) and the robot's torque limits (N·m), per joint kind.
KP = {"s0": 1500.0, "s1": 3000.0, "e0": 1000.0, "e1": 1000.0, "w0": 300.0, "w1": 300.0, "w2": 100.0}
TORQUE = {"s0": 50.0, "s1": 100.0, "e0": 50.0, "e1": 50.0, "w0": 15.0, "w1": 15.0, "w2": 15.0}
LEFT_TUCKED = (-1.0, -2.07, 3.0, 2.55, 0.0, 0.01, 0.0)
RIGHT_READY = (0.0, -0.55, 0.0, 1.25, 0.0, 0.85, 0.0)
#: Height of the robot's base frame above the floor; the table is 0.2 m below it.
ROBOT_HEIGHT = 0.95
CUP_LENGTH = 0.04
CUP_RADIUS = 0.02
SUCTION_SITE = "suction_site"
BLOCK_MASS = 0.1


def block_body(colour: str) -> str:
    return f"block_{colour}"


def weld_name(colour: str) -> str:
    return f"suction_{colour}"


def robot_spec(for_ik: bool = False) -> mujoco.MjSpec:
    """The Baxter, servoed, with its suction cup. `for_ik`: the right arm's 7 joints only."""
    xml = baxter_xml()
    spec = mujoco.MjSpec.from_file(str(xml))
    for mesh in spec.meshes:
        mesh.file = str(xml.parent / mesh.file)  # absolute: the model is built elsewhere
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    if for_ik:
        for joint in LEFT_JOINTS:
            spec.delete(spec.joint(joint))
    else:
        for joint in (*RIGHT_JOINTS, *LEFT_JOINTS):
            kind = joint.split("_")[1]
            servo = spec.add_actuator(
                name=f"{joint}_servo", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT
            )
            servo.set_to_position(kp=KP[kind], dampratio=1.0, inheritrange=True)
            servo.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            servo.forcerange = [-TORQUE[kind], TORQUE[kind]]
    for body in spec.bodies:
        if body.name != "world":
            body.gravcomp = 1.0
    # Baxter's red paint would pass for a red block in the camera: the simulated one is grey.
    for material in spec.materials:
        material.rgba = _grey(material.rgba)
    for geom in spec.geoms:
        geom.rgba = _grey(geom.rgba)
    torso_hull = spec.geom("base_link_col")
    torso_hull.contype = 0
    torso_hull.conaffinity = 0
    spec.body("torso").add_geom(
        name="torso_box", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.12, 0.11, 0.3],
        pos=[-0.05, 0, 0.3], group=3, rgba=[0.5, 0.5, 0.5, 0.2],
    )  # fmt: skip
    for part in ("upper_elbow", "lower_elbow", "upper_forearm", "lower_forearm", "wrist"):
        for other in ("torso", "collision_head_link_1", "collision_head_link_2"):
            if not for_ik:
                spec.add_exclude(bodyname1=other, bodyname2=f"left_{part}")
    _add_suction_cup(spec)
    base = spec.body("base")
    base.pos = [base.pos[0], base.pos[1], base.pos[2] + ROBOT_HEIGHT]
    return spec


def _grey(rgba: Sequence[float]) -> list[float]:
    luma = 0.3 * rgba[0] + 0.59 * rgba[1] + 0.11 * rgba[2]
    return [luma, luma, luma, rgba[3]]


def _add_suction_cup(spec: mujoco.MjSpec) -> None:
    hand = spec.body("right_hand")  # its +z axis points out of the flange
    cup = hand.add_body(name="suction_cup")
    cup.gravcomp = 1.0
    cup.add_geom(
        name="cup_stem", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.012, CUP_LENGTH / 2 - 0.005, 0], pos=[0, 0, CUP_LENGTH / 2 - 0.005],
        rgba=[0.2, 0.2, 0.2, 1], contype=0, conaffinity=0, mass=0.05,
    )  # fmt: skip
    cup.add_geom(
        name="cup_lip", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CUP_RADIUS, 0.005, 0],
        pos=[0, 0, CUP_LENGTH - 0.005], rgba=[0.1, 0.1, 0.1, 1], mass=0.02,
        contype=4, conaffinity=3, friction=[1.0, 0.005, 0.0001],
    )  # fmt: skip
    cup.add_site(name=SUCTION_SITE, pos=[0, 0, CUP_LENGTH], size=[0.006, 0, 0], group=4)
    # Beside the cup, tilted 20° towards its axis; image up is world +x at the grasp yaw.
    look = np.array([[-0.7071068, -0.7071068, 0.0], [-0.7071068, 0.7071068, 0.0], [0, 0, -1.0]])
    tilt = np.deg2rad(-20.0)
    pitch = np.array([[np.cos(tilt), 0, np.sin(tilt)], [0, 1, 0], [-np.sin(tilt), 0, np.cos(tilt)]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (pitch @ look).flatten())
    hand.add_camera(name="wrist", pos=[0.07, 0.0, CUP_LENGTH - 0.005], quat=quat, fovy=65)


def cell_spec(scene: Scene, colours: Sequence[str] = tuple(COLOURS)) -> mujoco.MjSpec:
    """The robot, the scene's table, zones and cameras, and one block of each colour (shaped and
    sized as in the scene, where it has that block; a cube otherwise). Where blocks start is set by the simulator."""
    spec = robot_spec()
    spec.modelname = "demoplan_cell"
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    # No shadows and no multisampling: offscreen frames on a CPU renderer cost ~20 ms, not ~600.
    spec.visual.quality.shadowsize = 0
    spec.visual.quality.offsamples = 0
    spec.visual.global_.offwidth = max([640, *(c.width for c in scene.cameras)])
    spec.visual.global_.offheight = max([480, *(c.height for c in scene.cameras)])
    spec.visual.map.znear = 0.002
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]
    world = spec.worldbody
    spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.3, 0.33, 0.36], rgb2=[0.25, 0.27, 0.3], width=256, height=256,
    )  # fmt: skip
    spec.add_material(name="floor", textures=["", "grid"], texrepeat=[8, 8])
    spec.add_material(name="matte", specular=0.0, shininess=0.0)
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.05], material="floor"
    )
    world.add_light(
        name="key", pos=[0.9, -0.35, 3.0], dir=[0, 0, -1], diffuse=[0.6, 0.6, 0.6], castshadow=False
    )
    world.add_geom(
        name="pedestal", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.15, (ROBOT_HEIGHT - 0.07) / 2, 0], pos=[0, 0, (ROBOT_HEIGHT - 0.07) / 2],
        rgba=[0.15, 0.15, 0.15, 1],
    )  # fmt: skip
    _add_table(spec, scene)
    blocks = {b.colour: b for b in scene.blocks}
    for colour in colours:
        _add_block(spec, scene, blocks.get(colour, Block(colour)))
    for camera in scene.cameras:
        if not camera.wrist:
            _add_camera(spec, camera)
    return spec


def _add_table(spec: mujoco.MjSpec, scene: Scene) -> None:
    table = scene.table
    (cx, cy), (hx, hy), top = table.center, table.half_size, table.height
    thick = 0.02
    body = spec.worldbody.add_body(name="table", pos=[cx, cy, top])
    # A pale, unsaturated top: block colours stand out against it in every lighting.
    body.add_geom(
        name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[hx, hy, thick], pos=[0, 0, -thick],
        rgba=[0.78, 0.76, 0.72, 1], material="matte", friction=[0.8, 0.005, 0.0001],
    )  # fmt: skip
    leg = (top - 2 * thick) / 2
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        body.add_geom(
            name=f"table_leg{i}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.025, 0.025, leg],
            pos=[sx * (hx - 0.04), sy * (hy - 0.04), -2 * thick - leg], rgba=[0.4, 0.4, 0.42, 1],
        )  # fmt: skip
    for zone in scene.zones:
        half = zone.size / 2
        spec.worldbody.add_geom(
            name=f"zone_{zone.name}", type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, 0.0005],
            pos=[zone.x, zone.y, top + 0.0005], rgba=[0.45, 0.45, 0.47, 1], contype=0,
            conaffinity=0, material="matte",
        )  # fmt: skip


def _add_block(spec: mujoco.MjSpec, scene: Scene, block: Block) -> None:
    """A block's body (named after its colour: the cell has one block of each colour), its
    geometry by shape, and an inactive weld to the cup. The body's origin is the middle of the
    block's bounding box, so its top is half its height above the origin for every shape."""
    body_name = block_body(block.colour)
    half, up = block.size / 2, block.height / 2
    body = spec.worldbody.add_body(name=body_name, pos=[0, 0, scene.table.height + up])
    body.add_freejoint(name=f"{body_name}_free")
    geom = {
        "name": body_name, "rgba": [*COLOURS[block.colour], 1.0], "mass": BLOCK_MASS,
        "friction": [0.8, 0.005, 0.0001], "condim": 4, "material": "matte",
    }  # fmt: skip
    if block.shape is Shape.DISC:
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[half, up, 0], **geom)
    elif block.shape is Shape.ROOF:
        # A triangular prism, the ridge along the body's x axis: a convex mesh of 6 vertices.
        mesh = f"{body_name}_prism"
        spec.add_mesh(
            name=mesh,
            uservert=[v for x in (-half, half) for v in (x, -half, -up, x, half, -up, x, 0.0, up)],
        )
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh, **geom)
    else:
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[half, half, up], **geom)
    weld = spec.add_equality(
        name=weld_name(block.colour), type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY, name1="suction_cup", name2=body_name,
    )  # fmt: skip
    weld.active = False
    # The default data puts the weld anchor at (0, 1, 0); start from an identity relative pose.
    data = np.zeros(len(weld.data))
    data[6] = 1.0  # relquat w
    data[10:] = 1.0  # torque scale and the parser's default for the last field
    weld.data = data
    weld.solref = [0.01, 1.0]


def _add_camera(spec: mujoco.MjSpec, camera: Camera) -> None:
    forward = np.subtract(camera.target, camera.pos)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-6:  # looking straight down: image up is +x
        right = np.array([0.0, -1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    # MuJoCo cameras look along -z with +y up.
    rotation = np.column_stack([right, up, -forward])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.flatten())
    spec.worldbody.add_camera(name=camera.name, pos=list(camera.pos), quat=quat, fovy=camera.fovy)


def ik_model() -> mujoco.MjModel:
    return robot_spec(for_ik=True).compile()


def joint_addresses(model: mujoco.MjModel, joints: Sequence[str]) -> np.ndarray:
    return np.array([model.joint(j).qposadr[0] for j in joints])


def write_xml(spec: mujoco.MjSpec, path: Path) -> None:
    path.write_text(spec.to_xml())
