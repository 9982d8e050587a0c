"""The simulated work cell: MuJoCo physics, mink inverse kinematics at 50 Hz, position servos,
suction by weld, offscreen cameras. Implements `Robot`.

Every colour of the palette has a block in the model, shaped as the scene it was built for says
(a cube where it has no block of that colour); blocks a scene does not use wait on a shelf behind
the robot, so switching scenes with the same zones and block shapes needs no rebuild.
"""

from __future__ import annotations

import time as wallclock
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from demoplan.errors import ModelError
from demoplan.perception.camera import Frame, Intrinsics
from demoplan.robots.base import (
    GraspLost,
    Listener,
    MotionFailed,
    Pose,
    UnreachableTarget,
    Workspace,
)
from demoplan.scene.model import COLOURS, REACHABLE_X, REACHABLE_Y, Block, Scene, colour_of

if TYPE_CHECKING:
    import mink

    from demoplan.perception.perceivers import CameraPerceiver
    from demoplan.robots.render import OffscreenCamera

CONTROL_DT = 0.02
GRASP_YAW = np.deg2rad(135.0)
#: Where the cup waits between tasks: high, and beside the table so cameras see the zones.
PARK = np.array([0.45, -0.88, 1.05])
SHELF = np.array([-0.55, 0.0])


def top_down(yaw: float = GRASP_YAW) -> np.ndarray:
    """A rotation whose z axis points straight down."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


@dataclass
class Timing:
    """Where wall time went, for the real-time factor."""

    physics: float = 0.0
    ik: float = 0.0
    render: float = 0.0
    simulated: float = 0.0
    frames: int = 0
    solves: int = 0


class SimulatedCell:
    """The Baxter work cell in MuJoCo. `connect()` builds it; `with SimulatedCell(scene):`."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.timing = Timing()
        self.held: str | None = None
        self._listeners: list[Listener] = []
        self._renderers: dict[tuple[int, int], OffscreenCamera] = {}
        self._connected = False
        table = scene.table.height
        self.workspace = Workspace(
            (REACHABLE_X[0] - 0.10, REACHABLE_Y[0] - 0.20, table + 0.0),
            (REACHABLE_X[1] + 0.08, REACHABLE_Y[1] + 0.12, table + 0.45),
        )

    # -- lifecycle -----------------------------------------------------------------------

    def connect(self) -> SimulatedCell:
        import mink
        import mujoco

        from demoplan.robots import baxter

        spec = baxter.cell_spec(self.scene)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._arm_q = baxter.joint_addresses(m, baxter.RIGHT_JOINTS)
        self._arm_v = np.array([m.joint(j).dofadr[0] for j in baxter.RIGHT_JOINTS])
        self._left_q = baxter.joint_addresses(m, baxter.LEFT_JOINTS)
        self._arm_servo = np.array([m.actuator(f"{j}_servo").id for j in baxter.RIGHT_JOINTS])
        self._left_servo = np.array([m.actuator(f"{j}_servo").id for j in baxter.LEFT_JOINTS])
        self._site = m.site(baxter.SUCTION_SITE).id
        self._cup = m.body("suction_cup").id
        #: Per colour: the block's body, its free joint's address, its weld and its geom.
        self._blocks = {c: m.body(baxter.block_body(c)).id for c in COLOURS}
        self._free = {c: m.joint(f"{baxter.block_body(c)}_free").qposadr[0] for c in COLOURS}
        self._welds = {c: m.equality(baxter.weld_name(c)).id for c in COLOURS}
        self._geoms = {c: m.geom(baxter.block_body(c)).id for c in COLOURS}
        built = {b.colour: b for b in self.scene.blocks}
        self._built = {
            c: (built[c].shape, built[c].size) if c in built else (Block(c).shape, Block(c).size)
            for c in COLOURS
        }
        self._substeps = round(CONTROL_DT / m.opt.timestep)
        self._torque = m.actuator_forcerange[self._arm_servo, 1]

        ik = baxter.ik_model()
        self._ik = mink.Configuration(ik)
        self._ik_site = ik.site(baxter.SUCTION_SITE).id
        self._frame = mink.FrameTask(
            baxter.SUCTION_SITE, "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3
        )
        self._posture = mink.PostureTask(ik, cost=1e-2)
        speed = {j: (3.0 if "_w" in j else 1.5) for j in baxter.RIGHT_JOINTS}
        self._limits = [mink.ConfigurationLimit(ik), mink.VelocityLimit(ik, speed)]
        self._connected = True
        self._waiting = np.array(baxter.RIGHT_READY)
        self.reset(self.scene)
        # From now on every reset starts with the arm parked, out of the cameras' view.
        self.park()
        self._waiting = self.joint_positions()
        self.reset(self.scene)
        return self

    def close(self) -> None:
        for renderer in self._renderers.values():
            renderer.close()
        self._renderers.clear()
        self._connected = False

    def __enter__(self) -> SimulatedCell:
        return self.connect() if not self._connected else self

    def __exit__(self, *_: object) -> None:
        self.close()

    # -- state ---------------------------------------------------------------------------

    @property
    def time(self) -> float:
        return float(self.data.time)

    def reset(self, scene: Scene) -> None:
        """Arm parked, suction off, the scene's blocks on their zones (others on the shelf)."""
        import mujoco

        from demoplan.robots import baxter

        if not self.fits(scene):
            raise ModelError(
                "this cell was built for another table, zones or block shapes; build a new "
                "SimulatedCell for this layout"
            )
        self.scene = scene
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._arm_q] = self._waiting
        d.qpos[self._left_q] = baxter.LEFT_TUCKED
        d.ctrl[self._arm_servo] = self._waiting
        d.ctrl[self._left_servo] = baxter.LEFT_TUCKED
        d.eq_active[:] = 0
        self.held = None
        shelf = 0
        placed = {b.colour: b for b in scene.blocks}
        for colour in self._blocks:
            adr = self._free[colour]
            used = colour in placed
            # Blocks the scene does not use wait, invisible, on the shelf.
            m.geom_rgba[self._geoms[colour], 3] = 1.0 if used else 0.0
            yaw = 0.0
            if used:
                block = placed[colour]
                x, y = self._resting_xy(scene, block)
                z = scene.table.height + self._base(scene, block) + block.height / 2
                d.qpos[adr : adr + 3] = [x, y, z]
                yaw = np.deg2rad(block.yaw)
            else:
                d.qpos[adr : adr + 3] = [SHELF[0], SHELF[1] + 0.1 * shelf - 0.25, 0.03]
                shelf += 1
            d.qpos[adr + 3 : adr + 7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        mujoco.mj_forward(m, d)
        self._ik.update(d.qpos[self._arm_q].copy())
        self._posture.set_target(np.array(baxter.RIGHT_READY))
        self.ee_target = d.site_xpos[self._site].copy()
        self._frame.set_target(self._se3(self.ee_target))
        self.advance(0.2)  # let blocks settle on their supports

    def fits(self, scene: Scene) -> bool:
        """Whether this cell, as built, can hold the scene: the same table and zones, and each
        of its blocks of the shape and size the cell's block of that colour has."""
        return (
            scene.zones == self.scene.zones
            and scene.table == self.scene.table
            and all(self._built[b.colour] == (b.shape, b.size) for b in scene.blocks)
        )

    @staticmethod
    def _base(scene: Scene, block: Block) -> float:
        """How high above the table a block's bottom is: the heights of the stack under it."""
        base = 0.0
        while block.on is not None:
            block = scene.block(block.on)
            base += block.height
        return base

    @staticmethod
    def _resting_xy(scene: Scene, block: Block) -> tuple[float, float]:
        """A block's centre: its support's centre plus its offset, down the stack."""
        if block.on is not None:
            x, y = SimulatedCell._resting_xy(scene, scene.block(block.on))
        else:
            zone = scene.support_of(block)
            x, y = zone.x, zone.y
        return x + block.offset[0], y + block.offset[1]

    def joint_positions(self) -> np.ndarray:
        return np.array(self.data.qpos[self._arm_q])

    def ee_pose(self) -> Pose:
        return Pose(
            self.data.site_xpos[self._site].copy(),
            self.data.site_xmat[self._site].reshape(3, 3).copy(),
        )

    def block_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Positions and orientations (quaternions) of the scene's blocks: the ground truth."""
        return {
            b.name: (
                self.data.xpos[self._blocks[b.colour]].copy(),
                self.data.xquat[self._blocks[b.colour]].copy(),
            )
            for b in self.scene.blocks
        }

    # -- control -------------------------------------------------------------------------

    def add_listener(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def remove_listener(self, listener: Listener) -> None:
        self._listeners.remove(listener)

    def set_ee_target(self, position: np.ndarray) -> None:
        position = np.asarray(position, dtype=float)
        self.workspace.check(position)
        self.ee_target = position
        self._frame.set_target(self._se3(position))

    def advance(self, seconds: float) -> None:
        for _ in range(max(1, round(seconds / CONTROL_DT))):
            self._tick()

    def move_ee(
        self,
        position: np.ndarray,
        speed: float = 0.25,
        stop_on_contact: bool = False,
        holding: str | None = None,
    ) -> bool:
        """Straight line with smooth start and stop; raises `UnreachableTarget` when the arm's
        kinematics converge short of the goal and `MotionFailed` when it is held back.

        With `stop_on_contact`, a held block touching anything ends the move where it is (how a
        block is set down on whatever is below); returns whether that happened."""
        goal = np.asarray(position, dtype=float)
        self.workspace.check(goal)
        start = self.ee_target.copy()
        duration = float(np.linalg.norm(goal - start)) / speed
        t0 = self.time
        stalled_since: float | None = None
        previous = self.ee_pose().position
        while True:
            elapsed = self.time - t0
            s = min(1.0, elapsed / duration) if duration > 0 else 1.0
            self.set_ee_target(start + (s * s * (3 - 2 * s)) * (goal - start))
            self._tick()
            if holding is not None and self.held != holding:
                self.set_ee_target(self.ee_pose().position)
                raise GraspLost(
                    f"the cup let go of the {holding.replace('_', ' ')} on the way to "
                    f"({goal[0]:.3f}, {goal[1]:.3f}, {goal[2]:.3f})"
                )
            if stop_on_contact and self.held_block_touches():
                self.set_ee_target(self.ee_pose().position)
                return True
            here = self.ee_pose().position
            commanded = self._ik.data.site_xpos[self._ik_site]
            residual = float(np.linalg.norm(commanded - goal))
            lag = float(np.linalg.norm(here - commanded))
            moving = float(np.linalg.norm(here - previous)) / CONTROL_DT
            previous = here
            forces = np.abs(self.data.actuator_force[self._arm_servo])
            saturated = bool(np.any(forces >= 0.99 * self._torque))
            if (lag > 0.01 and moving < 0.01) or (saturated and lag > 0.005):
                stalled_since = self.time if stalled_since is None else stalled_since
                if self.time - stalled_since > 0.5:
                    raise MotionFailed(
                        f"the arm is stuck {lag * 1000:.0f} mm from where it should be on the way "
                        f"to ({goal[0]:.3f}, {goal[1]:.3f}, {goal[2]:.3f}): a collision or a "
                        "joint at its torque limit"
                    )
            else:
                stalled_since = None
            if elapsed >= duration:
                settled = float(np.abs(self.data.qvel[self._arm_v]).max()) < 0.02
                if residual < 0.002 and lag < 0.002 and settled:
                    return False
                if residual > 0.002 and elapsed > duration + 1.0:
                    raise UnreachableTarget(
                        f"the arm cannot reach ({goal[0]:.3f}, {goal[1]:.3f}, {goal[2]:.3f}) with "
                        f"the cup pointing down: it stops {residual * 1000:.0f} mm short"
                    )
                if elapsed > duration + 6.0:
                    raise MotionFailed(f"the arm did not settle at {goal.round(3).tolist()}")

    def put_block(
        self, name: str, x: float, y: float, z: float | None = None, settle: bool = True
    ) -> None:
        """A person's hand: set a block down at (x, y) on whatever is there, and let it settle
        (without `settle`, the physics goes on as it was: for a hand that acts while the arm is
        moving, from a control-step listener). The scene's record of where blocks started is
        not changed."""
        import mujoco

        from demoplan.robots import baxter

        block = self.scene.block(name)
        if z is None:
            heights = {b.name: b.height for b in self.scene.blocks}
            reach = (block.size + max(b.size for b in self.scene.blocks)) / 2
            others = [
                p[2] + heights[other] / 2
                for other, (p, _) in self.block_poses().items()
                if other != name and abs(p[0] - x) < reach and abs(p[1] - y) < reach
            ]
            z = max([self.scene.table.height, *others]) + block.height / 2 + 0.001
        adr = self._free[block.colour]
        self.data.qpos[adr : adr + 7] = [x, y, z, 1, 0, 0, 0]
        joint = self.model.joint(f"{baxter.block_body(block.colour)}_free").id
        self.data.qvel[self.model.jnt_dofadr[joint] :][:6] = 0
        mujoco.mj_forward(self.model, self.data)
        if settle:
            self.advance(0.3)

    def body_poses(self, names: Sequence[str]) -> list[tuple[np.ndarray, np.ndarray]]:
        """World positions and quaternions (w, x, y, z) of named bodies, for drawing them."""
        return [
            (
                self.data.xpos[self.model.body(n).id].copy(),
                self.data.xquat[self.model.body(n).id].copy(),
            )
            for n in names
        ]

    def put_stranger(self, x: float, y: float) -> str:
        """A person sets down an object the scene does not list (one of the cell's spare blocks,
        none of the scene's colours) at (x, y); returns which. The scene is not told."""
        import mujoco

        used = {b.colour for b in self.scene.blocks}
        spare = next((colour for colour in self._blocks if colour not in used), None)
        if spare is None:
            raise ModelError("every object of the cell is in the scene: there is none to add")
        shape, size = self._built[spare]
        self.model.geom_rgba[self._geoms[spare], 3] = 1.0
        adr = self._free[spare]
        z = self.scene.table.height + size * shape.height_ratio / 2 + 0.001
        self.data.qpos[adr : adr + 7] = [x, y, z, 1, 0, 0, 0]
        mujoco.mj_forward(self.model, self.data)
        self.advance(0.3)
        return Block(spare, shape=shape).name

    def held_block_touches(self) -> bool:
        """Whether the block in the cup is in contact with anything but the cup."""
        if self.held is None:
            return False
        from demoplan.robots import baxter

        block = self.model.geom(baxter.block_body(colour_of(self.held))).id
        cup = self.model.geom("cup_lip").id
        for i in range(self.data.ncon):
            pair = {int(self.data.contact[i].geom1), int(self.data.contact[i].geom2)}
            if block in pair and cup not in pair:
                return True
        return False

    def park(self) -> None:
        """Lift, then wait beside the table, out of the cameras' view of the zones."""
        up = self.ee_target.copy()
        up[2] = max(up[2], self.scene.table.height + 0.2)
        self.move_ee(up, speed=0.3)
        self.move_ee(PARK, speed=0.4)

    @property
    def suction(self) -> bool:
        return self.held is not None or self._suction_on

    _suction_on = False

    def set_suction(self, on: bool) -> str | None:
        """On: weld the block whose top face is just under the cup (none if there is none)."""
        import mujoco

        self._suction_on = on
        if not on:
            if self.held is not None:
                self.data.eq_active[self._welds[colour_of(self.held)]] = 0
            self.held = None
            return None
        if self.held is not None:
            return self.held
        cup = self.ee_pose().position
        for block in self.scene.blocks:
            body = self._blocks[block.colour]
            # The cup is on the block's top face (on a roof, its ridge), over its footprint.
            offset = cup - (self.data.xpos[body] + [0, 0, block.height / 2])
            if (
                abs(offset[0]) < block.size / 2
                and abs(offset[1]) < block.size / 2
                and -0.005 < offset[2] < 0.01
            ):
                d, m = self.data, self.model
                rotation = d.xmat[self._cup].reshape(3, 3)
                weld = self._welds[block.colour]
                inverse = np.zeros(4)
                mujoco.mju_negQuat(inverse, d.xquat[self._cup])
                relative = np.zeros(4)
                mujoco.mju_mulQuat(relative, inverse, d.xquat[body])
                m.eq_data[weld, 0:3] = 0.0
                m.eq_data[weld, 3:6] = rotation.T @ (d.xpos[body] - d.xpos[self._cup])
                m.eq_data[weld, 6:10] = relative
                d.eq_active[weld] = 1
                self.held = block.name
                return block.name
        return None

    def _tick(self) -> None:
        import mink
        import mujoco

        started = wallclock.perf_counter()
        velocity = mink.solve_ik(
            self._ik, [self._frame, self._posture], CONTROL_DT, "daqp", damping=1e-3,
            limits=self._limits,
        )  # fmt: skip
        self._ik.integrate_inplace(velocity, CONTROL_DT)
        solved = wallclock.perf_counter()
        self.data.ctrl[self._arm_servo] = self._ik.q
        mujoco.mj_step(self.model, self.data, nstep=self._substeps)
        stepped = wallclock.perf_counter()
        self.timing.ik += solved - started
        self.timing.physics += stepped - solved
        self.timing.simulated += CONTROL_DT
        self.timing.solves += 1
        for listener in self._listeners:
            listener(self)

    def _se3(self, position: np.ndarray) -> mink.SE3:
        import mink

        return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(top_down()), position)

    # -- cameras -------------------------------------------------------------------------

    def image(self, camera: str) -> np.ndarray:
        return self.render(camera)[0]

    def render(self, camera: str, depth: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB (H, W, 3) and, when asked, metric depth (H, W) along the camera axis."""
        spec = self.scene.camera(camera)
        renderer = self._renderer(spec.width, spec.height)
        started = wallclock.perf_counter()
        rgb, distance = renderer.render(self.data, self.model.camera(camera).id, depth)
        self.timing.render += wallclock.perf_counter() - started
        self.timing.frames += 1
        return rgb, distance

    def camera_perceiver(self) -> CameraPerceiver:
        """A camera perceiver on this cell's perception camera, for the scene now in the cell."""
        from demoplan.perception.perceivers import CameraPerceiver

        return CameraPerceiver(self.camera(self.scene.perception_camera), self.scene)

    def camera(self, name: str) -> SimulatedCamera:
        """One of the scene's cameras, as a source of RGB-D frames."""
        self.scene.camera(name)  # refuses an unknown name, listing the cameras
        return SimulatedCamera(self, name)

    def frame(self, camera: str) -> Frame:
        """An RGB-D frame of a named camera, with its model and current pose."""
        import mujoco

        rgb, depth = self.render(camera, depth=True)
        assert depth is not None
        cam = self.model.camera(camera).id
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)
        spec = self.scene.camera(camera)
        return Frame(
            rgb=rgb,
            depth=depth,
            intrinsics=Intrinsics(spec.width, spec.height, float(self.model.cam_fovy[cam])),
            position=self.data.cam_xpos[cam].copy(),
            rotation=self.data.cam_xmat[cam].reshape(3, 3).copy(),
        )

    def _renderer(self, width: int, height: int) -> OffscreenCamera:
        from demoplan.robots.render import OffscreenCamera

        key = (width, height)
        if key not in self._renderers:
            self._renderers[key] = OffscreenCamera(self.model, width, height)
        return self._renderers[key]


class SimulatedCamera:
    """A camera of the simulated cell behind the `Camera` interface perceivers read."""

    def __init__(self, cell: SimulatedCell, name: str) -> None:
        self.cell = cell
        self.name = name

    def read(self) -> Frame:
        return self.cell.frame(self.name)


@contextmanager
def open_cell(scene: Scene) -> Iterator[SimulatedCell]:
    cell = SimulatedCell(scene).connect()
    try:
        yield cell
    finally:
        cell.close()
