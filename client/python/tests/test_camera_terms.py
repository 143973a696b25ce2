"""Camera terms (eye, focal_point, view_up, view_angle_deg; proto
CameraTerms) and the push's origin (TimestepHeader.origin /
TimestepInfo.origin): every reply that names a pose carries them."""
import math

import numpy as np
import pytest

import vopt
from conftest import blobs

def need(present, what):
    assert present, "the server does not report %s" % what


def direction(theta, phi):
    return np.array([math.cos(phi) * math.sin(theta), math.sin(phi), math.cos(phi) * math.cos(theta)])


SHAPE = (20, 22, 24)  # nz, ny, nx
SPACING = (1.0, 0.5, 2.0)


def expected_centre(origin=(0, 0, 0)):
    nz, ny, nx = SHAPE
    ext = np.array([(nx - 1) * SPACING[0], (ny - 1) * SPACING[1], (nz - 1) * SPACING[2]])
    return np.array(origin) + ext / 2, np.linalg.norm(ext) / 2


def check_terms(pose, fov_deg=30.0, distance=4.0, origin=(0, 0, 0)):
    need(pose.eye is not None, "camera terms")
    centre, radius = expected_centre(origin)
    eye, focal, up = np.array(pose.eye), np.array(pose.focal_point), np.array(pose.view_up)
    np.testing.assert_allclose(focal, centre, atol=1e-6)
    np.testing.assert_allclose(eye - focal, distance * radius * direction(pose.theta, pose.phi), atol=1e-6)
    assert np.linalg.norm(up) == pytest.approx(1.0, abs=1e-9)
    assert abs(np.dot(up, eye - focal)) < 1e-6 * np.linalg.norm(eye - focal)
    assert pose.view_angle_deg == pytest.approx(fov_deg)


def test_camera_terms_in_every_reply(client, scene):
    client.push(scene, blobs(SHAPE), 1, spacing=SPACING)
    e = client.evaluate(scene, [(0.3, 0.2), (0.0, 0.0)])
    check_terms(e.views[0])
    check_terms(e.views[1])
    assert e.views[1].view_up == pytest.approx((0.0, 1.0, 0.0))  # theta = phi = 0: +y up
    b = client.best_view(scene)
    check_terms(b)
    check_terms(b.best)
    for v in b.views[:3]:
        check_terms(v)
    for v in client.map(scene, grid=(4, 2)).views:
        check_terms(v)
    check_terms(client.render(scene, (0.5, -0.2)).pose)
    with client.watch(scene, latest=True) as w:
        check_terms(next(w))
    check_terms(client.get_scene(scene).history[-1])


def test_camera_terms_follow_the_scene_camera(client):
    client.create_scene("cam", width=16, height=16, fov_y_deg=50, distance=2.5, coarse_views=4, max_evals=4)
    try:
        client.push("cam", blobs(SHAPE), 1, spacing=SPACING)
        check_terms(client.evaluate("cam", (1.0, 0.4)).views[0], fov_deg=50, distance=2.5)
    finally:
        client.delete_scene("cam")


def test_origin_echoed_and_shifts_the_camera(client, scene):
    origin = (10.0, -2.0, 3.5)
    r = client.push(scene, blobs(SHAPE), 1, spacing=SPACING, origin=origin)
    need(r.timestep.origin is not None, "TimestepInfo.origin")
    assert r.timestep.origin == origin and client.get_scene(scene).current.origin == origin
    shifted = client.evaluate(scene, (0.7, 0.1))
    check_terms(shifted.views[0], origin=origin)
    client.push(scene, blobs(SHAPE), 2, spacing=SPACING)  # origin 0
    plain = client.evaluate(scene, (0.7, 0.1))
    assert shifted[0] == plain[0]  # the metric does not depend on the origin
    np.testing.assert_allclose(np.array(shifted.views[0].eye) - plain.views[0].eye, origin, atol=1e-9)
