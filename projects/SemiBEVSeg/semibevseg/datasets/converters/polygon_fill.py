"""Polygon rasterisation on the BEV grid: exact (cell centres) and PON's convex fill.

Coordinates here are continuous cell coordinates ``(col, row)``: cell ``(i, j)`` spans
``[j, j + 1] x [i, i + 1]`` and its centre is ``(j + 0.5, i + 0.5)`` (``BEVGrid.metric_to_cell``).
"""
from typing import Optional, Sequence

import cv2
import numpy as np


def fill_rings_exact(vertices: np.ndarray,
                     ring_lengths: np.ndarray,
                     ring_channels: np.ndarray,
                     ring_is_hole: np.ndarray,
                     shape: Sequence[int],
                     ring_images: Optional[np.ndarray] = None,
                     num_images: int = 1) -> np.ndarray:
    """Bit-packed masks of the cells whose centre lies inside the union of each channel's polygons.

    One vectorised scan-line pass over all rings of all channels and images (no Python loop per
    polygon, row or image). Rings are oriented so that exteriors count +1 and holes -1; a cell is
    inside a channel when the winding number at its centre is positive, i.e. in the union of that
    channel's polygons minus their holes (a hole of one polygon covered by another polygon stays set).
    Crossings of the row centres are found with the half-open rule ``min(r0, r1) <= i + 0.5 <
    max(r0, r1)``, so a vertex shared by two edges counts once. Rings may extend beyond the grid.

    The result is written straight into the label codec's layout (bit ``c`` of a cell = channel ``c``,
    see ``encode_bev_label``): per (image, channel, row) the union's inside runs are disjoint, so adding
    ``2**c`` at run starts and subtracting it at run ends, then summing along the row, gives the packed
    map without materialising ``C`` boolean masks (which would cost more than the rasterisation).

    Args:
        vertices: ``N x 2`` ``(col, row)`` continuous cell coordinates of all rings, ring after ring
            (a ring's first vertex need not be repeated).
        ring_lengths: ``K`` number of vertices of each ring.
        ring_channels: ``K`` channel (bit index, ``0 <= c < 16``) of each ring.
        ring_is_hole: ``K`` whether each ring is a hole of its polygon.
        shape: ``(Z, X)`` grid shape.
        ring_images: ``K`` output image of each ring (default: all in image 0).
        num_images: ``n``.

    Returns:
        ``n x Z x X`` uint16 packed masks.
    """
    num_rows, num_cols = int(shape[0]), int(shape[1])
    packed = np.zeros((num_images, num_rows, num_cols), dtype=np.uint16)
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 2)
    lengths = np.asarray(ring_lengths, dtype=np.int64).reshape(-1)
    if lengths.sum() != len(vertices):
        raise ValueError(f'ring_lengths sum to {lengths.sum()} but there are {len(vertices)} vertices')
    if len(vertices) == 0:
        return packed
    ring_images = np.zeros(len(lengths), np.int64) if ring_images is None else np.asarray(ring_images, np.int64)
    ring_of_vertex = np.repeat(np.arange(len(lengths)), lengths)
    # Index of each vertex's successor within its ring (the last vertex closes onto the first).
    successor = np.arange(len(vertices)) + 1
    ends = np.cumsum(lengths)
    nonempty = lengths > 0
    successor[ends[nonempty] - 1] = (ends - lengths)[nonempty]
    col0, row0 = vertices[:, 0], vertices[:, 1]
    col1, row1 = vertices[successor, 0], vertices[successor, 1]

    # Orientation: shoelace area per ring, sign chosen so that a ring's interior gets +1 (exterior)
    # or -1 (hole) from the crossings on its left, whatever order its vertices come in.
    area = np.bincount(ring_of_vertex, weights=col0 * row1 - col1 * row0, minlength=len(lengths))
    role = np.where(np.asarray(ring_is_hole, dtype=bool), -1, 1)
    ring_weight = (-np.sign(area) * role).astype(np.int64)
    edge_weight = ring_weight[ring_of_vertex] * np.sign(row1 - row0).astype(np.int64)
    # Line of each edge: (image, channel) pair; rows are added below.
    edge_line = (ring_images * 16 + np.asarray(ring_channels, dtype=np.int64))[ring_of_vertex]

    # Rows whose centre (i + 0.5) an edge crosses: i in [ceil(lo - 0.5), ceil(hi - 0.5)).
    low, high = np.minimum(row0, row1), np.maximum(row0, row1)
    first_row = np.clip(np.ceil(low - 0.5), 0, num_rows).astype(np.int64)
    end_row = np.clip(np.ceil(high - 0.5), 0, num_rows).astype(np.int64)
    counts = np.where(edge_weight != 0, np.maximum(end_row - first_row, 0), 0)
    total = int(counts.sum())
    if total == 0:
        return packed
    edge = np.repeat(np.arange(len(counts)), counts)
    row = np.arange(total) - np.repeat(np.cumsum(counts) - counts - first_row, counts)
    t = (row + 0.5 - row0[edge]) / (row1[edge] - row0[edge])
    crossing_col = col0[edge] + t * (col1[edge] - col0[edge])
    # A crossing changes the winding number of the cells whose centre lies to its right, the first
    # being column floor(x - 0.5) + 1; columns are clipped (not dropped) to [0, X], so every line keeps
    # all its crossings and its winding returns to 0 at its end.
    first_col = np.clip(np.floor(crossing_col - 0.5) + 1, 0, num_cols).astype(np.int64)
    line = edge_line[edge] * num_rows + row
    key = line * (num_cols + 1) + first_col
    order = np.argsort(key.astype(np.int32) if num_images * 16 * num_rows * (num_cols + 1) < 2**31 else key)
    weight = edge_weight[edge[order]]
    winding_after = np.cumsum(weight)  # lines are consecutive and each sums to 0: no reset needed
    winding_before = winding_after - weight
    starts = (winding_before <= 0) & (winding_after > 0)
    changes = starts | ((winding_before > 0) & (winding_after <= 0))
    changed = order[changes]
    line, first_col = line[changed], first_col[changed]
    bit = np.left_shift(1, (line // num_rows) % 16).astype(np.int32)
    image_row = (line // num_rows // 16) * num_rows + line % num_rows
    # Column-major accumulation, so that the running sum adds whole contiguous rows (int32: numpy's
    # running sum is several times faster on it than on uint16).
    steps = np.zeros((num_cols + 1) * num_images * num_rows, dtype=np.int32)
    np.add.at(steps, first_col * (num_images * num_rows) + image_row, np.where(starts[changes], bit, -bit))
    sums = np.cumsum(steps.reshape(num_cols + 1, num_images * num_rows)[:num_cols], axis=0, dtype=np.int32)
    return sums.T.astype(np.uint16).reshape(num_images, num_rows, num_cols)


def fill_convex_pon(mask: np.ndarray, ring: np.ndarray, value: int = 1) -> None:
    """PON's polygon rendering, in place: ``cv2.fillConvexPoly`` on vertices rounded to whole cells.

    PON treats rounded continuous coordinates as integer pixel centres, i.e. it samples cells at their
    corners, and fills the convex hull of every ring (over-filling non-convex polygons; holes are
    cleared by filling their own hull with 0 afterwards). Kept only to reproduce PON's labels.

    Args:
        mask: ``Z x X`` uint8 mask, modified in place.
        ring: ``N x 2`` ``(col, row)`` continuous cell coordinates.
        value: Fill value (1 for exteriors and boxes, 0 for holes).
    """
    ring = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    if len(ring) == 0:
        return
    cv2.fillConvexPoly(mask, np.ascontiguousarray(ring.round().astype(np.int32)), value)
