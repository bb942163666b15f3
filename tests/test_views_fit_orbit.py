"""The suggested ("fit") view and orbit views: orientation, exactness at the presets, framing, bad specs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist
from scipy.spatial.transform import Rotation

from retime.camera import (
    VIEW_SPECS_HELP,
    fit_view,
    make_view,
    orbit_view,
    parse_orbit,
    plane_fit,
    preset_view,
)
from retime.errors import RetimeError
from retime.scene import Scene

W, H = 1280, 720


def planar_points(rng, n=60, spread=(3.0, 1.0)):
    """Points (n, 2) spread in two in-plane directions."""
    return np.column_stack([rng.normal(size=n) * spread[0], rng.normal(size=n) * spread[1]])


def rotation_matrix(view):
    return view.world_to_camera[:3, :3]


def assert_proper_rotation(R):
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


def assert_framed(view, world, margin=0.1):
    """Inside the viewport less the margin, touching it on at least one axis, centred."""
    s = view.project(world)
    lo, hi = s.min(axis=0), s.max(axis=0)
    tol = 1e-6
    assert lo[0] >= margin * view.width - tol and hi[0] <= (1 - margin) * view.width + tol
    assert lo[1] >= margin * view.height - tol and hi[1] <= (1 - margin) * view.height + tol
    usable = np.array([view.width, view.height]) * (1 - 2 * margin)
    assert np.max((hi - lo) / usable) == pytest.approx(1.0, rel=1e-9)
    np.testing.assert_allclose((lo + hi) / 2, [view.width / 2, view.height / 2], atol=1e-6)


# --------------------------------------------------------------------------- fit
@pytest.mark.parametrize("z", [0.0, 2.5, -4.0])
def test_fit_of_an_xy_path_is_the_front_view(z):
    rng = np.random.default_rng(1)
    p = planar_points(rng)
    world = np.column_stack([p, np.full(p.shape[0], z)])
    fit = fit_view(world, W, H)
    front = preset_view("front", world, W, H)
    assert fit.name == "fit" and fit.kind == "orthographic"
    np.testing.assert_allclose(rotation_matrix(fit), rotation_matrix(front), atol=1e-12)
    np.testing.assert_allclose(fit.project(world), front.project(world), atol=1e-9)
    n, flat = plane_fit(world)
    np.testing.assert_allclose(n, [0, 0, 1], atol=1e-12)
    assert flat == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("axes, preset", [((0, 2), "top"), ((1, 2), "side")])
def test_fit_of_the_other_axis_planes_is_their_preset(axes, preset):
    rng = np.random.default_rng(2)
    world = np.zeros((60, 3))
    world[:, list(axes)] = planar_points(rng)
    world[:, 3 - sum(axes)] = 0.75
    np.testing.assert_allclose(fit_view(world, W, H).project(world), preset_view(preset, world, W, H).project(world),
                               atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_fit_projects_a_tilted_plane_without_distortion(seed):
    """Orthographic onto the path's own plane: screen distances are world distances times one scale."""
    rng = np.random.default_rng(seed)
    rot = Rotation.random(random_state=rng).as_matrix()
    p = planar_points(rng, spread=(rng.uniform(0.5, 5), rng.uniform(0.2, 2)))
    world = np.column_stack([p, np.zeros(p.shape[0])]) @ rot.T + rng.normal(size=3) * 5
    view = fit_view(world, W, H)
    assert_proper_rotation(rotation_matrix(view))
    ratio = pdist(view.project(world)) / pdist(world)
    np.testing.assert_allclose(ratio, view.fx, rtol=1e-9)
    n, flat = plane_fit(world)
    assert abs(n @ rot[:, 2]) == pytest.approx(1.0, abs=1e-9)
    assert flat < 1e-12
    # the camera looks along the normal (its z axis is the normal) and sits on the (1, 1, 1) side
    np.testing.assert_allclose(rotation_matrix(view)[2], n, atol=1e-12)
    assert n @ np.ones(3) >= 0
    assert_framed(view, world)


def test_fit_up_is_world_up_in_the_plane():
    """A vertical plane turned about Y: +Y stays up on screen."""
    rng = np.random.default_rng(3)
    p = planar_points(rng)
    rot = Rotation.from_euler("y", 35, degrees=True).as_matrix()
    world = np.column_stack([p, np.zeros(p.shape[0])]) @ rot.T
    R = rotation_matrix(fit_view(world, W, H))
    np.testing.assert_allclose(R[1], [0, 1, 0], atol=1e-12)
    # a plane tilted 30 degrees back: up is +Y projected into it, still pointing up
    rot = Rotation.from_euler("x", -30, degrees=True).as_matrix()
    world = np.column_stack([p, np.zeros(p.shape[0])]) @ rot.T
    R = rotation_matrix(fit_view(world, W, H))
    assert R[1, 1] == pytest.approx(np.cos(np.radians(30)), abs=1e-9)


def test_fit_orientation_is_stable_under_noise():
    """A nearly horizontal path seen from above whatever the sign of its tiny tilt (no flips)."""
    rng = np.random.default_rng(4)
    p = planar_points(rng)
    for tilt in (-1e-6, 0.0, 1e-6, 0.05, -0.05):
        world = np.column_stack([p[:, 0], p[:, 1] * tilt, p[:, 1]])
        R = rotation_matrix(fit_view(world, W, H))
        assert R[2, 1] > 0.99  # camera above, looking down
        assert R[1, 2] < -0.99  # screen up is -Z, as in the top view
        assert R[0, 0] > 0.99  # screen right is +X


def test_fit_of_a_3d_path_reports_how_flat_it_is():
    rng = np.random.default_rng(5)
    blob = rng.normal(size=(400, 3))
    _n, flat = plane_fit(blob)
    assert 0.5 < flat <= 1.0
    squashed = blob * [3, 2, 0.1]
    _n, flat2 = plane_fit(squashed)
    assert 0 < flat2 < 0.1
    assert_framed(fit_view(squashed, W, H), squashed)


@pytest.mark.parametrize(
    "world",
    [
        np.zeros((5, 3)),  # a point
        np.ones((1, 3)),  # one sample
        np.outer(np.linspace(0, 1, 9), [1.0, 0, 0]),  # a line along X
        np.outer(np.linspace(0, 1, 9), [0, 1.0, 0]),  # along Y
        np.outer(np.linspace(0, 1, 9), [0, 0, 1.0]) + 2,  # along Z
        np.outer(np.linspace(-1, 1, 9), [1.0, 2.0, -3.0]),  # oblique
    ],
)
def test_degenerate_paths_get_a_valid_view(world):
    view = fit_view(world, W, H)
    R = rotation_matrix(view)
    assert_proper_rotation(R)
    s = view.project(world)
    assert np.all(np.isfinite(s))
    assert np.all((s >= 0) & (s <= [W, H]))
    n, flat = plane_fit(world)
    assert np.linalg.norm(n) == pytest.approx(1.0) and flat == 0.0
    d = world[-1] - world[0]
    if np.linalg.norm(d) > 0:
        assert abs(n @ d) < 1e-9 * np.linalg.norm(d)  # a plane containing the line
        assert_framed(view, world)  # seen side-on, filling the viewport less the margin
    else:
        np.testing.assert_allclose(R, np.eye(3))  # a point: the front view, at the centre
        np.testing.assert_allclose(s, [[W / 2, H / 2]] * len(s))


def test_fit_rejects_bad_input():
    for bad in (np.zeros((4, 2)), np.zeros((0, 3)), np.array([[0, 0, np.nan]])):
        with pytest.raises(RetimeError, match="world_path"):
            fit_view(bad, W, H)
    with pytest.raises(RetimeError, match="world_path"):
        plane_fit(np.zeros(3))


# --------------------------------------------------------------------------- orbit
def random_path(seed=6):
    return np.random.default_rng(seed).normal(size=(50, 3)) * [3, 1, 2]


@pytest.mark.parametrize("az, el, preset", [(0, 0, "front"), (90, 0, "side"), (0, 90, "top"), (360, 0, "front"),
                                            (-270, 0, "side"), (0, 135, "top")])
def test_orbit_at_the_presets_is_the_preset_exactly(az, el, preset):
    world = random_path()
    o = orbit_view(world, az, el, W, H)
    p = preset_view(preset, world, W, H)
    assert np.array_equal(o.world_to_camera, p.world_to_camera)
    assert np.array_equal(o.project(world), p.project(world))
    assert (o.fx, o.fy, o.cx, o.cy) == (p.fx, p.fy, p.cx, p.cy)


def test_orbit_turns_and_raises_the_camera():
    world = random_path()
    o = orbit_view(world, 30, 20, W, H)
    assert o.name == "orbit:30,20" and o.kind == "orthographic"
    R = rotation_matrix(o)
    assert_proper_rotation(R)
    back = R[2]  # from the scene towards the camera
    assert back[1] == pytest.approx(np.sin(np.radians(20)))  # above, looking down
    assert np.degrees(np.arctan2(back[0], back[2])) == pytest.approx(30)  # turned from +Z towards +X
    assert rotation_matrix(orbit_view(world, 30, -20, W, H))[2, 1] < 0  # below, looking up
    # elevation is clamped
    assert orbit_view(world, 10, 200, W, H).name == "orbit:10,90"
    assert np.array_equal(rotation_matrix(orbit_view(world, 10, 200, W, H)), rotation_matrix(orbit_view(world, 10, 90, W, H)))
    assert np.array_equal(rotation_matrix(orbit_view(world, 10, -95, W, H)), rotation_matrix(orbit_view(world, 10, -90, W, H)))
    assert_framed(o, world)


@settings(max_examples=50, deadline=None)
@given(az=st.floats(-720, 720), el=st.floats(-90, 90))
def test_orbit_views_are_rotations_that_frame_the_path(az, el):
    world = random_path(7)
    o = orbit_view(world, az, el, W, H)
    assert_proper_rotation(rotation_matrix(o))
    assert_framed(o, world)
    # screen right stays horizontal (no roll)
    assert rotation_matrix(o)[0, 1] == 0.0


def test_make_view_specs():
    world = random_path()
    scene = Scene()
    f = make_view(scene, "fit", world, W, H)
    assert np.array_equal(f.world_to_camera, fit_view(world, W, H).world_to_camera)
    o = make_view(scene, "orbit:30,15", world, W, H)
    assert np.array_equal(o.world_to_camera, orbit_view(world, 30, 15, W, H).world_to_camera)
    o2 = make_view(scene, "orbit:-12.5,7.25", world, W, H)
    assert o2.name == "orbit:-12.5,7.25"
    assert np.array_equal(make_view(scene, "orbit:90,0", world, W, H).world_to_camera,
                          make_view(scene, "side", world, W, H).world_to_camera)
    for word in ("front", "side", "top", "fit", "orbit:AZ,EL"):
        assert word in VIEW_SPECS_HELP


@pytest.mark.parametrize("spec", ["orbit:30", "orbit:", "orbit:a,b", "orbit:30,15,2", "orbit:nan,1", "orbit:1,inf",
                                  "orbit:30;15"])
def test_bad_orbit_specs_name_the_spec_and_the_form(spec):
    with pytest.raises(RetimeError) as ei:
        make_view(Scene(), spec, random_path(), W, H)
    msg = str(ei.value)
    assert repr(spec) in msg and "orbit:30,15" in msg
    with pytest.raises(RetimeError):
        parse_orbit(spec)


def test_parse_orbit():
    assert parse_orbit("orbit:30,15") == (30.0, 15.0)
    assert parse_orbit("orbit:-1e1, 2.5") == (-10.0, 2.5)


def test_unknown_camera_lists_the_new_specs():
    with pytest.raises(RetimeError, match="unknown camera 'nope'.*fit and orbit:AZ,EL"):
        make_view(Scene(), "nope", random_path(), W, H)
