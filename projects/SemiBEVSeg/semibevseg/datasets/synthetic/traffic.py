"""Scenes: the ego vehicle's drive along a road and the objects around it, moving over time.

Traffic is built so that boxes never collide by construction: every lane or walkway line has one speed
shared by everything on it, and parked objects are packed along the parking strips with gaps. The ego
drives in a lane of its road; vehicles lead and follow it in its lane, a stream comes the other way,
parked vehicles, cones, barriers and debris line the parking strips, pedestrians (and an animal, a pram)
walk the walkways. Every scene holds every detection class and a few categories the devkit does not map,
close to the ego's start.
"""
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from .catalog import BOX_SIZES
from .layout import ROAD_HALF_WIDTH, Road, WorldLayout, lateral_slots

KEYFRAME_INTERVAL_S = 0.5  # nuScenes keyframes are annotated at 2 Hz
ANNOTATION_RANGE_M = 70.0  # objects farther than this from the ego are neither annotated nor rendered
EGO_ROADS = ('avenue_a', 'avenue_b', 'ring', 'diagonal')
KERB_GAP_M = 0.2  # parked objects stand this far from the kerb
PARKING_BEND_SPAN_M = 6.0  # no parking where the heading turns more than
PARKING_MAX_BEND_RAD = 0.12  # this much within +-PARKING_BEND_SPAN_M

# Parked along the strips (category, attribute, weight); cones and barriers come in groups.
_PARKED_CHOICES = (('vehicle.car', 'vehicle.parked', 0.52), ('vehicle.truck', 'vehicle.parked', 0.1),
                   ('vehicle.trailer', 'vehicle.parked', 0.05), ('vehicle.construction', 'vehicle.parked', 0.05),
                   ('movable_object.trafficcone', None, 0.07), ('movable_object.barrier', None, 0.07),
                   ('movable_object.debris', None, 0.03), ('vehicle.motorcycle', 'cycle.without_rider',
                                                           0.05), ('vehicle.bicycle', 'cycle.without_rider', 0.06))
_MOVING_CHOICES = (('vehicle.car', 0.6), ('vehicle.truck', 0.12), ('vehicle.bus.rigid', 0.1),
                   ('vehicle.motorcycle', 0.08), ('vehicle.emergency.police', 0.05), ('vehicle.bicycle', 0.05))
_WALKER_CHOICES = (('human.pedestrian.adult', 0.8), ('human.pedestrian.child', 0.1),
                   ('movable_object.pushable_pullable', 0.05), ('animal', 0.05))
# Near the ego's start in every scene, so every class is in every scene (even a 2-keyframe one).
_MANDATORY_PARKED = ('vehicle.car', 'vehicle.truck', 'vehicle.trailer', 'vehicle.construction',
                     'movable_object.trafficcone', 'movable_object.barrier', 'movable_object.debris',
                     'vehicle.motorcycle', 'vehicle.bicycle')
_GROUP_SIZE = {'movable_object.trafficcone': 4, 'movable_object.barrier': 3}


@dataclass
class SceneObject:
    """One object's box over the scene's keyframes.

    Attributes:
        category: nuScenes category name.
        attribute: nuScenes attribute name or ``None``.
        size: ``(width, length, height)`` in metres.
        xy: ``K x 2`` box centre in the map frame per keyframe.
        yaw: ``K`` heading in radians (box length along it).
        present: ``K`` bool, whether the object is within range (annotated and rendered).
    """

    category: str
    attribute: Optional[str]
    size: Tuple[float, float, float]
    xy: np.ndarray
    yaw: np.ndarray
    present: np.ndarray


@dataclass
class SceneSpec:
    """A scene: where the ego drives and what is around it.

    Attributes:
        index: Scene index in the world.
        location: nuScenes map name.
        road: Name of the road the ego drives on.
        ego_xy: ``K x 2`` ego position in the map frame (ego z = 0 on the ground).
        ego_yaw: ``K`` ego heading.
        objects: Objects present at least at one keyframe.
    """

    index: int
    location: str
    road: str
    ego_xy: np.ndarray
    ego_yaw: np.ndarray
    objects: List[SceneObject]

    @property
    def num_keyframes(self) -> int:
        """Number of keyframes (samples)."""
        return len(self.ego_yaw)


def _choose(rng: np.random.Generator, choices: tuple) -> tuple:
    weights = np.array([choice[-1] for choice in choices], dtype=np.float64)
    return choices[rng.choice(len(choices), p=weights / weights.sum())]


def _size(rng: np.random.Generator, category: str) -> Tuple[float, float, float]:
    w, l, h = BOX_SIZES[category]
    # Widths vary little so the widest vehicles still fit their lane or parking strip side by side.
    scale = rng.uniform([0.97, 0.92, 0.92], [1.03, 1.08, 1.08])
    return float(w * scale[0]), float(l * scale[1]), float(h * scale[2])


class _SceneBuilder:
    """Places the objects of one scene along the ego's road (lanes, parking strips, walkways)."""

    def __init__(self, layout: WorldLayout, road: Road, rng: np.random.Generator, times: np.ndarray) -> None:
        self.layout, self.road, self.rng, self.times = layout, road, rng, times
        self.objects: List[SceneObject] = []
        others = [r.area(ROAD_HALF_WIDTH + 2.0) for r in layout.roads if r.name != road.name]
        self.blocked = unary_union(others + [c.polygon.buffer(1.0) for c in layout.crossings])
        self.parked: List[Polygon] = []

    def add(self,
            category: str,
            attribute: Optional[str],
            size: Tuple[float, float, float],
            arc: np.ndarray,
            lateral: float,
            backwards: bool,
            yaw_offset: float = 0.0) -> None:
        """Add an object at arc positions ``arc`` (one per keyframe), facing along (or against) the road."""
        xy, heading = self.road.pose(arc, lateral)
        self.objects.append(
            SceneObject(category, attribute, size, xy, heading + (np.pi if backwards else 0.0) + yaw_offset,
                        np.ones(len(arc), dtype=bool)))

    def arc_valid(self, arc: np.ndarray) -> np.ndarray:
        """Whether arc positions lie on the road (always on a loop; 2 m inside the ends otherwise)."""
        if self.road.closed:
            return np.ones(arc.shape, dtype=bool)
        return (arc > 2.0) & (arc < self.road.length - 2.0)

    def _footprint(self, arc: float, lateral: float, length: float, width: float) -> Polygon:
        (centre, ), (heading, ) = self.road.pose(np.array([arc]), lateral)
        along = np.array([np.cos(heading), np.sin(heading)]) * length / 2
        across = np.array([-np.sin(heading), np.cos(heading)]) * width / 2
        return Polygon([centre + a * along + b * across for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])

    def _straight_enough(self, arc: float) -> bool:
        # On tight bends long moving boxes cut into the parking strip: park only where the road is straight.
        _, heading = self.road.pose(np.array([arc - PARKING_BEND_SPAN_M, arc + PARKING_BEND_SPAN_M]))
        return abs(np.angle(np.exp(1j * (heading[1] - heading[0])))) < PARKING_MAX_BEND_RAD

    def add_parked_strip(self, side: int, start: float, stop: float, mandatory: Tuple[str, ...]) -> None:
        """Pack parked objects against the kerb on ``side`` (+1 left, -1 right) from arc ``start`` to ``stop``.

        Objects are kept off junctions, crossings and bends, and off every footprint parked before.
        """
        s = start
        queue = list(mandatory)
        while s < stop:
            if queue:
                category = queue.pop(0)
                attribute = next(c[1] for c in _PARKED_CHOICES if c[0] == category)
            else:
                if self.rng.random() < 0.5:
                    s += self.rng.uniform(6.0, 30.0)
                    continue
                category, attribute, _ = _choose(self.rng, _PARKED_CHOICES)
            for _ in range(_GROUP_SIZE.get(category, 1)):
                size = _size(self.rng, category)
                # Barriers stand across their heading (nuScenes: width is the long side), so turn them.
                is_barrier = category == 'movable_object.barrier'
                along_extent, across_extent = (size[0], size[1]) if is_barrier else (size[1], size[0])
                if s + along_extent > stop:  # the rest of the strip belongs to another call
                    return
                centre = s + along_extent / 2
                lateral = side * (ROAD_HALF_WIDTH - KERB_GAP_M - across_extent / 2)
                footprint = self._footprint(centre, lateral, along_extent + 0.2, across_extent + 0.2)
                if (self.arc_valid(np.array([centre]))[0] and self._straight_enough(centre)
                        and not footprint.intersects(self.blocked)
                        and not any(footprint.intersects(other) for other in self.parked)):
                    self.parked.append(footprint)
                    self.add(category, attribute, size, np.full(len(self.times), centre), lateral,
                             bool(self.rng.random() < 0.5) and not is_barrier, np.pi / 2 if is_barrier else 0.0)
                elif category in mandatory and category not in queue:
                    queue.append(category)  # blocked here: try further along
                s += along_extent + self.rng.uniform(0.6, 2.5)

    def add_stream(self,
                   lateral: float,
                   speed: float,
                   start: float,
                   stop: float,
                   choices: tuple,
                   attribute: str,
                   spacing: Tuple[float, float],
                   first: Tuple[str, ...] = ()) -> None:
        """Objects spaced along a lane or walkway line at ``t=0``, all moving at ``speed`` (signed, m/s)."""
        s = start
        queue = list(first)
        while s < stop:
            category = queue.pop(0) if queue else _choose(self.rng, choices)[0]
            size = _size(self.rng, category)
            arc = s + size[1] / 2 + speed * self.times
            valid = self.arc_valid(arc)
            if valid.any():
                object_attribute = attribute
                if category in ('vehicle.bicycle', 'vehicle.motorcycle'):
                    object_attribute = 'cycle.with_rider'
                elif category.startswith('human.pedestrian'):
                    object_attribute = 'pedestrian.moving' if speed != 0 else 'pedestrian.standing'
                elif not category.startswith('vehicle'):
                    object_attribute = None
                self.add(category, object_attribute, size, arc, lateral, speed < 0)
                self.objects[-1].present &= valid
            s += size[1] + self.rng.uniform(*spacing)


def build_scene(index: int, layout: WorldLayout, num_keyframes: int, rng: np.random.Generator) -> SceneSpec:
    """Build scene ``index`` at ``layout``'s location.

    Args:
        index: Scene index (picks the ego's road round-robin with a random start).
        layout: The location's map.
        num_keyframes: Number of keyframes (2 Hz).
        rng: The scene's own generator.
    """
    times = np.arange(num_keyframes) * KEYFRAME_INTERVAL_S
    traffic_side = -1 if layout.location.startswith('singapore') else 1
    speed = rng.uniform(5.0, 8.0)
    route_length = speed * times[-1]
    margin = 40.0
    candidates = [
        name for name in EGO_ROADS
        if layout.road(name).closed or layout.road(name).length > route_length + 2 * margin + 10
    ]
    road = layout.road(candidates[(index + int(rng.integers(len(candidates)))) % len(candidates)])
    backwards = bool(rng.random() < 0.5)
    if road.closed:
        start = rng.uniform(0.0, road.length)
    else:
        low, high = margin, road.length - margin - route_length
        start = rng.uniform(low, high) if not backwards else rng.uniform(low + route_length, high + route_length)
    direction = -1.0 if backwards else 1.0
    ego_arc = start + direction * speed * times
    slots = lateral_slots(traffic_side)
    ego_lane = slots['backward_lane' if backwards else 'forward_lane']
    ego_xy, ego_heading = road.pose(ego_arc, ego_lane)
    ego_yaw = ego_heading + (np.pi if backwards else 0.0)

    builder = _SceneBuilder(layout, road, rng, times)
    reach = ANNOTATION_RANGE_M + 10.0
    first, last = min(ego_arc[0], ego_arc[-1]), max(ego_arc[0], ego_arc[-1])
    # Vehicles leading (a bus among them) and following (a police car) the ego in its lane at its speed.
    for gap in (rng.uniform(14.0, 24.0), rng.uniform(34.0, 50.0), -rng.uniform(12.0, 20.0)):
        category = ('vehicle.bus.rigid'
                    if gap > 30 else 'vehicle.emergency.police' if gap < 0 else _choose(rng, _MOVING_CHOICES)[0])
        size = _size(rng, category)
        arc = ego_arc + direction * gap
        builder.add(category, 'vehicle.moving', size, arc, ego_lane, backwards)
        builder.objects[-1].present &= builder.arc_valid(arc)
    # The oncoming stream, on the other lane, moving against the ego.
    oncoming_lane = slots['forward_lane' if backwards else 'backward_lane']
    oncoming_speed = -direction * rng.uniform(5.0, 9.0)
    span = (first - reach - 60.0, last + reach + 60.0)
    builder.add_stream(oncoming_lane, oncoming_speed, *span, _MOVING_CHOICES, 'vehicle.moving', (15.0, 50.0))
    # Parked strips: the mandatory classes 10-60 m ahead of the ego's start (seen by the front cameras
    # first, then passed), random packing elsewhere.
    ego_start = ego_arc[0]
    mandatory_start = ego_start + 10.0 if not backwards else ego_start - 60.0
    half = (len(_MANDATORY_PARKED) + 1) // 2
    for side, mandatory in ((1, _MANDATORY_PARKED[:half]), (-1, _MANDATORY_PARKED[half:])):
        builder.add_parked_strip(side, mandatory_start, last + reach, mandatory)
        builder.add_parked_strip(side, first - reach, mandatory_start - 1.0, ())
    # Walkway lines: pedestrians both ways, a slower line with prams and animals, one standing line.
    walkers = (('walkway_left_inner', 1.3, ('human.pedestrian.adult', 'animal')), ('walkway_left_outer', -1.1,
                                                                                   ('human.pedestrian.adult', )),
               ('walkway_right_inner', -1.4, ('human.pedestrian.child', 'movable_object.pushable_pullable')),
               ('walkway_right_outer', 0.0, ('human.pedestrian.adult', )))
    for line, walker_speed, leaders in walkers:
        builder.add_stream(
            slots[line],
            walker_speed,
            ego_start - 20.0,
            last + reach,
            _WALKER_CHOICES,
            'pedestrian.moving', (6.0, 35.0),
            first=leaders)
        builder.add_stream(slots[line], walker_speed, first - reach, ego_start - 21.0, _WALKER_CHOICES,
                           'pedestrian.moving', (8.0, 40.0))
    objects = []
    for obj in builder.objects:
        distance = np.linalg.norm(obj.xy - ego_xy, axis=1)
        obj.present &= distance <= ANNOTATION_RANGE_M
        if obj.present.any():
            objects.append(obj)
    return SceneSpec(
        index=index, location=layout.location, road=road.name, ego_xy=ego_xy, ego_yaw=ego_yaw, objects=objects)
