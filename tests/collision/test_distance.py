"""robokin.collision.distance against two independent references (coal and MuJoCo) and brute force.

Random shapes the size of robot parts (5-60 mm), random rotations, B placed from deep inside A to
about 100 mm away; seeded, so every run checks the same thousands of pairs.
"""

from __future__ import annotations

import itertools
import math

import coal
import mujoco
import numpy as np
import pytest

from robokin.collision.distance import Distance, halfspace_distance, pair_distance

KINDS = ("sphere", "capsule", "cylinder", "box")
PAIRS = list(itertools.combinations_with_replacement(KINDS, 2))
N = 1500
TENTH_MM = 1e-4


# ---------------------------------------------------------------------------------- random shapes
def rotations(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)), -1),
            np.stack((2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)), -1),
            np.stack((2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)), -1),
        ),
        1,
    )


def halves(rng: np.random.Generator, kind: str, n: int) -> np.ndarray:
    h = rng.uniform(0.0025, 0.03, size=(n, 3))  # full sizes 5-60 mm
    if kind == "sphere":
        h[:, 1:] = 0.0
    elif kind in ("capsule", "cylinder"):
        h[:, 2] = 0.0
    return h


def reach(kind: str, h: np.ndarray) -> np.ndarray:
    if kind == "sphere":
        return h[:, 0]
    if kind == "capsule":
        return h[:, 0] + h[:, 1]
    if kind == "cylinder":
        return np.hypot(h[:, 0], h[:, 1])
    return np.linalg.norm(h, axis=1)


def problems(kind_a: str, kind_b: str, n: int = N, seed: int = 0):
    """Shapes and poses: B's centre at a random distance from A's, from 0 to both reaches + 100 mm."""
    rng = np.random.default_rng([seed, KINDS.index(kind_a), KINDS.index(kind_b)])
    ha, hb = halves(rng, kind_a, n), halves(rng, kind_b, n)
    Ta = np.tile(np.eye(4), (n, 1, 1))
    Tb = np.tile(np.eye(4), (n, 1, 1))
    Ta[:, :3, :3], Tb[:, :3, :3] = rotations(rng, n), rotations(rng, n)
    Ta[:, :3, 3] = rng.uniform(-0.2, 0.2, (n, 3))
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    far = rng.uniform(0.0, 1.0, n) ** 1.5 * (reach(kind_a, ha) + reach(kind_b, hb) + 0.1)
    Tb[:, :3, 3] = Ta[:, :3, 3] + u * far[:, None]
    return ha, Ta, hb, Tb


# ---------------------------------------------------------------------------------- references
def coal_shape(kind: str, h: np.ndarray):
    if kind == "sphere":
        return coal.Sphere(h[0])
    if kind == "capsule":
        return coal.Capsule(h[0], 2 * h[1])
    if kind == "cylinder":
        return coal.Cylinder(h[0], 2 * h[1])
    return coal.Box(*(2 * h))


def coal_distances(kind_a, ha, Ta, kind_b, hb, Tb) -> np.ndarray:
    out = np.empty(len(Ta))
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    req.gjk_tolerance = 1e-10
    for i in range(len(Ta)):
        res = coal.DistanceResult()
        t1 = coal.Transform3s(Ta[i, :3, :3], Ta[i, :3, 3])
        t2 = coal.Transform3s(Tb[i, :3, :3], Tb[i, :3, 3])
        out[i] = coal.distance(coal_shape(kind_a, ha[i]), t1, coal_shape(kind_b, hb[i]), t2, req, res)
    return out


MJ_TYPE = {"sphere": "sphere", "capsule": "capsule", "cylinder": "cylinder", "box": "box"}


def mujoco_distances(kind_a, ha, Ta, kind_b, hb, Tb) -> np.ndarray:
    xml = (
        f'<mujoco><worldbody><geom type="{MJ_TYPE[kind_a]}" size="0.01 0.01 0.01"/>'
        f'<geom type="{MJ_TYPE[kind_b]}" size="0.01 0.01 0.01"/></worldbody></mujoco>'
    )
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    out = np.empty(len(Ta))
    ft = np.zeros(6)
    for i in range(len(Ta)):
        for g, (k, h, T) in enumerate(((kind_a, ha[i], Ta[i]), (kind_b, hb[i], Tb[i]))):
            m.geom_size[g] = h
            m.geom_rbound[g] = reach(k, h[None])[0]
            d.geom_xpos[g] = T[:3, 3]
            d.geom_xmat[g] = T[:3, :3].ravel()
        out[i] = mujoco.mj_geomDistance(m, d, 0, 1, 10.0, ft)
    return out


def sdf(kind: str, h: np.ndarray, T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Signed distance of world points ``p`` (n, 3) to the shapes (closed form), for witness checks."""
    q = np.einsum("nji,nj->ni", T[:, :3, :3], p - T[:, :3, 3])
    if kind == "sphere":
        return np.linalg.norm(q, axis=1) - h[:, 0]
    if kind == "capsule":
        z = np.clip(q[:, 2], -h[:, 1], h[:, 1])
        return np.linalg.norm(q - np.stack((0 * z, 0 * z, z), 1), axis=1) - h[:, 0]
    if kind == "cylinder":
        dd = np.stack((np.hypot(q[:, 0], q[:, 1]) - h[:, 0], np.abs(q[:, 2]) - h[:, 1]), 1)
        return np.minimum(dd.max(1), 0) + np.linalg.norm(np.maximum(dd, 0), axis=1)
    dd = np.abs(q) - h
    return np.minimum(dd.max(1), 0) + np.linalg.norm(np.maximum(dd, 0), axis=1)


def coal_wrong_sphere_in_cylinder(kind_a, ha, Ta, kind_b, hb, Tb) -> np.ndarray:
    """Where coal 3.0.3 is wrong: a sphere whose centre is inside a cylinder, nearer a cap than the
    side. coal reports the side's depth (radius - centre's distance from the axis) + the sphere's
    radius; the shortest way out is through the cap (see the brute-force test below)."""
    if {kind_a, kind_b} != {"sphere", "cylinder"}:
        return np.zeros(len(Ta), dtype=bool)
    (hc, Tc), (_hs, Ts) = ((ha, Ta), (hb, Tb)) if kind_a == "cylinder" else ((hb, Tb), (ha, Ta))
    q = np.einsum("nji,nj->ni", Tc[:, :3, :3], Ts[:, :3, 3] - Tc[:, :3, 3])
    dr = hc[:, 0] - np.hypot(q[:, 0], q[:, 1])
    dz = hc[:, 1] - np.abs(q[:, 2])
    return (dr > 0) & (dz > 0) & (dz < dr)


# ---------------------------------------------------------------------------------- coal
SEPARATED_TOL = {  # closed form pairs exact; GJK (cylinders) to 1e-10 m, coal's GJK to its tolerance
    ("sphere", "sphere"): 1e-12,
    ("sphere", "capsule"): 1e-12,
    ("capsule", "capsule"): 1e-12,
    ("sphere", "box"): 1e-12,
    ("capsule", "box"): 1e-12,
    ("box", "box"): 1e-12,
}


@pytest.mark.parametrize(("kind_a", "kind_b"), PAIRS, ids=[f"{a}-{b}" for a, b in PAIRS])
def test_distances_and_penetration_depths_agree_with_coal_within_a_tenth_of_a_millimetre(kind_a, kind_b):
    ha, Ta, hb, Tb = problems(kind_a, kind_b)
    got = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb).distance
    ref = coal_distances(kind_a, ha, Ta, kind_b, hb, Tb)
    wrong = coal_wrong_sphere_in_cylinder(kind_a, ha, Ta, kind_b, hb, Tb)
    sep, pen = (ref > 0) & ~wrong, (ref <= 0) & ~wrong
    assert sep.sum() > N // 5 and pen.sum() > N // 5
    err = np.abs(got - ref)
    print(
        f"\n{kind_a}-{kind_b}: max |robokin - coal| separated {err[sep].max():.1e} m,"
        f" penetrating {err[pen].max():.1e} m"
    )
    assert err[sep].max() <= SEPARATED_TOL.get((kind_a, kind_b), 1e-6)
    assert err[pen].max() <= TENTH_MM


def test_a_sphere_inside_a_cylinder_near_a_cap_goes_out_through_the_cap_where_coal_reports_the_side():
    ha, Ta, hb, Tb = problems("cylinder", "sphere", n=3000, seed=5)
    wrong = coal_wrong_sphere_in_cylinder("cylinder", ha, Ta, "sphere", hb, Tb)
    assert wrong.sum() > 20
    i = np.flatnonzero(wrong)
    got = pair_distance("cylinder", ha[i], Ta[i], "sphere", hb[i], Tb[i]).distance
    ref = coal_distances("cylinder", ha[i], Ta[i], "sphere", hb[i], Tb[i])
    hc, Tc, rs = ha[i], Ta[i], hb[i, 0]
    q = np.einsum("nji,nj->ni", Tc[:, :3, :3], Tb[i, :3, 3] - Tc[:, :3, 3])
    dr = hc[:, 0] - np.hypot(q[:, 0], q[:, 1])
    dz = hc[:, 1] - np.abs(q[:, 2])
    assert np.abs(got + dz + rs).max() <= 1e-12  # out through the cap
    assert np.abs(ref + dr + rs).max() <= 1e-9  # coal: out through the side, further
    # brute force: moved robokin's depth (+ 1 nm) along the axis, the sphere clears the cylinder;
    # moved 0.1 mm less, in none of 20000 random directions nor along the axis
    rng = np.random.default_rng(7)
    dirs = rng.normal(size=(20000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for j, k in enumerate(i[:10]):
        hc, Tc, rs, c = ha[k], Ta[k], hb[k, 0], Tb[k, :3, 3]
        depth = -got[j]
        both = np.concatenate((dirs, [Tc[:3, 2], -Tc[:3, 2]]))  # and the two ways along the axis
        for scale, clear in ((depth + 1e-9, True), (depth - 1e-4, False)):
            moved = c + scale * both
            s = sdf("cylinder", np.tile(hc, (len(both), 1)), np.tile(Tc, (len(both), 1, 1)), moved)
            assert (s.max() >= rs) == clear


# ---------------------------------------------------------------------------------- MuJoCo
MUJOCO_EXACT_PENETRATION = {
    ("sphere", "sphere"),
    ("sphere", "capsule"),
    ("capsule", "capsule"),
    ("sphere", "box"),
    ("sphere", "cylinder"),
}


@pytest.mark.parametrize(("kind_a", "kind_b"), PAIRS, ids=[f"{a}-{b}" for a, b in PAIRS])
def test_distances_agree_with_mujoco_within_a_tenth_of_a_millimetre(kind_a, kind_b):
    ha, Ta, hb, Tb = problems(kind_a, kind_b, n=600, seed=1)
    got = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb).distance
    ref = mujoco_distances(kind_a, ha, Ta, kind_b, hb, Tb)
    sep = (ref > 0) & (got > 0)
    err = np.abs(got - ref)
    msg = f"\n{kind_a}-{kind_b}: max |robokin - MuJoCo| separated {err[sep].max():.1e} m"
    assert err[sep].max() <= TENTH_MM
    assert np.all((got > 1e-6) == (ref > 1e-6)) or np.all(np.abs(got[(got > 0) != (ref > 0)]) < TENTH_MM)
    if (kind_a, kind_b) in MUJOCO_EXACT_PENETRATION:
        pen = (ref < 0) & (got < 0)
        msg += f", penetrating {err[pen].max():.1e} m"
        assert err[pen].max() <= TENTH_MM
    print(msg)


# ---------------------------------------------------------------------------------- witness points
@pytest.mark.parametrize(("kind_a", "kind_b"), PAIRS, ids=[f"{a}-{b}" for a, b in PAIRS])
def test_witness_points_lie_on_both_surfaces_as_far_apart_as_the_distance(kind_a, kind_b):
    ha, Ta, hb, Tb = problems(kind_a, kind_b, n=800, seed=2)
    r = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb)
    gap = np.linalg.norm(r.point_a - r.point_b, axis=1)
    assert np.abs(gap - np.abs(r.distance)).max() <= 1e-6
    assert np.abs(sdf(kind_a, ha, Ta, r.point_a)).max() <= 1e-6
    assert np.abs(sdf(kind_b, hb, Tb, r.point_b)).max() <= 1e-6
    # the direction from A's point to B's is the outward one: moving B along it by -distance clears
    sep = r.distance > 1e-6
    assert np.all(sdf(kind_a, ha, Ta, r.point_b)[sep] > 0)


@pytest.mark.parametrize(("kind_a", "kind_b"), PAIRS, ids=[f"{a}-{b}" for a, b in PAIRS])
def test_swapping_the_shapes_gives_the_same_distance_with_the_points_swapped(kind_a, kind_b):
    ha, Ta, hb, Tb = problems(kind_a, kind_b, n=500, seed=3)
    ab = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb)
    ba = pair_distance(kind_b, hb, Tb, kind_a, ha, Ta)
    assert np.abs(ab.distance - ba.distance).max() <= 1e-9
    assert np.abs(ab.point_a - ba.point_b).max() <= 1e-9
    assert np.abs(ab.point_b - ba.point_a).max() <= 1e-9


@pytest.mark.parametrize(("kind_a", "kind_b"), PAIRS, ids=[f"{a}-{b}" for a, b in PAIRS])
def test_a_batch_gives_what_one_call_per_pair_gives(kind_a, kind_b):
    ha, Ta, hb, Tb = problems(kind_a, kind_b, n=40, seed=4)
    batch = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb)
    for i in range(len(Ta)):
        one = pair_distance(kind_a, ha[i], Ta[i], kind_b, hb[i], Tb[i])
        assert one.distance.shape == () and one.point_a.shape == (3,)
        assert abs(float(one.distance) - batch.distance[i]) <= 1e-12
        assert np.abs(one.point_a - batch.point_a[i]).max() <= 1e-12
        assert np.abs(one.point_b - batch.point_b[i]).max() <= 1e-12


def test_one_size_broadcasts_over_many_poses_and_leading_shapes_are_kept():
    ha, Ta, hb, Tb = problems("box", "capsule", n=24, seed=6)
    r = pair_distance("box", ha[0], Ta.reshape(4, 6, 4, 4), "capsule", hb[0], Tb[:6])
    assert r.distance.shape == (4, 6) and r.point_a.shape == (4, 6, 3) and r.point_b.shape == (4, 6, 3)
    flat = pair_distance(
        "box", np.tile(ha[0], (24, 1)), Ta, "capsule", np.tile(hb[0], (24, 1)), np.tile(Tb[:6], (4, 1, 1))
    )
    assert np.abs(r.distance.ravel() - flat.distance).max() <= 1e-12
    assert isinstance(r, Distance)


# ---------------------------------------------------------------------------------- half space
def extreme_points(kind: str, h: np.ndarray, T: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Brute force: the lowest value of ``n . x`` over many points of the shape's surface."""
    k = 720
    th = np.linspace(0, 2 * np.pi, k, endpoint=False)
    if kind == "box":
        local = np.array(list(itertools.product((-1, 1), repeat=3)), dtype=float) * h
    elif kind == "cylinder":
        ring = np.stack((h[0] * np.cos(th), h[0] * np.sin(th), np.zeros(k)), 1)
        local = np.concatenate((ring + [0, 0, h[1]], ring - [0, 0, h[1]]))
    else:  # sphere, capsule: the segment's ends, then the radius
        local = np.array([[0, 0, -h[1]], [0, 0, h[1]]])
    world = local @ T[:3, :3].T + T[:3, 3]
    low = (world @ n).min()
    return low - (h[0] if kind in ("sphere", "capsule") else 0.0)


@pytest.mark.parametrize("kind", KINDS)
def test_half_space_distances_match_coal_and_the_lowest_point_of_the_shape(kind):
    ha, Ta, _, _ = problems(kind, "sphere", n=400, seed=8)
    rng = np.random.default_rng(9)
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    offset = 0.05
    r = halfspace_distance(kind, ha, Ta, normal, offset)
    plane = coal.Halfspace(normal, offset)
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    for i in range(len(Ta)):
        res = coal.DistanceResult()
        t = coal.Transform3s(Ta[i, :3, :3], Ta[i, :3, 3])
        ref = coal.distance(coal_shape(kind, ha[i]), t, plane, coal.Transform3s(), req, res)
        assert abs(r.distance[i] - ref) <= 1e-9
        brute = extreme_points(kind, ha[i], Ta[i], normal) - offset
        assert abs(r.distance[i] - brute) <= (2e-5 * ha[i, 0] if kind == "cylinder" else 1e-12)
    assert np.abs(r.point_b @ normal - offset).max() <= 1e-12
    assert np.abs(np.linalg.norm(r.point_a - r.point_b, axis=1) - np.abs(r.distance)).max() <= 1e-12
    assert np.abs(sdf(kind, ha, Ta, r.point_a)).max() <= 1e-12


def test_the_table_is_the_default_half_space():
    T = np.eye(4)
    T[2, 3] = 0.1
    r = halfspace_distance("box", (0.01, 0.02, 0.03), T)
    assert math.isclose(float(r.distance), 0.07) and np.allclose(r.point_b, (0, 0, 0))


# ---------------------------------------------------------------------------------- degenerate cases
def pose(p=(0, 0, 0), R=None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    if R is not None:
        T[:3, :3] = R
    return T


RX90 = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
DEGENERATE = [
    (
        "parallel capsules side by side",
        "capsule",
        (0.01, 0.03, 0),
        pose(),
        "capsule",
        (0.01, 0.02, 0),
        pose((0.03, 0, 0.01)),
        0.01,
    ),
    (
        "collinear capsules overlapping",
        "capsule",
        (0.01, 0.03, 0),
        pose(),
        "capsule",
        (0.01, 0.02, 0),
        pose((0, 0, 0.01)),
        -0.02,
    ),
    ("coincident spheres", "sphere", (0.01, 0, 0), pose(), "sphere", (0.02, 0, 0), pose(), -0.03),
    ("crossing capsule cores", "capsule", (0.01, 0.03, 0), pose(), "capsule", (0.01, 0.02, 0), pose(R=RX90), -0.02),
    ("coincident boxes", "box", (0.01, 0.02, 0.03), pose(), "box", (0.01, 0.02, 0.03), pose(), -0.02),
    (
        "axis-aligned boxes face to face",
        "box",
        (0.01, 0.01, 0.01),
        pose(),
        "box",
        (0.01, 0.01, 0.01),
        pose((0.025, 0.005, 0)),
        0.005,
    ),
    (
        "axis-aligned boxes touching",
        "box",
        (0.01, 0.01, 0.01),
        pose(),
        "box",
        (0.02, 0.01, 0.01),
        pose((0.03, 0, 0)),
        0.0,
    ),
    (
        "sphere centre inside a box",
        "box",
        (0.01, 0.02, 0.03),
        pose(),
        "sphere",
        (0.005, 0, 0),
        pose((0.008, 0, 0)),
        -0.007,
    ),
    ("sphere centre at the box centre", "box", (0.01, 0.02, 0.03), pose(), "sphere", (0.005, 0, 0), pose(), -0.015),
    (
        "capsule along a box's face",
        "box",
        (0.01, 0.02, 0.03),
        pose(),
        "capsule",
        (0.005, 0.01, 0),
        pose((0.02, 0, 0)),
        0.005,
    ),
    (
        "capsule core through a box centre",
        "box",
        (0.01, 0.02, 0.03),
        pose(),
        "capsule",
        (0.005, 0.05, 0),
        pose(),
        -0.015,
    ),
    ("coaxial cylinders", "cylinder", (0.01, 0.02, 0), pose(), "cylinder", (0.02, 0.01, 0), pose(), -0.03),
    (
        "cylinders end to end",
        "cylinder",
        (0.01, 0.02, 0),
        pose(),
        "cylinder",
        (0.01, 0.02, 0),
        pose((0, 0, 0.05)),
        0.01,
    ),
    (
        "cylinder on a box face",
        "box",
        (0.02, 0.02, 0.01),
        pose(),
        "cylinder",
        (0.01, 0.02, 0),
        pose((0, 0, 0.04)),
        0.01,
    ),
    (
        "cylinder lying on a box",
        "box",
        (0.02, 0.02, 0.01),
        pose(),
        "cylinder",
        (0.01, 0.02, 0),
        pose((0, 0, 0.025), RX90),
        0.005,
    ),
    ("sphere at a cylinder's centre", "cylinder", (0.01, 0.02, 0), pose(), "sphere", (0.005, 0, 0), pose(), -0.015),
    ("capsule on a cylinder's axis", "cylinder", (0.01, 0.02, 0), pose(), "capsule", (0.005, 0.01, 0), pose(), -0.015),
    ("tiny shapes touching", "sphere", (1e-4, 0, 0), pose(), "box", (1e-4, 1e-4, 1e-4), pose((2e-4, 0, 0)), 0.0),
]


@pytest.mark.parametrize("case", DEGENERATE, ids=[c[0] for c in DEGENERATE])
def test_degenerate_configurations_give_the_right_distance_and_no_nan(case):
    _, ka, ha, Ta, kb, hb, Tb, expected = case
    for r in (pair_distance(ka, ha, Ta, kb, hb, Tb), pair_distance(kb, hb, Tb, ka, ha, Ta)):
        assert np.all(np.isfinite(r.distance)) and np.all(np.isfinite(r.point_a)) and np.all(np.isfinite(r.point_b))
        assert abs(float(r.distance) - expected) <= 1e-9
        assert abs(np.linalg.norm(r.point_a - r.point_b) - abs(float(r.distance))) <= 1e-9


def test_unknown_kinds_and_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="kind"):
        pair_distance("cone", (0.01, 0, 0), np.eye(4), "box", (0.01, 0.01, 0.01), np.eye(4))
    with pytest.raises(ValueError, match="pose"):
        pair_distance("box", (0.01, 0.01, 0.01), np.eye(3), "box", (0.01, 0.01, 0.01), np.eye(4))
    with pytest.raises(ValueError, match="normal"):
        halfspace_distance("box", (0.01, 0.01, 0.01), np.eye(4), (0, 0, 0))


def test_boxes_turned_about_a_common_axis_like_parallel_joints_agree_with_coal():
    """Box - box picks its edge pair from the separating axes; boxes turned about one common axis (the
    arm's parallel pitch joints: edges parallel, cross axes all along that axis, centres coplanar or
    not) are where a wrong pick would show."""
    rng = np.random.default_rng(11)
    n = 600
    ha, hb = halves(rng, "box", n), halves(rng, "box", n)
    Ta = np.tile(np.eye(4), (n, 1, 1))
    Tb = np.tile(np.eye(4), (n, 1, 1))
    for T in (Ta, Tb):
        a = rng.uniform(-np.pi, np.pi, n)
        a[: n // 4] = rng.choice([0.0, np.pi / 2, np.pi / 4], n // 4)
        T[:, 0, 0], T[:, 0, 2], T[:, 2, 0], T[:, 2, 2] = np.cos(a), np.sin(a), -np.sin(a), np.cos(a)
    Tb[:, :3, 3] = rng.uniform(-0.08, 0.08, (n, 3))
    Tb[: n // 2, 1, 3] = 0.0  # coplanar centres
    got = pair_distance("box", ha, Ta, "box", hb, Tb)
    ref = coal_distances("box", ha, Ta, "box", hb, Tb)
    sep = ref > 0
    assert sep.sum() > n // 5 and (~sep).sum() > n // 10
    assert np.abs(got.distance - ref)[sep].max() <= 1e-10  # coal's GJK (tolerance 1e-10) on these: 6e-12
    assert np.abs(got.distance - ref)[~sep].max() <= TENTH_MM
    assert np.abs(np.linalg.norm(got.point_a - got.point_b, axis=1) - np.abs(got.distance)).max() <= 1e-9
    assert np.abs(sdf("box", ha, Ta, got.point_a)).max() <= 1e-9
    assert np.abs(sdf("box", hb, Tb, got.point_b)).max() <= 1e-9


# ---------------------------------------------------------------------------------- cylinders, closely
def _random_turn(rng: np.random.Generator, n: int, angle: float) -> np.ndarray:
    """Rotations by ``angle`` (rad) about random axes."""
    k = rng.normal(size=(n, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    K = np.zeros((n, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K -= K.transpose(0, 2, 1)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


CYLINDER_PAIRS = [("cylinder", "capsule"), ("cylinder", "box"), ("cylinder", "cylinder")]


def separation(kind_a, ha, Ta, kind_b, hb, Tb, u) -> np.ndarray:
    """The gap between the shapes along unit ``u`` (n, 3) A -> B: a lower bound of their distance."""

    def extent(kind, h, T):
        a = np.einsum("nji,nj->ni", T[:, :3, :3], u)  # u in the shape's frame
        if kind == "box":
            return (np.abs(a) * h).sum(1)
        side = np.hypot(a[:, 0], a[:, 1])
        if kind == "cylinder":
            return h[:, 1] * np.abs(a[:, 2]) + h[:, 0] * side
        return h[:, 1] * np.abs(a[:, 2]) + h[:, 0]  # capsule

    return np.einsum("ni,ni->n", u, Tb[:, :3, 3] - Ta[:, :3, 3]) - extent(kind_a, ha, Ta) - extent(kind_b, hb, Tb)


@pytest.mark.parametrize(("kind_a", "kind_b"), CYLINDER_PAIRS, ids=[f"{a}-{b}" for a, b in CYLINDER_PAIRS])
def test_cylinder_pairs_brought_nearly_into_contact_agree_with_coal_to_a_nanometre(kind_a, kind_b):
    """Separated pairs moved along their closest direction until 10 nm to 1 mm apart (near-tangent),
    so that a closest-feature search or an early stop would show."""
    ha, Ta, hb, Tb = problems(kind_a, kind_b, n=1500, seed=12)
    r = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb)
    sep = np.flatnonzero(r.distance > 1e-4)
    gap = 10.0 ** np.random.default_rng(13).uniform(-8, -3, sep.size)
    u = (r.point_b - r.point_a)[sep] / r.distance[sep, None]
    Tb2 = Tb[sep].copy()
    Tb2[:, :3, 3] -= u * (r.distance[sep] - gap)[:, None]
    got = pair_distance(kind_a, ha[sep], Ta[sep], kind_b, hb[sep], Tb2)
    ref = coal_distances(kind_a, ha[sep], Ta[sep], kind_b, hb[sep], Tb2)
    # the points are gap apart (so the distance is at most that), and the shapes are as far apart
    # along the points' direction (so at least that): exact. A pair the features cannot certify (1 in
    # ~900 here, within 1e-7 m of contact) falls back to GJK, which is then within 3e-8 m, as coal.
    u2 = (got.point_b - got.point_a) / got.distance[:, None]
    err = got.distance - gap
    assert np.all(got.distance > 0) and err.max() <= 1e-7 and np.mean(err <= 1e-9) >= 0.995
    exact = separation(kind_a, ha[sep], Ta[sep], kind_b, hb[sep], Tb2, u2) >= got.distance - 1e-9
    assert np.mean(exact) >= 0.99
    assert np.all(got.distance <= ref + 1e-9)
    assert np.abs(sdf(kind_a, ha[sep], Ta[sep], got.point_a)).max() <= 1e-9
    assert np.abs(sdf(kind_b, hb[sep], Tb2, got.point_b)).max() <= 1e-9


def test_parallel_coaxial_and_nearly_parallel_cylinders_give_the_exact_gap():
    rng = np.random.default_rng(14)
    n = 400
    ha, hb = halves(rng, "cylinder", n), halves(rng, "cylinder", n)
    gap = 10.0 ** rng.uniform(-8, -2, n)
    Ta = np.tile(np.eye(4), (n, 1, 1))
    Ta[:, :3, :3] = rotations(rng, n)
    Tb = Ta.copy()
    x, z = Ta[:, :3, 0], Ta[:, :3, 2]
    side = np.arange(n) % 2 == 0
    # side by side (axes parallel, lengths overlapping) or end to end (coaxial)
    along = rng.uniform(-1, 1, n) * np.minimum(ha[:, 1], hb[:, 1])
    off = np.where(side, ha[:, 0] + hb[:, 0] + gap, 0.0)
    off_z = np.where(side, along, ha[:, 1] + hb[:, 1] + gap)
    Tb[:, :3, 3] = Ta[:, :3, 3] + x * off[:, None] + z * off_z[:, None]
    got = pair_distance("cylinder", ha, Ta, "cylinder", hb, Tb).distance
    assert np.abs(got - gap).max() <= 1e-12
    # B tilted by 1e-6 rad about a random axis through its centre: the gap changes by < 1e-6 r
    Tb2 = Tb.copy()
    Tb2[:, :3, :3] = _random_turn(rng, n, 1e-6) @ Tb[:, :3, :3]
    r2 = pair_distance("cylinder", ha, Ta, "cylinder", hb, Tb2)
    got2 = r2.distance
    ref2 = coal_distances("cylinder", ha, Ta, "cylinder", hb, Tb2)
    assert np.all(got2 <= ref2 + 1e-9)  # coal's GJK stops up to ~3e-8 high on these near-flat contacts
    pos = got2 > 1e-9
    u2 = (r2.point_b - r2.point_a)[pos] / got2[pos, None]
    assert np.all(separation("cylinder", ha[pos], Ta[pos], "cylinder", hb[pos], Tb2[pos], u2) >= got2[pos] - 1e-9)
    assert np.abs(got2 - gap).max() <= 1e-6 * 0.03
    # capsules along the side, boxes on the caps
    hc = halves(rng, "capsule", n)
    Tc = Ta.copy()
    Tc[:, :3, 3] = Ta[:, :3, 3] + x * (ha[:, 0] + hc[:, 0] + gap)[:, None] + z * along[:, None] * 0.5
    got3 = pair_distance("cylinder", ha, Ta, "capsule", hc, Tc).distance
    assert np.abs(got3 - gap).max() <= 1e-12
    hx = halves(rng, "box", n)
    Tx = Ta.copy()
    Tx[:, :3, 3] = (
        Ta[:, :3, 3] + z * (ha[:, 1] + hx[:, 2] + gap)[:, None] + x * rng.uniform(-0.5, 0.5, (n, 1)) * ha[:, :1]
    )
    got4 = pair_distance("cylinder", ha, Ta, "box", hx, Tx).distance
    assert np.abs(got4 - gap).max() <= 1e-12


def _directions(n: int) -> np.ndarray:
    """``n`` unit vectors spread evenly over the sphere (a Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5.0**0.5) * i
    rho = np.sqrt(1.0 - z * z)
    return np.stack((rho * np.cos(phi), rho * np.sin(phi), z), axis=1)


@pytest.mark.parametrize(("kind_a", "kind_b"), CYLINDER_PAIRS, ids=[f"{a}-{b}" for a, b in CYLINDER_PAIRS])
def test_cylinder_penetration_depths_are_no_deeper_than_the_least_overlap_over_many_directions(kind_a, kind_b):
    """The depth is the least overlap over all directions: the curved families' minima, searched
    from samples and refined, are at least as shallow as the least over 4000 directions."""
    ha, Ta, hb, Tb = problems(kind_a, kind_b, n=1500, seed=21)
    got = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb).distance
    pen = np.flatnonzero(got < 0)[:300]
    assert pen.size >= 200
    best = np.full(pen.size, -np.inf)
    for u in np.array_split(_directions(4000), 8):
        uu = np.broadcast_to(u[None], (pen.size,) + u.shape)
        for k in range(u.shape[0]):
            sep_k = separation(kind_a, ha[pen], Ta[pen], kind_b, hb[pen], Tb[pen], uu[:, k])
            sep_k = np.maximum(sep_k, separation(kind_a, ha[pen], Ta[pen], kind_b, hb[pen], Tb[pen], -uu[:, k]))
            best = np.maximum(best, sep_k)
    # the signed distance is the largest separation over directions: never below the sampled one
    assert np.all(got[pen] >= best - 1e-9)


@pytest.mark.parametrize(("kind_a", "kind_b"), CYLINDER_PAIRS, ids=[f"{a}-{b}" for a, b in CYLINDER_PAIRS])
def test_cylinder_pairs_overlapping_deeply_agree_with_coal_and_their_points_lie_on_the_surfaces(kind_a, kind_b):
    """B's centre near A's (an axis through the other shape): the separated features are skipped."""
    rng = np.random.default_rng(22)
    n = 400
    ha, hb = halves(rng, kind_a, n), halves(rng, kind_b, n)
    Ta = np.tile(np.eye(4), (n, 1, 1))
    Tb = np.tile(np.eye(4), (n, 1, 1))
    Ta[:, :3, :3], Tb[:, :3, :3] = rotations(rng, n), rotations(rng, n)
    Ta[:, :3, 3] = rng.uniform(-0.2, 0.2, (n, 3))
    Tb[:, :3, 3] = Ta[:, :3, 3] + rng.uniform(-0.3, 0.3, (n, 3)) * np.minimum(ha[:, :1], hb[:, :1])
    r = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb)
    ref = coal_distances(kind_a, ha, Ta, kind_b, hb, Tb)
    assert np.all(r.distance < 0)
    assert np.abs(r.distance - ref).max() <= TENTH_MM
    assert np.abs(np.linalg.norm(r.point_a - r.point_b, axis=1) - np.abs(r.distance)).max() <= 1e-9
    assert np.abs(sdf(kind_a, ha, Ta, r.point_a)).max() <= 1e-6
    assert np.abs(sdf(kind_b, hb, Tb, r.point_b)).max() <= 1e-6


def test_parallel_overlapping_cylinders_give_the_exact_depth():
    """Parallel axes (coaxial, side by side; each circle of normals then flat or kinked at the
    fixed axes): the Minkowski difference is a cylinder, so the depth is closed form."""
    rng = np.random.default_rng(23)
    n = 400
    ha, hb = halves(rng, "cylinder", n), halves(rng, "cylinder", n)
    Ta = np.tile(np.eye(4), (n, 1, 1))
    Ta[:, :3, :3] = rotations(rng, n)
    Tb = Ta.copy()
    Tb[:, :3, :3] = Ta[:, :3, :3] @ np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # flipped: still parallel
    x, z = Ta[:, :3, 0], Ta[:, :3, 2]
    rho = np.where(np.arange(n) % 3 == 0, 0.0, rng.uniform(0.0, 0.95, n) * (ha[:, 0] + hb[:, 0]))
    dz = rng.uniform(-0.95, 0.95, n) * (ha[:, 1] + hb[:, 1])
    Tb[:, :3, 3] = Ta[:, :3, 3] + x * rho[:, None] + z * dz[:, None]
    depth = np.minimum(ha[:, 0] + hb[:, 0] - rho, ha[:, 1] + hb[:, 1] - np.abs(dz))
    r = pair_distance("cylinder", ha, Ta, "cylinder", hb, Tb)
    assert np.abs(r.distance + depth).max() <= 1e-9
    assert np.abs(np.linalg.norm(r.point_a - r.point_b, axis=1) - depth).max() <= 1e-9


@pytest.mark.parametrize(("kind_a", "kind_b"), CYLINDER_PAIRS, ids=[f"{a}-{b}" for a, b in CYLINDER_PAIRS])
def test_a_large_batch_gives_what_small_batches_give(kind_a, kind_b):
    """The iterative cylinder searches drop converged or hopeless entries per pair: a pair's result
    does not depend on what else is in the batch (3000 pairs at once, or 50 at a time)."""
    ha, Ta, hb, Tb = problems(kind_a, kind_b, n=3000, seed=24)
    big = pair_distance(kind_a, ha, Ta, kind_b, hb, Tb)
    for i in range(0, 3000, 50):
        s = slice(i, i + 50)
        small = pair_distance(kind_a, ha[s], Ta[s], kind_b, hb[s], Tb[s])
        assert np.abs(small.distance - big.distance[s]).max() <= 1e-12
        assert np.abs(small.point_a - big.point_a[s]).max() <= 1e-12
        assert np.abs(small.point_b - big.point_b[s]).max() <= 1e-12
