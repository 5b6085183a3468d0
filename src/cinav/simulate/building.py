"""A simulated building for the optical walks of thesis appendix D (D.1, D.3).

The thesis recorded its five optical walks in two floors of the building of the Facultad de
Informática de San Sebastián. We cannot have that building, so this module draws one that
has what the walks describe: on the third floor a laboratory, a corridor and two halls
joined by a second corridor (walks 01–03), the first hall furnished with couches, cabinets
and plant pots; on the first floor a large, very regular hall with a grid of columns,
stairs and a wall of windows (walks 04–05).

The model is a 2-D floor plan in metres (x east, y north, z up from the floor) made of
vertical textured rectangles, :class:`Segment`: walls (full height, floor to ceiling),
faces of boxes (columns, furniture, lower than the ceiling, so that they hide the lower part
of the wall behind them), posters and notice boards (thin patches 1 cm in front of a wall),
recessed doors, windows and the risers of a stair flight. Floors and ceilings are textured
by rectangular zones. Every texture is procedural (:mod:`cinav.simulate._textures`) and
drawn from a seeded :class:`numpy.random.Generator`, so a seed gives one building.

:data:`NOMINAL_PATHS` holds the polyline each walk follows in its floor; their lengths and
right-angle turns are those of D.3 (see :func:`path_length`, :func:`turn_angles`).
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from cinav.errors import ConfigError, InputError
from cinav.simulate import _textures as tx

__all__ = [
    "FLOOR_OF_WALK",
    "NOMINAL_PATHS",
    "Building",
    "Segment",
    "Texture",
    "Zone",
    "building_for_walk",
    "floor1",
    "floor3",
    "path_length",
    "turn_angles",
]

#: kinds of segments; "window" is a wall the sun passes through between its glass heights
SEGMENT_KINDS = ("wall", "box", "poster", "door", "window", "glass", "lintel", "stairs")


@dataclass(frozen=True)
class Texture:
    """A texture image and the size in metres that one copy of it covers.

    Attributes
    ----------
    image : ndarray of float32, shape (rows, cols)
        Reflectances, row 0 at the top; above 1 for emissive parts (lamps, window glass).
    width_m, height_m : float
        Size of one copy: along the segment (u) and in height (v) on walls; along x and y
        on floors and ceilings.
    """

    image: np.ndarray
    width_m: float
    height_m: float


@dataclass(frozen=True)
class Segment:
    """One vertical textured rectangle (or trapezoid) of the floor plan.

    Attributes
    ----------
    a, b : (float, float)
        End points in the plan, metres.
    z0, z1 : (float, float)
        Bottom and top heights at ``a`` and at ``b`` (linear in between: a stair stringer
        has a sloping top).
    texture : str
        Name of a texture of the building.
    u_offset_m : float
        Position along the texture where ``a`` lies, so that a wall broken by doors keeps
        one continuous texture.
    u_repeat_m, v_repeat_m : float or None
        Size of one copy of the texture on this segment; the texture's own size if None.
    z_top_m : float or None
        Height of the texture's top row; the segment's highest point if None.
    brightness : float
        Multiplies the texture.
    kind : str
        One of ``SEGMENT_KINDS``; ``"glass"`` does not cast shadows and ``"window"`` lets the
        sun through between the heights in ``glass``.
    glass : (float, float) or None
        For a ``"window"``: the sill and top heights of its glass.
    """

    a: tuple[float, float]
    b: tuple[float, float]
    z0: tuple[float, float]
    z1: tuple[float, float]
    texture: str
    u_offset_m: float = 0.0
    u_repeat_m: float | None = None
    v_repeat_m: float | None = None
    z_top_m: float | None = None
    brightness: float = 1.0
    kind: str = "wall"
    glass: tuple[float, float] | None = None

    @property
    def length_m(self) -> float:
        return math.hypot(self.b[0] - self.a[0], self.b[1] - self.a[1])


@dataclass(frozen=True)
class Zone:
    """A rectangle of floor or ceiling with one texture; later zones cover earlier ones.

    ``offset`` shifts the texture (e.g. to centre the lamps of a corridor on its axis).
    """

    x0: float
    y0: float
    x1: float
    y1: float
    texture: str
    brightness: float = 1.0
    offset: tuple[float, float] = (0.0, 0.0)


@dataclass
class Building:
    """A floor of the simulated building: textures, segments and floor / ceiling zones.

    Build one with the ``add_*`` and drawing methods, or take a ready floor from
    :func:`floor3` or :func:`floor1`.

    Parameters
    ----------
    name : str
    ceiling_height_m : float
        Height of the (flat) ceiling; walls reach it.

    Examples
    --------
    A room of 4 × 3 m with a poster:

    >>> import numpy as np
    >>> b = Building("room", ceiling_height_m=2.5)
    >>> b.add_texture("white", np.full((8, 8), 0.8, np.float32), 1.0, 2.5)
    'white'
    >>> b.add_texture("red", np.full((8, 8), 0.3, np.float32), 0.6, 0.8)
    'red'
    >>> segs = b.walls([(0, 0), (4, 0), (4, 3), (0, 3)], "white", closed=True)
    >>> p = b.poster((4, 0), (4, 3), side=+1, u_center=1.5, width=0.6, z=(1.0, 1.8),
    ...              texture="red")
    >>> len(b.segments), round(p.a[0], 2)
    (5, 3.99)
    """

    name: str
    ceiling_height_m: float
    textures: dict[str, Texture] = field(default_factory=dict)
    segments: list[Segment] = field(default_factory=list)
    floor_zones: list[Zone] = field(default_factory=list)
    ceiling_zones: list[Zone] = field(default_factory=list)

    # --- textures and raw segments ----------------------------------------------------

    def add_texture(self, name: str, image: np.ndarray, width_m: float, height_m: float) -> str:
        """Register a texture (float image, row 0 at the top) covering width × height metres."""
        img = np.ascontiguousarray(image, dtype=np.float32)
        if img.ndim != 2 or min(img.shape) < 1:
            raise InputError(f"texture {name!r} must be a 2-D image, got shape {img.shape}")
        if not (width_m > 0 and height_m > 0):
            raise InputError(
                f"texture {name!r} must cover a positive size, got {width_m}×{height_m}"
            )
        self.textures[name] = Texture(img, float(width_m), float(height_m))
        return name

    def add_segment(self, segment: Segment) -> Segment:
        if segment.texture not in self.textures:
            raise InputError(f"segment uses unknown texture {segment.texture!r}")
        if segment.kind not in SEGMENT_KINDS:
            raise InputError(f"segment kind must be one of {SEGMENT_KINDS}, got {segment.kind!r}")
        if segment.length_m <= 0:
            raise InputError(f"segment from {segment.a} to {segment.b} has no length")
        self.segments.append(segment)
        return segment

    def wall(
        self,
        a: Sequence[float],
        b: Sequence[float],
        texture: str,
        *,
        z: tuple[float, float] | None = None,
        u_offset_m: float = 0.0,
        kind: str = "wall",
        brightness: float = 1.0,
        **extra,
    ) -> Segment:
        """A vertical rectangle from ``a`` to ``b``, heights ``z`` (floor to ceiling if None)."""
        z0, z1 = (0.0, self.ceiling_height_m) if z is None else z
        return self.add_segment(
            Segment(
                (float(a[0]), float(a[1])),
                (float(b[0]), float(b[1])),
                (float(z0), float(z0)),
                (float(z1), float(z1)),
                texture,
                u_offset_m=u_offset_m,
                kind=kind,
                brightness=brightness,
                **extra,
            )
        )

    def walls(self, points: Sequence[Sequence[float]], texture: str, *, closed: bool = False):
        """Full-height walls along a polyline, the texture continuous around corners."""
        pts = [tuple(map(float, p)) for p in points]
        if closed:
            pts.append(pts[0])
        out, u = [], 0.0
        for p, q in itertools.pairwise(pts):
            out.append(self.wall(p, q, texture, u_offset_m=u))
            u += math.hypot(q[0] - p[0], q[1] - p[1])
        return out

    # --- things on walls ----------------------------------------------------------------

    @staticmethod
    def _frame(a, b):
        a, b = np.asarray(a, float), np.asarray(b, float)
        e = b - a
        length = float(np.hypot(*e))
        t = e / length
        return a, t, np.array([-t[1], t[0]]), length

    def poster(
        self,
        a: Sequence[float],
        b: Sequence[float],
        *,
        side: int,
        u_center: float,
        width: float,
        z: tuple[float, float],
        texture: str,
        kind: str = "poster",
        offset_m: float = 0.01,
        brightness: float = 1.0,
    ) -> Segment:
        """A flat patch on the wall from ``a`` to ``b``, ``offset_m`` in front of it.

        ``side`` = +1 puts it on the left of a → b (the side a room traced counter-clockwise
        lies on), −1 on the right; ``u_center`` is measured from ``a``.
        """
        p, t, n, _ = self._frame(a, b)
        n = n * side
        c = p + t * u_center + n * offset_m
        # ordered so that the texture reads left to right for a viewer on that side: the
        # viewer's right is -t on the left side of a → b and +t on its right side
        s, e = (c - t * width / 2, c + t * width / 2)
        if side > 0:
            s, e = e, s
        return self.add_segment(
            Segment(
                (float(s[0]), float(s[1])),
                (float(e[0]), float(e[1])),
                (z[0], z[0]),
                (z[1], z[1]),
                texture,
                u_repeat_m=width,
                v_repeat_m=z[1] - z[0],
                kind=kind,
                brightness=brightness,
            )
        )

    def feature_wall(
        self,
        a: Sequence[float],
        b: Sequence[float],
        texture: str,
        *,
        side: int = 1,
        doors: Sequence[tuple] = (),
        openings: Sequence[tuple] = (),
        windows: Sequence[tuple] = (),
        door_height_m: float = 2.05,
        depth_m: float = 0.1,
    ) -> list[Segment]:
        """A full-height wall from ``a`` to ``b`` broken by doors, openings and windows.

        Positions are measured from ``a`` along the wall; ``side`` says where the room is
        (as in :meth:`poster`).

        - ``doors``: ``(u_center, width, texture)``: a closed door recessed ``depth_m``
          into the wall, with its reveals and a lintel above ``door_height_m``;
        - ``openings``: ``(u_center, width)`` or ``(u_center, width, lintel)``: a gap one
          can drive through; with a lintel (a doorway) when ``lintel`` is a height, a plain
          gap (a corridor joining a hall) when it is None;
        - ``windows``: ``(u_center, width, sill, top, glass_texture)``: a wall the sun
          passes through between ``sill`` and ``top``, glass drawn 1 cm inside.
        """
        p, t, n, length = self._frame(a, b)
        n = n * side
        H = self.ceiling_height_m
        holes = []  # (u0, u1, kind, params)
        for d in doors:
            holes.append((d[0] - d[1] / 2, d[0] + d[1] / 2, "door", d))
        for o in openings:
            holes.append((o[0] - o[1] / 2, o[0] + o[1] / 2, "opening", o))
        for w in windows:
            holes.append((w[0] - w[1] / 2, w[0] + w[1] / 2, "window", w))
        holes.sort(key=lambda h: h[0])
        out: list[Segment] = []
        u = 0.0

        def pt(uu: float, back: float = 0.0):
            q = p + t * uu - n * back
            return (float(q[0]), float(q[1]))

        for u0, u1, kind, prm in holes:
            if u0 < u - 1e-9 or u1 > length + 1e-9:
                raise InputError(f"{kind} at {prm[0]} m does not fit the wall or overlaps")
            if u0 > u:
                out.append(self.wall(pt(u), pt(u0), texture, u_offset_m=u))
            if kind == "window":
                sill, top, glass_tex = prm[2], prm[3], prm[4]
                out.append(
                    self.wall(
                        pt(u0), pt(u1), texture, u_offset_m=u0, kind="window", glass=(sill, top)
                    )
                )
                out.append(
                    self.poster(
                        a, b, side=side, u_center=(u0 + u1) / 2, width=u1 - u0,
                        z=(sill, top), texture=glass_tex, kind="glass",
                    )
                )  # fmt: skip
            else:
                lintel = door_height_m if kind == "door" else (prm[2] if len(prm) > 2 else 2.1)
                if lintel is not None:
                    out.append(
                        self.wall(
                            pt(u0), pt(u1), texture, z=(lintel, H), u_offset_m=u0, kind="lintel"
                        )
                    )
                if kind == "door":
                    # traced so that the door reads left to right from the room
                    da, db = pt(u0, depth_m), pt(u1, depth_m)
                    if side > 0:
                        da, db = db, da
                    out.append(
                        self.add_segment(
                            Segment(da, db, (0.0, 0.0), (H, H), prm[2], u_repeat_m=u1 - u0,
                                    kind="door")
                        )
                    )  # fmt: skip
                if lintel is not None:  # reveals of the doorway
                    out.append(self.wall(pt(u0), pt(u0, depth_m), texture, u_offset_m=u0))
                    out.append(self.wall(pt(u1, depth_m), pt(u1), texture, u_offset_m=u1))
            u = u1
        if u < length:
            out.append(self.wall(pt(u), pt(length), texture, u_offset_m=u))
        return out

    def box(
        self,
        x0: float,
        y0: float,
        x1: float,
        y1: float,
        height: float,
        texture: str,
        *,
        front: str | None = None,
        front_texture: str | None = None,
        kind: str = "box",
        stretch: bool = True,
    ) -> list[Segment]:
        """An axis-aligned box (column, couch, cabinet, plant pot) standing on the floor.

        Faces are traced counter-clockwise (south, east, north, west), so that the outside
        is on the right of each face (``side=-1`` for :meth:`poster`) and textures read left
        to right from outside; ``front`` ("s", "e", "n" or "w") gets
        ``front_texture``. With ``stretch`` a face maps its texture once across its width
        (a cabinet's doors); otherwise the texture repeats at its own size.

        The top of a box is not drawn: keep boxes taller than the camera (0.45 m), or at
        its height, so that their tops are never seen.
        """
        x0, x1 = sorted((float(x0), float(x1)))
        y0, y1 = sorted((float(y0), float(y1)))
        faces = {
            "s": ((x0, y0), (x1, y0)),
            "e": ((x1, y0), (x1, y1)),
            "n": ((x1, y1), (x0, y1)),
            "w": ((x0, y1), (x0, y0)),
        }
        out = []
        for key, (a, b) in faces.items():
            tex = front_texture if (front == key and front_texture) else texture
            w = math.hypot(b[0] - a[0], b[1] - a[1])
            out.append(
                self.add_segment(
                    Segment(a, b, (0.0, 0.0), (height, height), tex,
                            u_repeat_m=w if stretch else None,
                            v_repeat_m=height if stretch else None, kind=kind)
                )
            )  # fmt: skip
        return out

    # --- floors and ceilings ------------------------------------------------------------

    def floor_zone(self, x0, y0, x1, y1, texture: str, **kw) -> Zone:
        z = Zone(float(x0), float(y0), float(x1), float(y1), texture, **kw)
        if texture not in self.textures:
            raise InputError(f"floor zone uses unknown texture {texture!r}")
        self.floor_zones.append(z)
        return z

    def ceiling_zone(self, x0, y0, x1, y1, texture: str, **kw) -> Zone:
        z = Zone(float(x0), float(y0), float(x1), float(y1), texture, **kw)
        if texture not in self.textures:
            raise InputError(f"ceiling zone uses unknown texture {texture!r}")
        self.ceiling_zones.append(z)
        return z

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of every segment and zone, metres."""
        xs = [c for s in self.segments for c in (s.a[0], s.b[0])]
        ys = [c for s in self.segments for c in (s.a[1], s.b[1])]
        for z in self.floor_zones + self.ceiling_zones:
            xs += [z.x0, z.x1]
            ys += [z.y0, z.y1]
        if not xs:
            return (0.0, 0.0, 0.0, 0.0)
        return (min(xs), min(ys), max(xs), max(ys))


# --- the nominal paths of D.3 -------------------------------------------------------------

_WALK2 = ((1.5, 2.5), (5.0, 2.5), (5.0, -17.5), (-3.0, -17.5), (-3.0, -34.5), (8.5, -34.5))

NOMINAL_PATHS: dict[int, np.ndarray] = {
    # 01 Lab–Corridor–Hall: right through the lab door, the corridor, right into the hall,
    # round the furniture to the door of the stairs
    1: np.array(
        [
            (1.2, 2.5),
            (5.0, 2.5),
            (5.0, -17.5),
            (0.5, -17.5),
            (-1.5, -18.3),
            (-6.5, -18.3),
            (-8.3, -17.5),
            (-10.3, -17.5),
        ]
    ),
    # 02 Lab–Corridor–Hall–Corridor–Hall: right, right, left, left; stops in front of a door
    2: np.array(_WALK2),
    # 03 the same in the opposite direction
    3: np.array(_WALK2[::-1]),
    # 04 Hall 1: a rectangle round the middle columns of the first floor hall, clockwise
    4: np.array([(12.5, 7.0), (5.4, 7.0), (5.4, 13.1), (19.6, 13.1), (19.6, 7.0), (12.5, 7.0)]),
    # 05 Hall 2: the same rectangle counter-clockwise
    5: np.array([(12.5, 7.0), (19.6, 7.0), (19.6, 13.1), (5.4, 13.1), (5.4, 7.0), (12.5, 7.0)]),
}
"""Walk number → nominal polyline (k, 2) in metres in its floor's plan."""

FLOOR_OF_WALK: dict[int, int] = {1: 3, 2: 3, 3: 3, 4: 1, 5: 1}
"""Walk number → floor of the building (third floor: walks 01–03; first floor: 04–05)."""


def path_length(path: np.ndarray) -> float:
    """Length of a polyline (k, 2), in its units.

    >>> path_length(np.array([[0, 0], [3, 0], [3, 4]]))
    7.0
    """
    p = np.asarray(path, dtype=float)
    return float(np.hypot(*np.diff(p, axis=0).T).sum())


def turn_angles(path: np.ndarray) -> np.ndarray:
    """Signed heading changes (degrees, counter-clockwise positive) at the inner vertices.

    A right turn is negative, as θ decreases (the thesis's frame, figure D.3).

    >>> turn_angles(np.array([[0, 0], [1, 0], [1, -1], [2, -1]])).round(1).tolist()
    [-90.0, 90.0]
    """
    d = np.diff(np.asarray(path, dtype=float), axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return np.degrees((np.diff(h) + np.pi) % (2 * np.pi) - np.pi)


# --- floors ---------------------------------------------------------------------------------


def _posters(b: Building, rng, prefix: str, n: int) -> list[str]:
    names = []
    for i in range(n):
        w = float(rng.choice([0.42, 0.5, 0.6, 0.7, 0.84]))
        h = float(rng.choice([0.6, 0.7, 0.84, 1.0]))
        names.append(b.add_texture(f"{prefix}{i}", tx.poster(rng, width_m=w, height_m=h), w, h))
    return names


def _hang(b: Building, a, c, side, u, name, z0=1.05):
    """Hang poster ``name`` (its own size) on the wall a → c, centred at u, bottom at z0."""
    t = b.textures[name]
    return b.poster(a, c, side=side, u_center=u, width=t.width_m, z=(z0, z0 + t.height_m),
                    texture=name)  # fmt: skip


def _doors(b: Building, rng, prefix: str, n: int, H: float, width=0.9) -> list[str]:
    return [
        b.add_texture(
            f"{prefix}{i}",
            tx.door(rng, width_m=width, wall_height_m=H, sign=bool(i % 3), glass=(i % 4 == 1)),
            width,
            H,
        )
        for i in range(n)
    ]


@functools.lru_cache(maxsize=4)
def floor3(seed: int = 0) -> Building:
    """The third floor: a laboratory, corridor 1, hall 1 (furnished), corridor 2, hall 2.

    Layout (metres, x east, y north): the lab x∈[0, 8], y∈[0, 7] with windows on its north
    wall and a doorway at x = 5 in its south wall; corridor 1 (2.4 m wide) runs south from
    it to hall 1, x∈[−12, 7.5], y∈[−23, −15.5], whose west wall has the door to the stairs
    and whose south wall has windows and the mouth of corridor 2 (x∈[−4.2, −1.8]), which
    leads to hall 2, x∈[−6, 10], y∈[−38, −32.5], with a door in its east wall.

    The result is cached: treat it as read-only.
    """
    rng = np.random.default_rng([int(seed), 3])
    H = 2.7
    b = Building("floor 3", ceiling_height_m=H)
    T = b.add_texture
    T("lab_wall", tx.painted_wall(rng, H, base=0.78), 2.0, H)
    T("corr1_wall", tx.painted_wall(rng, H, base=0.7, dado=(1.0, 0.42)), 2.0, H)
    T("corr2_wall", tx.painted_wall(rng, H, base=0.6, dado=(0.9, 0.3), rail_m=2.0), 2.0, H)
    T("corr2_wood", tx.wood_panels(rng, H, base=0.4), 2.0, H)
    T("hall1_wood", tx.wood_panels(rng, H, base=0.5, plank_m=0.25), 2.0, H)
    T("hall1_brick", tx.brick(rng, base=0.45), 1.2, 0.6)
    T("hall1_wall", tx.painted_wall(rng, H, base=0.74, rail_m=1.0), 2.0, H)
    T("hall1_tiles", tx.tiles(rng, base=0.8, var=0.04, grout=0.55), 0.8, 0.8)
    T("hall2_wall", tx.painted_wall(rng, H, base=0.66, dado=(1.2, 0.5)), 2.0, H)
    T("hall2_brick", tx.brick(rng, base=0.32, var=0.06, mortar=0.55), 1.2, 0.6)
    T("glass", tx.window_glass(rng, width_m=1.4, height_m=1.4, level=1.9), 1.4, 1.4)
    T("glass_wide", tx.window_glass(rng, width_m=1.6, height_m=1.6, level=1.9), 1.6, 1.6)
    T("whiteboard", tx.whiteboard(rng, width_m=2.0, height_m=1.2), 2.0, 1.2)
    T("desk", tx.cabinet(rng, width_m=1.6, height_m=0.75, metal=False), 1.6, 0.75)
    T("shelf", tx.cabinet(rng, width_m=1.0, height_m=1.9), 1.0, 1.9)
    T("shelf_side", tx.plaster(rng, (0.5, 1.9), base=0.5, amp=0.02), 0.5, 1.9)
    T("couch", tx.fabric(rng, width_m=2.0, height_m=0.85), 2.0, 0.85)
    T("couch_red", tx.fabric(rng, width_m=1.4, height_m=0.85, base=0.35), 1.4, 0.85)
    T("plant", tx.plant(rng, width_m=0.5, height_m=1.2), 0.5, 1.2)
    T("vending", tx.cabinet(rng, width_m=0.9, height_m=1.8), 0.9, 1.8)
    T("vending_front", tx.poster(rng, width_m=0.9, height_m=1.8) * 1.4, 0.9, 1.8)
    T("extinguisher", tx.cabinet(rng, width_m=0.3, height_m=0.6, metal=False) * 0.6, 0.3, 0.6)
    T("linoleum", tx.linoleum(rng, base=0.42), 2.0, 2.0)
    T("terrazzo", tx.terrazzo(rng, base=0.5), 1.0, 1.0)
    T("terrazzo_dark", tx.terrazzo(rng, base=0.38), 1.0, 1.0)
    T("hall_tiles", tx.floor_tiles(rng, tile_m=0.5, base=0.55), 2.0, 2.0)
    T("ceil_lamps", tx.ceiling(rng, n=4, lamp=(1, 2)), 2.4, 2.4)
    T("ceil_corr", tx.ceiling(rng, n=4, lamp=(2, 1)), 2.4, 2.4)
    T("ceil_hall", tx.ceiling(rng, n=4, lamp=(2, 2), base=0.8), 2.4, 2.4)
    posters = iter(_posters(b, rng, "poster", 24))
    boards = [b.add_texture(f"board{i}", tx.cork_board(rng, width_m=1.5, height_m=1.0), 1.5, 1.0)
              for i in range(4)]  # fmt: skip
    doors = iter(_doors(b, rng, "door", 12, H))
    stairs_door = T(
        "stairs_door", tx.door(rng, width_m=1.6, wall_height_m=H, base=0.3, glass=True), 1.6, H
    )

    # laboratory (walls counter-clockwise, room on the left)
    b.feature_wall((0, 0), (8, 0), "lab_wall", openings=[(5.0, 1.1)])
    b.feature_wall((8, 0), (8, 7), "lab_wall")
    b.feature_wall(
        (8, 7), (0, 7), "lab_wall",
        windows=[(u, 1.4, 0.9, 2.3, "glass") for u in (1.5, 4.0, 6.5)],
    )  # fmt: skip
    b.feature_wall((0, 7), (0, 0), "lab_wall", doors=[(5.8, 0.9, next(doors))])
    b.poster((8, 0), (8, 7), side=1, u_center=3.6, width=2.0, z=(0.9, 2.1), texture="whiteboard")
    _hang(b, (8, 0), (8, 7), 1, 1.2, next(posters))
    _hang(b, (0, 7), (0, 0), 1, 1.6, next(posters))
    _hang(b, (0, 0), (8, 0), 1, 2.0, next(posters))
    _hang(b, (0, 0), (8, 0), 1, 7.0, next(posters), z0=1.2)
    b.box(0.5, 4.6, 3.7, 5.4, 0.75, "desk", stretch=False)
    b.box(4.3, 4.6, 7.5, 5.4, 0.75, "desk", stretch=False)
    b.box(0.4, 0.3, 3.4, 1.1, 0.75, "desk", stretch=False)
    b.box(6.3, 0.3, 7.7, 1.5, 0.75, "desk", stretch=False)
    b.box(7.5, 5.8, 7.98, 6.8, 1.9, "shelf_side", front="w", front_texture="shelf")
    b.box(0.02, 2.2, 0.5, 3.2, 1.9, "shelf_side", front="e", front_texture="shelf")
    b.box(0.02, 3.2, 0.5, 4.2, 1.9, "shelf_side", front="e", front_texture="shelf")
    b.floor_zone(0, 0, 8, 7, "linoleum")
    b.ceiling_zone(0, 0, 8, 7, "ceil_lamps", offset=(0.4, 0.3))

    # corridor 1, x in [3.8, 6.2], from the lab (y = 0) to hall 1 (y = -15.5)
    b.feature_wall(
        (3.8, 0), (3.8, -15.5), "corr1_wall",
        doors=[(2.5, 0.9, next(doors)), (7.0, 0.9, next(doors)), (11.5, 0.9, next(doors))],
    )  # fmt: skip
    b.feature_wall(
        (6.2, -15.5), (6.2, 0), "corr1_wall",
        doors=[(3.0, 0.9, next(doors)), (9.0, 0.9, next(doors))],
    )  # fmt: skip
    w_a, w_b = (3.8, 0), (3.8, -15.5)
    _hang(b, w_a, w_b, 1, 4.6, next(posters))
    _hang(b, w_a, w_b, 1, 9.2, next(posters), z0=1.2)
    b.poster(w_a, w_b, side=1, u_center=13.6, width=1.5, z=(0.9, 1.9), texture=boards[0])
    b.poster(w_a, w_b, side=1, u_center=8.2, width=0.3, z=(0.7, 1.3), texture="extinguisher")
    e_a, e_b = (6.2, -15.5), (6.2, 0)
    b.poster(e_a, e_b, side=1, u_center=6.0, width=1.5, z=(0.9, 1.9), texture=boards[1])
    _hang(b, e_a, e_b, 1, 11.3, next(posters))
    _hang(b, e_a, e_b, 1, 13.6, next(posters), z0=0.95)
    b.floor_zone(3.8, -15.5, 6.2, 0, "terrazzo")
    b.ceiling_zone(3.8, -15.5, 6.2, 0, "ceil_corr", offset=(3.8, 0.0))

    # hall 1, x in [-12, 7.5], y in [-23, -15.5]
    b.feature_wall(
        (-12, -23), (7.5, -23), "hall1_wall",
        openings=[(9.0, 2.4, None)],
        windows=[(u, 1.6, 0.8, 2.4, "glass_wide") for u in (3.0, 5.5, 13.0, 15.5, 18.0)],
    )  # fmt: skip
    b.feature_wall((7.5, -23), (7.5, -15.5), "hall1_brick")
    b.wall((7.5, -15.5), (6.2, -15.5), "hall1_wood")
    b.feature_wall((3.8, -15.5), (-12, -15.5), "hall1_wood", doors=[(13.9, 0.9, next(doors))])
    b.feature_wall((-12, -15.5), (-12, -23), "hall1_tiles", doors=[(2.0, 1.6, stairs_door)])
    n_a, n_b = (3.8, -15.5), (-12, -15.5)
    b.poster(n_a, n_b, side=1, u_center=4.3, width=1.5, z=(1.0, 2.0), texture=boards[2])
    _hang(b, n_a, n_b, 1, 1.8, next(posters), z0=1.15)
    _hang(b, n_a, n_b, 1, 12.6, next(posters), z0=1.15)
    _hang(b, (7.5, -23), (7.5, -15.5), 1, 3.8, next(posters), z0=1.0)
    _hang(b, (-12, -15.5), (-12, -23), 1, 3.9, next(posters), z0=1.1)
    _hang(b, (-12, -23), (7.5, -23), 1, 10.8, next(posters), z0=1.0)
    # the furnishings walk 01 goes round: couches, cabinets and plant pots
    b.box(-6.8, -17.2, -4.3, -16.35, 0.85, "couch", stretch=False)
    b.box(-7.6, -17.0, -7.05, -16.45, 1.2, "plant")
    b.box(-4.05, -16.95, -3.55, -16.45, 1.2, "plant")
    b.box(-1.6, -16.3, 0.6, -15.52, 0.85, "couch_red", stretch=False)
    b.box(-11.97, -22.4, -11.5, -21.4, 1.9, "shelf_side", front="e", front_texture="shelf")
    b.box(-11.97, -21.4, -11.5, -20.4, 1.9, "shelf_side", front="e", front_texture="shelf")
    b.box(1.8, -22.95, 4.0, -22.15, 0.85, "couch", stretch=False)
    b.box(-10.0, -21.0, -9.5, -20.5, 1.2, "plant")
    b.box(6.8, -22.9, 7.4, -22.3, 1.2, "plant")
    b.box(6.7, -16.5, 7.45, -15.55, 1.9, "shelf_side", front="w", front_texture="shelf")
    b.floor_zone(-12, -23, 7.5, -15.5, "hall_tiles")
    b.ceiling_zone(-12, -23, 7.5, -15.5, "ceil_hall", offset=(-1.0, -0.2))

    # corridor 2, x in [-4.2, -1.8], from hall 1 (y = -23) to hall 2 (y = -32.5)
    b.feature_wall((-4.2, -23), (-4.2, -32.5), "corr2_wood", doors=[(3.0, 0.9, next(doors))])
    b.feature_wall(
        (-1.8, -32.5), (-1.8, -23), "corr2_wall",
        doors=[(2.5, 0.9, next(doors)), (7.2, 0.9, next(doors))],
    )  # fmt: skip
    _hang(b, (-1.8, -32.5), (-1.8, -23), 1, 4.8, next(posters))
    _hang(b, (-4.2, -23), (-4.2, -32.5), 1, 6.2, next(posters), z0=1.2)
    b.poster((-4.2, -23), (-4.2, -32.5), side=1, u_center=8.0, width=1.5, z=(0.9, 1.9),
             texture=boards[3])  # fmt: skip
    b.floor_zone(-4.2, -32.5, -1.8, -23, "terrazzo")
    b.ceiling_zone(-4.2, -32.5, -1.8, -23, "ceil_corr", offset=(-4.2, 0.0))

    # hall 2, x in [-6, 10], y in [-38, -32.5]
    b.feature_wall(
        (-6, -38), (10, -38), "hall2_wall",
        windows=[(u, 1.6, 0.8, 2.4, "glass_wide") for u in (2.0, 5.0, 8.0, 11.0, 14.0)],
    )  # fmt: skip
    b.feature_wall((10, -38), (10, -32.5), "hall2_brick", doors=[(3.5, 0.9, next(doors))])
    b.feature_wall((10, -32.5), (-1.8, -32.5), "hall2_wall", doors=[(3.0, 0.9, next(doors))])
    b.wall((-4.2, -32.5), (-6, -32.5), "hall2_wall")
    b.feature_wall((-6, -32.5), (-6, -38), "hall2_brick")
    _hang(b, (10, -38), (10, -32.5), 1, 1.6, next(posters), z0=1.1)
    _hang(b, (10, -38), (10, -32.5), 1, 4.9, next(posters), z0=1.2)
    _hang(b, (10, -32.5), (-1.8, -32.5), 1, 5.8, next(posters), z0=1.1)
    _hang(b, (10, -32.5), (-1.8, -32.5), 1, 10.2, next(posters), z0=1.0)
    _hang(b, (-6, -32.5), (-6, -38), 1, 2.7, next(posters), z0=1.0)
    b.box(1.0, -33.35, 1.9, -32.55, 1.8, "vending", front="s", front_texture="vending_front")
    b.box(1.95, -33.35, 2.85, -32.55, 1.8, "vending", front="s", front_texture="vending_front")
    b.box(9.35, -37.95, 9.9, -37.4, 1.2, "plant")
    b.box(-5.9, -37.95, -5.35, -37.4, 1.2, "plant")
    b.box(3.0, -37.95, 6.0, -37.5, 0.45, "couch_red", stretch=False)
    b.floor_zone(-6, -38, 10, -32.5, "terrazzo_dark")
    b.ceiling_zone(-6, -38, 10, -32.5, "ceil_hall", offset=(0.3, -0.5))
    return b


@functools.lru_cache(maxsize=4)
def floor1(seed: int = 0) -> Building:
    """The first floor: one large hall, x∈[0, 30], y∈[0, 20], 3.6 m high.

    A regular grid of 0.6 m concrete columns (x = 3, 9, …, 27; y = 4, 10, 16), a wall of
    tall windows to the south and more windows to the west (natural light), doors and notice
    boards on the north and east walls, a reception counter, and a stair flight rising
    east along the north wall (x∈[22, 27.4]).

    The result is cached: treat it as read-only.
    """
    rng = np.random.default_rng([int(seed), 1])
    H = 3.6
    b = Building("floor 1", ceiling_height_m=H)
    T = b.add_texture
    T("wall", tx.painted_wall(rng, H, base=0.76, rail_m=1.1), 2.0, H)
    T("wall_dado", tx.painted_wall(rng, H, base=0.7, dado=(1.1, 0.4)), 2.0, H)
    T("brick", tx.brick(rng, base=0.5), 1.2, 0.6)
    T("column", tx.column(rng, width_m=0.6, height_m=H), 0.6, H)
    T("glass", tx.window_glass(rng, width_m=2.2, height_m=2.6, level=2.2), 2.2, 2.6)
    T("glass_w", tx.window_glass(rng, width_m=2.0, height_m=2.6, level=2.2), 2.0, 2.6)
    T("counter", tx.cabinet(rng, width_m=4.0, height_m=1.1, metal=False), 4.0, 1.1)
    T("counter_side", tx.plaster(rng, (0.8, 1.1), base=0.4, amp=0.02), 0.8, 1.1)
    T("vending", tx.cabinet(rng, width_m=0.9, height_m=1.8), 0.9, 1.8)
    T("vending_front", tx.poster(rng, width_m=0.9, height_m=1.8) * 1.4, 0.9, 1.8)
    T("bench", tx.fabric(rng, width_m=2.0, height_m=0.45, base=0.3, seat_m=0.3), 2.0, 0.45)
    T("plant", tx.plant(rng, width_m=0.6, height_m=1.4), 0.6, 1.4)
    T("riser", tx.stairs_front(rng, width_m=1.6, height_m=0.2, riser_m=0.2), 1.6, 0.2)
    T("stair_side", tx.stairs_side(rng, width_m=2.0, height_m=1.0), 2.0, 1.0)
    T("stand", tx.plaster(rng, (1.6, 1.9), base=0.3, amp=0.02), 1.6, 1.9)
    T("floor", tx.floor_tiles(rng, tile_m=0.6, base=0.52, var=0.03), 2.4, 2.4)
    T("ceil", tx.ceiling(rng, n=4, lamp=(1, 1), base=0.7, px_per_tile=30), 3.6, 3.6)
    posters = iter(_posters(b, rng, "poster", 20))
    boards = [b.add_texture(f"board{i}", tx.cork_board(rng, width_m=1.5, height_m=1.0), 1.5, 1.0)
              for i in range(3)]  # fmt: skip
    column_posters = iter(
        [
            T(f"column_poster{i}", tx.poster(rng, width_m=0.5, height_m=0.7), 0.5, 0.7)
            for i in range(6)
        ]
    )
    doors = iter(_doors(b, rng, "door", 8, H, width=1.0))
    T("entrance", tx.door(rng, width_m=1.8, wall_height_m=H, base=0.25, glass=True), 1.8, H)

    b.feature_wall(
        (0, 0), (30, 0), "wall",
        windows=[(1.5 + 3 * k, 2.2, 0.4, 3.0, "glass") for k in range(10)],
    )  # fmt: skip
    b.feature_wall(
        (30, 0), (30, 20), "brick",
        doors=[(4.0, 1.8, "entrance"), (9.5, 1.0, next(doors)), (15.0, 1.0, next(doors))],
    )  # fmt: skip
    b.feature_wall(
        (30, 20), (0, 20), "wall_dado",
        doors=[(11.0, 1.0, next(doors)), (20.0, 1.0, next(doors)), (26.0, 1.0, next(doors))],
    )  # fmt: skip
    b.feature_wall(
        (0, 20), (0, 0), "wall",
        windows=[(u, 2.0, 0.4, 3.0, "glass_w") for u in (5.0, 9.0, 13.0, 17.0)],
    )  # fmt: skip
    _hang(b, (30, 0), (30, 20), 1, 7.0, next(posters), z0=1.2)
    _hang(b, (30, 0), (30, 20), 1, 13.6, next(posters), z0=1.1)
    b.poster((30, 0), (30, 20), side=1, u_center=17.8, width=1.5, z=(1.0, 2.0), texture=boards[0])
    b.poster((30, 20), (0, 20), side=1, u_center=14.0, width=1.5, z=(1.1, 2.1), texture=boards[1])
    _hang(b, (30, 20), (0, 20), 1, 16.5, next(posters), z0=1.2)
    _hang(b, (30, 20), (0, 20), 1, 22.5, next(posters), z0=1.2)
    _hang(b, (30, 20), (0, 20), 1, 28.0, next(posters), z0=1.1)
    b.poster((0, 20), (0, 0), side=1, u_center=1.8, width=1.5, z=(1.0, 2.0), texture=boards[2])
    _hang(b, (0, 20), (0, 0), 1, 11.0, next(posters), z0=1.3)
    _hang(b, (0, 20), (0, 0), 1, 19.0, next(posters), z0=1.2)

    # the grid of columns, some with a poster on one face
    k = 0
    for y in (4.0, 10.0, 16.0):
        for x in (3.0, 9.0, 15.0, 21.0, 27.0):
            b.box(x - 0.3, y - 0.3, x + 0.3, y + 0.3, H, "column")
            if k % 3 == 1:  # the south or the north face, traced as box() traces them
                south = ((x - 0.3, y - 0.3), (x + 0.3, y - 0.3))
                north = ((x + 0.3, y + 0.3), (x - 0.3, y + 0.3))
                a_, c_ = south if k % 2 else north
                _hang(b, a_, c_, -1, 0.3, next(column_posters), z0=1.1)
            k += 1

    # stair flight rising east along the north wall, risers facing west
    x0, run, rise, n_steps = 22.0, 0.3, 0.2, 18
    for i in range(n_steps):
        x = x0 + i * run
        top = min(H, (i + 1) * rise)
        b.add_segment(
            Segment((x, 18.4), (x, 20.0), (0.0, 0.0), (top, top), "riser", v_repeat_m=rise,
                    z_top_m=top, kind="stairs")
        )  # fmt: skip
    x_end = x0 + n_steps * run
    b.add_segment(  # the stringer with its balustrade, seen from the hall (south)
        Segment((x0, 18.4), (x_end, 18.4), (0.0, 0.0), (rise + 0.9, H), "stair_side",
                z_top_m=H, v_repeat_m=1.0, kind="stairs")
    )  # fmt: skip

    b.box(12.0, 18.6, 16.0, 19.4, 1.1, "counter_side", front="s", front_texture="counter")
    b.box(28.9, 10.5, 29.7, 11.4, 1.8, "vending", front="w", front_texture="vending_front")
    b.box(28.9, 11.45, 29.7, 12.35, 1.8, "vending", front="w", front_texture="vending_front")
    b.box(11.2, 9.95, 12.8, 10.05, 1.9, "stand", front="s", front_texture=next(posters))
    b.box(0.3, 7.0, 0.8, 9.0, 0.45, "bench", stretch=False)
    b.box(0.3, 11.0, 0.8, 13.0, 0.45, "bench", stretch=False)
    for x, y in ((3.0, 19.2), (8.9, 19.3), (29.2, 1.0), (20.4, 0.8), (1.0, 19.2)):
        b.box(x - 0.3, y - 0.3, x + 0.3, y + 0.3, 1.4, "plant")
    b.floor_zone(0, 0, 30, 20, "floor")
    b.ceiling_zone(0, 0, 30, 20, "ceil", offset=(1.2, 2.2))
    return b


def building_for_walk(walk: int, seed: int = 0) -> Building:
    """The floor of the building where ``walk`` (1–5) was recorded."""
    if walk not in FLOOR_OF_WALK:
        raise ConfigError(f"walk must be 1..5 (thesis appendix D.3), got {walk}")
    return floor3(seed) if FLOOR_OF_WALK[walk] == 3 else floor1(seed)
