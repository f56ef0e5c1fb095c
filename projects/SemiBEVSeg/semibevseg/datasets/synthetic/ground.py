"""The ground as a map-frame raster of surface types, for the camera renderer and the lidar.

The world's polygons are rasterised once per location at 0.1 m (the nuScenes semantic-prior
resolution). Rendering then needs one lookup per pixel instead of point-in-polygon tests. Painting
order gives each cell one surface: background < walkway < road < car park < lane markings < zebra stripes.
Each cell also carries one of 16 texture-noise levels (a fine 0.1 m grain plus coarse 0.8 m blotches,
tiled with periods of about 50 m), packed with the surface into one uint8 "appearance" index.
"""
import functools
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
STRIPE_WIDTH = 0.5  # zebra stripes and gaps
DASH_ON, DASH_PERIOD = 3.0, 9.0
MARKING_WIDTH_PIXELS = 2
NOISE_BITS = 4
NOISE_LEVELS = 1 << NOISE_BITS
NOISE_AMPLITUDE = 0.07  # relative brightness change of the ground texture


def _to_fixed_point(xy: np.ndarray) -> np.ndarray:
    # cv2 puts pixel (i, j) centre at integer (j, i); our cell j is centred at (j + 0.5) * resolution.
    return np.round((np.asarray(xy, dtype=np.float64) / RASTER_RESOLUTION - 0.5) * (1 << _SUBPIXEL_BITS)) \
        .astype(np.int32)


def _fill_polygons(raster: np.ndarray, polygons: Iterable[Polygon], value: int) -> None:
    """Fill polygons (with holes) into ``raster`` rows = y, columns = x."""
    for polygon in polygons:
        rings = [polygon.exterior] + list(polygon.interiors)
        # cv2.fillPoly with all rings at once fills by parity, so holes stay unfilled.
        cv2.fillPoly(
            raster, [_to_fixed_point(np.asarray(ring.coords)) for ring in rings],
            int(value),
            lineType=cv2.LINE_8,
            shift=_SUBPIXEL_BITS)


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
        appearance: ``H x W`` uint8, ``16 * layer + noise level``, layer indexing
            :data:`catalog.GROUND_LAYERS`; row ``i`` covers ``y in [i*0.1, (i+1)*0.1)`` (north up in world
            terms, i.e. *not* image-flipped), column ``j`` covers ``x in [j*0.1, (j+1)*0.1)``.
        colour_table: ``256 x 3`` float32 RGB of every appearance index.
        intensities: lidar intensity per layer.
    """

    def __init__(self, layout: WorldLayout) -> None:
        width, height = layout.canvas_edge
        shape = (int(round(height / RASTER_RESOLUTION)), int(round(width / RASTER_RESOLUTION)))
        layers = np.full(shape, LAYER_INDEX['background'], dtype=np.uint8)
        _fill_polygons(layers, layout.walkways, LAYER_INDEX['walkway'])
        _fill_polygons(layers, layout.drivable_area.geoms, LAYER_INDEX['road'])
        _fill_polygons(layers, layout.carparks, LAYER_INDEX['carpark'])
        self._paint_lane_markings(layers, layout)
        self._paint_crossings(layers, layout)
        self.appearance = (layers << NOISE_BITS) | _noise_levels(shape)
        colours = np.array([GROUND_COLOURS[name] for name in GROUND_LAYERS], dtype=np.float32)
        levels = (np.arange(NOISE_LEVELS, dtype=np.float32) + 0.5) / NOISE_LEVELS * 2.0 - 1.0
        table = colours[:, None, :] * (1.0 + NOISE_AMPLITUDE * levels)[None, :, None]
        self.colour_table = np.zeros((256, 3), dtype=np.float32)
        self.colour_table[:table.shape[0] * NOISE_LEVELS] = table.reshape(-1, 3)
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
        overlaps = [
            a.intersection(b).buffer(3.0) for i, a in enumerate(areas) for b in areas[i + 1:] if a.intersects(b)
        ]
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
            shifted = Polygon(
                np.asarray(crossing.polygon.exterior.coords) - [c0 * RASTER_RESOLUTION, r0 * RASTER_RESOLUTION])
            _fill_polygons(patch, [shifted], 1)
            rows, cols = np.nonzero(patch)
            centre = np.asarray(crossing.polygon.centroid.coords[0])
            cell_x = (cols + c0 + 0.5) * RASTER_RESOLUTION - centre[0]
            cell_y = (rows + r0 + 0.5) * RASTER_RESOLUTION - centre[1]
            across = cell_x * crossing.across[0] + cell_y * crossing.across[1]
            stripe = np.floor(across / STRIPE_WIDTH + 0.5).astype(np.int64) % 2 == 0
            layers[rows + r0, cols + c0] = np.where(stripe, LAYER_INDEX['crossing_stripe'], LAYER_INDEX['road'])

    @property
    def background_appearance(self) -> int:
        """Appearance index used outside the canvas (background, mid noise level)."""
        return (LAYER_INDEX['background'] << NOISE_BITS) | (NOISE_LEVELS // 2)

    def lookup(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Surface index at map-frame points (background outside the canvas).

        Args:
            x: ``...`` map-frame x in metres.
            y: ``...`` map-frame y in metres, same shape.

        Returns:
            ``...`` uint8 layer indices.
        """
        col = np.floor(np.asarray(x) / RASTER_RESOLUTION)
        row = np.floor(np.asarray(y) / RASTER_RESOLUTION)
        inside = (col >= 0) & (row >= 0) & (col < self.appearance.shape[1]) & (row < self.appearance.shape[0])
        result = np.full(np.shape(x), LAYER_INDEX['background'], dtype=np.uint8)
        result[inside] = self.appearance[row[inside].astype(np.int64), col[inside].astype(np.int64)] >> NOISE_BITS
        return result

    def semantic_prior(self) -> np.ndarray:
        """The nuScenes-style semantic prior image: drivable = 255, image row 0 = north edge (devkit MapMask)."""
        drivable = (self.appearance[::-1] >> NOISE_BITS) >= LAYER_INDEX['road']
        return drivable.astype(np.uint8) * 255


@functools.lru_cache(maxsize=2)
def _noise_levels(shape: tuple) -> np.ndarray:
    """Texture-noise level (0..15) of every cell: tiles of fine and coarse noise, fixed by a constant seed.

    Tiles rather than a full-size random image keep building a location's raster fast; the two periods
    (50.9 m, 48.8 m) differ so the pattern does not visibly repeat. The result is shared (read-only).
    """
    rng = np.random.default_rng(12345)
    fine = (rng.random((509, 509)) * 10).astype(np.uint8)  # 0..9
    coarse = np.repeat(np.repeat((rng.random((61, 61)) * 6).astype(np.uint8), 8, axis=0), 8, axis=1)  # 0..5

    def tiled(tile: np.ndarray) -> np.ndarray:
        reps = (-(-shape[0] // tile.shape[0]), -(-shape[1] // tile.shape[1]))
        return np.tile(tile, reps)[:shape[0], :shape[1]]

    levels = tiled(fine) + tiled(coarse)
    levels.flags.writeable = False
    return levels
