"""Issue 38 ("A scientist's first day"), the Python package's items, against
a real server: a scene that may exist already (2), the array's layout said
explicitly, strided views (3), angles in degrees and radians that look like
degrees (4), a flat MI landscape said out loud (5)."""
import math
import time
import warnings

import numpy as np
import pytest

import vopt
from conftest import blobs

POSES = [(0.3, 0.2), (-1.2, 0.5), (2.0, -0.4), (0.9, 1.2)]


def no_warnings(category=None):
    """A context recording every warning of `category` (default: the
    package's, vopt.VoptWarning; none expected)."""
    category = category or vopt.VoptWarning
    class Ctx:
        def __enter__(self):
            self.cm = warnings.catch_warnings(record=True)
            self.got = self.cm.__enter__()
            warnings.simplefilter("always", category)
            return self

        def __exit__(self, *exc):
            self.cm.__exit__(*exc)
            mine = [w for w in self.got if issubclass(w.category, category)]
            assert not mine, [str(w.message) for w in mine]
    return Ctx()


# ------------------------------------------------------------ 2: exist_ok


def test_create_scene_exist_ok_is_get_or_create(client):
    try:
        with no_warnings():
            first = client.create_scene("again", width=40, height=24, auto_search="never", exist_ok=True)
            second = client.create_scene("again", width=40, height=24, auto_search="never", exist_ok=True)
        assert first.name == second.name == "again"
        assert second.config == first.config and second.created_unix_ms == first.created_unix_ms
        with pytest.raises(vopt.AlreadyExists):  # without exist_ok: as before
            client.create_scene("again", width=40)
        # Another configuration asked: the scene is kept, and a warning names what differs.
        with pytest.warns(vopt.SceneConfigWarning, match=r"width=40 \(asked 64\)") as said:
            kept = client.create_scene("again", width=64, height=24, auto_search="never", exist_ok=True)
        assert "height" not in str(said[0].message) and "auto_search" not in str(said[0].message)
        assert kept.config["width"] == 40
        with pytest.raises(vopt.InvalidArgument, match="exist_ok: expected True or False"):
            client.create_scene("again", exist_ok="yes")
    finally:
        client.delete_scene("again")


# ------------------------------------------------------------ 3: layout


def mi(client, scene, array, step, **kw):
    info = client.push(scene, array, step, **kw).timestep
    return info.dims, client.evaluate(scene, POSES)


def test_layout_xyz_reads_a_c_ordered_xyz_array(client, scene):
    a = blobs((18, 22, 26))                          # [z, y, x]
    dims, ref = mi(client, scene, a, 1)
    assert dims == (26, 22, 18)
    xyz_c = np.ascontiguousarray(a.transpose(2, 1, 0))  # [x, y, z] in C order: memory cannot tell
    assert xyz_c.flags.c_contiguous and xyz_c.shape == (26, 22, 18)
    d, got = mi(client, scene, xyz_c, 2, layout="xyz")
    assert d == (26, 22, 18)
    np.testing.assert_array_equal(got, ref)
    # ... which, without layout, is read as [z, y, x], as documented
    d, _ = mi(client, scene, xyz_c, 3)
    assert d == (18, 22, 26)
    # layout="zyx" holds for a Fortran-ordered [z, y, x] array too
    d, got = mi(client, scene, np.asfortranarray(a), 4, layout="zyx")
    assert d == (26, 22, 18)
    np.testing.assert_array_equal(got, ref)
    # and "xyz" for a Fortran-ordered [x, y, z] one (sent without a copy)
    d, got = mi(client, scene, np.asfortranarray(a.transpose(2, 1, 0)), 5, layout="xyz")
    assert d == (26, 22, 18)
    np.testing.assert_array_equal(got, ref)


def test_strided_views_keep_their_axes(client, scene):
    big = blobs((20, 24, 28))                         # [z, y, x], C order
    ref_zyx = np.ascontiguousarray(big[::2, ::2, ::2])
    dims, ref = mi(client, scene, ref_zyx, 1)
    assert dims == (14, 12, 10)
    # A strided view of a Fortran [x, y, z] array is [x, y, z] too
    f = np.asfortranarray(big.transpose(2, 1, 0))
    view = f[::2, ::2, ::2]
    assert not view.flags.c_contiguous and not view.flags.f_contiguous
    d, got = mi(client, scene, view, 2)
    assert d == (14, 12, 10)
    np.testing.assert_array_equal(got, ref)
    d, got = mi(client, scene, view, 3, layout="xyz")
    assert d == (14, 12, 10)
    np.testing.assert_array_equal(got, ref)
    # A strided view of a C array stays [z, y, x]; so does a reversed one, read as numpy indexes it
    d, got = mi(client, scene, big[::2, ::2, ::2], 4)
    assert d == (14, 12, 10)
    np.testing.assert_array_equal(got, ref)
    rev = big[::-2, ::2, ::2]
    d, got = mi(client, scene, rev, 5)
    assert d == (14, 12, 10)
    _, want = mi(client, scene, np.ascontiguousarray(rev), 6)
    np.testing.assert_array_equal(got, want)
    # The AsyncPusher takes layout as push does
    with vopt.AsyncPusher(client, scene, capacity=1, policy="block") as p:
        p.push(view, 7, layout="xyz")
        assert p.flush(30)
    assert client.get_scene(scene).current.dims == (14, 12, 10)
    np.testing.assert_array_equal(client.evaluate(scene, POSES), ref)


def test_layout_refusals_name_the_problem():
    c = vopt.Client("127.0.0.1:1")  # refused locally: never reaches the network
    a = blobs((8, 10, 12))
    mixed = a.transpose(1, 0, 2)[::2]  # strides in neither C nor Fortran order
    with pytest.raises(vopt.InvalidArgument, match=r"array: a view whose strides .* layout='zyx' or layout='xyz'"):
        c.push("s", mixed, 0)
    with pytest.raises(vopt.InvalidArgument, match=r"layout: expected 'zyx' .* or 'xyz' .*got 'zxy'"):
        c.push("s", a, 0, layout="zxy")
    with pytest.raises(vopt.InvalidArgument, match="layout: expected"):
        vopt.AsyncPusher(c, "s").push(a, 0, layout="C")


def test_a_mixed_view_with_its_layout_given(client, scene):
    a = blobs((8, 10, 12))
    mixed = a.transpose(1, 0, 2)  # [y, z, x] -> given as [z, y, x] indexing of that view
    d, got = mi(client, scene, mixed, 1, layout="zyx")
    assert d == (12, 8, 10)
    _, want = mi(client, scene, np.ascontiguousarray(mixed), 2)
    np.testing.assert_array_equal(got, want)


# ------------------------------------------------------------ 4: degrees


def test_degrees_keyword(client, scene):
    client.push(scene, blobs(), 1)
    rad = client.evaluate(scene, [(math.radians(30), math.radians(45)), (math.radians(-100), math.radians(-20))])
    with no_warnings():
        deg = client.evaluate(scene, [(30, 45), (-100, -20)], degrees=True)
        np.testing.assert_array_equal(deg, rad)
        img = client.render(scene, (30, 45), degrees=True)
        assert (img.pose.theta, img.pose.phi) == pytest.approx((math.radians(30), math.radians(45)))
        assert (img.pose.theta_deg, img.pose.phi_deg) == pytest.approx((30, 45))
        arr = client.evaluate(scene, np.array([[30.0, 45.0]]), degrees=True)
        assert arr[0] == rad[0]
        b = client.best_view(scene, seeds=[(120, 60)], degrees=True, warm_start=False)
        assert any(v.theta == pytest.approx(math.radians(120)) and v.phi == pytest.approx(math.radians(60))
                   for v in b.views)
        assert b.theta_deg == pytest.approx(math.degrees(b.theta))
    with pytest.raises(vopt.InvalidArgument, match=r"pose: a vopt.Pose is in radians"):
        client.render(scene, vopt.Pose(0.5, 0.2), degrees=True)
    with pytest.raises(vopt.InvalidArgument, match="degrees: expected True or False"):
        client.evaluate(scene, (1, 1), degrees="yes")


def test_radians_that_look_like_degrees_warn(client, scene):
    client.push(scene, blobs(), 1)
    with pytest.warns(vopt.AngleUnitWarning, match=r"render: pose = \(30, 45\) .*degrees=True"):
        client.render(scene, (30, 45))
    with pytest.warns(vopt.AngleUnitWarning, match=r"evaluate: 1 of 3 poses, the first poses\[2\] = \(7, 0\)"):
        client.evaluate(scene, [(0.1, 0.2), (-3, 1.5), (7, 0)])
    with pytest.warns(vopt.AngleUnitWarning, match=r"phi\| > pi/2"):
        client.evaluate(scene, (0.1, 2.0))  # a pitch over the pole: valid, but most likely degrees
    with pytest.warns(vopt.AngleUnitWarning, match="best_view"):
        client.best_view(scene, seeds=[(45, 10)], max_evals=3, include_views=False)
    with no_warnings():  # the whole radian range is quiet
        client.evaluate(scene, [(2 * math.pi, math.pi / 2), (-2 * math.pi, -math.pi / 2), (3.1, -1.5)])
        client.render(scene, (6.0, 1.5))


# ------------------------------------------------------------ 5: a flat landscape


def test_a_constant_field_says_the_landscape_is_flat(client, scene):
    client.push(scene, np.full((12, 14, 16), 3.0, np.float32), 1)
    with pytest.warns(vopt.FlatLandscapeWarning, match=r"scene 't\d+', step 1: the MI landscape is flat .*"
                                                       r"no view sees a visible sample.*constant"):
        b = client.best_view(scene)
    assert b.flat_landscape and b.mi_bits == 0.0
    for kw in ({"include_views": False}, {"include_views": False, "warm_start": False}):
        with pytest.warns(vopt.FlatLandscapeWarning):
            assert client.best_view(scene, **kw).flat_landscape
    with pytest.warns(vopt.FlatLandscapeWarning, match="all 64 views of the map"):
        m = client.map(scene, (8, 8))
    assert m.flat_landscape and float(m.max()) == float(m.min()) == 0.0
    assert client.get_scene(scene).history[-1].flat_landscape
    # Data with structure: no warning, and the flag says False
    client.push(scene, blobs(), 2)
    with no_warnings():
        b = client.best_view(scene)
        assert b.flat_landscape is False
        b = client.best_view(scene, include_views=False, warm_start=False)
        assert b.flat_landscape is False
        m = client.map(scene, (8, 8))
        assert m.flat_landscape is False and float(m.max()) > float(m.min())
    assert client.get_scene(scene).history[-1].flat_landscape is False


def test_watch_says_a_flat_landscape_too(client, scene):
    import threading
    got = []
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always", vopt.FlatLandscapeWarning)
        with client.watch(scene) as w:
            t = threading.Thread(target=lambda: got.append(next(w)))
            t.start()
            time.sleep(0.3)  # the watch open before the push, so the server searches after it
            client.push(scene, np.zeros((10, 10, 10), np.uint8), 4)
            t.join(60)
    assert got and got[0].step == 4 and got[0].flat_landscape
    assert any(issubclass(x.category, vopt.FlatLandscapeWarning) and "step 4" in str(x.message) for x in said)
