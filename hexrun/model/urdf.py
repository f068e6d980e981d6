"""URDF text -> per-leg kinematic chains as plain arrays.

Only the subset of URDF a legged robot description needs is read: links with
inertials, revolute/continuous joints and fixed joints. Fixed joints are folded
into their neighbours: a fixed joint inside a leg chain is merged into the next
moving joint's origin, links hanging off a chain through fixed joints add their
mass to the moving link they are welded to. No code from the file is executed;
the XML is parsed by the standard library's expat-based parser.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from hexrun.errors import ModelError
from hexrun.geometry import rpy_to_matrix

_MOVING = ("revolute", "continuous")
_SUPPORTED = (*_MOVING, "fixed")


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray  # (3,) [m]
    R: np.ndarray  # (3, 3) origin rotation
    axis: np.ndarray  # (3,) unit, in the joint frame
    lower: float  # [rad]
    upper: float  # [rad]
    velocity: float  # [rad/s]


@dataclass(frozen=True)
class _Inertial:
    mass: float  # [kg]
    com: np.ndarray  # (3,) in the link frame [m]


def _floats(text: str | None, n: int, what: str, default: str) -> np.ndarray:
    raw = (text if text is not None else default).split()
    try:
        values = np.array([float(v) for v in raw])
    except ValueError as exc:
        raise ModelError(f"URDF {what}: cannot read numbers from {text!r}") from exc
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise ModelError(f"URDF {what}: expected {n} finite numbers, got {text!r}")
    return values


def _origin(elem: ET.Element | None, what: str) -> tuple[np.ndarray, np.ndarray]:
    if elem is None:
        return np.zeros(3), np.eye(3)
    xyz = _floats(elem.get("xyz"), 3, f"{what} origin xyz", "0 0 0")
    rpy = _floats(elem.get("rpy"), 3, f"{what} origin rpy", "0 0 0")
    return xyz, rpy_to_matrix(rpy)


def _parse_joint(elem: ET.Element) -> _Joint:
    name = elem.get("name") or "<unnamed>"
    kind = elem.get("type") or ""
    if kind not in _SUPPORTED:
        raise ModelError(
            f"URDF joint '{name}': type '{kind}' is not supported "
            f"(allowed: {', '.join(_SUPPORTED)})"
        )
    parent, child = elem.find("parent"), elem.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise ModelError(f"URDF joint '{name}': needs <parent link=...> and <child link=...>")
    xyz, R = _origin(elem.find("origin"), f"joint '{name}'")
    axis_elem = elem.find("axis")
    axis = _floats(None if axis_elem is None else axis_elem.get("xyz"), 3,
                   f"joint '{name}' axis", "1 0 0")
    norm = float(np.linalg.norm(axis))
    if kind in _MOVING and norm < 1e-9:
        raise ModelError(f"URDF joint '{name}': axis has zero length")
    axis = axis / norm if norm > 0 else axis
    lower, upper, velocity = -np.pi, np.pi, np.inf
    limit = elem.find("limit")
    if kind == "revolute":
        if limit is None:
            raise ModelError(f"URDF joint '{name}': a revolute joint needs <limit>")
        lower = float(_floats(limit.get("lower"), 1, f"joint '{name}' limit lower", "0")[0])
        upper = float(_floats(limit.get("upper"), 1, f"joint '{name}' limit upper", "0")[0])
        if not lower < upper:
            raise ModelError(
                f"URDF joint '{name}': limit lower {lower} must be below upper {upper}")
    if limit is not None and limit.get("velocity") is not None:  # optional: unbounded
        velocity = float(_floats(limit.get("velocity"), 1, f"joint '{name}' velocity", "")[0])
    return _Joint(name, kind, parent.get("link", ""), child.get("link", ""), xyz, R, axis,
                  lower, upper, velocity)


def _parse_inertial(link: ET.Element) -> _Inertial:
    name = link.get("name")
    inertial = link.find("inertial")
    if inertial is None:
        return _Inertial(0.0, np.zeros(3))
    mass_elem = inertial.find("mass")
    mass = 0.0 if mass_elem is None else float(
        _floats(mass_elem.get("value"), 1, f"link '{name}' mass", "0")[0])
    if mass < 0:
        raise ModelError(f"URDF link '{name}': negative mass {mass}")
    xyz, _ = _origin(inertial.find("origin"), f"link '{name}' inertial")
    return _Inertial(mass, xyz)


@dataclass(frozen=True)
class LegChainData:
    """Arrays describing every leg as a chain of J moving joints (L legs).

    Attributes:
        joint_names: (L*J,) leg-major joint names.
        origin_xyz: (L, J, 3) position of joint j in the frame of the previous moving
            joint's child (joint 0: in the base frame) [m].
        origin_R: (L, J, 3, 3) rotation of joint j's frame at q = 0 relative to the same.
        axis: (L, J, 3) joint axes in their own frames (unit).
        tip_xyz: (L, 3) foot tip in the last moving joint's child frame [m].
        lower, upper: (L*J,) joint limits [rad]. velocity: (L*J,) [rad/s].
        link_mass: (L, J) mass welded to each moving joint's child frame [kg].
        link_com: (L, J, 3) centre of that mass in the child frame [m].
        base_mass: mass welded to the base [kg]. base_com: (3,) in the base frame [m].
    """

    joint_names: tuple[str, ...]
    origin_xyz: np.ndarray
    origin_R: np.ndarray
    axis: np.ndarray
    tip_xyz: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    link_mass: np.ndarray
    link_com: np.ndarray
    base_mass: float
    base_com: np.ndarray


def parse_urdf(text: str, base_link: str, foot_frames: list[str]) -> LegChainData:
    """Read the leg chains from URDF text.

    Args:
        text: the URDF document.
        base_link: name of the body link (frame B).
        foot_frames: one link name per leg, in the configuration's leg order.

    Raises:
        ModelError: the text is not a usable URDF for a legged robot with these names.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"URDF is not well-formed XML: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"URDF root element is <{root.tag}>, expected <robot>")
    links, joints, by_child = _links_and_joints(root)
    if base_link not in links:
        raise ModelError(f"URDF has no link '{base_link}' (links: {', '.join(sorted(links))})")
    chains = _leg_chains(links, joints, by_child, base_link, foot_frames)
    names, origin_xyz, origin_R, axis, tip_xyz, limits, moving_frame_of = _chain_arrays(chains)
    link_mass, link_com, base_mass, base_com = _welded_masses(
        links, by_child, moving_frame_of, base_link, origin_xyz.shape[:2])
    return LegChainData(
        joint_names=tuple(names), origin_xyz=origin_xyz, origin_R=origin_R, axis=axis,
        tip_xyz=tip_xyz, lower=limits[0].copy(), upper=limits[1].copy(),
        velocity=limits[2].copy(), link_mass=link_mass,
        link_com=link_com, base_mass=base_mass, base_com=base_com,
    )


def _links_and_joints(root: ET.Element
                      ) -> tuple[dict[str, _Inertial], list[_Joint], dict[str, _Joint]]:
    """The links (name -> inertial), the joints and each link's parent joint."""
    links = {}
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise ModelError("URDF has a <link> without a name")
        links[name] = _parse_inertial(link)
    joints = [_parse_joint(j) for j in root.findall("joint")]
    by_child: dict[str, _Joint] = {}
    for j in joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise ModelError(f"URDF joint '{j.name}' refers to unknown link '{end}'")
        if j.child in by_child:
            raise ModelError(f"URDF link '{j.child}' has two parent joints")
        by_child[j.child] = j
    return links, joints, by_child


def _leg_chains(links: dict[str, _Inertial], joints: list[_Joint], by_child: dict[str, _Joint],
                base_link: str, foot_frames: list[str]) -> list[list[_Joint]]:
    """Each foot's joints from the base out; every leg with its own, equally long chain."""

    def path_to_base(link: str) -> list[_Joint]:
        path: list[_Joint] = []
        seen = set()
        while link != base_link:
            if link not in by_child or link in seen:
                raise ModelError(f"URDF link '{link}' is not connected to base link '{base_link}'")
            seen.add(link)
            path.append(by_child[link])
            link = by_child[link].parent
        return path[::-1]

    chains = []
    for foot in foot_frames:
        if foot not in links:
            raise ModelError(
                f"URDF has no foot frame '{foot}' (links: {', '.join(sorted(links))})")
        chains.append(path_to_base(foot))
    n_moving = [sum(j.kind in _MOVING for j in c) for c in chains]
    if len(set(n_moving)) != 1 or n_moving[0] == 0:
        raise ModelError(
            "every leg must have the same, non-zero number of moving joints; found "
            + ", ".join(f"{f}: {n}" for f, n in zip(foot_frames, n_moving, strict=True)))
    J, L = n_moving[0], len(chains)
    leg_joints = {j.name for c in chains for j in c if j.kind in _MOVING}
    stray = [j.name for j in joints if j.kind in _MOVING and j.name not in leg_joints]
    if stray:
        raise ModelError(f"URDF has moving joints outside the legs: {', '.join(stray)}")
    if len(leg_joints) != L * J:
        raise ModelError("legs share moving joints; each leg needs its own chain from the base")
    return chains


def _chain_arrays(chains: list[list[_Joint]]) -> tuple[
        list[str], np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
        dict[str, tuple[int, int, np.ndarray, np.ndarray]]]:
    """The chains as arrays (see :class:`LegChainData`), fixed joints folded into the next
    moving joint's origin; also the (leg, joint) whose child frame each moving joint's child
    link is."""
    L = len(chains)
    J = sum(j.kind in _MOVING for j in chains[0])
    origin_xyz = np.zeros((L, J, 3))
    origin_R = np.zeros((L, J, 3, 3))
    axis = np.zeros((L, J, 3))
    tip_xyz = np.zeros((L, 3))
    names: list[str] = []
    limits = np.zeros((3, L * J))
    moving_frame_of: dict[str, tuple[int, int, np.ndarray, np.ndarray]] = {}
    for leg, chain in enumerate(chains):
        T_p, T_R = np.zeros(3), np.eye(3)  # accumulated fixed transform since the last moving frame
        j_idx = 0
        for joint in chain:
            p = T_p + T_R @ joint.xyz
            R = T_R @ joint.R
            if joint.kind in _MOVING:
                origin_xyz[leg, j_idx], origin_R[leg, j_idx], axis[leg, j_idx] = p, R, joint.axis
                names.append(joint.name)
                limits[:, leg * J + j_idx] = (joint.lower, joint.upper, joint.velocity)
                moving_frame_of[joint.child] = (leg, j_idx, np.zeros(3), np.eye(3))
                T_p, T_R = np.zeros(3), np.eye(3)
                j_idx += 1
            else:
                T_p, T_R = p, R
        tip_xyz[leg] = T_p
    return names, origin_xyz, origin_R, axis, tip_xyz, limits, moving_frame_of


def _welded_masses(links: dict[str, _Inertial], by_child: dict[str, _Joint],
                   moving_frame_of: dict[str, tuple[int, int, np.ndarray, np.ndarray]],
                   base_link: str, shape: tuple[int, ...]
                   ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Every link's mass welded to its nearest moving ancestor (or the base): the (L, J)
    masses [kg] and (L, J, 3) centres [m] per moving joint, the base's mass and centre."""
    link_mass = np.zeros(shape)
    link_moment = np.zeros((*shape, 3))
    base_mass, base_moment = 0.0, np.zeros(3)
    for name, inertial in links.items():
        if inertial.mass == 0.0:
            continue
        p, link = inertial.com.copy(), name
        while link != base_link and link not in moving_frame_of:
            if link not in by_child:
                raise ModelError(f"URDF link '{link}' is not connected to base link '{base_link}'")
            j = by_child[link]
            if j.kind in _MOVING:  # pragma: no cover - every moving joint is a leg joint
                raise ModelError(f"URDF joint '{j.name}' is not part of a leg")
            p = j.xyz + j.R @ p
            link = j.parent
        if link == base_link:
            base_mass += inertial.mass
            base_moment += inertial.mass * p
        else:
            leg, j_idx, _, _ = moving_frame_of[link]
            link_mass[leg, j_idx] += inertial.mass
            link_moment[leg, j_idx] += inertial.mass * p
    with np.errstate(invalid="ignore", divide="ignore"):
        link_com = np.where(link_mass[..., None] > 0, link_moment / link_mass[..., None], 0.0)
    base_com = base_moment / base_mass if base_mass > 0 else np.zeros(3)
    if base_mass + float(link_mass.sum()) <= 0:
        raise ModelError("URDF has no mass: a centre of mass is needed for the support plane")
    return link_mass, link_com, base_mass, base_com
