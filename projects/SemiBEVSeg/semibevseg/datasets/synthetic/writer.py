"""Writing the dataroot: the map-expansion JSON, the semantic prior and the 13 tables, each file atomically."""
import hashlib
import json
import os
import re
import shutil
from typing import Dict, List, Sequence

import cv2
import numpy as np
from pyquaternion import Quaternion
from shapely.geometry import Polygon

from ...fileio import TEMPORARY_NAME, write_bytes_atomic, write_image_atomic
from .layout import WorldLayout

MAP_EXPANSION_VERSION = '1.3'
# Every layer list NuScenesMap reads (empty ones included) besides the geometric tables.
_EMPTY_MAP_LAYERS = ('road_segment', 'road_block', 'lane', 'stop_line', 'road_divider', 'lane_divider', 'traffic_light',
                     'lane_connector')
_COORDINATE_DECIMALS = 4


def make_token(seed: int, *parts: object) -> str:
    """A 32-hex-digit token, a pure function of the world seed and the record's identity."""
    return hashlib.md5('/'.join(str(p) for p in (seed, ) + parts).encode()).hexdigest()


def atomic_write_json(path: str, obj: object) -> None:
    """JSON (compact, key order as built) written atomically."""
    write_bytes_atomic(path, json.dumps(obj, separators=(',', ':')).encode())


def atomic_write_png(path: str, image: np.ndarray) -> None:
    """A ``.png`` file written atomically with fixed compression (deterministic bytes)."""
    write_image_atomic(path, image, params=(cv2.IMWRITE_PNG_COMPRESSION, 6))


# The staging and replaced table directories of write_tables (suffixed with the writing process's id).
_TEMPORARY_DIRECTORY_NAME = re.compile(r'\.(tmp|old)-\d+$')


def remove_temporaries(root: str) -> int:
    """Delete the temporary files and directories a killed run left under ``root``; return how many."""
    removed = 0
    for directory, subdirectories, files in os.walk(root):
        for name in list(subdirectories):
            if _TEMPORARY_DIRECTORY_NAME.search(name):
                shutil.rmtree(os.path.join(directory, name))
                subdirectories.remove(name)
                removed += 1
        for name in files:
            if TEMPORARY_NAME.search(name):
                os.remove(os.path.join(directory, name))
                removed += 1
    return removed


def replace_directory(staging: str, target: str) -> None:
    """Move a fully written ``staging`` directory to ``target``, replacing what was there."""
    old = f'{target}.old-{os.getpid()}'
    if os.path.exists(target):
        os.replace(target, old)
    os.replace(staging, target)
    if os.path.exists(old):
        shutil.rmtree(old)


def yaw_quaternion(yaw: float) -> List[float]:
    """nuScenes rotation ``[w, x, y, z]`` of a heading about the z axis."""
    return [float(v) for v in Quaternion(axis=[0.0, 0.0, 1.0], angle=float(yaw)).elements]


def matrix_quaternion(rotation: np.ndarray) -> List[float]:
    """nuScenes rotation ``[w, x, y, z]`` of a 3 x 3 rotation matrix."""
    return [float(v) for v in Quaternion(matrix=np.asarray(rotation, dtype=np.float64)).elements]


class _MapJsonBuilder:
    """Accumulates nodes and polygons in the map-expansion format."""

    def __init__(self, seed: int, location: str) -> None:
        self.seed, self.location = seed, location
        self.nodes: List[dict] = []
        self.polygons: List[dict] = []

    def _ring_nodes(self, coords: Sequence[Sequence[float]]) -> List[str]:
        tokens = []
        for x, y in list(coords)[:-1]:  # shapely repeats the first vertex at the end
            token = make_token(self.seed, self.location, 'node', len(self.nodes))
            self.nodes.append(
                dict(token=token, x=round(float(x), _COORDINATE_DECIMALS), y=round(float(y), _COORDINATE_DECIMALS)))
            tokens.append(token)
        return tokens

    def add_polygon(self, polygon: Polygon) -> str:
        token = make_token(self.seed, self.location, 'polygon', len(self.polygons))
        self.polygons.append(
            dict(
                token=token,
                exterior_node_tokens=self._ring_nodes(polygon.exterior.coords),
                holes=[dict(node_tokens=self._ring_nodes(ring.coords)) for ring in polygon.interiors]))
        return token


def map_expansion_json(layout: WorldLayout, seed: int) -> dict:
    """The ``maps/expansion/<location>.json`` content for a layout (NuScenesMap format, version 1.3)."""
    builder = _MapJsonBuilder(seed, layout.location)

    def record(layer: str, index: int, **fields: object) -> dict:
        return dict(token=make_token(seed, layout.location, layer, index), **fields)

    drivable = [record('drivable_area', 0, polygon_tokens=[builder.add_polygon(p) for p in layout.drivable_area.geoms])]
    crossings = [
        record('ped_crossing', i, polygon_token=builder.add_polygon(c.polygon), road_segment_token='')
        for i, c in enumerate(layout.crossings)
    ]
    walkways = [record('walkway', i, polygon_token=builder.add_polygon(p)) for i, p in enumerate(layout.walkways)]
    carparks = [
        record('carpark_area', i, polygon_token=builder.add_polygon(p), orientation=0.0, road_block_token='')
        for i, p in enumerate(layout.carparks)
    ]
    content = dict(
        version=MAP_EXPANSION_VERSION,
        canvas_edge=list(layout.canvas_edge),
        polygon=builder.polygons,
        line=[],
        node=builder.nodes,
        drivable_area=drivable,
        ped_crossing=crossings,
        walkway=walkways,
        carpark_area=carparks,
        arcline_path_3={},
        connectivity={})
    for layer in _EMPTY_MAP_LAYERS:
        content[layer] = []
    return content


def write_tables(table_root: str, tables: Dict[str, List[dict]]) -> None:
    """Write all tables into ``table_root`` at once (staged in a sibling directory, then swapped in)."""
    staging = f'{table_root}.tmp-{os.getpid()}'
    if os.path.exists(staging):
        shutil.rmtree(staging)
    os.makedirs(staging)
    for name, records in tables.items():
        atomic_write_json(os.path.join(staging, f'{name}.json'), records)
    replace_directory(staging, table_root)
