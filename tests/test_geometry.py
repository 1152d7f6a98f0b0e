"""Exact 2-D geometry of mrnav_sim.model.geometry against closed-form distances and a brute-force cross-check.

Every expected value is derived in a comment next to the assertion.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from mrnav_sim.model.geometry import (Circle, Polygon, Rectangle, min_segment_distance, min_signed_distance,
                                point_segment_distance, segment_segment_distance, segments_intersect, wall_distance)

EXACT = 1e-12

TRIANGLE = Polygon(((0.0, 0.0), (4.0, 0.0), (0.0, 3.0)))  # legs 4 and 3, hypotenuse 3x + 4y = 12 (length 5)
# A "U" (counter-clockwise): a 3 x 3 square with the notch 1 < x < 2, 1 < y < 3 cut out of its top.
U_SHAPE = Polygon(((0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (2.0, 3.0), (2.0, 1.0), (1.0, 1.0), (1.0, 3.0), (0.0, 3.0)))
UNIT_SQUARE = Polygon(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)))


def _p(x, y):
    """One point as a (2,) array [m]."""
    return np.array([x, y], dtype=float)


def _pts(*rows):
    """Points as an (M, 2) array [m]."""
    return np.array(rows, dtype=float).reshape(-1, 2)


# --------------------------------------------------------------------------- point to segment
def test_point_segment_distance_interior_end_points_and_degenerate_segment():
    a, b = _p(0, 0), _p(4, 0)
    # Foot of the perpendicular inside the segment: distance is |y|.
    assert point_segment_distance(_p(1, 2), a, b) == pytest.approx(2.0, abs=EXACT)
    # Beyond b at (7, 4): nearest point is b, distance hypot(3, 4) = 5.
    assert point_segment_distance(_p(7, 4), a, b) == pytest.approx(5.0, abs=EXACT)
    # Before a at (-3, -4): nearest point is a, distance 5.
    assert point_segment_distance(_p(-3, -4), a, b) == pytest.approx(5.0, abs=EXACT)
    # On the segment: 0.
    assert point_segment_distance(_p(2.5, 0), a, b) == 0.0
    # A segment of zero length is a point: distance from (4, 5) to (1, 1) is 5.
    assert point_segment_distance(_p(4, 5), _p(1, 1), _p(1, 1)) == pytest.approx(5.0, abs=EXACT)


def test_point_segment_distance_vectorised_rows():
    p = _pts([1, 2], [7, 4], [-3, -4])
    a = np.zeros((3, 2))
    b = np.tile([4.0, 0.0], (3, 1))
    np.testing.assert_allclose(point_segment_distance(p, a, b), [2.0, 5.0, 5.0], atol=EXACT)


def test_point_segment_distance_single_point_against_a_grid_of_segments_keeps_the_grid_shape():
    # Regression: a 1-D point against (M, K, 2) segment arrays once gave a transposed (K, M) result.
    p = _p(0, 0)
    # Segment [m, k] runs vertically from (k + 1, 5 m) to (k + 1, 5 m + 1): distance from the origin is
    # k + 1 for m = 0 and hypot(k + 1, 5) for m = 1.
    a = np.zeros((2, 3, 2))
    a[..., 0] = np.arange(3)[np.newaxis, :] + 1.0
    a[1, :, 1] = 5.0
    b = a + [0.0, 1.0]
    expected = np.array([[1.0, 2.0, 3.0], [math.hypot(1, 5), math.hypot(2, 5), math.hypot(3, 5)]])
    got = point_segment_distance(p, a, b)
    assert got.shape == (2, 3)
    np.testing.assert_allclose(got, expected, atol=EXACT)


# --------------------------------------------------------------------------- segment to segment
def test_segment_segment_distance_broadcasts_one_segment_against_a_grid():
    # Regression: one segment against an (M, K) grid of segments (M != K) once failed to broadcast.
    a, b = _p(0, 0), _p(0, 1)
    c = np.zeros((2, 3, 2))
    c[..., 0] = np.arange(3)[np.newaxis, :] + 1.0   # vertical segments at x = k + 1 ...
    c[1, :, 1] = 0.5                                 # ... from y = 0 (m = 0) or y = 0.5 (m = 1), length 1
    d = c + [0.0, 1.0]
    # Every grid segment overlaps the y range of a-b, so the distance is the x gap k + 1.
    expected = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    np.testing.assert_allclose(segment_segment_distance(a, b, c, d), expected, atol=EXACT)


def test_segment_segment_distance_parallel_cases():
    # Parallel, overlapping in x, 1 apart.
    assert segment_segment_distance(_p(0, 0), _p(2, 0), _p(0, 1), _p(2, 1)) == pytest.approx(1.0)
    # Parallel, shifted: nearest points (2, 0) and (3, 1), distance sqrt(2).
    assert segment_segment_distance(_p(0, 0), _p(2, 0), _p(3, 1), _p(5, 1)) == \
        pytest.approx(math.sqrt(2.0), abs=EXACT)
    # Collinear and disjoint: gap from x = 1 to x = 3.
    assert segment_segment_distance(_p(0, 0), _p(1, 0), _p(3, 0), _p(4, 0)) == pytest.approx(2.0)
    assert not segments_intersect(_p(0, 0), _p(1, 0), _p(3, 0), _p(4, 0))
    # Collinear and overlapping: they share [1, 2].
    assert segment_segment_distance(_p(0, 0), _p(2, 0), _p(1, 0), _p(3, 0)) == 0.0
    assert segments_intersect(_p(0, 0), _p(2, 0), _p(1, 0), _p(3, 0))


def test_segment_segment_distance_crossing_touching_and_near_miss():
    # The diagonals of the square [0, 2]^2 cross at (1, 1).
    assert segments_intersect(_p(0, 0), _p(2, 2), _p(0, 2), _p(2, 0))
    assert segment_segment_distance(_p(0, 0), _p(2, 2), _p(0, 2), _p(2, 0)) == 0.0
    # T junction: (1, 0), an end of the second segment, lies inside the first.
    assert segments_intersect(_p(0, 0), _p(2, 0), _p(1, 0), _p(1, 3))
    assert segment_segment_distance(_p(0, 0), _p(2, 0), _p(1, 0), _p(1, 3)) == 0.0
    # End to end at (1, 1).
    assert segments_intersect(_p(0, 0), _p(1, 1), _p(1, 1), _p(2, 0))
    assert segment_segment_distance(_p(0, 0), _p(1, 1), _p(1, 1), _p(2, 0)) == 0.0
    # Near miss: the vertical segment stops 0.5 above the horizontal one.
    assert not segments_intersect(_p(0, 0), _p(2, 0), _p(1, 0.5), _p(1, 3))
    assert segment_segment_distance(_p(0, 0), _p(2, 0), _p(1, 0.5), _p(1, 3)) == pytest.approx(0.5)
    # The lines cross at (3, 0) but the segments do not: the second runs from (3, 1) to (3, 4), so the
    # nearest points are the end points (2, 0) and (3, 1), sqrt(2) apart.
    assert segment_segment_distance(_p(0, 0), _p(2, 0), _p(3, 1), _p(3, 4)) == \
        pytest.approx(math.sqrt(2.0), abs=EXACT)
    # A zero-length segment (a point at (1, 1)) against the x axis segment: 1.
    assert segment_segment_distance(_p(1, 1), _p(1, 1), _p(0, 0), _p(2, 0)) == pytest.approx(1.0)


def test_segment_segment_distance_is_symmetric_and_vectorised():
    a = _pts([0, 0], [0, 0], [0, 0])
    b = _pts([2, 0], [2, 2], [2, 0])
    c = _pts([0, 1], [0, 2], [1, 0.5])
    d = _pts([2, 1], [2, 0], [1, 3])
    expected = [1.0, 0.0, 0.5]
    np.testing.assert_allclose(segment_segment_distance(a, b, c, d), expected, atol=EXACT)
    np.testing.assert_allclose(segment_segment_distance(c, d, a, b), expected, atol=EXACT)
    np.testing.assert_array_equal(segments_intersect(a, b, c, d), [False, True, False])


# --------------------------------------------------------------------------- circle
def test_circle_signed_distance():
    c = Circle(center=(1.0, 2.0), radius=0.5)
    # (4, 6) is hypot(3, 4) = 5 from the centre: 5 - 0.5. The centre: -r. (1.5, 2) on the rim: 0.
    # (1, 2.25) is 0.25 inside.
    np.testing.assert_allclose(c.signed_distance(_pts([4, 6], [1, 2], [1.5, 2], [1, 2.25])),
                               [4.5, -0.5, 0.0, -0.25], atol=EXACT)
    # A single (2,) point gives a (1,) result.
    assert c.signed_distance(_p(4, 6)).shape == (1,)
    assert c.bounds() == (0.5, 1.5, 1.5, 2.5)


def test_circle_segment_distance_tangent_crossing_clear_and_inside():
    c = Circle(center=(0.0, 0.0), radius=1.0)
    a = _pts([-2, 1], [-2, 0], [-2, 3], [2, 0], [3, 4], [-0.1, 0], [-2, 1.5])
    b = _pts([2, 1], [2, 0], [2, 3], [5, 0], [6, 8], [0.1, 0], [2, 1.5])
    expected = [
        0.0,   # tangent: y = 1 touches the unit circle at (0, 1)
        0.0,   # crossing through the centre
        2.0,   # clear: line y = 3 is 3 from the centre, 2 from the rim
        1.0,   # starts at (2, 0) and goes away: end point 2 from the centre, 1 from the rim
        4.0,   # (3, 4) to (6, 8) points away from the centre: nearest end 5 from it, 4 from the rim
        0.0,   # entirely inside the disc
        0.5,   # clear by 0.5 above the top of the circle
    ]
    np.testing.assert_allclose(c.segment_distance(a, b), expected, atol=EXACT)


# --------------------------------------------------------------------------- rectangle
def test_rectangle_signed_distance_inside_edge_side_and_corner():
    r = Rectangle.from_corners((1.0, 1.0), (4.0, 3.0))
    assert r.lo == (1.0, 1.0) and r.hi == (4.0, 3.0) and r.bounds() == (1.0, 1.0, 4.0, 3.0)
    pts = _pts([2.5, 2.0], [1.25, 2.0], [4.0, 2.0], [6.0, 2.0], [7.0, 7.0], [5.0, 4.0], [0.0, 0.0], [4.0, 3.0])
    expected = [
        -1.0,              # centre: 1 from the top and bottom, 1.5 from the sides
        -0.25,             # 0.25 right of the left side
        0.0,               # on the right side
        2.0,               # 2 right of the right side
        5.0,               # corner (4, 3) to (7, 7): hypot(3, 4)
        math.sqrt(2.0),    # corner (4, 3) to (5, 4)
        math.sqrt(2.0),    # corner (1, 1) to (0, 0)
        0.0,               # on the corner
    ]
    np.testing.assert_allclose(r.signed_distance(pts), expected, atol=EXACT)


def test_rectangle_segment_distance():
    r = Rectangle.from_corners((1.0, 1.0), (4.0, 3.0))
    a = _pts([0, 2], [2, 1.5], [6, 0], [5, 4], [0, 4])
    b = _pts([5, 2], [3, 2.5], [6, 5], [6, 6], [1, 4])
    expected = [0.0,            # crosses the rectangle
                0.0,            # entirely inside
                2.0,            # vertical, 2 right of the right side
                math.sqrt(2.0),  # nearest end (5, 4) to corner (4, 3)
                1.0]            # horizontal, 1 above the top-left corner
    np.testing.assert_allclose(r.segment_distance(a, b), expected, atol=EXACT)


# --------------------------------------------------------------------------- polygon
@pytest.mark.parametrize("reverse", [False, True], ids=["ccw", "cw"])
def test_convex_polygon_signed_distance(reverse):
    poly = Polygon(tuple(reversed(TRIANGLE.vertices))) if reverse else TRIANGLE
    pts = _pts([4, 3], [1, 1], [2, 0], [0, 1.5], [5, -1], [-3, -4], [2, 1.5], [0.5, 0.25])
    expected = [
        2.4,               # outside the hypotenuse 3x + 4y = 12: |12 + 12 - 12| / 5, foot (2.56, 1.08) on it
        -1.0,              # inside, 1 from each leg and |3 + 4 - 12| / 5 = 1 from the hypotenuse
        0.0,               # on the bottom leg
        0.0,               # on the left leg
        math.sqrt(2.0),    # beyond vertex (4, 0)
        5.0,               # beyond vertex (0, 0): hypot(3, 4)
        0.0,               # the midpoint of the hypotenuse
        -0.25,             # inside, nearest the bottom leg
    ]
    np.testing.assert_allclose(poly.signed_distance(pts), expected, atol=EXACT)
    np.testing.assert_array_equal(poly.contains(pts), [False, True, True, True, False, False, True, True])
    assert poly.area() == pytest.approx(-6.0 if reverse else 6.0)


def test_concave_polygon_signed_distance_and_contains():
    pts = _pts([1.5, 2.5], [1.5, 0.5], [0.5, 2.0], [1.5, 1.0], [0.25, 2.0], [1.2, 2.0], [1.5, 4.0],
               [2.5, 3.0], [1.5, 1.8], [2.0, 3.0], [3.5, 1.5])
    expected = [
        0.5,                 # in the notch: 0.5 from both of its sides
        -0.5,                # in the bottom bar: 0.5 from y = 0 and from the notch floor y = 1
        -0.5,                # in the left arm: 0.5 from x = 0 and from x = 1
        0.0,                 # on the notch floor
        -0.25,               # in the left arm, 0.25 from x = 0
        0.2,                 # in the notch, 0.2 from its left side x = 1
        math.sqrt(1.25),     # above the notch: vertices (1, 3) and (2, 3) at hypot(0.5, 1)
        0.0,                 # on the top of the right arm
        0.5,                 # inside the bounding box but outside the polygon (notch), nearest the sides
        0.0,                 # the top-left corner of the right arm (a vertex)
        0.5,                 # right of the right side x = 3
    ]
    np.testing.assert_allclose(U_SHAPE.signed_distance(pts), expected, atol=EXACT)
    np.testing.assert_array_equal(U_SHAPE.contains(pts),
                                  [False, True, True, True, True, False, False, True, False, True, False])
    assert U_SHAPE.area() == pytest.approx(7.0)  # 9 minus the 1 x 2 notch


def test_polygon_segment_distance_crossing_inside_and_clear():
    # Convex: crossing, fully inside (distance 0 even though no edge is crossed), clear of an edge and a corner.
    a = _pts([-1, 0.5], [0.2, 0.2], [2, 0], [2, 2])
    b = _pts([2, 0.5], [0.8, 0.8], [2, 1], [3, 3])
    np.testing.assert_allclose(UNIT_SQUARE.segment_distance(a, b), [0.0, 0.0, 1.0, math.sqrt(2.0)], atol=EXACT)
    # Concave: a segment inside the notch is clear (0.5 from both sides) although both end points lie inside
    # the bounding box; one across the notch crosses both arms; one from the notch into the bottom bar crosses
    # the notch floor; one fully inside the bottom bar is inside.
    a = _pts([1.5, 1.5], [0.5, 2.0], [1.5, 2.0], [0.2, 0.5])
    b = _pts([1.5, 2.5], [2.5, 2.0], [1.5, 0.5], [2.8, 0.5])
    np.testing.assert_allclose(U_SHAPE.segment_distance(a, b), [0.5, 0.0, 0.0, 0.0], atol=EXACT)
    # The reverse direction of every segment gives the same distance.
    np.testing.assert_allclose(U_SHAPE.segment_distance(b, a), [0.5, 0.0, 0.0, 0.0], atol=EXACT)


# --------------------------------------------------------------------------- walls and collections
def test_wall_distance():
    bounds = (0.0, 0.0, 10.0, 5.0)
    pts = _pts([1, 2], [5, 2.5], [11, 2], [10, 5], [-3, -4], [9.5, 0.25])
    # Nearest walls: x = 0 at 1; y = 0 / y = 5 at 2.5; 1 beyond x = 10; on a corner; 4 below y = 0 (the
    # smallest of -3, 13, -4, 9); y = 0 at 0.25.
    np.testing.assert_allclose(wall_distance(bounds, pts), [1.0, 2.5, -1.0, 0.0, -4.0, 0.25], atol=EXACT)


def test_min_distances_over_obstacles():
    obstacles = [Circle((0.0, 0.0), 1.0), Rectangle.from_corners((3.0, -1.0), (4.0, 1.0))]
    # (2, 0): 1 from the circle and 1 from the rectangle; (3.5, 0) inside the rectangle (-0.5); (0, 3): circle 2.
    np.testing.assert_allclose(min_signed_distance(obstacles, _pts([2, 0], [3.5, 0], [0, 3])), [1.0, -0.5, 2.0],
                               atol=EXACT)
    # Segment x = 2 from y = -3 to 3: 1 from both; a segment above everything at y = 3 over x in [3, 4]: 2.
    np.testing.assert_allclose(min_segment_distance(obstacles, _pts([2, -3], [3, 3]), _pts([2, 3], [4, 3])),
                               [1.0, 2.0], atol=EXACT)
    assert np.all(np.isinf(min_signed_distance([], _pts([0, 0], [1, 1]))))
    assert np.all(np.isinf(min_segment_distance([], _p(0, 0), _p(1, 1))))


# --------------------------------------------------------------------------- randomized cross-checks
def _star_polygon(rng: np.random.Generator, k: int) -> Polygon:
    """A random simple (star-shaped about its centre, usually concave) polygon with ``k`` vertices."""
    angles = np.sort(rng.uniform(0.0, 2 * np.pi, k))
    radii = rng.uniform(0.3, 2.0, k)
    center = rng.uniform(-3.0, 3.0, 2)
    verts = center + np.column_stack([radii * np.cos(angles), radii * np.sin(angles)])
    return Polygon(tuple(map(tuple, verts)))


def _boundary_samples(poly: Polygon, h: float) -> np.ndarray:
    """Points along every edge of ``poly``, at most ``h`` apart, including every vertex."""
    out = []
    for p, q in zip(*poly.edges()):
        n = max(1, int(math.ceil(np.linalg.norm(q - p) / h)))
        t = np.arange(n)[:, np.newaxis] / n
        out.append(p + t * (q - p))
    return np.vstack(out)


def _winding_inside(poly: Polygon, pts: np.ndarray) -> np.ndarray:
    """Inside test by winding number (sum of the angles the edges subtend), independent of ray casting."""
    v0, v1 = poly.edges()
    d0 = v0[np.newaxis] - pts[:, np.newaxis]
    d1 = v1[np.newaxis] - pts[:, np.newaxis]
    angle = np.arctan2(d0[..., 0] * d1[..., 1] - d0[..., 1] * d1[..., 0], np.sum(d0 * d1, axis=-1))
    return np.abs(angle.sum(axis=1)) > np.pi


def test_polygon_signed_distance_matches_brute_force_boundary_sampling():
    rng = np.random.default_rng(12345)
    h = 1e-3  # boundary sampling step [m]: any boundary point is within h/2 of a sample
    for _ in range(25):
        poly = _star_polygon(rng, int(rng.integers(3, 12)))
        samples = _boundary_samples(poly, h)
        xmin, ymin, xmax, ymax = poly.bounds()
        pts = rng.uniform([xmin - 1, ymin - 1], [xmax + 1, ymax + 1], (150, 2))
        brute = np.min(np.linalg.norm(pts[:, np.newaxis] - samples[np.newaxis], axis=-1), axis=1)
        sd = poly.signed_distance(pts)
        # The exact distance is at most the distance to any sample and at least that minus h / 2.
        assert np.all(np.abs(sd) <= brute + EXACT)
        assert np.all(brute - np.abs(sd) <= h / 2 + EXACT)
        far = brute > h  # sign checks away from the boundary only
        np.testing.assert_array_equal(sd[far] < 0, _winding_inside(poly, pts[far]))


def test_segment_distance_matches_dense_sampling_along_the_segment():
    rng = np.random.default_rng(777)
    h = 1e-3  # sampling step along the segment [m]; distances are 1-Lipschitz, so the error is <= h / 2
    shapes = [_star_polygon(rng, 7) for _ in range(6)] + [Circle((0.5, -0.5), 1.2), U_SHAPE]
    for shape in shapes:
        a = rng.uniform(-5, 5, (40, 2))
        b = a + rng.uniform(-2, 2, (40, 2))
        got = shape.segment_distance(a, b)
        for i in range(len(a)):
            n = int(math.ceil(np.linalg.norm(b[i] - a[i]) / h)) + 1
            line = a[i] + np.linspace(0.0, 1.0, n)[:, np.newaxis] * (b[i] - a[i])
            sampled = np.maximum(shape.signed_distance(line), 0.0).min()
            assert sampled - h / 2 - EXACT <= got[i] <= sampled + EXACT


def test_rectangle_signed_distance_equals_polygon_of_same_rectangle():
    rng = np.random.default_rng(2024)
    for _ in range(50):
        lo = rng.uniform(-5, 5, 2)
        hi = lo + rng.uniform(0.05, 4, 2)
        rect = Rectangle.from_corners(tuple(lo), tuple(hi))
        poly = Polygon(rect.vertices)
        pts = rng.uniform(lo - 2, hi + 2, (200, 2))
        # Add points on the edges and the corners.
        pts = np.vstack([pts, rect.array, 0.5 * (rect.array + np.roll(rect.array, -1, axis=0))])
        np.testing.assert_allclose(rect.signed_distance(pts), poly.signed_distance(pts), atol=EXACT)


def test_segment_segment_distance_equals_the_intersection_test_and_four_end_distances():
    # Seeded segments on a coarse grid (touching, collinear and crossing cases happen often) and off it:
    # zero exactly where segments_intersect says they meet, else the smallest end-point distance.
    rng = np.random.default_rng(7)
    for pts in (rng.integers(0, 4, (4, 5000, 2)).astype(float), rng.uniform(0, 3, (4, 5000, 2))):
        a, b, c, d = pts
        plain = np.where(segments_intersect(a, b, c, d), 0.0, np.minimum(
            np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
            np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b))))
        got = segment_segment_distance(a, b, c, d)
        assert np.array_equal(got, plain)
        assert 0 < np.count_nonzero(got == 0.0) < len(got)
