"""Scan-line fill at cell centres: exact against shapely, off-by-one and half-cell safe, union of
overlapping polygons, holes removed; PON's convex fill over-fills concave polygons."""
import numpy as np
import pytest
import shapely

from projects.SemiBEVSeg.semibevseg.datasets.converters import fill_convex_pon, fill_rings_exact

SHAPE = (196, 200)
ROWS, COLS = np.meshgrid(np.arange(SHAPE[0]) + 0.5, np.arange(SHAPE[1]) + 0.5, indexing='ij')


def fill(rings, channels=None, holes=None, images=None, num_images=1):
    lengths = [len(ring) for ring in rings]
    return fill_rings_exact(
        np.concatenate(rings), lengths, channels or [0] * len(rings), holes or [False] * len(rings), SHAPE, images,
        num_images)


def rectangle(col0, row0, col1, row1):
    return np.array([[col0, row0], [col1, row0], [col1, row1], [col0, row1]], dtype=float)


@pytest.mark.parametrize(
    'bounds, cols, rows',
    [
        ((2.0, 1.0, 5.0, 3.0), (2, 5), (1, 3)),  # edges on cell boundaries: cells 2..4 x 1..2
        ((2.6, 1.4, 5.4, 3.6), (3, 5), (1, 4)),  # column centres 2.5 / 5.5 outside, 3.5 / 4.5 inside
        ((2.4, 1.6, 5.6, 3.4), (2, 6), (2, 3)),
        ((-10.0, -5.0, 3.0, 2.0), (0, 3), (0, 2)),  # reaching past the grid's near-left corner
        ((198.2, 194.7, 250.0, 300.0), (198, 200), (195, 196)),
    ])
def test_rectangle_covers_exactly_the_cells_whose_centre_is_inside(bounds, cols, rows) -> None:
    expected = np.zeros(SHAPE, dtype=np.uint16)
    expected[rows[0]:rows[1], cols[0]:cols[1]] = 1
    np.testing.assert_array_equal(fill([rectangle(*bounds)])[0], expected)


def test_orientation_and_vertex_order_do_not_matter() -> None:
    ring = rectangle(10.3, 20.2, 40.7, 30.9)
    forward = fill([ring])
    np.testing.assert_array_equal(fill([ring[::-1]]), forward)
    np.testing.assert_array_equal(fill([np.roll(ring, 2, axis=0)]), forward)


def random_star(rng: np.random.Generator) -> shapely.Polygon:
    count = rng.integers(3, 40)
    angles = np.sort(rng.uniform(0, 2 * np.pi, count))
    radii = rng.uniform(3, 120, count)
    centre = rng.uniform(-40, 240, 2)
    ring = np.stack([centre[0] + radii * np.cos(angles), centre[1] + radii * np.sin(angles)], 1)
    hole = centre + rng.uniform(1, 4) * np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]])
    polygon = shapely.Polygon(ring[::-1] if rng.random() < 0.5 else ring, [hole])
    return polygon if polygon.is_valid else shapely.Polygon(ring)


def test_random_overlapping_polygons_with_holes_match_shapely_per_channel_and_image() -> None:
    rng = np.random.default_rng(0)
    for _ in range(15):
        polygons = []
        rings, channels, holes, images = [], [], [], []
        for _ in range(6):
            polygon = random_star(rng)
            if not polygon.is_valid:
                continue
            channel, image = int(rng.integers(0, 15)), int(rng.integers(0, 2))
            polygons.append((image, channel, polygon))
            for index, ring in enumerate([polygon.exterior, *polygon.interiors]):
                rings.append(np.asarray(ring.coords)[:-1])
                channels.append(channel)
                holes.append(index > 0)
                images.append(image)
        packed = fill(rings, channels, holes, images, num_images=2)
        expected = np.zeros((2, 15) + SHAPE, dtype=bool)
        for image, channel, polygon in polygons:
            expected[image, channel] |= shapely.contains_xy(polygon, COLS, ROWS)
        for image in range(2):
            for channel in range(15):
                np.testing.assert_array_equal((packed[image] >> channel) & 1, expected[image, channel])


def test_hole_covered_by_another_polygon_stays_filled() -> None:
    outer, hole, patch = rectangle(10, 10, 50, 50), rectangle(20, 20, 30, 30), rectangle(18, 18, 25, 25)
    packed = fill([outer, hole, patch], holes=[False, True, False])[0]
    assert packed[22, 22] == 1  # in the hole, under the patch
    assert packed[28, 28] == 0  # in the hole, outside the patch
    assert packed[40, 40] == 1


def test_pon_convex_fill_over_fills_a_concave_polygon() -> None:
    # A U open towards larger rows: each row through the arms crosses four edges.
    u_shape = np.array([[10, 10], [60, 10], [60, 60], [50, 60], [50, 20], [20, 20], [20, 60], [10, 60]], float)
    exact = fill([u_shape])[0].astype(bool)
    pon = np.zeros(SHAPE, dtype=np.uint8)
    fill_convex_pon(pon, u_shape)
    assert exact.sum() == 50 * 10 + 2 * 10 * 40
    assert not exact[40, 20:50].any()
    # fillConvexPoly spans from the leftmost to the rightmost edge: the gap between the arms is filled,
    # and vertices at cell corners count as cell centres (one extra row and column).
    assert pon[40, 10:61].all()
    assert (pon.astype(bool) & ~exact).sum() > 0.9 * exact.sum()
