"""Generated hexapods: a URDF and a matching hexstab TOML from a few numbers.

:class:`HexapodSpec` describes a radially symmetric hexapod (legs every ``mount_step_deg``
around a hip circle), its link lengths and masses, how its links, joints and legs are named
and which way its femur and tibia axes turn (so one generator makes a mirrored-axis robot
too: :meth:`HexapodSpec.mirrored`). :meth:`HexapodSpec.write` puts ``NAME.urdf`` and
``NAME.toml`` in a folder; the TOML's stance, constraints, gait and plate are scaled from the
robot's own sizes (its ``[runtime]`` lengths and joint speed are left to hexrun, which
derives them from the foot reach and the URDF's velocity limits), and its ``[sim]`` table
has generic servo and sensor values (none of the default PhantomX's). Units: metres,
kilograms, radians unless a name says otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

LETTER_LEGS = tuple(f"leg_{c}" for c in "abcdef")
"""Legs named ``leg_a`` .. ``leg_f``, counter-clockwise from above."""
NUMBERED_LEGS = ("L1", "L2", "L3", "R3", "R2", "R1")
"""Another naming: left legs front to back, then right legs back to front (counter-clockwise
from the front left when the first mount is at 30 deg)."""


def _cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    """(ixx, iyy, izz) of a solid cylinder along x about its centre [kg m^2]."""
    axial = mass * radius**2 / 2
    transverse = mass * (3 * radius**2 + length**2) / 12
    return axial, transverse, transverse


def _box_inertia(mass: float, size: Sequence[float]) -> tuple[float, float, float]:
    """(ixx, iyy, izz) of a solid box of edge lengths ``size`` [kg m^2]."""
    x, y, z = size
    return mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12


@dataclass(frozen=True)
class HexapodSpec:
    """One generated hexapod: geometry, masses, names, axes, and its TOML's numbers.

    Attributes:
        name: robot name (also the file stem of :meth:`write`).
        legs: leg names, in the order of their mounts (counter-clockwise from above).
        first_mount_deg: yaw of the first leg's mount in B (x forward, y left) [deg]; 30
            puts a leg front-left, 0 one straight ahead.
        mount_step_deg: yaw between consecutive mounts [deg].
        hip_radius: distance of every coxa axis from B's origin [m].
        coxa, femur, tibia: link lengths [m]. foot_radius: sphere foot [m].
        coxa_mass, femur_mass, tibia_mass, body_mass: [kg].
        joint_names: patterns of the three joints of a leg (``{leg}`` is replaced).
        link_names: patterns of the three moving links of a leg.
        foot_frame: pattern of the foot-tip frame (the centre of the sphere foot).
        base_link: the body link (frame B).
        axis_signs: per leg, +1 where a positive femur or tibia angle lifts the distal link
            (axis (0, -1, 0) of the leg frame), -1 where it lowers it (axis (0, 1, 0)); None:
            all +1.
        coxa_limit_deg, femur_limit_deg, tibia_limit_deg: symmetric joint limits [deg].
        effort: servo torque limit of every joint [N m]. velocity: no-load speed [rad/s].
        body_height, foot_reach: the nominal stance [m] (``[stance]``).
        ik_seed_deg: the IK guess of a leg whose axis sign is +1 [deg].
        period, step_length, lift_height: the tripod gait [s, m, m].
        extra_toml: table -> keys set over the generated TOML's.
    """

    name: str = "hexa60"
    legs: tuple[str, ...] = LETTER_LEGS
    first_mount_deg: float = 30.0
    mount_step_deg: float = 60.0
    hip_radius: float = 0.09
    coxa: float = 0.04
    femur: float = 0.07
    tibia: float = 0.25
    foot_radius: float = 0.01
    coxa_mass: float = 0.04
    femur_mass: float = 0.05
    tibia_mass: float = 0.03
    body_mass: float = 0.9
    joint_names: tuple[str, str, str] = ("{leg}_yaw", "{leg}_lift", "{leg}_knee")
    link_names: tuple[str, str, str] = ("{leg}_hip", "{leg}_thigh", "{leg}_shank")
    foot_frame: str = "{leg}_toe"
    base_link: str = "torso"
    axis_signs: tuple[int, ...] | None = None
    coxa_limit_deg: float = 80.0
    femur_limit_deg: float = 105.0
    tibia_limit_deg: float = 150.0
    effort: float = 1.2
    velocity: float = 6.0
    body_height: float = 0.2
    foot_reach: float = 0.16
    ik_seed_deg: tuple[float, float, float] = (0.0, 30.0, -100.0)
    period: float = 1.2
    step_length: float = 0.04
    lift_height: float = 0.03
    extra_toml: dict[str, dict[str, object]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.legs) != len(set(self.legs)) or not self.legs:
            raise ValueError(f"leg names must be distinct: {self.legs}")
        signs = self.axis_signs or (1,) * len(self.legs)
        if len(signs) != len(self.legs) or any(s not in (1, -1) for s in signs):
            raise ValueError(f"axis_signs: one +1 or -1 per leg, got {self.axis_signs}")
        object.__setattr__(self, "axis_signs", tuple(signs))

    # ------------------------------------------------------------------ geometry
    def mount_yaw(self, i: int) -> float:
        """Yaw of leg ``i``'s mount in B [rad]."""
        return math.radians(self.first_mount_deg + i * self.mount_step_deg)

    def hip_xy(self, i: int) -> tuple[float, float]:
        """Where leg ``i``'s coxa axis meets B's x-y plane [m]."""
        a = self.mount_yaw(i)
        return self.hip_radius * math.cos(a), self.hip_radius * math.sin(a)

    @property
    def total_mass(self) -> float:
        """The robot's mass [kg]."""
        return self.body_mass + len(self.legs) * (self.coxa_mass + self.femur_mass
                                                  + self.tibia_mass)

    @property
    def tripods(self) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """Alternate legs around the body: every second mount swings together."""
        return self.legs[0::2], self.legs[1::2]

    def mirrored(self, name: str | None = None) -> HexapodSpec:
        """The same robot with the femur and tibia axes of its right legs (hip y < 0)
        turned the other way, as when servos are mounted mirror-image on that side."""
        signs = tuple(-1 if self.hip_xy(i)[1] < -1e-9 else 1 for i in range(len(self.legs)))
        return replace(self, name=name or f"{self.name}_mirrored", axis_signs=signs)

    def joint(self, leg: str, j: int) -> str:
        """Name of joint ``j`` (0 coxa, 1 femur, 2 tibia) of ``leg``."""
        return self.joint_names[j].replace("{leg}", leg)

    # ------------------------------------------------------------------ URDF
    def urdf(self) -> str:
        """The robot's URDF text."""
        body = (2.2 * self.hip_radius, 1.6 * self.hip_radius, 0.04)
        ixx, iyy, izz = _box_inertia(self.body_mass, body)
        lines = ['<?xml version="1.0"?>',
                 f"<!-- Generated test hexapod '{self.name}' (hexsim/synthetic/robots.py). -->",
                 f'<robot name="{self.name}">',
                 f'  <link name="{self.base_link}">',
                 f'    <inertial><origin xyz="0 0 0"/><mass value="{self.body_mass:.6g}"/>'
                 f'<inertia ixx="{ixx:.6e}" ixy="0" ixz="0" iyy="{iyy:.6e}" iyz="0" '
                 f'izz="{izz:.6e}"/></inertial>',
                 f'    <collision><geometry><box size="{body[0]:.6g} {body[1]:.6g} '
                 f'{body[2]:.6g}"/></geometry></collision>',
                 "  </link>"]
        for i, leg in enumerate(self.legs):
            lines += self._leg_urdf(i, leg)
        lines.append("</robot>")
        return "\n".join(lines) + "\n"

    def _leg_urdf(self, i: int, leg: str) -> list[str]:
        x, y = self.hip_xy(i)
        links = [p.replace("{leg}", leg) for p in self.link_names]
        lengths = (self.coxa, self.femur, self.tibia)
        masses = (self.coxa_mass, self.femur_mass, self.tibia_mass)
        radii = (0.015, 0.012, 0.007)
        limits = (self.coxa_limit_deg, self.femur_limit_deg, self.tibia_limit_deg)
        sign = self.axis_signs[i]  # type: ignore[index]
        axes = ("0 0 1", f"0 {-sign} 0", f"0 {-sign} 0")
        parents = (self.base_link, links[0], links[1])
        origins = (f'xyz="{x:.9g} {y:.9g} 0" rpy="0 0 {self.mount_yaw(i):.10g}"',
                   f'xyz="{self.coxa:.9g} 0 0" rpy="0 0 0"',
                   f'xyz="{self.femur:.9g} 0 0" rpy="0 0 0"')
        out: list[str] = []
        for j in range(3):
            lim = math.radians(limits[j])
            half = lengths[j] / 2
            a, b, c = _cylinder_inertia(masses[j], radii[j], lengths[j])
            out += [f'  <joint name="{self.joint(leg, j)}" type="revolute">',
                    f'    <parent link="{parents[j]}"/><child link="{links[j]}"/>',
                    f"    <origin {origins[j]}/>",
                    f'    <axis xyz="{axes[j]}"/>',
                    f'    <limit lower="{-lim:.9g}" upper="{lim:.9g}" '
                    f'effort="{self.effort:.6g}" velocity="{self.velocity:.6g}"/>',
                    '    <dynamics damping="0.05" friction="0.01"/>',
                    "  </joint>",
                    f'  <link name="{links[j]}">',
                    f'    <inertial><origin xyz="{half:.9g} 0 0"/><mass value="{masses[j]:.6g}"/>'
                    f'<inertia ixx="{a:.6e}" ixy="0" ixz="0" iyy="{b:.6e}" iyz="0" '
                    f'izz="{c:.6e}"/></inertial>',
                    f'    <collision><origin xyz="{half:.9g} 0 0" rpy="0 1.5707963268 0"/>'
                    f'<geometry><cylinder radius="{radii[j]:.6g}" length="{lengths[j]:.9g}"/>'
                    "</geometry></collision>"]
            if j == 2:
                out.append(f'    <collision><origin xyz="{self.tibia:.9g} 0 0"/><geometry>'
                           f'<sphere radius="{self.foot_radius:.6g}"/></geometry></collision>')
            out.append("  </link>")
        foot = self.foot_frame.replace("{leg}", leg)
        out += [f'  <joint name="{foot}_fixed" type="fixed">',
                f'    <parent link="{links[2]}"/><child link="{foot}"/>',
                f'    <origin xyz="{self.tibia:.9g} 0 0"/>',
                "  </joint>",
                f'  <link name="{foot}"/>']
        return out

    # ------------------------------------------------------------------ TOML
    @property
    def size_ratio(self) -> float:
        """The robot's foot reach over the default PhantomX's (0.27 m): how the TOML's
        lengths are scaled from the default config's."""
        return self.foot_reach / 0.27

    def toml(self, urdf_name: str) -> str:
        """The hexstab config of this robot, its URDF at ``urdf_name`` (relative to the
        TOML's folder)."""
        mm = 1000.0
        k = self.size_ratio
        # cuboids: the tips travel +-step/2 along x and lift by lift_height inside the inner
        # cuboid, with the default's margins scaled to the robot
        inner = (self.step_length * mm + 40 * k, 60 * k, 2 * (self.lift_height * mm + 10 * k))
        outer = (inner[0] + 20 * k, inner[1] + 20 * k, inner[2] + 20 * k)
        tables: dict[str, dict[str, object]] = {
            "robot": {"urdf": urdf_name, "base_link": self.base_link, "legs": list(self.legs),
                      "foot_frame": self.foot_frame, "joints_per_leg": 3},
            "stance": {"body_height_mm": self.body_height * mm,
                       "foot_reach_mm": self.foot_reach * mm,
                       "ik_seed_deg": list(self.ik_seed_deg)},
            "constraints": {"mode": "both", "outer_size_mm": [round(v, 1) for v in outer],
                            "inner_size_mm": [round(v, 1) for v in inner],
                            "roll_limit_deg": 5.0, "pitch_limit_deg": 6.0,
                            "contact_tol_mm": 1.0},
            "gait": {"tripods": [list(t) for t in self.tripods], "period_s": self.period,
                     "step_length_mm": self.step_length * mm,
                     "lift_height_mm": self.lift_height * mm, "samples": 240},
            "build": {"seeds": 8, "nodes_per_tree": 120, "seed": 1, "range_rad": 0.05,
                      "bounds_margin_rad": 0.25, "tip_resolution_mm": round(3.0 * k, 2)},
            "runtime": {"mode": "both"},
            "sim": {"timestep_s": 0.002, "foot_friction": 0.9, "servo_compliance_deg": 9.0,
                    "armature_kg_m2": 0.002, "joint_rate_hz": 50.0,
                    "joint_resolution_deg": 0.088, "joint_noise_deg": 0.1,
                    "imu_rate_hz": 200.0, "imu_noise_deg": 0.05, "gyro_noise_rad_s": 0.005},
            "scenario.plate": {"friction": 0.05},
        }
        for name, values in self.extra_toml.items():
            tables.setdefault(name, {}).update(values)
        out = [f"# Generated test hexapod '{self.name}' (hexsim/synthetic/robots.py)."]
        for name, values in tables.items():
            out += ["", f"[{name}]"] + [f"{key} = {_toml_value(v)}" for key, v in values.items()]
        return "\n".join(out) + "\n"

    def write(self, folder: Path) -> Path:
        """Write ``NAME.urdf`` and ``NAME.toml`` into ``folder`` (created); returns the
        TOML's path."""
        folder.mkdir(parents=True, exist_ok=True)
        urdf = folder / f"{self.name}.urdf"
        urdf.write_text(self.urdf(), encoding="utf-8")
        toml = folder / f"{self.name}.toml"
        toml.write_text(self.toml(urdf.name), encoding="utf-8")
        return toml


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(round(v, 9))
    return str(v)
