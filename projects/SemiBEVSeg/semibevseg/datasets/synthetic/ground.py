"""The ground as a map-frame raster of surface types, for the camera renderer and the lidar.

The world's polygons are rasterised once per location at 0.1 m (the nuScenes semantic-prior
resolution). Rendering then needs one lookup per pixel instead of point-in-polygon tests. Painting
order gives each cell one surface: background < walkway < road < car park < lane markings < zebra stripes.
"""
from typing import Iterable, List

import cv2
import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from .catalog import GROUND_COLOURS, GROUND_INTENSITIES, GROUND_LAYERS
from .layout import LANE_OFFSET, WorldLayout

RASTER_RESOLUTION = 0.1
_SUBPIXEL_BITS = 4
LAYER_INDEX = {name: index for index, name in enumerate(GROUND_LAYERS)}
STRIPE_WIDTH = 0.5   # zebra stripes and gaps
DASH_ON, DASH_PERIOD = 3.0, 9.0
MARKING_WIDTH_PIXELS = 2


def _to_fixed_point(xy: np.ndarray) -> np.ndarray:
    # cv2 puts pixel (i, j) centre at integer (j, i); our cell j is centred at (j + 0.5) * resolution.
    return np.round((np.asarray(xy, dtype=np.float64) / RASTER_RESOLUTION - 0.5) * (1 << _SUBPIXEL_BITS)) \
        .astype(np.int32)


def _fill_polygons(raster: np.ndarray, polygons: Iterable[Polygon], value: int) -> None:
    """Fill polygons (with holes) into ``raster`` rows = y, columns = x."""
    for polygon in polygons:
        rings = [polygon.exterior] + list(polygon.interiors)
        # cv2.fillPoly with all rings at once fills by parity, so holes stay unfilled.
        cv2.fillPoly(raster, [_to_fixed_point(np.asarray(ring.coords)) for ring in rings], int(value),
                     lineType=cv2.LINE_8, shift=_SUBPIXEL_BITS)


def _polyline_segments(road_points: np.ndarray, arc: np.ndarray, on: float, period: float) -> List[np.ndarray]:
    segments = []
    for start in np.arange(0.0, arc[-1] - on, period):
        keep = (arc >= start) & (arc <= start + on)
        if keep.sum() >= 2:
            segments.append(_to_fixed_point(road_points[keep]))
    return segments


class GroundRaster:
    """Surface type of every 0.1 m cell of a location's map canvas.

    Args:
        layout: The location's map geometry.

    Attributes:
        layers: ``H x W`` uint8 indices into :data:`catalog.GROUND_LAYERS`; row ``i`` covers
            ``y in [i*0.1, (i+1)*0.1)`` (north up in world terms, i.e. *not* image-flipped).
    """

    def __init__(self, layout: WorldLayout) -> None:
        width, height = layout.canvas_edge
        shape = (int(round(height / RASTER_RESOLUTION)), int(round(width / RASTER_RESOLUTION)))
        layers = np.full(shape, LAYER_INDEX['background'], dtype=np.uint8)
        _fill_polygons(layers, layout.walkways, LAYER_INDEX['walkway'])
        _fill_polygons(layers, layout.drivable_area.geoms, LAYER_INDEX['road'])
        _fill_polygons(layers, layout.carparks, LAYER_INDEX['carpark'])
        self.drivable = layers != LAYER_INDEX['background']
        self.drivable &= layers != LAYER_INDEX['walkway']
        self._paint_lane_markings(layers, layout)
        self._paint_crossings(layers, layout)
        self.layers = layers
        self._padded = np.pad(layers, 1, constant_values=LAYER_INDEX['background'])
        self.colours = np.array([GROUND_COLOURS[name] for name in GROUND_LAYERS], dtype=np.float32)
        self.intensities = np.array([GROUND_INTENSITIES[name] for name in GROUND_LAYERS], dtype=np.float32)

    def _paint_lane_markings(self, layers: np.ndarray, layout: WorldLayout) -> None:
        """Dashed centre lines and solid lane edges, interrupted at junctions and off the roads."""
        markings = np.zeros_like(layers)
        for road in layout.roads:
            points = np.vstack([road.centreline, road.centreline[:1]]) if road.closed else road.centreline
            centre = _polyline_segments(points, road.arc, DASH_ON, DASH_PERIOD)
            edges = [_to_fixed_point(road.pose(road.arc, side * 2 * LANE_OFFSET)[0]) for side in (-1, 1)]
            cv2.polylines(markings, centre, False, 1, MARKING_WIDTH_PIXELS, cv2.LINE_8, _SUBPIXEL_BITS)
            cv2.polylines(markings, edges, False, 1, MARKING_WIDTH_PIXELS, cv2.LINE_8, _SUBPIXEL_BITS)
        junctions = np.zeros_like(layers)
        areas = [road.area(2 * LANE_OFFSET + 0.5) for road in layout.roads]
        overlaps = [a.intersection(b).buffer(3.0) for i, a in enumerate(areas) for b in areas[i + 1:]
                    if a.intersects(b)]
        if overlaps:
            merged = unary_union(overlaps)
            _fill_polygons(junctions, getattr(merged, 'geoms', [merged]), 1)
        paint = (markings > 0) & (junctions == 0) & (layers == LAYER_INDEX['road'])
        layers[paint] = LAYER_INDEX['lane_marking']

    def _paint_crossings(self, layers: np.ndarray, layout: WorldLayout) -> None:
        """Zebra stripes across the road inside every crossing polygon (gaps show bare road)."""
        for crossing in layout.crossings:
            x0, y0, x1, y1 = crossing.polygon.bounds
            c0, r0 = int(x0 / RASTER_RESOLUTION) - 1, int(y0 / RASTER_RESOLUTION) - 1
            c1, r1 = int(np.ceil(x1 / RASTER_RESOLUTION)) + 1, int(np.ceil(y1 / RASTER_RESOLUTION)) + 1
            patch = np.zeros((r1 - r0, c1 - c0), dtype=np.uint8)
            shifted = Polygon(np.asarray(crossing.polygon.exterior.coords) - [c0 * RASTER_RESOLUTION,
                                                                              r0 * RASTER_RESOLUTION])
            _fill_polygons(patch, [shifted], 1)
            rows, cols = np.nonzero(patch)
            centre = np.asarray(crossing.polygon.centroid.coords[0])
            cell_x = (cols + c0 + 0.5) * RASTER_RESOLUTION - centre[0]
            cell_y = (rows + r0 + 0.5) * RASTER_RESOLUTION - centre[1]
            across = cell_x * crossing.across[0] + cell_y * crossing.across[1]
            stripe = np.floor(across / STRIPE_WIDTH + 0.5).astype(np.int64) % 2 == 0
            layers[rows + r0, cols + c0] = np.where(stripe, LAYER_INDEX['crossing_stripe'], LAYER_INDEX['road'])

    def lookup(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Surface index at map-frame points (background outside the canvas).

        Args:
            x: ``...`` map-frame x in metres.
            y: ``...`` map-frame y in metres, same shape.

        Returns:
            ``...`` uint8 layer indices.
        """
        # The padded raster has a background border, so clipping indices into it handles the outside.
        col = np.clip(np.floor(x * (1.0 / RASTER_RESOLUTION)) + 1, 0, self._padded.shape[1] - 1).astype(np.int64)
        row = np.clip(np.floor(y * (1.0 / RASTER_RESOLUTION)) + 1, 0, self._padded.shape[0] - 1).astype(np.int64)
        return self._padded[row, col]

    def semantic_prior(self) -> np.ndarray:
        """The nuScenes-style semantic prior image: drivable = 255, image row 0 = north edge (devkit MapMask)."""
        return np.ascontiguousarray(self.drivable[::-1]).astype(np.uint8) * 255


def cell_noise(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Deterministic texture noise in [-1, 1] attached to the ground (fine 0.1 m grain + coarse 0.8 m blotches).

    A hash of the cell index rather than a stored noise image: no memory, same value from any viewpoint.
    """
    def hashed(scale: float) -> np.ndarray:
        ix = np.floor(x / scale).astype(np.int64)
        iy = np.floor(y / scale).astype(np.int64)
        h = (ix * 73856093) ^ (iy * 19349663)
        h = (h ^ (h >> 13)) * 1274126177
        return ((h >> 7) & 1023).astype(np.float32) / 511.5 - 1.0
    return 0.6 * hashed(RASTER_RESOLUTION) + 0.4 * hashed(0.8)
