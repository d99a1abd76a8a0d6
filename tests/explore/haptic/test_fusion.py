"""Fusion rule (sec. 3), the Contact record, and the alignment scores (sec. 4.2.2)."""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np
import pytest

from explore.haptic.fusion import (
    AlignmentTracker,
    Contact,
    ContactKind,
    TactileLike,
    fuse,
    line_scores,
    q2_m,
    tactile_scores,
    xy_score,
    z_score,
)
from explore.haptic.kinesthetic import KinestheticPerception
from explore.specs import ForceTorqueSensorSpec
from explore.types import PadGeometry, Pose, Wrench

G = np.array([0.0, 0.0, -9.81])
SIZE = (0.0536, 0.0264)
A, B = SIZE[0] / 2, SIZE[1] / 2
PAD = PadGeometry(size_m=SIZE, surface_in_ft=Pose([0.0, 0.0, 0.005]), mass_kg=0.2)
# pad pressing down: tool z (outward normal) = world -z, tool x = world x
TOOL_DOWN = Pose.from_xyz_rpy((0.5, 0.1, 0.2), (math.pi, 0.0, 0.0))


@dataclass
class TactileStub:
    """Stand-in for explore.haptic.tactile.TactileFeatures."""

    in_contact: bool = True
    contact_position_m: np.ndarray = field(default_factory=lambda: np.array([0.004, -0.002]))
    position_sigma_m: float = 0.001
    total_force_n: float = 6.5
    theta_rad: float = 0.05
    q2: float = 0.012
    fault: str | None = None

    def as_dict(self) -> dict:
        d = asdict(self)
        d["contact_position_m"] = np.asarray(self.contact_position_m)  # fusion must sanitise
        return d


def kinesthetic(point_tool, force_tool, tool_pose=TOOL_DOWN):
    """A KinestheticEstimate from a noise-free synthetic reading of a point contact."""
    ft_pose = tool_pose @ PAD.surface_in_ft.inverse()
    kp = KinestheticPerception(PAD, ForceTorqueSensorSpec(), G)
    S = PAD.surface_in_ft
    f_ft = S.transform_vector(np.asarray(force_tool, float))
    r_ft = S.transform_point(np.asarray(point_tool, float))
    w_ft = PAD.mass_kg * ft_pose.R.T @ G
    raw = Wrench(f_ft + w_ft, np.cross(r_ft, f_ft), 1.25)
    est = None
    for _ in range(7):
        est = kp.process(raw, ft_pose, tool_pose)
    return est


# ----------------------------------------------------------------------- decision rule
def test_stub_satisfies_the_protocol():
    assert isinstance(TactileStub(), TactileLike)


def test_ts_and_fts_gives_a_ts_contact():
    tac = TactileStub()
    kin = kinesthetic((0.004, -0.002, 0.0), (0.0, 0.0, -8.0))
    c = fuse(tac, kin, TOOL_DOWN)
    assert c is not None and c.kind is ContactKind.TS
    np.testing.assert_allclose(c.position_pad_m, tac.contact_position_m)
    np.testing.assert_allclose(c.position_w, TOOL_DOWN.transform_point([0.004, -0.002, 0.0]))
    np.testing.assert_allclose(c.normal_w, [0.0, 0.0, 1.0], atol=1e-12)  # object surface faces up
    assert c.force_n == pytest.approx(8.0)  # the F/T force along the normal
    assert c.sigma_m == tac.position_sigma_m and c.safe
    assert c.features["theta_rad"] == tac.theta_rad and c.features["tactile_force_n"] == 6.5
    assert c.time_s == 1.25 and c.tool_pose == TOOL_DOWN


def test_fts_only_gives_an_fts_contact_on_the_border():
    kin = kinesthetic((A, 0.003, 0.0), (0.0, 0.0, -8.0))
    for tac in (TactileStub(in_contact=False), None, TactileStub(fault="NaN frame")):
        c = fuse(tac, kin, TOOL_DOWN)
        assert c is not None and c.kind is ContactKind.FTS
        np.testing.assert_allclose(c.position_pad_m, [A, 0.003], atol=1e-9)
        np.testing.assert_allclose(c.position_w, TOOL_DOWN.transform_point([A, 0.003, 0.0]), atol=1e-9)
        np.testing.assert_allclose(c.normal_w, [0.0, 0.0, 1.0], atol=1e-9)
        assert c.force_n == pytest.approx(8.0)
        assert c.safe and c.features["side"] == "+x"
        assert c.sigma_m >= 0.003


def test_fts_corner_contact_is_unsafe():
    c = fuse(None, kinesthetic((-A, B, 0.0), (0.0, 0.0, -8.0)), TOOL_DOWN)
    assert c is not None and c.kind is ContactKind.FTS and not c.safe
    assert c.features["near_corner"] is True


def test_no_contact_gives_none():
    kin = kinesthetic((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert not kin.in_contact
    assert fuse(TactileStub(in_contact=False), kin, TOOL_DOWN) is None
    assert fuse(None, kin, TOOL_DOWN) is None


def test_ts_contact_without_ft_contact_uses_the_tactile_force():
    kin = kinesthetic((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    c = fuse(TactileStub(total_force_n=0.4), kin, TOOL_DOWN)
    assert c is not None and c.kind is ContactKind.TS and c.force_n == 0.4


# ------------------------------------------------------------------------- the record
def test_contact_round_trips_through_json():
    c = fuse(TactileStub(), kinesthetic((0.004, -0.002, 0.0), (0.3, 0.0, -8.0)), TOOL_DOWN)
    text = json.dumps(c.to_dict(), allow_nan=False)
    back = Contact.from_dict(json.loads(text))
    assert back.kind is c.kind and back.safe == c.safe and back.time_s == c.time_s
    for name in ("position_w", "normal_w", "position_pad_m"):
        np.testing.assert_allclose(getattr(back, name), getattr(c, name), rtol=0, atol=1e-15)
    assert back.features == c.features
    np.testing.assert_allclose(back.tool_pose.matrix(), c.tool_pose.matrix(), atol=1e-15)
    assert c.features["tactile"]["contact_position_m"] == [0.004, -0.002]
    assert c == c and c != back.__class__(**{**c.__dict__, "safe": not c.safe})


# ---------------------------------------------------------------------------- scores
def test_score_functions_on_the_paper_scale():
    hw = B
    assert xy_score(0.0, hw) == 10.0 and xy_score(hw, hw) == 0.0 and xy_score(2 * hw, hw) == 0.0
    assert q2_m(0.0, hw) == hw  # eq. 11 at the centre is y_p
    xs = [xy_score(d, hw) for d in np.linspace(0, hw, 12)]
    assert all(a > b for a, b in zip(xs, xs[1:], strict=False))
    assert xy_score(-0.004, hw) == xy_score(0.004, hw)
    assert z_score(0.0) == 10.0 and z_score(math.radians(45)) == 0.0 and z_score(1.2) == 0.0
    zs = [z_score(t) for t in np.linspace(0, math.radians(45), 10)]
    assert all(a > b for a, b in zip(zs, zs[1:], strict=False))
    assert z_score(math.radians(9)) == pytest.approx(8.0)


def test_tactile_scores():
    s = tactile_scores(TactileStub(contact_position_m=np.array([0.01, 0.0]), theta_rad=0.0), SIZE)
    assert s == {"xy": 10.0, "z": 10.0}
    s = tactile_scores(TactileStub(contact_position_m=np.array([0.0, B / 2]), theta_rad=0.2), SIZE)
    assert 0 < s["xy"] < 10 and 0 < s["z"] < 10
    assert tactile_scores(TactileStub(in_contact=False), SIZE) == {"xy": None, "z": None}


def edge_contact(x: float, y: float = 0.1, t: float = 0.0, sigma: float = 0.001, safe=True) -> Contact:
    """A contact on an edge running along world x at (y, z = 0.2)."""
    return Contact(
        time_s=t, kind=ContactKind.TS, position_w=[x, y, 0.2], normal_w=[0, 0, 1], force_n=8.0,
        position_pad_m=[0, 0], sigma_m=sigma, safe=safe, features={}, tool_pose=TOOL_DOWN,
    )


def pad_on_edge(dy: float = 0.0, yaw: float = 0.0, x: float = 0.5) -> Pose:
    """The pad pressing down, centred dy (world y) beside the edge, rotated yaw about world z."""
    return Pose.from_xyz_rpy((x, 0.1 + dy, 0.2), (math.pi, 0.0, 0.0)) if yaw == 0 else (
        Pose.from_xyz_rpy((x, 0.1 + dy, 0.2), (0.0, 0.0, yaw)) @ Pose.from_xyz_rpy((0, 0, 0), (math.pi, 0, 0))
    )


def test_scores_need_two_contacts():
    tr = AlignmentTracker(SIZE)
    keys = ("xy_2point", "z_2point", "xy_local", "z_local")
    assert tr.scores(pad_on_edge()) == dict.fromkeys(keys)
    tr.add(edge_contact(0.45))
    assert tr.edge_estimate("2point") is None and tr.edge_estimate("local") is None
    assert tr.scores(pad_on_edge()) == dict.fromkeys(keys)
    tr.add(edge_contact(0.47))
    assert all(v is not None for v in tr.scores(pad_on_edge()).values())
    with pytest.raises(ValueError):
        tr.edge_estimate("three-point")  # type: ignore[arg-type]


def test_centred_and_parallel_scores_ten():
    tr = AlignmentTracker(SIZE)
    for i, x in enumerate((0.42, 0.45, 0.48)):
        tr.add(edge_contact(x, t=i))
    s = tr.scores(pad_on_edge())
    assert s == pytest.approx({"xy_2point": 10.0, "z_2point": 10.0, "xy_local": 10.0, "z_local": 10.0})


def test_offset_and_rotation_lower_the_scores_monotonically():
    tr = AlignmentTracker(SIZE)
    for i, x in enumerate((0.42, 0.45, 0.48)):
        tr.add(edge_contact(x, t=i))
    xy = [tr.scores(pad_on_edge(dy=d))["xy_2point"] for d in (0.0, 0.003, 0.006, 0.01, 0.013, 0.02)]
    assert all(a > b for a, b in zip(xy, xy[1:-1], strict=False)) and xy[-1] == 0.0
    zs = [tr.scores(pad_on_edge(yaw=math.radians(a))) for a in (0.0, 5.0, 10.0, 20.0, 40.0, 60.0)]
    z2 = [s["z_2point"] for s in zs]
    assert all(a > b for a, b in zip(z2, z2[1:-1], strict=False)) and z2[-1] == 0.0
    assert [s["z_local"] for s in zs] == pytest.approx(z2)
    # rotating about the pad centre on the line keeps it centred: Z drops, XY stays
    assert zs[3]["xy_2point"] == pytest.approx(10.0)
    # either sign of offset/rotation scores the same
    assert tr.scores(pad_on_edge(dy=-0.006))["xy_local"] == pytest.approx(xy[2])
    assert tr.scores(pad_on_edge(yaw=math.radians(-10)))["z_local"] == pytest.approx(z2[2])
    # a pad turned by 180° is as well aligned (the edge is a line, not a direction)
    assert tr.scores(pad_on_edge(yaw=math.pi))["z_2point"] == pytest.approx(10.0)


def test_two_point_follows_the_last_contacts_local_all_of_them():
    tr = AlignmentTracker(SIZE)
    for i, x in enumerate(np.linspace(0.40, 0.48, 5)):
        tr.add(edge_contact(float(x), t=i))
    tr.add(edge_contact(0.50, y=0.104, t=6))  # last contact 4 mm off the line
    p2, d2 = tr.edge_estimate("2point")
    pl, dl = tr.edge_estimate("local")
    assert abs(d2[1]) > 0.15  # 4 mm over 20 mm tilts the 2-point line by ~11°
    assert abs(dl[1]) < abs(d2[1]) / 2
    assert d2[0] > 0 and dl[0] > 0  # older → newer
    np.testing.assert_allclose(p2, [0.50, 0.104, 0.2])
    s = tr.scores(pad_on_edge())
    assert s["z_local"] > s["z_2point"]


def test_local_weights_contacts_by_their_uncertainty():
    tr = AlignmentTracker(SIZE, accept_unsafe=True)
    for i, x in enumerate((0.40, 0.44, 0.48)):
        tr.add(edge_contact(x, t=i, sigma=0.001))
    tr.add(edge_contact(0.46, y=0.11, t=4, sigma=0.02))  # a vague FTS-like contact off the line
    _, d_weighted = tr.edge_estimate("local")
    tr_u = AlignmentTracker(SIZE, weighted=False)
    for c in tr.contacts:
        tr_u.add(c)
    _, d_unweighted = tr_u.edge_estimate("local")
    assert abs(d_weighted[1]) < abs(d_unweighted[1])


def test_unsafe_contacts_are_skipped_unless_accepted():
    tr = AlignmentTracker(SIZE)
    assert tr.add(edge_contact(0.40)) and not tr.add(edge_contact(0.45, y=0.2, safe=False))
    assert len(tr) == 1
    tr = AlignmentTracker(SIZE, accept_unsafe=True)
    assert tr.add(edge_contact(0.45, safe=False)) and len(tr) == 1


def test_coincident_contacts_give_no_line():
    tr = AlignmentTracker(SIZE)
    tr.add(edge_contact(0.45))
    tr.add(edge_contact(0.4502))
    assert tr.edge_estimate("2point") is None and tr.edge_estimate("local") is None


def test_line_along_the_pad_normal_scores_zero_z():
    xy, z = line_scores([0.5, 0.1, 0.2], [0, 0, 1], pad_on_edge(), SIZE)
    assert z == 0.0 and xy == 10.0


def test_a_cut_off_ts_contact_becomes_a_bound_with_a_wide_sigma():
    from explore.haptic.fusion import as_border_bound

    c = Contact(time_s=1.0, kind=ContactKind.TS, position_w=[0.5, 0.1, 0.2], normal_w=[0, 0, 1], force_n=8.0,
                position_pad_m=[0.002, 0.0083], sigma_m=0.0003, safe=True, features={"q2": 0.01},
                tool_pose=TOOL_DOWN)
    b = as_border_bound(c, "+y", B, 0.0034)
    assert b.features["border_bound"] == "+y" and b.features["q2"] == 0.01
    assert b.features["border_reach_m"] == pytest.approx(B - 0.0083)
    assert b.sigma_m == pytest.approx(B - 0.0083 + 0.0034)
    assert np.array_equal(b.position_w, c.position_w) and b.kind is ContactKind.TS
    assert c.sigma_m == 0.0003 and "border_bound" not in c.features  # the original is unchanged
    # the far side: the reach is measured to the -y border
    assert as_border_bound(c, "-y", B, 0.0034).features["border_reach_m"] == pytest.approx(B + 0.0083)
    # a bound weighs little in the local estimate: the line follows the located contacts
    tr = AlignmentTracker(SIZE)
    tr.add(edge_contact(0.50, sigma=0.0003))
    tr.add(as_border_bound(edge_contact(0.51, y=0.11, sigma=0.0003), "+y", B, 0.0034))
    tr.add(edge_contact(0.52, sigma=0.0003))
    p, d = tr.edge_estimate("local")
    assert abs(p[1] - 0.1) < 1e-4 and abs(d[1]) < 0.01
    with pytest.raises(ValueError):
        as_border_bound(c, "+x", B, 0.0034)
