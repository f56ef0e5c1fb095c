"""The four map layers of one nuScenes location as flat ring arrays plus a spatial index."""
import os.path as osp
from dataclasses import dataclass
from typing import List, Tuple

import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.strtree import STRtree

from ...structures import MAP_LAYERS

NUSCENES_LOCATIONS = ('singapore-onenorth', 'singapore-hollandvillage', 'singapore-queenstown', 'boston-seaport')


def map_expansion_path(dataroot: str, location: str) -> str:
    """``<dataroot>/maps/expansion/<location>.json``, the file ``NuScenesMap`` reads."""
    return osp.join(dataroot, 'maps', 'expansion', f'{location}.json')


@dataclass
class LayerPolygons:
    """Polygons of one layer in the map frame (metres), with a spatial index.

    Attributes:
        polygons: Shapely polygons in record order.
        tree: ``STRtree`` over ``polygons``.
    """

    polygons: List[Polygon]
    tree: STRtree

    @classmethod
    def from_polygons(cls, polygons: List[Polygon]) -> 'LayerPolygons':
        return cls(polygons=list(polygons), tree=STRtree(polygons))

    def query(self, region: Polygon) -> np.ndarray:
        """Indices (ascending, i.e. record order) of polygons whose bounding box meets ``region``'s."""
        return np.sort(self.tree.query(region))

    def clipped_rings(self, bounds: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rings of the layer's polygons clipped to a rectangle, as flat arrays (all vectorised in GEOS).

        Args:
            bounds: ``(x_min, y_min, x_max, y_max)`` in the map frame.

        Returns:
            ``(vertices N x 2, ring_lengths K, ring_is_hole K)``; a ring's closing vertex is dropped.
        """
        candidates = self.tree.query(box(*bounds))
        empty = np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
        if len(candidates) == 0:
            return empty
        clipped = shapely.clip_by_rect(self.tree.geometries.take(np.sort(candidates)), *bounds)
        parts = shapely.get_parts(clipped)
        parts = parts[(shapely.get_type_id(parts) == 3) & ~shapely.is_empty(parts)]  # polygons only
        if len(parts) == 0:
            return empty
        rings, part_of_ring = shapely.get_rings(parts, return_index=True)  # exterior first, then holes
        is_hole = np.ones(len(rings), dtype=bool)
        is_hole[np.r_[0, np.flatnonzero(np.diff(part_of_ring)) + 1]] = False
        coordinates, ring_of_vertex = shapely.get_coordinates(rings, return_index=True)
        lengths = np.bincount(ring_of_vertex, minlength=len(rings))
        closing = np.cumsum(lengths) - 1
        keep = np.ones(len(coordinates), dtype=bool)
        keep[closing] = False
        return coordinates[keep], lengths - 1, is_hole


def _layer_records_polygons(nusc_map, layer: str) -> List[Polygon]:
    """The layer's polygons in record order (a drivable_area record holds several polygons)."""
    records = getattr(nusc_map, layer)
    if layer == 'drivable_area':
        tokens = [token for record in records for token in record['polygon_tokens']]
    else:
        tokens = [record['polygon_token'] for record in records]
    return [nusc_map.extract_polygon(token) for token in tokens]


def _valid_parts(polygon: Polygon) -> List[Polygon]:
    """``polygon`` made valid (self-intersections resolved) as a list of polygons; lines/points dropped."""
    if polygon.is_empty:
        return []
    if polygon.is_valid:
        return [polygon]
    repaired = shapely.make_valid(polygon)
    parts = getattr(repaired, 'geoms', [repaired])
    return [part for part in parts if part.geom_type == 'Polygon' and not part.is_empty]


@dataclass
class MapLayerGeometry:
    """Polygons of every BEV map layer (``MAP_LAYERS`` order) of one location.

    ``exact`` keeps every polygon (invalid ones repaired with ``shapely.make_valid``); ``pon-convex``
    keeps only valid ones, as PON's label script did.
    """

    location: str
    layers: List[LayerPolygons]

    @classmethod
    def from_nusc_map(cls, nusc_map, protocol: str = 'exact') -> 'MapLayerGeometry':
        layers = []
        for layer in MAP_LAYERS:
            polygons = _layer_records_polygons(nusc_map, layer)
            if protocol == 'pon-convex':
                polygons = [polygon for polygon in polygons if polygon.is_valid]
            else:
                polygons = [part for polygon in polygons for part in _valid_parts(polygon)]
            layers.append(LayerPolygons.from_polygons(polygons))
        return cls(location=nusc_map.map_name, layers=layers)

    @classmethod
    def from_dataroot(cls, dataroot: str, location: str, protocol: str = 'exact') -> 'MapLayerGeometry':
        """Load ``maps/expansion/<location>.json`` with the devkit's ``NuScenesMap``."""
        from nuscenes.map_expansion.map_api import NuScenesMap
        path = map_expansion_path(dataroot, location)
        if location not in NUSCENES_LOCATIONS:
            raise ValueError(f'unknown map location {location!r} (a log record names it); expected one of '
                             f'{NUSCENES_LOCATIONS}')
        if not osp.isfile(path):
            raise FileNotFoundError(f'map expansion file not found: {path} (needed for location {location!r}; '
                                    f'download the nuScenes map expansion v1.3)')
        try:
            nusc_map = NuScenesMap(dataroot=dataroot, map_name=location)
        except Exception as error:  # the devkit raises bare Exceptions (e.g. for map versions < 1.3)
            raise ValueError(f'map expansion file {path} could not be loaded: {error}') from error
        return cls.from_nusc_map(nusc_map, protocol)
