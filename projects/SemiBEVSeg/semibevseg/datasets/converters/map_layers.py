"""The four map layers of one nuScenes location as flat ring arrays plus a spatial index."""
import os.path as osp
from dataclasses import dataclass
from typing import List, Tuple

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.strtree import STRtree

from ...structures import MAP_LAYERS

NUSCENES_LOCATIONS = ('singapore-onenorth', 'singapore-hollandvillage', 'singapore-queenstown', 'boston-seaport')


def map_expansion_path(dataroot: str, location: str) -> str:
    """``<dataroot>/maps/expansion/<location>.json``, the file ``NuScenesMap`` reads."""
    return osp.join(dataroot, 'maps', 'expansion', f'{location}.json')


@dataclass
class LayerPolygons:
    """Polygons of one layer in the map frame (metres), for both fill protocols.

    Attributes:
        polygons: Shapely polygons in record order (what ``STRtree`` indexes).
        vertices: ``N x 2`` map-frame vertices of all rings, polygon after polygon, exterior first.
        ring_lengths: ``K`` vertices per ring.
        ring_is_hole: ``K`` whether a ring is a hole.
        polygon_rings: ``P x 2`` ``[first ring, end ring)`` of each polygon.
        polygon_vertices: ``P x 2`` ``[first vertex, end vertex)`` of each polygon.
        tree: ``STRtree`` over ``polygons``.
    """

    polygons: List[Polygon]
    vertices: np.ndarray
    ring_lengths: np.ndarray
    ring_is_hole: np.ndarray
    polygon_rings: np.ndarray
    polygon_vertices: np.ndarray
    tree: STRtree

    @classmethod
    def from_polygons(cls, polygons: List[Polygon]) -> 'LayerPolygons':
        vertices, ring_lengths, ring_is_hole, polygon_rings, polygon_vertices = [], [], [], [], []
        num_rings = num_vertices = 0
        for polygon in polygons:
            rings = [np.asarray(polygon.exterior.coords)[:-1]]
            rings += [np.asarray(interior.coords)[:-1] for interior in polygon.interiors]
            start_ring, start_vertex = num_rings, num_vertices
            for index, ring in enumerate(rings):
                vertices.append(ring.reshape(-1, 2))
                ring_lengths.append(len(ring))
                ring_is_hole.append(index > 0)
                num_rings += 1
                num_vertices += len(ring)
            polygon_rings.append((start_ring, num_rings))
            polygon_vertices.append((start_vertex, num_vertices))
        return cls(
            polygons=list(polygons),
            vertices=np.concatenate(vertices, axis=0) if vertices else np.zeros((0, 2)),
            ring_lengths=np.asarray(ring_lengths, dtype=np.int64),
            ring_is_hole=np.asarray(ring_is_hole, dtype=bool),
            polygon_rings=np.asarray(polygon_rings, dtype=np.int64).reshape(-1, 2),
            polygon_vertices=np.asarray(polygon_vertices, dtype=np.int64).reshape(-1, 2),
            tree=STRtree(polygons))

    def query(self, region: Polygon) -> np.ndarray:
        """Indices (ascending, i.e. record order) of polygons whose bounding box meets ``region``'s."""
        return np.sort(self.tree.query(region))

    def rings_of(self, polygon_indices: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(vertices N x 2, ring_lengths K, ring_is_hole K)`` of the selected polygons."""
        if len(polygon_indices) == 0:
            return np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
        ring_slices = [np.arange(*self.polygon_rings[i]) for i in polygon_indices]
        vertex_slices = [np.arange(*self.polygon_vertices[i]) for i in polygon_indices]
        rings = np.concatenate(ring_slices)
        return (self.vertices[np.concatenate(vertex_slices)], self.ring_lengths[rings], self.ring_is_hole[rings])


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
