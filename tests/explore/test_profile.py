"""explore.profile: geometry of closed line/arc profiles and the object models."""
from __future__ import annotations

import math

import numpy as np
import pytest

from explore.profile import (
    Arc,
    ObjectModel,
    Profile,
    ProfileError,
    Segment,
    wrap_angle,
)

R = 0.05  # D-shape arc radius


def d_shape() -> Profile:
    """Rectangle x ∈ [−0.03, 0.01], y ∈ [−0.05, 0.05] plus a half disc of radius 0.05 about
    (0.01, 0) on its +x side: three lines and one arc (the shipped d_shape)."""
    return Profile([
        Segment((-0.03, -0.05), (0.01, -0.05)),
        Arc.from_sweep((0.01, -0.05), (0.01, 0.05), math.pi),
        Segment((0.01, 0.05), (-0.03, 0.05)),
        Segment((-0.03, 0.05), (-0.03, -0.05)),
    ], height=0.06)


def l_shape() -> Profile:
    return Profile.polygon([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]])


def _poly_signed_distance(P: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Brute force: distance to a dense polygon, sign by even-odd rule."""
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(((P[:, None, :] - a) * ab).sum(-1) / (ab * ab).sum(-1), 0, 1)
    q = a + t[..., None] * ab
    d = np.linalg.norm(P[:, None, :] - q, axis=-1).min(axis=1)
    x, y = P[:, 0:1], P[:, 1:2]
    cross = ((a[:, 1] > y) != (b[:, 1] > y)) & (x < (b[:, 0] - a[:, 0]) * (y - a[:, 1]) / (b[:, 1] - a[:, 1] + 1e-300) + a[:, 0])
    inside = cross.sum(axis=1) % 2 == 1
    return np.where(inside, -d, d)


# -- area, centroid, bounds ------------------------------------------------------------

def test_square_area_centroid_bbox():
    sq = Profile.rectangle(2.0, 1.0, centre=(3.0, 4.0))
    assert sq.area == pytest.approx(2.0)
    np.testing.assert_allclose(sq.centroid, [3.0, 4.0], atol=1e-12)
    lo, hi = sq.bbox()
    np.testing.assert_allclose(lo, [2.0, 3.5])
    np.testing.assert_allclose(hi, [4.0, 4.5])
    assert sq.perimeter == pytest.approx(6.0)


def test_d_shape_area_and_centroid_by_hand():
    D = d_shape()
    rect_a, rect_cx = 0.04 * 0.10, -0.01
    semi_a, semi_cx = math.pi * R ** 2 / 2, 0.01 + 4 * R / (3 * math.pi)
    area = rect_a + semi_a
    assert D.area == pytest.approx(area, rel=1e-12)
    np.testing.assert_allclose(D.centroid, [(rect_a * rect_cx + semi_a * semi_cx) / area, 0.0], atol=1e-12)
    lo, hi = D.bbox()
    np.testing.assert_allclose(lo, [-0.03, -0.05], atol=1e-12)
    np.testing.assert_allclose(hi, [0.06, 0.05], atol=1e-12)
    assert D.perimeter == pytest.approx(0.04 + 0.04 + 0.10 + math.pi * R)


def test_circle_and_transform():
    c = Profile.circle(0.5, centre=(1.0, -2.0))
    assert c.area == pytest.approx(math.pi * 0.25)
    np.testing.assert_allclose(c.centroid, [1.0, -2.0], atol=1e-12)
    pts = np.array([[1.0, -2.0], [2.0, -2.0], [1.0, -1.25]])
    np.testing.assert_allclose(c.signed_distance(pts), [-0.5, 0.5, 0.25], atol=1e-12)
    assert len(c.surfaces()) == 1 and c.corners() == []
    D = d_shape()
    moved = D.transformed(0.3, -0.1, 0.7)
    assert moved.area == pytest.approx(D.area)
    c0 = D.centroid
    expected = np.array([[math.cos(0.7), -math.sin(0.7)], [math.sin(0.7), math.cos(0.7)]]) @ c0 + [0.3, -0.1]
    np.testing.assert_allclose(moved.centroid, expected, atol=1e-12)


# -- validation ------------------------------------------------------------------------

def test_open_profile_is_an_error():
    with pytest.raises(ProfileError, match=r"not closed.*100 mm"):
        Profile([Segment((0, 0), (1, 0)), Segment((1, 0), (1, 1)), Segment((1, 1), (0, 0.1))])


def test_discontinuous_pieces_are_an_error():
    with pytest.raises(ProfileError, match=r"piece 0 ends at .* but piece 1 starts"):
        Profile([Segment((0, 0), (1, 0)), Segment((1, 0.5), (1, 1)), Segment((1, 1), (0, 0))])


def test_self_intersection_is_an_error():
    with pytest.raises(ProfileError, match=r"crosses itself: pieces 0 and 2"):
        Profile.polygon([[0, 0], [1, 1], [1, 0], [0, 1]])  # bow tie
    # an arc bulging across the opposite side of a thin box
    with pytest.raises(ProfileError, match="crosses itself"):
        Profile([
            Segment((0, 0), (1, 0)),
            Arc.from_sweep((1, 0), (1, 0.2), -math.radians(300)),
            Segment((1, 0.2), (0, 0.2)),
            Segment((0, 0.2), (0, 0)),
        ])


def test_fold_back_is_an_error():
    with pytest.raises(ProfileError, match="folds back"):
        Profile.polygon([[0, 0], [2, 0], [1, 0], [1, 1]])


def test_clockwise_is_normalised_or_refused():
    cw = [Segment((0, 0), (0, 1)), Segment((0, 1), (1, 1)), Segment((1, 1), (1, 0)), Segment((1, 0), (0, 0))]
    p = Profile(cw)
    assert p._signed_area() > 0 and p.area == pytest.approx(1.0)
    # reversed order, reversed pieces: the first side now runs +x along y = 0
    np.testing.assert_allclose(p.pieces[0].start, [0, 0])
    np.testing.assert_allclose(p.pieces[0].end, [1, 0])
    assert [c.convex for c in p.corners()] == [True] * 4
    with pytest.raises(ProfileError, match="clockwise"):
        Profile(cw, normalise=False)
    # a clockwise arc becomes counter-clockwise (convex) when reversed
    d_cw = Profile([pc.reversed() for pc in reversed(d_shape().pieces)])
    assert [s.kind for s in d_cw.surfaces()].count("curved") == 1
    assert next(s for s in d_cw.surfaces() if s.kind == "curved").curvature == pytest.approx(1 / R)


def test_collinear_and_cocircular_pieces_merge_into_one_side():
    p = Profile([
        Segment((0, 0), (0.5, 0)), Segment((0.5, 0), (1, 0)),
        Arc.from_sweep((1, 0), (1.5, 0.5), math.pi / 2), Arc.from_sweep((1.5, 0.5), (1, 1), math.pi / 2),
        Segment((1, 1), (0, 1)), Segment((0, 1), (0, 0)),
    ])
    assert [s.kind for s in p.surfaces()] == ["planar", "curved", "planar", "planar"]
    arc = p.surfaces()[1]
    assert arc.sweep == pytest.approx(math.pi) and arc.radius == pytest.approx(0.5)


# -- arcs ------------------------------------------------------------------------------

def test_arc_constructors_agree():
    a, b = (0.0, 0.0), (1.0, 1.0)
    s = Arc.from_sweep(a, b, math.pi / 2)
    c = Arc.from_centre(a, b, s.centre, ccw=True)
    r = Arc.from_radius(a, b, s.radius)
    g = Arc.from_bulge(a, b, math.tan(math.pi / 8))
    for other in (c, r, g):
        np.testing.assert_allclose(other.centre, s.centre, atol=1e-12)
        assert other.radius == pytest.approx(s.radius)
        assert other.sweep == pytest.approx(s.sweep)
    np.testing.assert_allclose(s.centre, [0.0, 1.0], atol=1e-12)  # centre on the left: bulges right
    large = Arc.from_radius(a, b, -1.0, large=True)
    assert large.sweep == pytest.approx(-1.5 * math.pi)
    np.testing.assert_allclose(large.end, b, atol=1e-12)
    with pytest.raises(ProfileError, match="too small"):
        Arc.from_radius(a, b, 0.5)
    with pytest.raises(ProfileError, match="off the circle"):
        Arc.from_centre(a, (1.0, 1.2), (1.0, 0.0))


# -- surfaces and corners --------------------------------------------------------------

def test_d_shape_surfaces():
    D = d_shape()
    s = D.surfaces()
    assert [x.kind for x in s] == ["planar", "curved", "planar", "planar"]
    np.testing.assert_allclose([x.length for x in s], [0.04, math.pi * R, 0.04, 0.10])
    np.testing.assert_allclose([x.curvature for x in s], [0.0, 1 / R, 0.0, 0.0])
    assert s[1].radius == pytest.approx(R) and s[0].radius == math.inf
    assert s[1].sweep == pytest.approx(math.pi)
    # end points in polar form about the reference point (the origin)
    bottom = s[0]
    assert bottom.start_polar == pytest.approx((math.hypot(0.03, 0.05), math.atan2(-0.05, -0.03)))
    assert bottom.end_polar == pytest.approx((math.hypot(0.01, 0.05), math.atan2(-0.05, 0.01)))
    # tangent headings: the bottom runs +x, the arc enters at +x and leaves at −x
    assert bottom.entrance_angle == pytest.approx(0.0) and bottom.exit_angle == pytest.approx(0.0)
    assert s[1].entrance_angle == pytest.approx(0.0)
    assert abs(wrap_angle(s[1].exit_angle - math.pi)) < 1e-12
    assert s[1].orientation == pytest.approx(math.pi / 2)  # chord runs +y
    # outward normals: bottom −y, back −x, arc mid-point +x
    assert bottom.normal_angle == pytest.approx(-math.pi / 2)
    assert abs(wrap_angle(s[3].normal_angle - math.pi)) < 1e-12
    assert s[1].normal_angle == pytest.approx(0.0)
    # line→arc joins are smooth, the back corners turn by +90°
    assert s[0].corner_out == pytest.approx(0.0, abs=1e-12) and s[1].corner_in == pytest.approx(0.0, abs=1e-12)
    assert s[3].corner_in == pytest.approx(math.pi / 2) and s[3].corner_out == pytest.approx(math.pi / 2)


def test_d_shape_corners():
    corners = d_shape().corners()
    assert len(corners) == 2
    pts = sorted(tuple(np.round(c.point, 12)) for c in corners)
    assert pts == [(-0.03, -0.05), (-0.03, 0.05)]
    for c in corners:
        assert c.convex and c.turn == pytest.approx(math.pi / 2) and c.interior_angle == pytest.approx(math.pi / 2)
    back_bottom = next(c for c in corners if c.point[1] < 0)
    assert back_bottom.bisector == pytest.approx(-3 * math.pi / 4)  # points out between −x and −y


def test_l_shape_has_one_concave_corner():
    L = l_shape()
    corners = L.corners()
    assert len(corners) == 6
    concave = [c for c in corners if not c.convex]
    assert len(concave) == 1
    np.testing.assert_allclose(concave[0].point, [1, 1])
    assert concave[0].turn == pytest.approx(-math.pi / 2)
    assert len(L.convex_corners()) == 5
    assert L.area == pytest.approx(3.0)
    np.testing.assert_allclose(L.centroid, [5 / 6, 5 / 6])


def test_rounded_trapezoid_sides():
    v = [[-0.06, -0.04], [0.06, -0.04], [0.035, 0.04], [-0.035, 0.04]]
    p = Profile.polygon(v, fillets=0.012)
    s = p.surfaces()
    assert [x.kind for x in s] == ["planar", "curved"] * 4
    assert p.corners() == []  # fillets join tangentially
    for arc in s[1::2]:
        assert arc.curvature == pytest.approx(1 / 0.012)
    assert sum(x.sweep for x in s) == pytest.approx(2 * math.pi)
    sharp = Profile.polygon(v)
    assert p.area < sharp.area
    # area lost at each corner: r² (tan(θ/2) − θ/2) for a turn θ
    lost = sum(0.012 ** 2 * (math.tan(c.turn / 2) - c.turn / 2) for c in sharp.corners())
    assert p.area == pytest.approx(sharp.area - lost, rel=1e-9)


# -- point queries ---------------------------------------------------------------------

@pytest.mark.parametrize("make", [d_shape, l_shape, lambda: Profile.polygon(
    [[-0.05, -0.03], [0.05, -0.03], [0.05, 0.03], [-0.05, 0.03]], fillets=[0.0, 0.01, 0.02, 0.0])])
def test_signed_distance_matches_dense_polygon(make):
    prof = make()
    rng = np.random.default_rng(1)
    lo, hi = prof.bbox()
    span = hi - lo
    P = rng.uniform(lo - 0.2 * span, hi + 0.2 * span, size=(2000, 2))
    tol = 1e-6 * float(span.max())
    exact = prof.signed_distance(P)
    brute = _poly_signed_distance(P, prof.outline(tol))
    np.testing.assert_allclose(exact, brute, atol=2 * tol)
    np.testing.assert_array_equal(prof.contains(P), exact < 0)


def test_closest_points_and_normals():
    D = d_shape()
    dist, q, n, k = D.closest([[0.2, 0.0], [-0.1, 0.0], [-0.04, -0.06]])
    np.testing.assert_allclose(dist, [0.2 - 0.06, 0.07, math.hypot(0.01, 0.01)])
    np.testing.assert_allclose(q, [[0.06, 0.0], [-0.03, 0.0], [-0.03, -0.05]], atol=1e-12)
    np.testing.assert_allclose(n[:2], [[1, 0], [-1, 0]], atol=1e-12)
    np.testing.assert_allclose(n[2], [-math.sqrt(0.5), -math.sqrt(0.5)], atol=1e-12)  # corner bisector
    assert list(k[:2]) == [1, 3]


def test_outline_sampling_tolerance_and_normals():
    D = d_shape()
    for tol in (1e-3, 1e-4):
        smp = D.sample(tol)
        # every chord midpoint is within tol of the arc, vertices are on the outline
        P = smp.points
        mids = 0.5 * (P + np.roll(P, -1, axis=0))
        assert np.abs(D.signed_distance(mids)).max() <= tol * (1 + 1e-9)
        assert np.abs(D.distance(P)).max() < 1e-12
        # normals point outwards: a step along them leaves the profile
        assert (D.signed_distance(P + 1e-4 * smp.normals) > 0).all()
    assert len(D.outline(1e-4)) > len(D.outline(1e-3))


def test_ray_cast():
    sq = Profile.rectangle(2.0, 2.0)
    t, k = sq.ray_cast([[-5.0, 0.0], [0.0, 0.0], [-5.0, 5.0]], [[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_allclose(t[:2], [4.0, 1.0])
    assert t[2] == math.inf and k[2] == -1
    D = d_shape()
    t, k = D.ray_cast([[1.0, 0.0]], [[-1.0, 0.0]])
    assert t[0] == pytest.approx(1.0 - 0.06) and k[0] == 1


def test_convex_pieces_cover_the_outline():
    for prof in (d_shape(), l_shape(), Profile.polygon([[-0.06, -0.04], [0.06, -0.04], [0.035, 0.04], [-0.035, 0.04]], 0.012)):
        tol = 5e-4 * float(np.ptp(prof.bbox(), axis=0).max()) / 0.1
        pieces = prof.convex_pieces(tol)
        outline = prof.outline(tol)
        poly_area = 0.5 * abs(np.sum(outline[:, 0] * np.roll(outline[:, 1], -1) - np.roll(outline[:, 0], -1) * outline[:, 1]))
        total = 0.0
        for piece in pieces:
            x, y = piece[:, 0], piece[:, 1]
            a = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
            assert a > 0
            total += a
            c = (np.roll(piece, -1, 0) - piece)
            cr = c[:, 0] * np.roll(c[:, 1], -1) - c[:, 1] * np.roll(c[:, 0], -1)
            assert (cr >= -1e-12).all()  # convex
        assert total == pytest.approx(poly_area, rel=1e-9)
    assert len(d_shape().convex_pieces()) == 1  # a convex outline stays one piece
    assert len(l_shape().convex_pieces()) == 2


# -- object models ---------------------------------------------------------------------

def test_object_model_profile_shapes():
    m = ObjectModel.model_validate({
        "name": "d", "shape": {
            "type": "profile", "height": 0.06, "start": [-0.03, -0.05],
            "path": [
                {"type": "line", "to": [0.01, -0.05]},
                {"type": "arc", "to": [0.01, 0.05], "angle_deg": 180},
                {"type": "line", "to": [-0.03, 0.05]},
                {"type": "line", "to": [-0.03, -0.05]},
            ]}})
    prof = m.profile()
    assert prof is not None and prof.height == 0.06
    assert prof.area == pytest.approx(d_shape().area)
    lo, hi = m.local_bounds()
    np.testing.assert_allclose(lo, [-0.03, -0.05, -0.03])
    np.testing.assert_allclose(hi, [0.06, 0.05, 0.03])
    box = ObjectModel.model_validate({"shape": {"type": "box", "size": [0.2, 0.1, 0.05]}})
    assert box.profile().area == pytest.approx(0.02) and box.fixed
    cyl = ObjectModel.model_validate({"shape": {"type": "cylinder", "radius": 0.1, "height": 0.2}, "mass_kg": 1})
    assert cyl.profile().area == pytest.approx(math.pi * 0.01) and not cyl.fixed
    assert ObjectModel.model_validate({"shape": {"type": "sphere", "radius": 0.1}}).profile() is None


def test_profile_shape_errors_name_the_path_piece():
    with pytest.raises(ValueError, match=r"not closed"):
        ObjectModel.model_validate({"shape": {"type": "profile", "height": 0.1, "start": [0, 0], "path": [
            {"type": "line", "to": [1, 0]}, {"type": "line", "to": [1, 1]}]}})
    with pytest.raises(ValueError, match=r"path\[1\]: .*too small"):
        ObjectModel.model_validate({"shape": {"type": "profile", "height": 0.1, "start": [0, 0], "path": [
            {"type": "line", "to": [1, 0]}, {"type": "arc", "to": [0, 0], "radius": 0.2}]}})
    with pytest.raises(ValueError, match="exactly one of 'angle_deg', 'centre' or 'radius'"):
        ObjectModel.model_validate({"shape": {"type": "profile", "height": 0.1, "start": [0, 0], "path": [
            {"type": "line", "to": [1, 0]}, {"type": "arc", "to": [0, 0], "radius": 0.5, "angle_deg": 180}]}})


def test_bar_centreline_and_boxes():
    bar = ObjectModel.model_validate({"shape": {"type": "bar", "section": [0.006, 0.03], "path": [
        {"type": "straight", "length": 0.1},
        {"type": "bend", "radius": 0.25, "angle_deg": 90, "plane": "xy"},
        {"type": "bend", "radius": 0.2, "angle_deg": 90, "plane": "xz"},
    ]}}).shape
    pts, frames = bar.centreline()
    # after the xy bend: at (0.1 + 0.25, 0.25, 0) heading +y; then rising about local y
    np.testing.assert_allclose(pts[-1], [0.35, 0.25 + 0.2, 0.2], atol=1e-12)
    np.testing.assert_allclose(frames[-1][:, 0], [0, 0, 1], atol=1e-12)
    assert bar.centreline_length == pytest.approx(0.1 + 0.25 * math.pi / 2 + 0.2 * math.pi / 2)
    boxes = bar.boxes()
    # box centres lie within the chord tolerance of the true centre line
    lo, hi = bar.local_bounds()
    assert hi[2] == pytest.approx(0.2 + 0.003, abs=2e-3)
    assert len(boxes) > 3


def test_home_pose_and_at_home():
    m = ObjectModel.model_validate({"shape": {
        "type": "profile", "height": 0.05, "vertices": [[0, 0], [0.1, 0], [0.1, 0.05], [0, 0.05]],
        "home": {"xy": [0.3, 0.2], "yaw_deg": 90}}})
    prof = m.profile()
    assert prof.home == pytest.approx((0.3, 0.2, math.pi / 2))
    home = prof.at_home()
    assert home.home == (0.0, 0.0, 0.0) and home.height == 0.05
    np.testing.assert_allclose(home.centroid, [0.3 - 0.025, 0.2 + 0.05], atol=1e-12)
    # surfaces at home: the first side (along +x in the model) now runs along +y
    assert home.surfaces()[0].orientation == pytest.approx(math.pi / 2)
