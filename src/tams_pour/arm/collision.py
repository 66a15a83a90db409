"""Geometric collision checks of the arm and the bottle (thesis 6.4.4, 6.4.8).

The arm's links, the gripper and the bottle are capsules (a segment and a radius) taken from
the cell's shapes; the environment is the table top (a plane), the glass, the arm's mounting
pedestal and the bottles standing on the table (vertical cylinders), all from
config/cell.yaml. The hand holds the cell's bottle, another bottle, or none (``held``). A
configuration collides when a capsule comes closer than ``margin`` to the table or a
cylinder, or closer than ``SELF_MARGIN`` to another capsule of the robot (self-collision):
every pair of body classes is checked except the explicit, commented ``SELF_EXCLUDED`` list
(neighbours across a joint, the rigid hand, the fingers on the bottle they hold).

:meth:`CollisionModel.clearance` computes every distance of many states at once (numpy: the
reasons and the tests' reference); :meth:`CollisionModel.first_collisions` and ``colliding``
decide the same per state with a compiled scan (numba, :mod:`.collision_kernels`) that
computes only the distances a state's capsule moves can make small.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from ..cell.config import Bottle, Cell
from ..geometry.robot_model import Shape, Tree
from ..geometry.transforms import Array, Index, Mask, invert_transform
from .collision_kernels import HOLLOW, PAIR, SOLID, TABLE, Compiled, scan_parallel, scan_paths
from .kinematics import UR5Kinematics

__all__ = ['Capsule', 'VerticalCylinder', 'CollisionModel', 'segment_distance', 'body_class',
           'standing_bottle', 'SELF_EXCLUDED', 'SELF_MARGIN', 'CELL_BOTTLE']

#: ``held`` of :class:`CollisionModel`: the hand holds the cell's bottle
CELL_BOTTLE = 'cell'


@dataclass(frozen=True)
class Capsule:
    """Segment a-b (m, in ``link``'s frame) swept by a sphere of ``radius`` m."""

    link: str
    a: Array
    b: Array
    radius: float
    name: str


@dataclass(frozen=True)
class VerticalCylinder:
    """Upright cylinder in the table-top frame: axis point (x, y), z from ``bottom`` to
    ``top``."""

    name: str
    x: float
    y: float
    radius: float
    bottom: float
    top: float
    ignore: tuple = ()          # links attached to it (the upper arm above the pedestal)
    margin: float = 0.005       # m
    inner_radius: float = 0.0   # > 0: hollow (a glass), open at the top
    floor: float = 0.0          # top of the solid part below the hollow (the glass bottom)


def segment_distance(p1: Array, q1: Array, p2: Array, q2: Array) -> Array:
    """Shortest distances (...,) between segments p1-q1 and p2-q2 (..., 3) (Ericson 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum('...i,...i', d1, d1)
    e = np.einsum('...i,...i', d2, d2)
    f = np.einsum('...i,...i', d2, r)
    c = np.einsum('...i,...i', d1, r)
    b = np.einsum('...i,...i', d1, d2)
    denom = a * e - b * b
    eps = 1e-12
    s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1), 0, 1), 0.0)
    t = np.where(e > eps, (b * s + f) / np.where(e > eps, e, 1), 0.0)
    # clamp t and recompute s where t left [0, 1]
    s = np.where(t < 0, np.where(a > eps, np.clip(-c / np.where(a > eps, a, 1), 0, 1), 0), s)
    s = np.where(t > 1, np.where(a > eps, np.clip((b - c) / np.where(a > eps, a, 1), 0, 1), 0), s)
    t = np.clip(t, 0, 1)
    diff = (p1 + d1 * s[..., None]) - (p2 + d2 * t[..., None])
    return np.linalg.norm(diff, axis=-1)


def _hollow_distance(a: Array, b: Array, cyl: VerticalCylinder, samples: int = 9) -> Array:
    """Distance (...,) from segments a-b (..., 3) to a glass: its wall (an annulus from
    ``bottom`` to ``top``) and the solid below ``floor``, from points along each segment."""
    s = np.linspace(0.0, 1.0, samples)
    p = a[..., None, :] + (b - a)[..., None, :] * s[:, None]          # (..., samples, 3)
    radial = np.hypot(p[..., 0] - cyl.x, p[..., 1] - cyl.y)
    z = p[..., 2]
    # to the wall: radial excess outside [inner, outer], height excess outside [bottom, top]
    dr = np.maximum.reduce([cyl.inner_radius - radial, np.zeros_like(radial),
                            radial - cyl.radius])
    dz = np.maximum.reduce([cyl.bottom - z, np.zeros_like(z), z - cyl.top])
    wall = np.hypot(dr, dz)
    # to the solid part: bottom of the glass and its stand, r <= outer, z <= floor
    fr = np.maximum(radial - cyl.radius, 0.0)
    fz = np.maximum.reduce([cyl.bottom - z, np.zeros_like(z), z - cyl.floor])
    solid = np.hypot(fr, fz)
    return np.minimum(wall, solid).min(axis=-1)


def _held_capsules(bottle: Bottle, tool_frame: str) -> tuple[Capsule, Capsule]:
    """The held bottle in the tool frame: axis along tool z, mouth half its height above; a
    thin capsule for the neck, a thick one for the body."""
    h = bottle.height
    mouth = h / 2
    shoulder = mouth - bottle.neck_height - bottle.shoulder_height / 2
    return (Capsule(tool_frame, np.array([0, 0, mouth - bottle.neck_radius]),
                    np.array([0, 0, shoulder]), bottle.neck_radius, 'bottle'),
            Capsule(tool_frame, np.array([0, 0, shoulder - bottle.body_radius / 2]),
                    np.array([0, 0, -h / 2 + bottle.body_radius]), bottle.body_radius, 'bottle'))


def standing_bottle(name: str, x: float, y: float, bottle: Bottle,
                    margin: float = 0.005) -> VerticalCylinder:
    """A bottle standing upright on the table top at (x, y) m as an obstacle: its body's
    cylinder up to the mouth (the neck is narrower: conservative by the shoulder's
    width)."""
    return VerticalCylinder(f'bottle {name}', x, y, bottle.body_radius, -0.01, bottle.height,
                            (), margin)


def _capsule_of(link: str, shape: Shape, name: str) -> Capsule:
    T = shape.origin.matrix()
    if shape.kind == 'cylinder':
        r, length = shape.size
        half = T[:3, 2] * length / 2
    elif shape.kind == 'box':
        size = np.array(shape.size)
        k = int(np.argmax(size))
        others = np.delete(size, k)
        r = float(max(others) / 2)
        half = T[:3, k] * max(size[k] / 2 - r, 0.0)
    else:
        r = shape.size[0]
        half = np.zeros(3)
    return Capsule(link, T[:3, 3] - half, T[:3, 3] + half, float(r), name)


# Links that sit on the pedestal above the table (not checked against the table).
_FIXED = ('base_link', 'shoulder_link')

# Body classes (link names without the cell prefix; the fingers are one class, the bottle one)
# and the self-collision pairs that are NOT checked; every other pair of classes is.
_HAND = ('wrist_3_link', 'ft150_link', 'wireless_link', 's_model_palm', 'bottle')
SELF_EXCLUDED = frozenset(frozenset(pair) for pair in (
    # neighbours across one joint: their capsules overlap at the joint by construction
    ('base_link', 'shoulder_link'), ('shoulder_link', 'upper_arm_link'),
    ('upper_arm_link', 'forearm_link'), ('forearm_link', 'wrist_1_link'),
    ('wrist_1_link', 'wrist_2_link'), ('wrist_2_link', 'wrist_3_link'),
    ('s_model_palm', 'fingers'),
    # the FT sensor sits on wrist 3's flange, touching wrist 2's capsule across joint 6
    ('wrist_2_link', 'ft150_link'),
    # the fingers hold the bottle
    ('fingers', 'bottle'),
) + tuple((a, b) for k, a in enumerate(_HAND) for b in _HAND[k + 1:]))
# ^ wrist 3, FT150, wireless adapter, palm and the held bottle are one rigid body
SELF_MARGIN = 0.005     # m: the self-collision margin (neighbours-but-one sit 7-8 mm apart)
#: uncertified items after which a state becomes the new anchor of the first-collision scan
REANCHOR = 8
#: states from which a scan of eight or more paths is spread over the cores
PARALLEL_STATES = 4096


def body_class(capsule: Capsule, prefix: str) -> str:
    """The class of a capsule for the self-collision pairs: its link without the prefix,
    ``fingers`` for any finger link, ``bottle`` for the bottle."""
    if capsule.name == 'bottle':
        return 'bottle'
    link = capsule.link[len(prefix):] if capsule.link.startswith(prefix) else capsule.link
    return 'fingers' if 'finger' in link else link


class CollisionModel:
    """Capsules of the arm, gripper and bottle against table, glass, pedestal and each other.

    Parameters
    ----------
    kinematics : UR5Kinematics
    cell : Cell
    base2table : array (4, 4), the table-top frame in the arm base frame
    base2glass : array (4, 4) or None (no glass)
    margin : float, m
    held : Bottle, None or ``CELL_BOTTLE`` (the default: the cell's bottle), what the hand
        holds; None: the hand is empty
    """

    def __init__(self, kinematics: UR5Kinematics, cell: Cell, tree: Tree, base2table: Array,
                 base2glass: Array | None = None, margin: float = 0.01,
                 held: Bottle | None | str = CELL_BOTTLE) -> None:
        self.kin = kinematics
        self.margin = margin
        self.table2base = invert_transform(base2table)
        p = cell.prefix
        capsules: list[Capsule] = []
        chain_links = [j.child for j in tree.chain(cell.base_frame, cell.tool_frame)]
        palm = cell.gripper.palm_frame
        finger_links = [j.child for j in tree.joints if j.parent == palm and j.kind == 'revolute']
        for link in [cell.base_frame] + chain_links + finger_links:
            for k, shape in enumerate(tree.link(link).visuals if tree.link(link).collision else ()):
                capsules.append(_capsule_of(link, shape, f'{link}/{k}'))
        bottle = cell.bottle if isinstance(held, str) else held
        self.held = bottle
        self.bottle_capsules = () if bottle is None else _held_capsules(bottle, cell.tool_frame)
        capsules += self.bottle_capsules
        self.capsules = capsules
        self.links = sorted({c.link for c in capsules})
        self._radii = np.array([c.radius for c in capsules])
        self._by_link = {link: (np.array([k for k, c in enumerate(capsules) if c.link == link]),
                                np.array([c.a for c in capsules if c.link == link]),
                                np.array([c.b for c in capsules if c.link == link]))
                         for link in self.links}
        self.moving = [i for i, c in enumerate(capsules)
                       if not any(c.link == p + f for f in _FIXED)]
        self.classes = [body_class(c, p) for c in capsules]
        self.self_pairs = [(i, j) for i in range(len(capsules)) for j in range(i + 1, len(capsules))
                           if self.classes[i] != self.classes[j]
                           and frozenset((self.classes[i], self.classes[j])) not in SELF_EXCLUDED]
        self.self_pair_names = [f'{self.classes[i]}-{self.classes[j]}' for i, j in self.self_pairs]
        self.cylinders: list[VerticalCylinder] = []
        self._arrays: Compiled | None = None
        plate = cell.mount_plate.size
        base_in_table = self.table2base[:3, 3]
        self.cylinders.append(VerticalCylinder(
            'pedestal', float(base_in_table[0]), float(base_in_table[1]),
            float(np.hypot(*plate[:2]) / 2), -0.01, plate[2] - 0.02,
            (p + 'upper_arm_link',), 0.005))
        if base2glass is not None:
            self.set_glass(base2glass, cell)

    def set_glass(self, base2glass: Array, cell: Cell) -> None:
        g = cell.glass
        table2glass = self.table2base @ base2glass
        x, y, z = table2glass[:3, 3]
        self.cylinders = [c for c in self.cylinders if c.name != 'glass']
        self._arrays = None
        bottom = float(z - g.bottom_thickness - g.stand_height)          # its stand
        # hollow, open at the top: a neck over the opening is clear of it; humans pour with
        # the neck just over the rim, hence the small margin
        self.cylinders.append(VerticalCylinder(
            'glass', float(x), float(y), g.outer_radius, bottom, float(z + g.inner_height), (),
            0.003, g.inner_radius, float(z)))

    def set_standing(self, bottles: Sequence[VerticalCylinder]) -> None:
        """The bottles standing on the table (their cylinders named ``bottle ...``), instead
        of those set before. The same set again keeps the compiled arrays (a planner sets
        it before each check)."""
        others = [c for c in self.cylinders if not c.name.startswith('bottle ')]
        if others + list(bottles) == self.cylinders:
            return
        self.cylinders = others + list(bottles)
        self._arrays = None

    def segments(self, q: Array) -> tuple[Array, Array, Array]:
        """Capsule end points in the table frame (m, c, 3) twice and radii (c,)."""
        frames = self.kin.fk_all(q, self.links)
        a = np.empty(q.shape[:-1] + (len(self.capsules), 3))
        b = np.empty_like(a)
        for link, (index, ends_a, ends_b) in self._by_link.items():
            T = self.table2base @ frames[link]            # once per link, for all its capsules
            R, t = T[..., :3, :3], T[..., None, :3, 3]
            a[..., index, :] = np.einsum('...ij,kj->...ki', R, ends_a) + t
            b[..., index, :] = np.einsum('...ij,kj->...ki', R, ends_b) + t
        return a, b, self._radii

    def clearance(self, q: Array) -> tuple[Array, list[str]]:
        """Smallest clearance (m,) in m per configuration (q (m, 6)) and what limits it;
        obstacles with their own margin are shifted so that ``clearance < margin`` collides."""
        return self._clearance(*self.segments(np.atleast_2d(q)))

    def first_collisions(self, paths: list[Array], reanchor: int = REANCHOR) -> list[int]:
        """Index of the first colliding state of each joint path (m_i, 6), -1 where none:
        exactly the decision of :meth:`clearance` (below the margin) on every state, with
        fewer distances computed (compiled, :func:`scan_paths`).

        The states of a path are taken in order, and each stops the path's scan when it
        collides. Every distance (a capsule to the table or a cylinder, a pair of capsules)
        is computed at an anchor state; a later state is certified free of an item when the
        item's surface distance above its threshold at the anchor exceeds how far the
        capsules moved since (the largest move of either end point of each: no point of a
        capsule, a segment swept by a ball, moves more than its ends, and each distance
        changes by at most the moves of the two). Only the items not certified so get their
        distances computed; when more than ``reanchor`` of them needed it, the state becomes
        the new anchor (-1: every state is an anchor, every distance computed).
        """
        if not len(paths):
            return []
        lengths = np.array([len(path) for path in paths])
        offsets = np.concatenate([[0], np.cumsum(lengths)])
        return [int(h) for h in self._first_hits(np.concatenate(paths), offsets, reanchor)]

    def _first_hits(self, q: Array, offsets: np.ndarray, reanchor: int) -> Index:
        """:func:`scan_paths` of this model: states q (m, 6), path p from offsets[p]; many
        paths of many states are spread over the cores."""
        m = self._compiled()
        q = np.ascontiguousarray(q, dtype=float)
        offsets = np.asarray(offsets, dtype=np.int64)
        out = np.empty(len(offsets) - 1, dtype=np.int64)
        args = (q, offsets, m.root, m.parent, m.origin, m.axis, m.joint, m.link, m.ends,
                m.radius, m.kind, m.first, m.second, m.threshold, m.cylinders, int(reanchor),
                out)
        if len(out) >= 8 and len(q) >= PARALLEL_STATES:
            scan_parallel(*args, min(len(out), 4 * numba.get_num_threads()))
        else:
            scan_paths(*args, 0, len(out))
        return out

    def _compiled(self) -> Compiled:
        """The model as the arrays of :func:`scan_paths` (built at the first scan after
        :meth:`set_glass`, with the margins as they are then)."""
        if self._arrays is not None:
            return self._arrays
        program = self.kin.program(self.links)
        # (kind, capsule, other capsule or cylinder, threshold) of every distance checked
        items: list[tuple[int, int, int, float]] = []
        for i in self.moving:
            items.append((TABLE, i, 0, self.margin))
            items += [(HOLLOW if cyl.inner_radius > 0 else SOLID, i, y, cyl.margin)
                      for y, cyl in enumerate(self.cylinders)
                      if self.capsules[i].link not in cyl.ignore]
        items += [(PAIR, i, j, SELF_MARGIN) for i, j in self.self_pairs]
        kind, first, second, threshold = zip(*items)
        cylinders = [[c.x, c.y, c.radius, c.bottom, c.top, c.inner_radius, c.floor]
                     for c in self.cylinders]
        self._arrays = Compiled(
            self.table2base.copy(), program.parent, program.origin, program.axis,
            program.joint, np.array([program.slots[c.link] for c in self.capsules],
                                    dtype=np.int64),
            np.array([[c.a, c.b] for c in self.capsules]), self._radii.copy(),
            np.array(kind, dtype=np.int64), np.array(first, dtype=np.int64),
            np.array(second, dtype=np.int64), np.array(threshold),
            np.array(cylinders).reshape(-1, 7))
        return self._arrays

    def _groups(self) -> list[str]:
        """The names of the distance groups: the table, each cylinder, the self pairs."""
        return ['table'] + [cyl.name for cyl in self.cylinders] + ['self']

    def _group_clearance(self, group: int, a: Array, b: Array, r: Array
                         ) -> tuple[Array, Array | None]:
        """Clearance (m,) in m of one distance group (see :meth:`_groups`) from capsule end
        points (m, c, 3) and radii (c,), against the table margin; for the self pairs also
        the closest pair (m,)."""
        if group == 0:
            low = np.minimum(a[:, self.moving, 2], b[:, self.moving, 2]) - r[self.moving]
            return low.min(axis=1), None
        if group <= len(self.cylinders):
            cyl = self.cylinders[group - 1]
            near = [i for i in self.moving if self.capsules[i].link not in cyl.ignore]
            if cyl.inner_radius > 0:
                d = _hollow_distance(a[:, near], b[:, near], cyl) - r[near]
            else:
                axis_a = np.broadcast_to([cyl.x, cyl.y, cyl.bottom], a[:, near].shape)
                axis_b = np.broadcast_to([cyl.x, cyl.y, cyl.top], a[:, near].shape)
                d = segment_distance(a[:, near], b[:, near], axis_a, axis_b) - r[near] - cyl.radius
            # expressed against the table margin, so one threshold decides for all
            return d.min(axis=1) - cyl.margin + self.margin, None
        d = self.self_distances(a, b, r)
        return d.min(axis=1) - SELF_MARGIN + self.margin, np.argmin(d, axis=1)

    def _clearance(self, a: Array, b: Array, r: Array) -> tuple[Array, list[str]]:
        names = self._groups()
        results = [self._group_clearance(k, a, b, r) for k in range(len(names))]
        stacked = np.stack([values for values, _ in results], axis=1)
        self_worst = results[-1][1]
        assert self_worst is not None
        worst = np.argmin(stacked, axis=1)
        what = [names[k] if names[k] != 'self' else self._self_name(self_worst[m])
                for m, k in enumerate(worst)]
        return stacked.min(axis=1), what

    def self_distances(self, a: Array, b: Array, r: Array) -> Array:
        """Surface distances (m, pairs) in m of the self-collision pairs, from the capsule end
        points (m, c, 3) and radii (c,) of :meth:`segments`; negative where they overlap."""
        i, j = np.array(self.self_pairs).T
        return segment_distance(a[:, i], b[:, i], a[:, j], b[:, j]) - r[i] - r[j]

    def self_clearance(self, q: Array) -> tuple[Array, list[str]]:
        """Smallest self-collision distance (m,) in m per configuration (q (m, 6)) and the
        pair, ``self (<class>-<class>)``; below ``SELF_MARGIN`` collides."""
        d = self.self_distances(*self.segments(np.atleast_2d(q)))
        return d.min(axis=1), [self._self_name(k) for k in np.argmin(d, axis=1)]

    def _self_name(self, pair: int) -> str:
        return f'self ({self.self_pair_names[pair]})'

    def colliding(self, q: Array) -> Mask:
        """Mask (m,) of configurations (q (m, 6)) closer than the margin to something: the
        compiled scan with every state a path of its own (each stops at its first item in
        collision); the same decision as ``clearance(q)[0] < margin``."""
        q = np.atleast_2d(q)
        return self._first_hits(q, np.arange(len(q) + 1), -1) == 0


# -- the compiled first-collision scan -------------------------------------------------------
