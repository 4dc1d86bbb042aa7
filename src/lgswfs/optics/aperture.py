"""Telescope apertures: where the pupil transmits light (issue 22).

An :class:`Aperture` is the telescope's outer circle, its central obstruction, the vanes that
hold its secondary (:class:`Vane`; the usual radial spiders: :func:`radial_vanes`), and,
for a segmented primary, its segments: hexagons on a lattice with gaps between them
(:class:`HexagonalSegments`, the ELT's and TMT's), or circles and ellipses
(:class:`EllipticalSegment`, the GMT's seven mirrors). It answers one question,
:meth:`Aperture.transmits` (is the point (x, y) in the beam?), vectorised over any array of
points, and from it the sampled transmission of a grid of pixels (:meth:`Aperture.transmission`:
the fraction of each pixel's sub-samples that transmit) and the collecting area
(:meth:`Aperture.area`, exact where the geometry allows).

The models of the ELT, TMT and GMT (:func:`elt`, :func:`tmt`, :func:`gmt`) are built from their
published dimensions, each cited in its docstring; :func:`from_config` builds any of them, or a
circular (annular, spidered) aperture, from a telescope's configuration.

Conventions (DESIGN §2): positions in metres, origin at the pupil centre, x to the right, y up;
angles in degrees counter-clockwise from +x.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

SQRT3 = np.sqrt(3.0)


@dataclass(frozen=True)
class Vane:
    """An opaque strip (a spider leg) from ``start`` (x, y, m) along ``angle_deg`` for
    ``length`` (m), ``width`` (m) wide at its start and widening by ``divergence_deg`` on each
    side, over the points within ``max_radius`` (m) of the axis."""

    start: tuple[float, float]
    angle_deg: float
    width: float
    length: float = np.inf
    divergence_deg: float = 0.0
    max_radius: float = np.inf

    def __post_init__(self) -> None:
        if self.width <= 0:
            raise ValueError(f"a vane's width must be positive, got {self.width} m")

    def _frame(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(along, across) coordinates of points (m) from the start."""
        a = np.radians(self.angle_deg)
        dx, dy = x - self.start[0], y - self.start[1]
        return dx * np.cos(a) + dy * np.sin(a), -dx * np.sin(a) + dy * np.cos(a)

    def blocks(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean, the shape of ``x``: the points (m) the vane covers."""
        s, t = self._frame(x, y)
        half = self.width / 2 + np.tan(np.radians(self.divergence_deg)) * s
        inside = np.hypot(x, y) <= self.max_radius
        return (s >= 0) & (s <= self.length) & (np.abs(t) <= half) & inside

    def area_over(self, transmits: Any, reach: float, samples: int = 20001) -> float:
        """The vane's area over the part of the aperture ``transmits(x, y)`` accepts, m²: the
        integral of its width along its centre line there, up to ``reach`` (m) from its start."""
        s = np.linspace(0.0, min(self.length, reach), samples)
        a = np.radians(self.angle_deg)
        x, y = self.start[0] + s * np.cos(a), self.start[1] + s * np.sin(a)
        on = transmits(x, y) & (np.hypot(x, y) <= self.max_radius)
        width = self.width + 2 * np.tan(np.radians(self.divergence_deg)) * s
        return float(np.mean(width * on) * s[-1])


def radial_vanes(
    width: float, angles_deg: Any, start: float = 0.0, end: float = np.inf
) -> tuple[Vane, ...]:
    """Vanes of ``width`` (m) along the radii at ``angles_deg``, from radius ``start`` to
    ``end`` (m): the usual spiders of a secondary."""
    return tuple(
        Vane(
            (start * np.cos(np.radians(a)), start * np.sin(np.radians(a))),
            float(a),
            width,
            end - start,
        )
        for a in angles_deg
    )


@dataclass(frozen=True)
class RegularPolygon:
    """An opaque regular polygon of ``sides`` sides centred on the axis, its vertices at
    ``circumdiameter`` / 2 (m), the first at ``angle_deg``."""

    sides: int
    circumdiameter: float
    angle_deg: float = 0.0

    def blocks(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean, the shape of ``x``: the points (m) inside the polygon."""
        apothem = np.cos(np.pi / self.sides) * self.circumdiameter / 2
        out = np.ones(np.broadcast(x, y).shape, dtype=bool)
        for k in range(self.sides):
            n = np.radians(self.angle_deg + (k + 0.5) * 360.0 / self.sides)
            out &= x * np.cos(n) + y * np.sin(n) <= apothem
        return out


@dataclass(frozen=True)
class HexagonalSegments:
    """Hexagonal segments on a lattice of ``pitch`` (m, centre to centre), each ``pitch − gap``
    flat to flat, the lattice's first neighbour at ``angle_deg``; ``kept`` are the segments
    present, as axial lattice indices (q, r): centre = q a₁ + r a₂ with a₁ at ``angle_deg``
    and a₂ at ``angle_deg`` + 60°, both of length ``pitch``."""

    pitch: float
    gap: float
    angle_deg: float
    kept: frozenset[tuple[int, int]]

    def __post_init__(self) -> None:
        if not 0 <= self.gap < self.pitch - self.gap:
            raise ValueError(
                f"the segment gap {self.gap} m must be in [0, the segment's width "
                f"{self.pitch - self.gap:.4g} m)"
            )

    @property
    def flat_to_flat(self) -> float:
        """A segment's width between opposite flats, m."""
        return self.pitch - self.gap

    def centres(self) -> np.ndarray:
        """Centres of the kept segments, m, shape (n_segments, 2), sorted by (q, r)."""
        qr = np.array(sorted(self.kept), dtype=float).reshape(-1, 2)
        a1, a2 = self._axes()
        return qr[:, :1] * a1 + qr[:, 1:] * a2

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        a = np.radians(self.angle_deg)
        b = a + np.pi / 3
        return (
            self.pitch * np.array([np.cos(a), np.sin(a)]),
            self.pitch * np.array([np.cos(b), np.sin(b)]),
        )

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean, the shape of ``x``: the points (m) on a kept segment.

        Each point belongs to the lattice cell of its nearest centre (the hexagonal cells of a
        hexagonal lattice are its Voronoi cells), found by rounding its cube coordinates; it is
        on that segment if its distance to the centre along each of the three flat normals (the
        directions to the neighbours) is at most half the flat-to-flat width."""
        a1, a2 = self._axes()
        # axial coordinates: solve [a1 a2] (q, r) = (x, y)
        inv = np.linalg.inv(np.column_stack([a1, a2]))
        q = inv[0, 0] * x + inv[0, 1] * y
        r = inv[1, 0] * x + inv[1, 1] * y
        qi, ri = _cube_round(q, r)
        dx = x - (qi * a1[0] + ri * a2[0])
        dy = y - (qi * a1[1] + ri * a2[1])
        inside = np.ones(qi.shape, dtype=bool)
        for k in range(3):
            n = np.radians(self.angle_deg + 60.0 * k)
            inside &= np.abs(dx * np.cos(n) + dy * np.sin(n)) <= self.flat_to_flat / 2
        table, n = self._table()
        ok = (np.abs(qi) <= n) & (np.abs(ri) <= n)
        kept = np.zeros(qi.shape, dtype=bool)
        kept[ok] = table[qi[ok] + n, ri[ok] + n]
        return inside & kept

    def _table(self) -> tuple[np.ndarray, int]:
        """The kept segments as a boolean table indexed [q + n, r + n], and n."""
        n = max((max(abs(q), abs(r)) for q, r in self.kept), default=0)
        table = np.zeros((2 * n + 1, 2 * n + 1), dtype=bool)
        for q, r in self.kept:
            table[q + n, r + n] = True
        return table, n

    def __len__(self) -> int:
        return len(self.kept)

    def area(self) -> float:
        """Area of the kept segments, m² (a hexagon of flat-to-flat f has area √3 f² / 2)."""
        return len(self.kept) * SQRT3 / 2 * self.flat_to_flat**2

    def circumscribed(self) -> float:
        """Diameter of the smallest circle about the origin that contains every kept segment,
        m (through their farthest corners)."""
        corners = np.radians(self.angle_deg + 30.0 + 60.0 * np.arange(6))
        offsets = self.flat_to_flat / SQRT3 * np.stack([np.cos(corners), np.sin(corners)], -1)
        points = self.centres()[:, None, :] + offsets[None]
        return float(2 * np.hypot(points[..., 0], points[..., 1]).max())


def _cube_round(q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The axial indices of the hexagonal lattice point nearest to axial coordinates (q, r)."""
    s = -q - r
    qi, ri, si = np.rint(q), np.rint(r), np.rint(s)
    dq, dr, ds = np.abs(qi - q), np.abs(ri - r), np.abs(si - s)
    fix_q = (dq > dr) & (dq > ds)
    fix_r = ~fix_q & (dr > ds)
    qi = np.where(fix_q, -ri - si, qi)
    ri = np.where(fix_r, -qi - si, ri)
    return qi.astype(int), ri.astype(int)


@dataclass(frozen=True)
class EllipticalSegment:
    """An elliptical mirror (a circle seen face-on, or tilted: its projection) of axes
    ``width`` (m, along ``angle_deg``) and ``height`` (m, across it), centred at ``centre``
    (m), with a central hole of diameter ``hole`` (m)."""

    centre: tuple[float, float]
    width: float
    height: float
    angle_deg: float = 0.0
    hole: float = 0.0

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean, the shape of ``x``: the points (m) on the mirror."""
        a = np.radians(self.angle_deg)
        dx, dy = x - self.centre[0], y - self.centre[1]
        u = dx * np.cos(a) + dy * np.sin(a)
        v = -dx * np.sin(a) + dy * np.cos(a)
        inside = (u / (self.width / 2)) ** 2 + (v / (self.height / 2)) ** 2 <= 1.0
        return inside & (np.hypot(dx, dy) >= self.hole / 2)

    def area(self) -> float:
        """The mirror's area, m²."""
        return np.pi / 4 * (self.width * self.height - self.hole**2)

    def circumscribed(self, samples: int = 3601) -> float:
        """Diameter of the smallest circle about the origin that contains the mirror, m (its
        outline sampled at ``samples`` points)."""
        t = np.linspace(0, 2 * np.pi, samples)
        a = np.radians(self.angle_deg)
        u, v = self.width / 2 * np.cos(t), self.height / 2 * np.sin(t)
        x = self.centre[0] + u * np.cos(a) - v * np.sin(a)
        y = self.centre[1] + u * np.sin(a) + v * np.cos(a)
        return float(2 * np.hypot(x, y).max())


@dataclass(frozen=True)
class EllipticalSegments:
    """A primary of separate elliptical (or circular) mirrors, ``mirrors``; the same interface
    as :class:`HexagonalSegments`."""

    mirrors: tuple[EllipticalSegment, ...]

    def __len__(self) -> int:
        return len(self.mirrors)

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean, the shape of ``x``: the points (m) on a mirror."""
        out = np.zeros(np.broadcast(x, y).shape, dtype=bool)
        for m in self.mirrors:
            out |= m.contains(x, y)
        return out

    def area(self) -> float:
        """Area of the mirrors, m²."""
        return sum(m.area() for m in self.mirrors)

    def circumscribed(self) -> float:
        """Diameter of the smallest circle about the origin that contains every mirror, m."""
        return max(m.circumscribed() for m in self.mirrors)


@dataclass(frozen=True)
class Aperture:
    """A telescope aperture.

    Parameters
    ----------
    diameter : float
        Diameter of the circle about the centre that contains it, m: the pupil grid's extent.
        Without segments the aperture is that disc; with them, the segments' outline (they must
        fit in it).
    obstruction : float
        Diameter of the central obstruction, m (0: none).
    vanes : tuple of Vane
        The legs that hold the secondary (its spiders).
    blocked : tuple of RegularPolygon
        Other opaque parts on the axis (the GMT's truss attachment).
    segments : HexagonalSegments or EllipticalSegments, optional
        The primary's segments.
    name : str
        What it models.
    """

    diameter: float
    obstruction: float = 0.0
    vanes: tuple[Vane, ...] = ()
    blocked: tuple[RegularPolygon, ...] = ()
    segments: HexagonalSegments | EllipticalSegments | None = None
    name: str = "circular"

    def __post_init__(self) -> None:
        if self.diameter <= 0:
            raise ValueError(f"diameter must be positive, got {self.diameter}")
        if not 0 <= self.obstruction < self.diameter:
            raise ValueError(
                f"obstruction must be in [0, diameter = {self.diameter}), got {self.obstruction}"
            )
        wide = [v.width for v in self.vanes if v.width >= self.diameter / 2]
        if wide:
            raise ValueError(f"a vane {wide[0]} m wide leaves no pupil of {self.diameter} m")
        if self.segments is not None and self.circumscribed() > self.diameter * (1 + 1e-9):
            raise ValueError(
                f"the segments reach a diameter of {self.circumscribed():.4g} m, beyond the "
                f"aperture's {self.diameter:.4g} m"
            )

    def circumscribed(self) -> float:
        """Diameter of the smallest circle about the centre that contains the mirrors, m."""
        return self.diameter if self.segments is None else self.segments.circumscribed()

    def transmits(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean, the shape of ``x``: the points (m) in the beam."""
        out = self.mirrors(x, y)
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        for v in (*self.vanes, *self.blocked):
            out &= ~v.blocks(x, y)
        return out

    def mirrors(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Boolean, the shape of ``x``: the points (m) on the primary's mirrors, clear of the
        obstruction (the vanes and opaque polygons not counted)."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        return (np.hypot(x, y) >= self.obstruction / 2) & self._primary(x, y)

    def _primary(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The points (m) on the primary: its segments, or the disc of the diameter."""
        if self.segments is None:
            return np.hypot(x, y) <= self.diameter / 2
        return self.segments.contains(x, y)

    def transmission(self, coordinates: np.ndarray, supersample: int = 1) -> np.ndarray:
        """Sampled transmission of the square grid of pixel centres ``coordinates`` (m, the
        1-D axis, (n,)): the fraction of each pixel's ``supersample`` × ``supersample``
        sub-pixel centres that transmit, shape (n, n), indexed [y, x]; 0 or 1 for
        ``supersample`` = 1 (the pixel centre)."""
        c = np.asarray(coordinates, dtype=float)
        pitch = c[1] - c[0] if c.size > 1 else self.diameter
        sub = (np.arange(supersample) + 0.5) / supersample - 0.5
        fine = (c[:, None] + sub[None, :] * pitch).ravel()
        x, y = np.meshgrid(fine, fine, indexing="xy")
        t = self.transmits(x, y).astype(np.float64)
        n = c.size
        return t.reshape(n, supersample, n, supersample).mean(axis=(1, 3))

    def area(self) -> float:
        """Collecting area, m²: the mirrors' (the annulus, or the segments less what the
        obstruction shadows of them) less the vanes' over them
        (:meth:`Vane.area_over`; exact but for the vanes' ends, O(width²), and where vanes cross
        one another or the polygons)."""
        if self.segments is None:
            eps = self.obstruction / self.diameter
            mirrors = np.pi * self.diameter**2 / 4.0 * (1.0 - eps**2)
        else:
            mirrors = self.segments.area()
        mirrors -= self._shadowed()
        mirrors -= sum(v.area_over(self.mirrors, self.diameter) for v in self.vanes)
        return float(mirrors)

    def _shadowed(self, samples: int = 1001) -> float:
        """The mirrors' area behind the central obstruction (of the segments: an annulus has
        none) and behind the opaque polygons, m² (sampled over the disc that holds them at
        ``samples`` × ``samples`` points: to ~1e-3 of its area)."""
        hole = self.obstruction if self.segments is not None else 0.0
        r = max([hole / 2] + [p.circumdiameter / 2 for p in self.blocked])
        if r == 0:
            return 0.0
        c = (np.arange(samples) + 0.5 - samples / 2) * (2 * r / samples)
        x, y = np.meshgrid(c, c)
        behind = np.hypot(x, y) < hole / 2
        for p in self.blocked:
            behind |= p.blocks(x, y)
        return float((self._primary(x, y) & behind).mean() * (2 * r) ** 2)

    def distance(self, x: np.ndarray, y: np.ndarray, step: float) -> np.ndarray:
        """Distance (m) from points to the nearest point of the mirrors, 0 on them: the disc
        less its obstruction, or the segments (the vanes and opaque polygons are not counted:
        a DM actuator under a spider still moves the light on both sides of it).

        Exact without segments: max(0, r − D/2, d_obs/2 − r). With segments, from the
        Euclidean distance transform of the mirrors sampled every ``step`` (m) over a square
        that holds the points, at each point's nearest sample: within ``step`` of the exact
        distance."""
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if self.segments is None:
            r = np.hypot(x, y)
            return np.maximum.reduce(
                [np.zeros_like(r), r - self.diameter / 2, self.obstruction / 2 - r]
            )
        half = max(self.diameter / 2, float(np.abs(x).max()), float(np.abs(y).max())) + step
        n = int(np.ceil(2 * half / step))
        c = (np.arange(n) + 0.5 - n / 2) * step
        gx, gy = np.meshgrid(c, c)
        light = self.mirrors(gx, gy)
        d = ndimage.distance_transform_edt(~light) * step
        ix = np.clip(np.rint((x + n * step / 2) / step - 0.5).astype(int), 0, n - 1)
        iy = np.clip(np.rint((y + n * step / 2) / step - 0.5).astype(int), 0, n - 1)
        return d[iy, ix]

    @property
    def n_segments(self) -> int:
        """Number of segments (1 for a monolithic primary)."""
        return 1 if self.segments is None else len(self.segments)


def _hexagonal_lattice(rings: int) -> list[tuple[int, int]]:
    """Axial indices (q, r) of the lattice points within ``rings`` rings of the origin."""
    return [
        (q, r)
        for q in range(-rings, rings + 1)
        for r in range(-rings, rings + 1)
        if max(abs(q), abs(r), abs(q + r)) <= rings
    ]


def _hexagon_distance(x: np.ndarray, y: np.ndarray, normal_deg: float) -> np.ndarray:
    """The largest of the points' distances (m) along the three normals at ``normal_deg`` +
    0°, 60°, 120°: half the flat-to-flat width of the smallest such hexagon through each."""
    n = np.radians(normal_deg + 60.0 * np.arange(3))
    return np.abs(np.multiply.outer(x, np.cos(n)) + np.multiply.outer(y, np.sin(n))).max(axis=-1)


def _hexagonal_primary(
    name: str,
    segment_size: float,
    gap: float,
    rings: int,
    keep: Any,
    spider_width: float,
    obstruction: float = 0.0,
) -> Aperture:
    """A primary of hexagonal segments ``segment_size`` (m) corner to corner with ``gap`` (m)
    between them, on the lattice whose first neighbour is at 90° (flats facing it), those of
    its first ``rings`` rings whose centre ``keep(x, y)`` accepts (x, y: arrays, m; a boolean
    array); six spiders at 30° + 60° k;
    its diameter the segments' circumscribed one."""
    pitch = segment_size * SQRT3 / 2 + gap
    lattice = HexagonalSegments(pitch, gap, 90.0, frozenset(_hexagonal_lattice(rings)))
    x, y = lattice.centres().T
    kept = np.array(sorted(lattice.kept))[keep(x, y)]
    segments = HexagonalSegments(pitch, gap, 90.0, frozenset(map(tuple, kept.tolist())))
    return Aperture(
        diameter=segments.circumscribed(),
        obstruction=obstruction,
        vanes=radial_vanes(spider_width, [30.0 + 60.0 * k for k in range(6)]),
        segments=segments,
        name=name,
    )


def elt(
    segment_size: float = 1.45,
    gap: float = 0.004,
    spider_width: float = 0.4,
    inner_hole: float = 9.4136,
    outline: float = 39.14634,
) -> Aperture:
    """The ELT's primary: 798 hexagonal segments of 1.45 m corner to corner with 4 mm gaps
    around a hexagonal hole of 9.41 m flat to flat, in rows that end at 39.15 m (``outline``),
    and the six 0.4 m spiders of the secondary at 30° + 60° k (ESO, *E-ELT Construction
    Proposal* (2011), Fig. 3.66 and §3.6; the same figures as HCIPy's ``make_elt_aperture``).
    Its diameter is the segments' circumscribed one, 40.18 m (the outermost corners).

    The segments kept are those whose centre lies outside the central hexagon (flat normals at
    0°, 60°, 120°) and inside 0.99 of the outline's radius along the three lattice directions
    (90°, 30°, −30°): the primary's outline of rows of segments."""
    limit = 0.99 * outline / 2
    return _hexagonal_primary(
        "elt",
        segment_size,
        gap,
        17,
        lambda x, y: (
            (_hexagon_distance(x, y, 0.0) > inner_hole / 2)
            & (_hexagon_distance(x, y, 30.0) < limit)
        ),
        spider_width,
    )


def tmt(
    segment_size: float = 1.44,
    gap: float = 0.0025,
    spider_width: float = 0.22,
    obstruction: float = 3.636,
    outline: float = 30.0,
) -> Aperture:
    """TMT's primary: 492 hexagonal segments of 1.44 m corner to corner with 2.5 mm gaps (no
    central segment and first ring), the centres within 0.98 of its 30 m (``outline``), a
    3.64 m central obstruction and six 0.22 m spiders at 30° + 60° k (TMT,
    tmt.org/page/optics; the secondary and spiders from Jensen-Clem et al., SPIE 11823 (2021),
    Fig. 5, as HCIPy's ``make_tmt_aperture``). Its diameter is the segments' circumscribed
    one, 30.23 m."""
    inner = 2.5 * segment_size
    return _hexagonal_primary(
        "tmt",
        segment_size,
        gap,
        13,
        lambda x, y: (
            (_hexagon_distance(x, y, 0.0) > inner / 2) & (np.hypot(x, y) <= 0.49 * outline)
        ),
        spider_width,
        obstruction,
    )


GMT_TRUSS = (
    # (radius of the attachment, offset across it, angle from the radius, width, divergence), m, °
    (2.386, 0.0, 9.83, 0.119, 1.16),
    (2.386, 0.0, 170.17, 0.119, 1.16),
    (2.409, -0.05, -11.2, 0.115, 0.0),
)
"""The GMT secondary's truss legs at each of its three attachments (HCIPy's GMT model, from
GMTO's pupil): per leg, the attachment's radius (m), its offset across the radius (m, towards
the clockwise side), the leg's angle clockwise from the radius's counter-clockwise
perpendicular (°), its width (m) and divergence (°). Checked pixel by pixel against HCIPy's
aperture (``tools/hcipy_apertures.py``)."""


def gmt(
    central_diameter: float = 8.293,
    off_axis_diameter: float = 8.35,
    central_hole: float = 3.495,
    off_axis_tilt_deg: float = 13.522,
    gap: float = 0.447,
    truss_size: float = 4.93,
) -> Aperture:
    """The GMT's primary: seven 8.365 m circular mirrors as the pupil sees them (the central
    one 8.293 m with a 3.495 m hole, the six off-axis ones 8.35 m, tilted by 13.52° and so seen
    as ellipses whose radial axis is shortened by the cosine), the off-axis ones 0.447 m from
    the central one, and the secondary's truss over the central one: a triangle of 4.93 m
    circumdiameter and three legs at each of its corners (:data:`GMT_TRUSS`), which shade the
    central mirror only (GMTO,
    *Observatory Architecture Document* GMT-REQ-03215 Rev. F, with the corrections to the actual
    pupil that HCIPy's ``make_gmt_aperture`` applies). Its diameter is the mirrors'
    circumscribed one, 25.42 m."""
    tilt = np.radians(off_axis_tilt_deg)
    width = off_axis_diameter * np.cos(tilt)
    distance = central_diameter / 2 + width / 2 + gap
    outer = [
        EllipticalSegment(
            (distance * np.cos(np.radians(60 * k)), distance * np.sin(np.radians(60 * k))),
            width,
            off_axis_diameter,
            60.0 * k,
        )
        for k in range(6)
    ]
    centre = EllipticalSegment((0.0, 0.0), central_diameter, central_diameter, hole=central_hole)
    segments = EllipticalSegments((centre, *outer))
    legs = []
    for corner in (270.0, 30.0, 150.0):  # the truss's corners, °
        c = np.radians(corner)
        radial, across = np.array([np.cos(c), np.sin(c)]), np.array([np.sin(c), -np.cos(c)])
        for radius, offset, angle, leg_width, divergence in GMT_TRUSS:
            start = radius * radial + offset * across
            legs.append(
                Vane(
                    (float(start[0]), float(start[1])),
                    corner + 90.0 - angle,
                    leg_width,
                    divergence_deg=divergence,
                    max_radius=central_diameter / 2,
                )
            )
    return Aperture(
        diameter=segments.circumscribed(),
        vanes=tuple(legs),
        blocked=(RegularPolygon(3, truss_size, 270.0),),
        segments=segments,
        name="gmt",
    )


def circular(
    diameter: float, obstruction_fraction: float = 0.0, spiders: Mapping[str, Any] | None = None
) -> Aperture:
    """A circular aperture of ``diameter`` (m), its central obstruction a fraction of it, with
    optional vanes (``spiders``: ``count``, ``width_m``, ``angle_deg`` of the first, evenly
    spaced, from the obstruction outwards)."""
    obstruction = obstruction_fraction * diameter
    vanes: tuple[Vane, ...] = ()
    if spiders:
        n = int(spiders["count"])
        first = float(spiders.get("angle_deg", 0.0))
        angles = [first + 360.0 * k / n for k in range(n)]
        vanes = radial_vanes(float(spiders["width_m"]), angles, obstruction / 2, diameter / 2)
    return Aperture(diameter=diameter, obstruction=obstruction, vanes=vanes)


PRESETS = {"elt": elt, "tmt": tmt, "gmt": gmt}
"""The segmented apertures by name; their keyword arguments are the ``pupil`` section's
parameters (metres, degrees)."""


PRESET_KEYS = {
    "elt": ("segment_size", "gap", "spider_width", "inner_hole", "outline"),
    "tmt": ("segment_size", "gap", "spider_width", "obstruction", "outline"),
    "gmt": (
        "central_diameter",
        "off_axis_diameter",
        "central_hole",
        "off_axis_tilt_deg",
        "gap",
        "truss_size",
    ),
}
"""Each preset's dimensions that a ``pupil`` section may override (its keys: ``<name>_m``, or
the name itself for an angle)."""


def from_config(telescope: Mapping[str, Any]) -> Aperture:
    """A telescope's aperture from its configuration (or from a slice or dataset attributes
    with its :func:`config_keys`; ``pupil`` may be JSON): ``pupil: {kind: circular | elt | tmt
    | gmt, ...}``; without ``pupil``, or ``kind: circular``, the circle of ``diameter_m`` with
    ``central_obstruction`` (and the pupil's ``spiders``). A preset's other keys override its
    dimensions (:data:`PRESET_KEYS`: ``segment_size_m`` → ``segment_size``, …)."""
    pupil = telescope.get("pupil") or {"kind": "circular"}
    pupil = dict(json.loads(pupil) if isinstance(pupil, str) else pupil)
    kind = pupil.pop("kind")
    if kind == "circular":
        return circular(
            float(telescope["diameter_m"]),
            float(telescope.get("central_obstruction", 0.0)),
            pupil.get("spiders"),
        )
    kwargs = {}
    for key, value in pupil.items():
        name = key.removesuffix("_m")
        if name not in PRESET_KEYS[kind]:
            raise ValueError(f"{key} is not a dimension of the {kind} pupil")
        kwargs[name] = float(value)
    return PRESETS[kind](**kwargs)


def config_keys(telescope: Mapping[str, Any], as_attributes: bool = False) -> dict[str, Any]:
    """The settings of a telescope's configuration that make its aperture other than the disc
    of its diameter: ``central_obstruction`` if not 0, ``pupil`` if set (JSON with
    ``as_attributes``, for a dataset). What a config slice or dataset carries besides
    ``diameter_m`` so that :func:`from_config` rebuilds the aperture; empty for the disc, so
    that a disc's slices and datasets do not change."""
    out: dict[str, Any] = {}
    if telescope.get("central_obstruction", 0.0):
        out["central_obstruction"] = telescope["central_obstruction"]
    if telescope.get("pupil") is not None:
        pupil = telescope["pupil"]
        out["pupil"] = json.dumps(pupil, sort_keys=True) if as_attributes else pupil
    return out
