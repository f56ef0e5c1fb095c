"""The world's map: roads as centre lines, and the map-layer polygons derived from them.

Every location has an avenue with a gentle S-curve, a straight avenue crossing it, a diagonal side road, a
ring road around a block joined by a spur, and two car parks with driveways. The union of the road areas
(drivable_area) is non-convex and has holes (the block inside the ring, the island of a car park);
walkways are the kerb-side strips around roads (holes inside the ring too); crossings sit on the roads
next to every junction and mid-block. World coordinates are metres in the map frame (x east, y north),
inside ``[0, CANVAS_SIZE]^2`` like a nuScenes map canvas.
"""
from dataclasses import dataclass, field
from typing import List, Tuple

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box
from shapely.ops import unary_union

CANVAS_SIZE = 500.0
ROAD_HALF_WIDTH = 6.5  # two 3.5 m driving lanes plus a 3 m parking strip on each side
LANE_OFFSET = 1.75  # centre of a driving lane from the road centre line
WALKWAY_WIDTH = 3.0
CROSSING_LENGTH = 4.0  # extent of a crossing along its road
COORDINATE_PRECISION = 1e-4


@dataclass
class Road:
    """A road given by its dense centre line (about 1 m spacing) and whether it closes on itself.

    Args:
        name: Human-readable name.
        centreline: ``N x 2`` map-frame points; for a closed road the last point is not repeated.
        closed: Whether the road is a loop (arc length wraps around).
    """

    name: str
    centreline: np.ndarray
    closed: bool = False
    arc: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        points = self._points()
        self.arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])

    def _points(self) -> np.ndarray:
        return np.vstack([self.centreline, self.centreline[:1]]) if self.closed else self.centreline

    @property
    def length(self) -> float:
        """Arc length of the centre line in metres."""
        return float(self.arc[-1])

    def line(self) -> LineString:
        """The centre line as a shapely line (closed roads end where they start)."""
        return LineString(self._points())

    def pose(self, arc_length: np.ndarray, lateral: np.ndarray = 0.0) -> Tuple[np.ndarray, np.ndarray]:
        """Points beside the centre line and the road heading there.

        Args:
            arc_length: ``N`` arc positions in metres (wrapped for closed roads, clipped otherwise).
            lateral: ``N`` (or scalar) offsets in metres, positive to the left of the driving direction.

        Returns:
            ``(xy N x 2, heading N)``; heading in radians from the map x axis, along increasing arc length.
        """
        s = np.atleast_1d(np.asarray(arc_length, dtype=np.float64))
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        points = self._points()

        def interpolate(values: np.ndarray) -> np.ndarray:
            return np.stack([np.interp(values, self.arc, points[:, k]) for k in range(2)], axis=-1)

        if self.closed:
            ahead, behind = np.mod(s + 0.5, self.length), np.mod(s - 0.5, self.length)
        else:
            ahead, behind = np.minimum(s + 0.5, self.length), np.maximum(s - 0.5, 0.0)
        tangent = interpolate(ahead) - interpolate(behind)
        heading = np.arctan2(tangent[:, 1], tangent[:, 0])
        normal = np.stack([-np.sin(heading), np.cos(heading)], axis=-1)
        xy = interpolate(s) + normal * np.broadcast_to(np.asarray(lateral, dtype=np.float64), s.shape)[:, None]
        return xy, heading

    def area(self, half_width: float) -> Polygon:
        """The strip within ``half_width`` of the centre line (flat ends on open roads)."""
        return self.line().buffer(
            half_width, cap_style='flat' if not self.closed else 'round', join_style='round', quad_segs=8)


@dataclass
class Crossing:
    """A pedestrian crossing: its polygon and the unit vector across its road (the zebra stripes vary along it)."""

    polygon: Polygon
    across: np.ndarray


@dataclass
class WorldLayout:
    """All map geometry of one location, in the map frame.

    Attributes:
        location: nuScenes map name.
        roads: Roads (centre lines) that traffic and the ego vehicle follow.
        drivable_area: Union of road areas, driveways and car parks.
        crossings: Pedestrian crossings (on the roads).
        walkways: Walkway polygons (beside the roads, outside the drivable area).
        carparks: Car-park polygons (inside the drivable area).
    """

    location: str
    roads: List[Road]
    drivable_area: MultiPolygon
    crossings: List[Crossing]
    walkways: List[Polygon]
    carparks: List[Polygon]

    @property
    def canvas_edge(self) -> Tuple[float, float]:
        """Map extent ``(width, height)`` in metres."""
        return CANVAS_SIZE, CANVAS_SIZE

    def road(self, name: str) -> Road:
        """The road called ``name``."""
        for road in self.roads:
            if road.name == name:
                return road
        raise KeyError(f'no road named {name!r} in the {self.location} layout')


def _densify(vertices: np.ndarray, spacing: float = 1.0, closed: bool = False) -> np.ndarray:
    """Resample a polyline to about ``spacing`` metres between points."""
    points = np.vstack([vertices, vertices[:1]]) if closed else vertices
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    count = max(int(np.ceil(arc[-1] / spacing)), 1)
    samples = np.linspace(0.0, arc[-1], count + 1)
    if closed:
        samples = samples[:-1]
    return np.stack([np.interp(samples, arc, points[:, k]) for k in range(2)], axis=-1)


def _polygons(geometry: shapely.Geometry, min_area: float = 1.0) -> List[Polygon]:
    """The polygon parts of a geometry, dropping slivers smaller than ``min_area`` square metres."""
    parts = getattr(geometry, 'geoms', [geometry])
    return [part for part in parts if isinstance(part, Polygon) and part.area >= min_area]


def _build_roads(rng: np.random.Generator) -> Tuple[List[Road], dict]:
    low, high = 50.0, CANVAS_SIZE - 50.0
    anchors = {}
    # Avenue A: west-east with a gentle S-curve.
    base_y = 230.0 + rng.uniform(-8, 8)
    amplitude, period, phase = rng.uniform(6, 12), rng.uniform(300, 450), rng.uniform(0, 2 * np.pi)
    x = np.arange(low, high + 0.5, 1.0)
    avenue_a = np.stack([x, base_y + amplitude * np.sin(2 * np.pi * (x - low) / period + phase)], axis=-1)
    # Avenue B: south-north, straight, slightly tilted.
    b_x0, b_dx = 215.0 + rng.uniform(-10, 10), rng.uniform(-15, 15)

    def avenue_b_x(y: float) -> float:
        return b_x0 + b_dx * (y - low) / (high - low)

    avenue_b = _densify(np.array([[avenue_b_x(low), low], [avenue_b_x(high), high]]))
    # Ring road around a block north-east of the crossing avenues.
    ring_box = box(290 + rng.uniform(-4, 4), 295 + rng.uniform(-4, 4), 432 + rng.uniform(-4, 4),
                   432 + rng.uniform(-4, 4))
    corner = 18.0
    ring_shape = ring_box.buffer(-corner).buffer(corner, quad_segs=16)
    ring = _densify(np.asarray(ring_shape.exterior.coords)[:-1], closed=True)
    ring_west = ring_box.bounds[0]
    spur_y = 0.5 * (ring_box.bounds[1] + ring_box.bounds[3])
    spur = _densify(np.array([[avenue_b_x(spur_y), spur_y], [ring_west, spur_y]]))
    # Diagonal side road from the west edge to avenue B.
    diag_start_y, diag_end_y = rng.uniform(85, 110), rng.uniform(150, 175)
    diagonal = _densify(np.array([[low, diag_start_y], [avenue_b_x(diag_end_y), diag_end_y]]))
    roads = [
        Road('avenue_a', avenue_a),
        Road('avenue_b', avenue_b),
        Road('ring', ring, closed=True),
        Road('spur', spur),
        Road('diagonal', diagonal)
    ]
    anchors.update(avenue_b_x=avenue_b_x, avenue_a=avenue_a, ring_box=ring_box)
    return roads, anchors


def _build_carparks(rng: np.random.Generator, anchors: dict) -> Tuple[List[Polygon], List[Polygon]]:
    """An L-shaped car park south of avenue A and one with an island north of it, each with a driveway."""
    avenue_b_x, avenue_a = anchors['avenue_b_x'], anchors['avenue_a']
    kerb = ROAD_HALF_WIDTH + WALKWAY_WIDTH
    # L-shaped (non-convex), east of avenue B, south of avenue A.
    west = avenue_b_x(200.0) + kerb + 20.0 + rng.uniform(0, 10)
    east = west + 60.0
    in_span = (avenue_a[:, 0] >= west) & (avenue_a[:, 0] <= east)
    top = float(avenue_a[in_span, 1].min()) - kerb - 8.0
    bottom = top - 45.0
    l_shape = box(west, bottom, east, top).difference(box(west - 1.0, bottom - 1.0, west + 25.0, bottom + 20.0))
    drive_x = east - 12.0
    drive_top = float(np.interp(drive_x, avenue_a[:, 0], avenue_a[:, 1]))
    driveway_a = box(drive_x - 3.5, top - 1.0, drive_x + 3.5, drive_top)
    # Rectangular with a landscaped island (a hole), west of avenue B, north of avenue A.
    south = float(avenue_a[:, 1].max()) + kerb + 25.0 + rng.uniform(0, 8)
    north = south + 36.0
    east_b = min(avenue_b_x(south), avenue_b_x(north)) - kerb - 8.0
    west_b = east_b - 52.0
    cx, cy = 0.5 * (west_b + east_b), 0.5 * (south + north)
    island = box(cx - 9.0, cy - 2.5, cx + 9.0, cy + 2.5)
    with_island = Polygon(box(west_b, south, east_b, north).exterior.coords, [island.exterior.coords[::-1]])
    driveway_b = box(east_b - 1.0, cy - 3.5, avenue_b_x(cy), cy + 3.5)
    return [l_shape, with_island], [driveway_a, driveway_b]


def _crossing_at(road: Road, arc_length: float) -> Crossing:
    (centre, ), (heading, ) = road.pose(np.array([arc_length]))
    along = np.array([np.cos(heading), np.sin(heading)])
    across = np.array([-along[1], along[0]])
    half_along = 0.5 * CROSSING_LENGTH
    corners = [
        centre + sa * half_along * along + sc * ROAD_HALF_WIDTH * across
        for sa, sc in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    # Clip the rectangle to the road strip so it follows the road on curves.
    polygon = Polygon(corners).buffer(0.0).intersection(road.area(ROAD_HALF_WIDTH))
    return Crossing(_polygons(polygon)[0], across)


def _build_crossings(roads: List[Road], rng: np.random.Generator) -> List[Crossing]:
    crossings: List[Crossing] = []
    areas = {road.name: road.area(ROAD_HALF_WIDTH) for road in roads}
    candidates: List[Tuple[Road, float]] = []
    for road in roads:
        line = road.line()
        for other in roads:
            if other is road:
                continue
            junction = line.intersection(other.line())
            for point in getattr(junction, 'geoms', [junction]):
                if not isinstance(point, Point):
                    continue
                s = line.project(point)
                gap = ROAD_HALF_WIDTH + WALKWAY_WIDTH + 0.5 * CROSSING_LENGTH + 1.0
                candidates += [(road, s - gap), (road, s + gap)]
    for name in ('avenue_a', 'ring'):
        road = next(r for r in roads if r.name == name)
        candidates.append((road, rng.uniform(0.2, 0.8) * road.length))
    for road, s in candidates:
        if not road.closed and not (CROSSING_LENGTH < s < road.length - CROSSING_LENGTH):
            continue
        crossing = _crossing_at(road, s)
        # A crossing lies on its own road only, and never on top of another crossing.
        others = unary_union([area for name, area in areas.items() if name != road.name])
        if crossing.polygon.intersects(others):
            continue
        if any(crossing.polygon.intersects(c.polygon) for c in crossings):
            continue
        crossings.append(crossing)
    return crossings


def build_layout(location: str, seed: int) -> WorldLayout:
    """Build the map of ``location`` deterministically from ``seed``.

    Args:
        location: One of :data:`catalog.LOCATIONS`.
        seed: World seed; each location draws its own variation from it.
    """
    from .catalog import LOCATIONS
    if location not in LOCATIONS:
        raise ValueError(f'unknown location {location!r}; expected one of {LOCATIONS}')
    rng = np.random.default_rng([seed, LOCATIONS.index(location), 101])
    roads, anchors = _build_roads(rng)
    carparks, driveways = _build_carparks(rng, anchors)
    road_areas = [road.area(ROAD_HALF_WIDTH) for road in roads]
    drivable = _on_grid(unary_union(road_areas + carparks + driveways).simplify(0.02))
    kerbside = unary_union([road.area(ROAD_HALF_WIDTH + WALKWAY_WIDTH) for road in roads])
    walkways = _polygons(_on_grid(kerbside.difference(drivable).simplify(0.02)))
    crossings = [
        Crossing(polygon, crossing.across) for crossing in _build_crossings(roads, rng)
        for polygon in _polygons(_on_grid(crossing.polygon))[:1]
    ]
    return WorldLayout(
        location=location,
        roads=roads,
        drivable_area=MultiPolygon(_polygons(drivable)),
        crossings=crossings,
        walkways=walkways,
        carparks=[_polygons(_on_grid(carpark.simplify(0.02)))[0] for carpark in carparks])


def _on_grid(geometry: shapely.Geometry) -> shapely.Geometry:
    """Snap to the map JSON's coordinate precision while keeping polygons valid (the JSON stores 1e-4 m)."""
    return shapely.set_precision(geometry, COORDINATE_PRECISION)


def lateral_slots(traffic_side: int) -> dict:
    """Lateral offsets (left of the arc direction positive) of the lanes and walkway lines.

    Args:
        traffic_side: ``+1`` for right-hand traffic (Boston), ``-1`` for left-hand traffic (Singapore).

    Returns:
        dict with ``forward_lane``, ``backward_lane`` ("forward" traffic moves with increasing arc length)
        and walkway lines ``walkway_left_inner/outer``, ``walkway_right_inner/outer``.
    """
    kerb = ROAD_HALF_WIDTH
    return dict(
        forward_lane=-traffic_side * LANE_OFFSET,
        backward_lane=traffic_side * LANE_OFFSET,
        walkway_left_inner=kerb + 0.8,
        walkway_left_outer=kerb + 2.2,
        walkway_right_inner=-(kerb + 0.8),
        walkway_right_outer=-(kerb + 2.2))
