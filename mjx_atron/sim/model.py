"""Morphology -> MuJoCo model: dome hemispheres, rigid clusters as bodies, one motor a module."""

from __future__ import annotations

import dataclasses
import math
from functools import cache, cached_property
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

from mjx_atron.sim.morphology import Morphology
from mjx_atron.sim.presets import DEFAULT_PRESET, PRESETS, PhysicsPreset
from mjx_atron.sim.self_collision import contact_pairs

# The module (shared/reference/atron-and-ussr.md).
HEMISPHERE_MASS = 0.4  # kg
DOME_RADIUS = 0.0577  # m, base radius of the 24-gon dome
DOME_HEIGHT = 0.042  # m, along the module axis
DOME_SIDES = 24
MOTOR_SPEED = 2 * math.pi / 6  # rad/s, one turn in 6 s unloaded
MOTOR_TORQUE = 3.0  # N m
MOTOR_KV = 10.0  # N m s/rad, the default servo gain (a preset's motor_kv): full torque at 0.3 rad/s
GRAVITY = 9.82
FRICTION = 1.0
RUBBER_SCALE, RUBBER_FREE_SCALE = 1.05, 0.95  # "wheel..." modules: north x1.05, south x0.95
SPAWN_CLEARANCE = 0.002  # m between the lowest vertex and the floor at t = 0
MESHES = {1.0: "dome", RUBBER_SCALE: "dome_rubber", RUBBER_FREE_SCALE: "dome_small"}

NORTH, SOUTH = 0, 1
COLORS = {
    (NORTH, True): "0.16 0.42 0.85 1",
    (SOUTH, True): "0.90 0.32 0.20 1",
    (NORTH, False): "0.55 0.55 0.58 1",
    (SOUTH, False): "0.72 0.72 0.74 1",
}


DOME_RINGS = {
    # shape: (latitude in degrees, polygon sides) of each ring below the apex
    "dome": ((0.0, DOME_SIDES), (35.0, 16), (65.0, 8)),
    "dome-coarse": ((0.0, 12), (45.0, 6)),
}
COLLISION_SHAPES = ("dome", "dome-coarse", "sphere")
# "sphere": the sphere whose cap is the dome (through the rim and the apex), centred behind the
# base; it bulges past the base plane, so it is only a stand-in to measure against.
CAP_RADIUS = (DOME_RADIUS**2 + DOME_HEIGHT**2) / (2 * DOME_HEIGHT)


def dome_vertices(scale: float = 1.0, shape: str = "dome") -> np.ndarray:
    """The flattened dome of one hemisphere: base on z = 0, apex at +DOME_HEIGHT.

    Rings of an elliptical profile (radius DOME_RADIUS, height DOME_HEIGHT). "dome" is the 2008
    mesh's 24-gon: the rim, a 16-gon at 35 deg, an 8-gon at 65 deg and the apex, 49 vertices (MJX
    advises <= 64); "dome-coarse" a 12-gon rim, a 6-gon at 45 deg and the apex, 19 vertices.
    """
    verts = []
    for lat_deg, sides in DOME_RINGS[shape]:
        lat = math.radians(lat_deg)
        r, z = DOME_RADIUS * math.cos(lat), DOME_HEIGHT * math.sin(lat)
        for k in range(sides):
            phi = 2 * math.pi * (k + 0.5 * (lat_deg > 0)) / sides
            verts.append((r * math.cos(phi), r * math.sin(phi), z))
    verts.append((0.0, 0.0, DOME_HEIGHT))
    return np.asarray(verts) * scale


def rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix taking +z onto a unit lattice direction."""
    d = np.asarray(direction, float)
    z = np.array([0.0, 0.0, 1.0])
    if np.allclose(d, z):
        return np.eye(3)
    if np.allclose(d, -z):
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(z, d)
    axis /= np.linalg.norm(axis)
    angle = math.acos(np.clip(d @ z, -1, 1))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def _quat(mat: np.ndarray) -> str:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, float).reshape(-1))
    return " ".join(f"{v:.9g}" for v in q)


def _vec(v) -> str:
    return " ".join(f"{x:.9g}" for x in v)


def hemisphere_scale(morph: Morphology, i: int, side: int) -> float:
    if morph.modules[i].name.lower().startswith("wheel"):
        return RUBBER_SCALE if side == NORTH else RUBBER_FREE_SCALE
    return 1.0


def hemisphere_direction(morph: Morphology, i: int, side: int) -> np.ndarray:
    """Outward direction of a hemisphere: north at -axis, south at +axis."""
    axis = morph.modules[i].axis_vector
    return -axis if side == NORTH else axis


def spawn_height(morph: Morphology, collision: str = "dome") -> float:
    """Height to lift the as-assembled robot so its lowest point is just above the floor."""
    lowest = math.inf
    for i, module in enumerate(morph.modules):
        for side in (NORTH, SOUTH):
            rot = rotation_z_to(hemisphere_direction(morph, i, side))
            scale = hemisphere_scale(morph, i, side)
            if collision == "sphere":
                centre = module.position + rot @ np.array(
                    [0, 0, (DOME_HEIGHT - CAP_RADIUS) * scale]
                )
                low = centre[2] - CAP_RADIUS * scale
            else:
                shape = collision if collision in DOME_RINGS else "dome"
                low = (dome_vertices(scale, shape) @ rot.T + module.position)[:, 2].min()
            lowest = min(lowest, low)
    return SPAWN_CLEARANCE - lowest


def hemisphere_profile(morph: Morphology, i: int, side: int, collision: str = "dome"):
    """Points (t, r) whose convex hull with their feet (t, 0) holds hemisphere (i, side)'s dome
    through module i's axis: t along the axis vector from the module's centre, r from the axis
    (self_collision.contact_pairs).
    """
    verts = dome_vertices(hemisphere_scale(morph, i, side), collision)
    outward = 1.0 if side == SOUTH else -1.0
    return np.stack([outward * verts[:, 2], np.hypot(verts[:, 0], verts[:, 1])], 1)


@cache
def _self_contacts(morph: Morphology, collision: str) -> tuple[tuple[int, int], ...]:
    hemispheres = range(2 * morph.n_modules)
    profiles = [hemisphere_profile(morph, h // 2, h % 2, collision) for h in hemispheres]
    return tuple(contact_pairs(morph, profiles))


def self_contact_pairs(morph: Morphology, collision: str = "dome") -> tuple[tuple[int, int], ...]:
    """The hemisphere pairs (h = 2 i + side) that collide in the model of a robot with
    self_collision on: those that can reach each other as the joints turn (self_collision.py);
    none where it is off. Computed once per robot and collision shape in a process.
    """
    if not morph.self_collision:
        return ()
    if collision not in DOME_RINGS:
        raise ValueError(
            f"self-collision needs a dome shape ({', '.join(DOME_RINGS)}), not {collision!r}: the "
            "sphere stand-in bulges past its base, into its neighbours as assembled"
        )
    return _self_contacts(morph, collision)


def contact_xml(morph: Morphology, collision: str = "dome", prefix: str = "") -> list[str]:
    """The <pair> lines of a robot's self-collisions (none where self_collision is off), with the
    hemispheres' own contact settings (condim 3, the floor's friction).
    """
    tags = ("north", "south")
    name = lambda h: f"{prefix}{morph.modules[h // 2].name}/{tags[h % 2]}"  # noqa: E731
    return [
        f'    <pair geom1="{name(g)}" geom2="{name(h)}" condim="3" '
        f'friction="{FRICTION} {FRICTION} 0.005 0.0001 0.0001"/>'
        for g, h in self_contact_pairs(morph, collision)
    ]


def build_mjcf(morph: Morphology, preset: PhysicsPreset, collision: str = "dome") -> str:
    """The MJCF text of a robot on a flat floor (with its self-collisions, where asked for)."""
    bodies, actuators = robot_xml(morph, collision, kv=preset.motor_kv)
    return mjcf_document(morph.name, preset, collision, bodies, actuators,
                         contacts=contact_xml(morph, collision))  # fmt: skip


def build_packed_mjcf(morphs: list[Morphology], preset: PhysicsPreset, collision: str = "dome"):
    """The MJCF text of several robots in one world (see packed.py), robot r's names prefixed
    with PACK_PREFIX.format(r). Hemispheres collide with the floor and, in a robot with
    self_collision on, with its own hemispheres that can reach them, never with another
    robot's: each stands where it would stand alone. The mass matrix is dense: MJX would pick
    its sparse path at nv >= 60, which is slower on a GPU at these sizes.
    """
    bodies, actuators, contacts = [], [], []
    for r, morph in enumerate(morphs):
        b, a = robot_xml(morph, collision, PACK_PREFIX.format(r), kv=preset.motor_kv)
        bodies += b
        actuators += a
        contacts += contact_xml(morph, collision, PACK_PREFIX.format(r))
    name = "+".join(m.name for m in morphs)
    return mjcf_document(name, preset, collision, bodies, actuators, jacobian="dense",
                         contacts=contacts)  # fmt: skip


PACK_PREFIX = "r{}/"


def robot_xml(morph: Morphology, collision: str = "dome", prefix: str = "", kv: float = MOTOR_KV):
    """(worldbody lines, actuator lines) of one robot, every name prefixed with `prefix`; its
    motors are velocity servos of gain kv.
    """
    if collision not in COLLISION_SHAPES:
        raise ValueError(f"unknown collision shape {collision!r}; choose from {COLLISION_SHAPES}")
    tree = morph.kinematic_tree()
    n_bodies = len(tree.parent)
    lift = np.array([0.0, 0.0, spawn_height(morph, collision)])
    members = [[] for _ in range(n_bodies)]
    for h, b in enumerate(tree.body_of_hemisphere):
        members[b].append((h // 2, h % 2))
    origin = np.zeros((n_bodies, 3))
    for b in range(n_bodies):
        if tree.parent[b] < 0:
            origin[b] = np.mean([morph.modules[i].position for i, _ in members[b]], axis=0) + lift
        else:
            origin[b] = morph.modules[tree.joint_module[b]].position + lift
    children = [[] for _ in range(n_bodies)]
    for b in range(n_bodies):
        if tree.parent[b] >= 0:
            children[tree.parent[b]].append(b)

    def body_xml(b: int, indent: str) -> list[str]:
        parent = tree.parent[b]
        rel = origin[b] - (origin[parent] if parent >= 0 else 0.0)
        lines = [f'{indent}<body name="{prefix}body{b}" pos="{_vec(rel)}">']
        inner = indent + "  "
        if parent < 0:
            lines.append(f'{inner}<freejoint name="{prefix}root"/>')
        else:
            i = tree.joint_module[b]
            module = morph.modules[i]
            # The joint angle is always the south hemisphere's turn about +axis relative to north.
            sign = 1.0 if tree.joint_child_side[b] == SOUTH else -1.0
            lines.append(
                f'{inner}<joint name="{prefix}{module.name}" type="hinge" pos="0 0 0" '
                f'axis="{_vec(sign * module.axis_vector)}"/>'
            )
        for i, side in members[b]:
            module = morph.modules[i]
            rot = rotation_z_to(hemisphere_direction(morph, i, side))
            pos = module.position + lift - origin[b]
            scale = hemisphere_scale(morph, i, side)
            tag = "north" if side == NORTH else "south"
            rgba = COLORS[(side, not module.disabled)]
            if collision == "sphere":
                centre = pos + rot @ np.array([0.0, 0.0, (DOME_HEIGHT - CAP_RADIUS) * scale])
                shape = f'type="sphere" size="{CAP_RADIUS * scale:.9g}" pos="{_vec(centre)}"'
            else:
                shape = f'mesh="{MESHES[scale]}" pos="{_vec(pos)}" quat="{_quat(rot)}"'
            name = f"{prefix}{module.name}/{tag}"
            lines.append(f'{inner}<geom name="{name}" class="hemisphere" {shape} rgba="{rgba}"/>')
            # A visual mark near the rim so a turning hemisphere can be seen turning.
            mark = pos + rot @ np.array([DOME_RADIUS * 0.8 * scale, 0.0, DOME_HEIGHT * 0.5])
            lines.append(f'{inner}<geom name="{name}/mark" class="mark" pos="{_vec(mark)}"/>')
        for c in children[b]:
            lines += body_xml(c, inner)
        lines.append(f"{indent}</body>")
        return lines

    root = [b for b in range(n_bodies) if tree.parent[b] < 0]
    assert root == [0], root
    actuators = [
        f'    <velocity name="{prefix}{m.name}" joint="{prefix}{m.name}" kv="{kv}" '
        'ctrllimited="false"/>'
        for m in morph.modules
    ]
    return body_xml(0, "    "), actuators


def mjcf_document(name, preset, collision, body_lines, actuators, jacobian="auto",
                  contacts=()) -> str:  # fmt: skip
    """The MJCF text around the robots' bodies and actuators: options, assets, floor, and the
    explicit contact pairs (self-collisions) where there are any.
    """
    pairs = f"\n  <contact>\n{chr(10).join(contacts)}\n  </contact>" if contacts else ""
    mesh_shape = collision if collision in DOME_RINGS else "dome"
    verts = " ".join(f"{v:.9g}" for v in dome_vertices(shape=mesh_shape).reshape(-1))
    jac = "" if jacobian == "auto" else f' jacobian="{jacobian}"'
    return f"""<mujoco model={quoteattr(name)}>
  <compiler angle="radian" inertiafromgeom="true"/>
  <option timestep="{preset.timestep}" gravity="0 0 {-GRAVITY}" integrator="implicitfast"
          solver="Newton" iterations="{preset.iterations}" ls_iterations="{preset.ls_iterations}"
          cone="pyramidal"{jac}>
    <flag eulerdamp="disable"/>
  </option>
  <visual>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.55 0.55 0.55"/>
    <global offwidth="1280" offheight="960"/>
  </visual>
  <asset>
    <mesh name="dome" vertex="{verts}"/>
    <mesh name="dome_rubber" vertex="{verts}" scale="{RUBBER_SCALE} {RUBBER_SCALE} {RUBBER_SCALE}"/>
    <mesh name="dome_small" vertex="{verts}"
          scale="{RUBBER_FREE_SCALE} {RUBBER_FREE_SCALE} {RUBBER_FREE_SCALE}"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.62 0.66 0.70" rgb2="0.50 0.54 0.58"
             width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="8 8" texuniform="true"/>
  </asset>
  <default>
    <default class="hemisphere">
      <geom type="mesh" mass="{HEMISPHERE_MASS}" contype="0" conaffinity="1" condim="3"
            friction="{FRICTION} 0.005 0.0001"/>
    </default>
    <default class="mark">
      <geom type="sphere" size="0.006" mass="0" contype="0" conaffinity="0" group="2"
            rgba="1 0.92 0.3 1"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1" conaffinity="0"
          condim="3" friction="{FRICTION} 0.005 0.0001"/>
{chr(10).join(body_lines)}
  </worldbody>
  <actuator>
{chr(10).join(actuators)}
  </actuator>{pairs}
</mujoco>
"""


@dataclasses.dataclass(frozen=True)
class Robot:
    """A compiled robot: the MuJoCo model and the index maps the controller needs."""

    morph: Morphology
    preset: PhysicsPreset
    mjcf: str
    prefix: str = ""  # of its names in mjcf (a robot of a packed world: packed.py)

    @cached_property
    def mj_model(self) -> mujoco.MjModel:
        return mujoco.MjModel.from_xml_string(self.mjcf)

    @property
    def n_modules(self) -> int:
        return self.morph.n_modules

    @cached_property
    def joint_ids(self) -> np.ndarray:
        """MuJoCo joint id of each module's hinge, in module order."""
        m = self.mj_model
        return np.asarray(
            [
                mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, self.prefix + mod.name)
                for mod in self.morph.modules
            ]
        )

    @cached_property
    def joint_qpos(self) -> np.ndarray:
        return np.asarray(self.mj_model.jnt_qposadr[self.joint_ids], np.int32)

    @cached_property
    def joint_dof(self) -> np.ndarray:
        return np.asarray(self.mj_model.jnt_dofadr[self.joint_ids], np.int32)

    @cached_property
    def root_xyz_qpos(self) -> np.ndarray:
        """The qpos indices of the root's position (x, y, z; its free joint's first three)."""
        m = self.mj_model
        adr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, self.prefix + "root")]
        return np.arange(adr, adr + 3, dtype=np.int32)

    @cached_property
    def hemisphere_geoms(self) -> np.ndarray:
        """Geom id of hemisphere h = 2 i + side; its compiled frame is at the dome's mass centre."""
        m = self.mj_model
        tags = ("north", "south")
        names = [f"{self.prefix}{mod.name}/{t}" for mod in self.morph.modules for t in tags]
        return np.asarray([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names])

    @cached_property
    def hemisphere_dof_mask(self) -> np.ndarray:
        """(H, nv) bool: the dofs that move hemisphere h (its body and all ancestors)."""
        m = self.mj_model
        mask = np.zeros((len(self.hemisphere_geoms), m.nv), bool)
        for h, g in enumerate(self.hemisphere_geoms):
            b = m.geom_bodyid[g]
            while b > 0:
                for dof in range(m.body_dofadr[b], m.body_dofadr[b] + m.body_dofnum[b]):
                    mask[h, dof] = True
                b = m.body_parentid[b]
        return mask

    @property
    def damping_coefficient(self) -> float:
        """Viscous coefficient (N s/m) per hemisphere that scales its linear velocity by the
        preset's factor in one explicit step: c dt / m = 1 - factor.
        """
        return (1.0 - self.preset.linear_velocity_factor) * HEMISPHERE_MASS / self.preset.timestep



def build_robot(morph: Morphology, physics: str = DEFAULT_PRESET, collision: str = "dome") -> Robot:
    if physics not in PRESETS:
        raise ValueError(f"unknown physics preset {physics!r}; choose from {', '.join(PRESETS)}")
    preset = PRESETS[physics]
    return Robot(morph=morph, preset=preset, mjcf=build_mjcf(morph, preset, collision))
