"""Every call of vopt.Client against a real vopt-server, bad inputs included."""
import importlib.util
import math
import os
import pickle
import threading
import time

import grpc
import numpy as np
import pytest

import vopt
from conftest import TOKEN, blobs

DEAD = "127.0.0.1:1"  # nothing listens: a call reaching the network would fail UNAVAILABLE


# ------------------------------------------------------------ packaging


def test_no_top_level_stub_packages():
    assert grpc.__file__.startswith("/usr/lib/python3/dist-packages/grpc") or "site-packages/grpc" in grpc.__file__
    assert importlib.util.find_spec("vopt._proto.view_optimiser_pb2") is not None
    assert importlib.util.find_spec("vopt.v1") is None
    import vopt._proto.view_optimiser_pb2_grpc as g
    assert "from vopt._proto import view_optimiser_pb2" in open(g.__file__).read()
    top = os.path.dirname(os.path.dirname(vopt.__file__))
    assert not os.path.exists(os.path.join(top, "vopt", "v1"))
    assert hasattr(grpc, "insecure_channel")  # grpcio itself, not a generated "grpc" package


def test_health(client):
    assert client.health() == "SERVING"
    assert client.health("vopt.v1.ViewOptimiser") == "SERVING"


# ------------------------------------------------------------ scenes


def test_create_scene_resolves_defaults(client):
    s = client.create_scene("cfg", width=40, estimator="plugin", fixed_range=(0, 2), objective="minimize",
                            starts=2, tf=[(0, 0, 0, 0, 0), (1, 1, 0, 0, 0.5)], auto_best_view=False)
    try:
        c = s.config
        assert s.name == "cfg" and not s.has_timestep and s.current is None and s.history == []
        assert c["width"] == 40 and c["height"] == 256 and c["distance"] == 4.0 and c["fov_y_deg"] == 30.0
        assert c["estimator"] == "plugin" and c["count"] == "visible" and c["fixed_range"] == (0.0, 2.0)
        assert c["objective"] == "minimize" and c["starts"] == 2 and c["coarse_views"] == 128 and c["plane_views"] == 96
        assert c["auto_best_view"] is False and c["history_size"] == 64
        assert len(c["tf"]["points"]) == 2
        assert set(c) == set(vopt.SCENE_KEYS)
        with pytest.raises(vopt.AlreadyExists) as e:
            client.create_scene("cfg")
        assert e.value.code == "ALREADY_EXISTS"
        # the resolved config round-trips
        again = client.update_scene("cfg", **c)
        assert again.config == c
    finally:
        client.delete_scene("cfg")


def test_binning_sample_offset_and_the_estimator_in_effect(client):
    s = client.create_scene("lin", width=24, height=24, binning="linear", sample_offset="r2", auto_best_view=False)
    try:
        c = s.config
        assert c["binning"] == "linear" and c["sample_offset"] == "r2"
        assert c["estimator"] == "plugin"  # the default AUTO under linear binning, named as in effect
        assert client.update_scene("lin", **c).config == c  # round-trips
        n = client.update_scene("lin", width=24, binning="nearest", sample_offset="centre", estimator="auto").config
        assert n["binning"] == "nearest" and n["sample_offset"] == "centre" and n["estimator"] == "miller_madow"
        d = client.update_scene("lin", width=24, estimator="auto").config  # the rest back to the defaults
        assert d["binning"] == "linear" and d["sample_offset"] == "r2" and d["estimator"] == "plugin"
        assert client.get_scene("lin").config == d
    finally:
        client.delete_scene("lin")


def test_scene_bad_options(client):
    with pytest.raises(vopt.InvalidArgument) as e:
        client.create_scene("bad", width=-3)  # checked by the server, which names field and value
    assert "config.camera.width -3" in e.value.message
    with pytest.raises(vopt.InvalidArgument, match="bogus: unknown scene option"):
        client.create_scene("bad", bogus=1)
    with pytest.raises(vopt.InvalidArgument, match="estimator: expected one of 'auto', 'miller_madow', 'plugin'"):
        client.create_scene("bad", estimator="median")
    with pytest.raises(vopt.InvalidArgument, match="binning: expected one of 'nearest', 'linear', got 'cubic'"):
        client.create_scene("bad", binning="cubic")
    with pytest.raises(vopt.InvalidArgument, match="sample_offset: expected one of 'centre', 'r2'"):
        client.create_scene("bad", sample_offset="random")
    with pytest.raises(vopt.InvalidArgument) as e:  # the server's refusal: Miller-Madow on linear weights
        client.create_scene("bad", estimator="miller_madow", binning="linear")
    assert "miller-madow" in e.value.message.lower() and "linear" in e.value.message.lower()
    with pytest.raises(vopt.InvalidArgument, match="width: expected an integer"):
        client.create_scene("bad", width=3.5)
    with pytest.raises(vopt.InvalidArgument, match="name"):
        client.create_scene("")
    with pytest.raises(vopt.InvalidArgument):
        client.create_scene("has space")  # the server's name rule
    assert "bad" not in [s.name for s in client.scenes()]


def test_get_list_update_delete(client, scene):
    assert scene in [s.name for s in client.scenes()]
    client.push(scene, blobs(), 7)
    s = client.update_scene(scene, width=48)
    assert s.config["width"] == 48 and s.config["value_bins"] == 512  # replaced, not merged
    assert s.has_timestep and s.current.step == 7  # the timestep stays
    assert client.get_scene(scene).config["width"] == 48
    client.delete_scene(scene)
    with pytest.raises(vopt.NotFound):
        client.get_scene(scene)
    with pytest.raises(vopt.NotFound):
        client.delete_scene(scene)
    with pytest.raises(vopt.NotFound):
        client.update_scene(scene, width=8)


# ------------------------------------------------------------ pushes


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.int16, np.int32, np.float32, np.float64])
def test_push_every_dtype(client, scene, dtype):
    a = blobs(dtype=dtype)
    r = client.push(scene, a, 1, spacing=(1.0, 0.5, 2.0))
    t = r.timestep
    assert r.step == 1 and t.dims == (24, 22, 20) and t.dtype == np.dtype(dtype).name
    assert t.bytes == a.nbytes and t.spacing == (1.0, 0.5, 2.0)
    assert t.value_min == pytest.approx(float(a.min())) and t.value_max == pytest.approx(float(a.max()))
    assert r.chunks == 1 and r.attempts == 1 and r.server_ms >= 0
    assert client.evaluate(scene, (0.3, 0.2))[0] > 0


def test_push_big_endian_same_as_little(client, scene):
    a = blobs()
    client.push(scene, a, 1)
    m1 = client.evaluate(scene, [(0.4, 0.1)])
    r = client.push(scene, a.astype(">f4"), 2)
    assert r.timestep.dtype == "float32"
    assert client.evaluate(scene, [(0.4, 0.1)])[0] == m1[0]


def test_push_larger_than_one_chunk(client, scene):
    a = blobs((90, 80, 80), dtype=np.float64)  # 4.6 MB > 4 MiB: two chunks
    assert a.nbytes > vopt.MAX_CHUNK_BYTES
    seen = []
    r = client.push(scene, a, 3, progress=lambda sent, total: seen.append((sent, total)))
    assert r.chunks == 2 and r.timestep.bytes == a.nbytes and r.timestep.dims == (80, 80, 90)
    assert seen == [(vopt.MAX_CHUNK_BYTES, a.nbytes), (a.nbytes, a.nbytes)]
    exact = np.zeros((64, 128, 128), np.float32)  # exactly 4 MiB: one chunk
    exact[20:40, 30:90, 30:90] = 1
    assert client.push(scene, exact, 4).chunks == 1


def test_push_small_chunks(server, scene):
    with vopt.Client(server.address, chunk_bytes=1000) as c:
        a = blobs()
        r = c.push(scene, a, 5)
        assert r.chunks == -(-a.nbytes // 1000) and r.timestep.bytes == a.nbytes
    with pytest.raises(vopt.InvalidArgument, match="chunk_bytes"):
        vopt.Client(server.address, chunk_bytes=8 << 20)


def test_push_fortran_twin_same_mi(client, scene):
    a = blobs((18, 22, 26))  # [z, y, x], C order
    f = np.asfortranarray(a.transpose(2, 1, 0))  # [x, y, z], Fortran order: the same memory layout
    assert f.flags.f_contiguous and not f.flags.c_contiguous and f.shape == (26, 22, 18)
    poses = [(0.3, 0.2), (-1.2, 0.5), (2.0, -0.4)]
    assert client.push(scene, a, 1).timestep.dims == (26, 22, 18)
    mi_c = client.evaluate(scene, poses)
    assert client.push(scene, f, 2).timestep.dims == (26, 22, 18)
    mi_f = client.evaluate(scene, poses)
    np.testing.assert_array_equal(mi_c, mi_f)
    # ... and a C array with the axes read the wrong way round would differ
    client.push(scene, np.ascontiguousarray(f), 3)
    assert not np.array_equal(client.evaluate(scene, poses), mi_c)


def test_push_non_contiguous_is_copied(client, scene):
    big = blobs((20, 22, 48))
    view = big[:, :, ::2]
    assert not view.flags.c_contiguous and not view.flags.f_contiguous
    client.push(scene, view, 1)
    m1 = client.evaluate(scene, [(0.5, 0.3)])
    client.push(scene, np.ascontiguousarray(view), 2)
    assert client.evaluate(scene, [(0.5, 0.3)])[0] == m1[0]


@pytest.mark.parametrize("array, match", [
    (np.zeros((4, 4, 4, 2), np.float32), "array: must be 3-D"),
    (np.zeros((4, 4), np.float32), "array: must be 3-D"),
    (np.zeros((4, 4, 4), np.int64), "array: dtype int64 not supported"),
    (np.zeros((4, 4, 4), np.float16), "array: dtype float16"),
    (np.zeros((4, 4, 4), bool), "array: dtype bool"),
    (np.zeros((4, 4, 4), np.complex64), "array: dtype complex64"),
    (np.zeros((4, 0, 4), np.float32), "array: every axis"),
    ("not an array", "array: must be 3-D"),
])
def test_push_bad_array_refused_locally(array, match):
    c = vopt.Client(DEAD)  # a network call would give UNAVAILABLE, not INVALID_ARGUMENT
    with pytest.raises(vopt.InvalidArgument, match=match):
        c.push("s", array, 0)


@pytest.mark.parametrize("kwargs, match", [
    ({"spacing": (1, float("nan"), 1)}, "spacing: must be finite"),
    ({"spacing": (1, 0, 1)}, "spacing: must be positive"),
    ({"spacing": (1, 1)}, "spacing: expected three"),
    ({"origin": (0, 0, float("inf"))}, "origin: must be finite"),
    ({"step": 1.5}, "step: expected an integer"),
    ({"step": True}, "step: expected an integer"),
    ({"scene": ""}, "scene: expected a non-empty string"),
])
def test_push_bad_parameters_refused_locally(kwargs, match):
    args = {"scene": "s", "array": np.zeros((4, 4, 4), np.float32), "step": 0}
    args.update(kwargs)
    with pytest.raises(vopt.InvalidArgument, match=match):
        vopt.Client(DEAD).push(**args)


def test_push_server_side_errors(client, scene):
    with pytest.raises(vopt.NotFound):
        client.push("no-such-scene", blobs(), 0)
    nan = blobs()
    nan[3, 4, 5] = np.nan
    with pytest.raises(vopt.InvalidArgument):  # NaN policy "reject"
        client.push(scene, nan, 0)
    assert not client.get_scene(scene).has_timestep


def test_push_steps_do_not_go_backwards_unless_replace(client, scene):
    client.push(scene, blobs(), 5)
    with pytest.raises(vopt.FailedPrecondition, match="step 3 .* latest step 5"):
        client.push(scene, blobs(), 3)
    assert client.get_scene(scene).current.step == 5  # nothing accepted is lost
    assert client.push(scene, blobs(), 5).step == 5  # the same step again: accepted
    assert client.push(scene, blobs(), 3, replace=True).step == 3
    assert client.get_scene(scene).current.step == 3


def test_crc32c_fallback_matches_and_server_accepts(client, scene, monkeypatch):
    import vopt._crc32c as crc
    rng = np.random.default_rng(1)
    for n in (0, 1, 9, 1023, 4096 * 5 + 17, 1 << 20):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert crc.crc32c_python(data) == crc.crc32c(data)
    assert crc.crc32c_python(b"123456789") == 0xE3069283
    monkeypatch.setattr(crc, "crc32c", crc.crc32c_python)
    assert client.push(scene, blobs(), 1).step == 1
    monkeypatch.setattr(crc, "crc32c", lambda data: crc.crc32c_python(data) ^ 1)
    with pytest.raises(vopt.DataLoss, match="checksum"):
        client.push(scene, blobs(), 2)
    assert client.get_scene(scene).current.step == 1


# ------------------------------------------------------------ queries


def test_queries_before_first_timestep(client, scene):
    with pytest.raises(vopt.FailedPrecondition):
        client.evaluate(scene, (0, 0))
    with pytest.raises(vopt.FailedPrecondition):
        client.best_view(scene)
    with pytest.raises(vopt.FailedPrecondition):
        client.map(scene, grid=(4, 2))
    with pytest.raises(vopt.FailedPrecondition):
        client.render(scene, (0, 0))


def test_queries_unknown_scene(client):
    for call in (lambda: client.evaluate("nope", (0, 0)), lambda: client.best_view("nope"),
                 lambda: client.map("nope"), lambda: client.render("nope", (0, 0))):
        with pytest.raises(vopt.NotFound) as e:
            call()
        assert e.value.code == "NOT_FOUND" and "nope" in e.value.message


def test_evaluate_pose_forms(client, scene):
    client.push(scene, blobs(), 9)
    e = client.evaluate(scene, [(0.1, 0.2), vopt.Pose(1.0, -0.3), {"theta": 2.0, "phi": 0.4}])
    assert isinstance(e, np.ndarray) and e.dtype == np.float64 and e.shape == (3,)
    assert e.step == 9 and e.engine and len(e.views) == 3
    v = e.views[1]
    assert (v.theta, v.phi) == pytest.approx((1.0, -0.3)) and v.mi_bits == e[1] and v.step == 9
    assert v.samples > 0 and v.h_xy_bits >= v.h_x_bits and not v.empty
    assert v.to_dict()["mi_bits"] == e[1]
    arr = client.evaluate(scene, np.array([[0.1, 0.2], [1.0, -0.3]]))
    np.testing.assert_array_equal(arr, e[:2])
    assert client.evaluate(scene, (0.1, 0.2))[0] == e[0]
    assert client.evaluate(scene, vopt.Pose(0.1, 0.2)).shape == (1,)
    # a pose outside [-pi/2, pi/2] comes back canonical
    with pytest.warns(vopt.AngleUnitWarning):  # valid, but most likely degrees: said so
        c = client.evaluate(scene, (0.1, math.pi - 0.2)).views[0]
    assert (c.theta, c.phi) == pytest.approx((0.1 + math.pi - 2 * math.pi, 0.2))


@pytest.mark.parametrize("poses, match", [
    ([], "poses: at least one"),
    ([(0.1, float("nan"))], r"poses\[0\]: theta and phi must be finite"),
    (np.zeros((3, 3)), r"shape \(n, 2\)"),
    ([(1, 2, 3)], r"poses\[0\]"),
    ([{"theta": 1}], r"poses\[0\]: a pose dict needs"),
])
def test_evaluate_bad_poses(poses, match):
    with pytest.raises(vopt.InvalidArgument, match=match):
        vopt.Client(DEAD).evaluate("s", poses)


def test_best_view(client, scene):
    client.push(scene, blobs(), 2)
    # Without warm start: the global search's answer, the best of its views.
    b = client.best_view(scene, warm_start=False)
    assert isinstance(b, vopt.Pose) and b.step == 2 and b.mi_bits == b.best.mi_bits > 0
    assert b.scan_evaluations == 8 and 0 < b.evaluations <= 8 + 12 and len(b.views) == b.evaluations
    assert b.effective_options["max_evals"] == 12 and b.effective_options["coarse_views"] == 8
    assert max(v.mi_bits for v in b.views) == pytest.approx(b.mi_bits)
    assert -math.pi <= b.theta < math.pi and -math.pi / 2 <= b.phi <= math.pi / 2
    one = client.best_view(scene, tol_deg=3.0, warm_start=False, include_views=False, seeds=[(0.5, 0.5)])
    assert one.effective_options["tol_deg"] == 3.0 and one.effective_options["max_evals"] == 12
    assert one.views == [] and not one.warm_started and one.regret is None
    low = client.best_view(scene, objective="minimize", warm_start=False, include_views=False)
    assert low.mi_bits < b.mi_bits
    ref = client.best_view(scene, reference=True, reference_views=50, include_views=False)
    assert ref.regret is not None and ref.regret.reference_evaluations >= 50
    assert ref.regret.reference_max_bits >= ref.regret.reference_min_bits and ref.setting_error is None
    fine = client.best_view(scene, reference=True, reference_views=50, include_views=False, setting_error=True,
                            setting_size=(40, 40), setting_step=0.25)
    s = fine.setting_error
    assert s is not None and s.reference_evaluations >= 50 and s.returned_mi_bits != fine.mi_bits
    assert abs(s.regret_bits - (s.reference_mi_bits - s.returned_mi_bits)) < 1e-12
    with pytest.raises(vopt.InvalidArgument, match="setting_error"):
        client.best_view(scene, setting_error=True)
    with pytest.raises(vopt.InvalidArgument):
        client.best_view(scene, max_evals=0)  # the server's range check
    with pytest.raises(vopt.InvalidArgument, match="max_evals: expected an integer"):
        client.best_view(scene, max_evals="many")
    with pytest.raises(vopt.InvalidArgument, match="objective"):
        client.best_view(scene, objective="best")


def _direction(p):
    """A pose's view direction (docs/spec.md §2)."""
    return (math.cos(p.phi) * math.sin(p.theta), math.sin(p.phi), math.cos(p.phi) * math.cos(p.theta))


def test_best_view_top(client, scene):
    """Best-N (docs/spec.md §6): top_views, best first, at least
    min_separation_deg apart, each with its MI and camera terms."""
    client.push(scene, blobs(), 4)
    b = client.best_view(scene, warm_start=False, include_views=False, coarse_views=32, starts=4, max_evals=80,
                         top=3, min_separation_deg=20)
    assert b.effective_options["top"] == 3 and b.effective_options["min_separation_deg"] == 20
    assert 1 <= len(b.top_views) <= 3 and b.top_views[0].mi_bits == b.mi_bits
    for i, v in enumerate(b.top_views):
        assert v.eye is not None and v.view_angle_deg > 0
        if i:
            assert v.mi_bits <= b.top_views[i - 1].mi_bits
        for u in b.top_views[:i]:
            cos = sum(a * c for a, c in zip(_direction(u), _direction(v)))
            assert math.degrees(math.acos(max(-1.0, min(1.0, cos)))) >= 20 - 1e-9
    assert len(client.best_view(scene, warm_start=False, include_views=False).top_views) == 1
    with pytest.raises(vopt.InvalidArgument, match="top"):
        client.best_view(scene, top=0)


def test_metric(client, scene):
    """docs/spec.md §5 "Other metrics": ``metric`` per query and per scene;
    mi_bits is then that metric's value, with the five fields filled."""
    client.push(scene, blobs(), 5)
    plain = client.evaluate(scene, [(0.3, 0.2)]).views[0]
    assert plain.mi_bits > 0 and plain.mi_plugin_bits > 0
    assert (plain.viewpoint_entropy_bits, plain.lightness_entropy_bits, plain.depth_entropy_bits, plain.vmi_bits,
            plain.dds) == (0.0, 0.0, 0.0, 0.0, 0.0)  # under data_colour_mi none is made
    assert client.get_scene(scene).config["metric"] == "data_colour_mi"
    b = client.best_view(scene, metric="depth_entropy", warm_start=False)
    assert b.effective_options["metric"] == "depth_entropy"
    assert b.mi_bits == b.best.mi_bits == b.best.depth_entropy_bits > 0
    assert 0.0 <= b.best.dds <= 1.0 and b.best.viewpoint_entropy_bits > 0 and b.best.lightness_entropy_bits > 0
    assert b.best.mi_plugin_bits > 0  # still the data-colour MI
    assert all(v.mi_bits == v.depth_entropy_bits and 0.0 <= v.dds <= 1.0 for v in b.views)
    assert max(v.mi_bits for v in b.views) == pytest.approx(b.mi_bits)
    # The override was this call's: the scene's own metric is unchanged.
    assert client.best_view(scene, warm_start=False, include_views=False).effective_options["metric"] == \
        "data_colour_mi"
    with pytest.raises(vopt.InvalidArgument, match="metric: expected one of 'data_colour_mi', 'viewpoint_entropy', "
                                                   "'depth_entropy', 'data_entropy', 'dds', 'vmi', got 'nope'"):
        client.best_view(scene, metric="nope")


def test_metric_of_a_scene(client):
    name = "metric-vmi"
    small = dict(width=32, height=32, value_bins=64, coarse_views=8, max_evals=12, plane_views=0, evals_per_start=0,
                 prune_rounds=0, polish_evals=0)
    s = client.create_scene(name, metric="vmi", objective="minimize", **small)
    try:
        assert s.config["metric"] == "vmi" and s.config["objective"] == "minimize"
        client.push(name, blobs(), 1)
        e = client.evaluate(name, [(0.3, 0.2), (-1.0, 0.5)])
        for v in e.views:
            assert v.mi_bits == v.vmi_bits >= 0.0 and 0.0 <= v.dds <= 1.0 and v.depth_entropy_bits > 0
        assert list(e) == [v.vmi_bits for v in e.views]
        b = client.best_view(name, warm_start=False, include_views=False)
        assert b.effective_options["metric"] == "vmi" and b.mi_bits == b.best.vmi_bits
        # update_scene takes it as well (and, not a merge, drops it when left out).
        assert client.update_scene(name, metric="Viewpoint-Entropy", **small).config["metric"] == "viewpoint_entropy"
        v = client.evaluate(name, [(0.3, 0.2)]).views[0]
        assert v.mi_bits == v.viewpoint_entropy_bits > 0
        assert client.update_scene(name, **small).config["metric"] == "data_colour_mi"
        with pytest.raises(vopt.InvalidArgument, match="metric: expected one of"):
            client.update_scene(name, metric="nope")
        with pytest.raises(vopt.InvalidArgument, match="metric"):
            client.create_scene("metric-bad", metric=3)
    finally:
        client.delete_scene(name)


def test_best_view_says_how_sure_the_answer_is(client, scene):
    """docs/spec.md §6: noise_bits (a float, > 0 here) and margin_bits (a float
    after a scan of the sphere; None when the search evaluated no view a
    basin separation away), on the reply, the scene's history and watch."""
    client.push(scene, blobs(), 3)
    b = client.best_view(scene, warm_start=False, include_views=False)
    assert isinstance(b.noise_bits, float) and b.noise_bits > 0
    assert isinstance(b.margin_bits, float) and b.margin_bits >= 0  # the answer is the best view evaluated
    h = client.get_scene(scene).history[-1]
    assert h.step == 3 and h.noise_bits == b.noise_bits and h.margin_bits == b.margin_bits
    with client.watch(scene, latest=True) as w:
        first = next(w)
        assert first.noise_bits == b.noise_bits and first.margin_bits == b.margin_bits
    # No scan, one seed, four evaluations within ~10 degrees of it: no margin.
    near = client.best_view(scene, coarse_views=0, max_evals=4, seeds=[(0.4, 0.3)], warm_start=False,
                            include_views=False)
    assert near.noise_bits >= 0 and near.margin_bits is None
    assert client.get_scene(scene).history[-1].margin_bits is None


def test_map_grid_and_fibonacci(client, scene):
    client.push(scene, blobs(), 4)
    m = client.map(scene, grid=(6, 4))
    assert isinstance(m, np.ndarray) and m.shape == (4, 6) and m.dtype == np.float64
    np.testing.assert_allclose(m.theta, -math.pi + 2 * math.pi * (np.arange(6) + 0.5) / 6)
    np.testing.assert_allclose(m.phi, -math.pi / 2 + math.pi * (np.arange(4) + 0.5) / 4)
    assert m.label == "6x4" and m.set_name == "grid" and m.step == 4 and len(m.views) == 24
    i, j = np.unravel_index(np.argmax(m), m.shape)
    assert m.best.mi_bits == m.max() and (m.best.theta, m.best.phi) == pytest.approx((m.theta[j], m.phi[i]))
    assert m.worst.mi_bits == m.min()
    # row i = phi[i], column j = theta[j]: the same numbers EvaluateView gives
    e = client.evaluate(scene, [(m.theta[1], m.phi[2]), (m.theta[5], m.phi[0])])
    np.testing.assert_allclose(e, [m[2, 1], m[0, 5]], rtol=1e-12)
    f = client.map(scene, fibonacci=10)
    assert f.shape == (10,) and f.theta.shape == (10,) and f.set_name == "fibonacci" and f.label == "10"
    assert client.map(scene).shape == (36, 36)
    with pytest.raises(vopt.InvalidArgument, match="grid"):
        client.map(scene, grid=(0, 4))
    with pytest.raises(vopt.InvalidArgument, match="grid: expected"):
        client.map(scene, grid=5)


def test_render(client, scene):
    client.push(scene, blobs(), 6)
    img = client.render(scene, (0.5, 0.2))
    assert isinstance(img, np.ndarray) and img.shape == (32, 32, 4) and img.dtype == np.uint8
    assert img.png[:8] == b"\x89PNG\r\n\x1a\n" and img.step == 6
    assert (img.pose.theta, img.pose.phi) == pytest.approx((0.5, 0.2))
    assert (img[16, 16] != img[0, 0]).any()  # the blobs in the middle, background in the corner
    np.testing.assert_array_equal(vopt.decode_png(img.png), img)
    try:
        from PIL import Image as PILImage
        import io
        np.testing.assert_array_equal(np.asarray(PILImage.open(io.BytesIO(img.png)).convert("RGBA")), img)
    except ImportError:
        pass
    wide = client.render(scene, vopt.Pose(0.5, 0.2), width=40, height=24)
    assert wide.shape == (24, 40, 4)
    # Transparent: alpha is the opacity (0 in the empty corner, between in the
    # blobs), and the straight colour times alpha is the opaque render again.
    clear = client.render(scene, (0.5, 0.2), transparent=True)
    assert (img[..., 3] == 255).all() and clear[0, 0, 3] == 0 and 0 < clear[16, 16, 3] <= 255
    back = np.rint(clear[..., :3].astype(float) * clear[..., 3:] / 255.0)
    assert np.abs(back - img[..., :3]).max() <= 2
    b = client.best_view(scene)
    best = client.render(scene, best=True)
    assert (best.pose.theta, best.pose.phi) == pytest.approx((b.theta, b.phi))
    with pytest.raises(vopt.InvalidArgument, match="pose: a pose is needed"):
        client.render(scene)
    with pytest.raises(vopt.InvalidArgument):
        client.render(scene, (0, 0), width=-5)


def test_watch(client, scene):
    got = []
    w = client.watch(scene)

    def read():
        for p in w:
            got.append(p)

    t = threading.Thread(target=read)
    t.start()
    time.sleep(0.3)
    client.push(scene, blobs(), 11)
    deadline = time.time() + 30
    while not got and time.time() < deadline:
        time.sleep(0.02)
    w.cancel()
    t.join(10)
    assert not t.is_alive()
    assert got and got[0].step == 11 and got[0].scene == scene and got[0].mi_bits > 0
    assert isinstance(got[0], vopt.Pose) and got[0].evaluations > 0
    hist = client.get_scene(scene).history
    assert hist and hist[-1].step == 11 and hist[-1].theta == got[0].theta
    with client.watch(scene, latest=True) as w2:
        first = next(w2)
        assert first.step == 11 and first.theta == got[0].theta
    assert list(w2) == []  # cancelled: iteration stops


def test_watch_unknown_scene_and_delete(client, scene):
    with pytest.raises(vopt.NotFound):
        next(client.watch("no-such-scene"))
    w = client.watch(scene)
    done = []
    t = threading.Thread(target=lambda: done.append(list(w)))
    t.start()
    time.sleep(0.3)
    client.delete_scene(scene)
    t.join(10)
    assert done == [[]]  # the stream ended with the scene


def test_stats(client, scene):
    client.push(scene, blobs(), 1)
    s = client.stats()
    assert s["pushes"] >= 1 and s["scenes"] >= 1 and s["staging_bytes"] == 0
    assert isinstance(s["push_latency"], dict) and s["push_latency"]["count"] >= 1


def test_unavailable_after_retries():
    c = vopt.Client(DEAD, retries=2, backoff=0.01, timeout=5)
    t = time.monotonic()
    with pytest.raises(vopt.Unavailable) as e:
        c.scenes()
    assert e.value.code == "UNAVAILABLE" and time.monotonic() - t >= 0.03 - 1e-3
    with pytest.raises(vopt.Unavailable):
        c.push("s", blobs(), 0)


# ------------------------------------------------------------ errors


def test_error_classes():
    e = vopt.Error("NOT_FOUND", "scene 'x' not found")
    assert e.code == "NOT_FOUND" and str(e) == "NOT_FOUND: scene 'x' not found"
    from vopt._errors import error
    assert type(error("NOT_FOUND", "m")) is vopt.NotFound and isinstance(error("NOT_FOUND", "m"), vopt.Error)
    for code in grpc.StatusCode:
        if code is not grpc.StatusCode.OK:
            err = error(code.name, "m")
            assert err.code == code.name and (type(err) is not vopt.Error)
    p = pickle.loads(pickle.dumps(vopt.DataLoss("DATA_LOSS", "checksum mismatch")))
    assert type(p) is vopt.DataLoss and p.message == "checksum mismatch"


def test_cancelled_by_the_server_is_unavailable():
    # gRPC core's CANCELLED for a call that reached a server shutting down
    # (this package cancels only a watch it ends, and drops that error; a
    # closed channel's CANCELLED stays CANCELLED).
    from vopt._errors import effective_code, from_rpc_error

    class Rpc(grpc.RpcError):
        def __init__(self, code, details):
            self._code, self._details = code, details

        def code(self):
            return self._code

        def details(self):
            return self._details

    e = from_rpc_error(Rpc(grpc.StatusCode.CANCELLED, "Cancelled"))
    assert type(e) is vopt.Unavailable
    assert e.message == ("the server ended the call (it is shutting down, or dropped a stalled stream); "
                         "gRPC said CANCELLED: Cancelled")
    assert effective_code(Rpc(grpc.StatusCode.CANCELLED, "")) is grpc.StatusCode.UNAVAILABLE
    assert type(from_rpc_error(Rpc(grpc.StatusCode.NOT_FOUND, "scene 'x' not found"))) is vopt.NotFound
    # Cancelled here (the call, or the channel closed under it): CANCELLED.
    for local in ("Locally cancelled by application!", "Channel closed!"):
        assert type(from_rpc_error(Rpc(grpc.StatusCode.CANCELLED, local))) is vopt.Cancelled
        assert effective_code(Rpc(grpc.StatusCode.CANCELLED, local)) is grpc.StatusCode.CANCELLED


# ------------------------------------------------------------ tokens


class TestToken:
    def test_missing_and_wrong_token(self, token_server, monkeypatch):
        monkeypatch.delenv("VOPT_TOKEN", raising=False)
        with pytest.raises(vopt.Unauthenticated) as e:
            vopt.Client(token_server.address).scenes()
        assert e.value.code == "UNAUTHENTICATED"
        with pytest.raises(vopt.Unauthenticated):
            vopt.Client(token_server.address, token="wrong").create_scene("x")
        with pytest.raises(vopt.Unauthenticated):
            vopt.Client(token_server.address).push("x", blobs(), 0)
        assert vopt.Client(token_server.address).health() == "SERVING"  # health needs no token

    def test_token_ways(self, token_server, monkeypatch):
        c = vopt.Client(token_server.address, token=TOKEN)
        c.create_scene("tok", width=16, height=16, coarse_views=4, max_evals=4)
        c.push("tok", blobs(), 1)
        assert c.best_view("tok").step == 1
        assert vopt.Client(token_server.address, token_file=token_server.token_file).get_scene("tok").has_timestep
        monkeypatch.setenv("VOPT_TOKEN", TOKEN)
        monkeypatch.setenv("VOPT_SERVER", token_server.address)
        assert [s.name for s in vopt.Client().scenes()] == ["tok"]
        with pytest.raises(vopt.InvalidArgument, match="token_file"):
            vopt.Client(token_server.address, token_file="/nonexistent/token")


# ------------------------------------------------------------ mutual TLS


class TestMutualTls:
    def test_client_certificate_signed_by_the_ca(self, mtls_server):
        d = mtls_server.certs
        pem = lambda n: os.path.join(d, n + ".pem")
        key = lambda n: os.path.join(d, n + ".key")
        c = vopt.Client(mtls_server.address, tls=pem("ca"), tls_cert=pem("client"), tls_key=key("client"))
        assert c.scenes() == [] and c.health() == "SERVING"
        with open(pem("client"), "rb") as f, open(key("client"), "rb") as k:  # PEM bytes work too
            assert vopt.Client(mtls_server.address, tls=pem("ca"), tls_cert=f.read(), tls_key=k.read()).scenes() == []

    def test_no_certificate_or_another_cas_refused(self, mtls_server):
        d = mtls_server.certs
        pem = lambda n: os.path.join(d, n + ".pem")
        key = lambda n: os.path.join(d, n + ".key")
        with pytest.raises(vopt.Unavailable):
            vopt.Client(mtls_server.address, tls=pem("ca"), timeout=3, retries=0).scenes()
        with pytest.raises(vopt.Unavailable):
            vopt.Client(mtls_server.address, tls=pem("ca"), tls_cert=pem("other-client"), tls_key=key("other-client"),
                        timeout=3, retries=0).scenes()

    def test_arguments_checked(self, mtls_server):
        pem = os.path.join(mtls_server.certs, "client.pem")
        with pytest.raises(vopt.InvalidArgument, match="tls_key"):
            vopt.Client(mtls_server.address, tls=True, tls_cert=pem)
        with pytest.raises(vopt.InvalidArgument, match="needs TLS"):
            vopt.Client(mtls_server.address, tls_cert=pem, tls_key=pem)
        with pytest.raises(vopt.InvalidArgument, match="tls_cert"):
            vopt.Client(mtls_server.address, tls=True, tls_cert="/nonexistent.pem", tls_key=pem)


# ------------------------------------------------------------ AsyncPusher


def test_async_pusher_drop_oldest_counts(client, scene):
    gate = threading.Event()
    outcomes = []

    def on_done(o):
        outcomes.append(o)
        gate.wait(30)  # hold the pusher's thread after its first send

    p = vopt.AsyncPusher(client, scene, capacity=2, policy="drop_oldest", on_done=on_done)
    field = blobs()
    p.push(field, 0)
    deadline = time.time() + 30
    while not outcomes and time.time() < deadline:
        time.sleep(0.01)
    for step in range(1, 6):  # queue holds 2: steps 1, 2, 3 are dropped
        assert p.push(field, step) is True
    assert p.counters.dropped == 3 and p.pending == 3
    gate.set()
    assert p.flush(30)
    p.close()
    assert p.counters == vopt.Counters(queued=6, pushed=3, dropped=3, failed=0)
    assert [o.step for o in outcomes] == [0, 4, 5] and all(o.error is None for o in outcomes)
    assert p.last_error is None and client.get_scene(scene).current.step == 5
    with pytest.raises(vopt.FailedPrecondition):
        p.push(field, 6)


def test_async_pusher_block_and_failures(client, scene):
    gate = threading.Event()
    first = threading.Event()

    def on_done(o):
        first.set()
        gate.wait(30)

    with vopt.AsyncPusher(client, scene, capacity=1, policy="block", on_done=on_done) as p:
        field = blobs()
        p.push(field, 0)
        assert first.wait(30)
        assert p.push(field, 1) is True            # fills the queue
        assert p.push(field, 2, timeout=0.2) is False  # no room: the caller waited, then gave up
        gate.set()
        assert p.push(field, 3, timeout=30) is True
    assert p.counters == vopt.Counters(queued=3, pushed=3, dropped=0, failed=0)
    assert client.get_scene(scene).current.step == 3

    with vopt.AsyncPusher(client, "no-such-scene") as bad:
        bad.push(field, 0)
        with pytest.raises(vopt.InvalidArgument, match="array: must be 3-D"):
            bad.push(field[0], 1)  # refused at once, not queued
    assert bad.counters.failed == 1 and bad.counters.queued == 1
    assert isinstance(bad.last_error, vopt.NotFound)
    with pytest.raises(vopt.InvalidArgument, match="policy"):
        vopt.AsyncPusher(client, scene, policy="newest")


def test_async_pusher_copies_the_array(client, scene):
    field = blobs()
    peak = float(field.max())
    with vopt.AsyncPusher(client, scene) as p:
        p.push(field, 0)
        field *= 10  # the simulation goes on writing its buffer
    assert client.get_scene(scene).current.value_max == pytest.approx(peak)
