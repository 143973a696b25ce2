"""vopt.Client: the service's calls over grpcio, with chunking, CRC-32C,
deadlines and retries inside."""
from __future__ import annotations

import json
import os
import time
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Tuple, Union

import grpc
import numpy as np
from google.protobuf import wrappers_pb2

from ._errors import Error, effective_code, from_rpc_error, invalid
from ._png import decode_png
from ._proto import view_optimiser_pb2 as pb
from ._proto import view_optimiser_pb2_grpc as pbg
from ._push import PushCalls
from ._types import (BestView, Evaluation, Image, Move, Pose, Regret, SceneInfo, SteeringPose, TimestepInfo, View,
                     ViewMap, pose_list)
from ._volume import DTYPE_NAMES, boolean, integer, name as _name, number, sequence

DEFAULT_ADDRESS = "127.0.0.1:50051"
MAX_CHUNK_BYTES = 4 << 20  # the server's limit per PushTimestep chunk

PoseLike = Union[Pose, Tuple[float, float], Dict[str, float]]

# ------------------------------------------------------------ configuration

_ENUMS: Dict[str, Tuple[str, Dict[str, int]]] = {
    "count": ("COUNT_MODE", {"visible": pb.COUNT_MODE_VISIBLE, "all": pb.COUNT_MODE_ALL}),
    "colour": ("COLOUR_MODE", {"composite": pb.COLOUR_MODE_COMPOSITE, "sample": pb.COLOUR_MODE_SAMPLE}),
    "estimator": ("ESTIMATOR", {"miller_madow": pb.ESTIMATOR_MILLER_MADOW, "plugin": pb.ESTIMATOR_PLUGIN}),
    "nan_policy": ("NAN_POLICY", {"reject": pb.NAN_POLICY_REJECT, "empty": pb.NAN_POLICY_EMPTY}),
    "sampling": ("SAMPLING", {"exact": pb.SAMPLING_EXACT, "fast": pb.SAMPLING_FAST}),
    "objective": ("OBJECTIVE", {"maximize": pb.OBJECTIVE_MAXIMIZE, "minimize": pb.OBJECTIVE_MINIMIZE}),
}
_CAMERA_KEYS = {"width": ("width", int), "height": ("height", int), "fov_y_deg": ("fov_y_deg", float),
                "distance": ("distance", float)}
_METRIC_KEYS = {"value_bins": int, "colour_levels": int, "step_factor": float, "ert": float}
_STEERING_KEYS = {"switch_margin": float, "max_turn_deg": float, "path_points": int, "min_change": float}
_AUTO_SEARCH = {"watched": 0, "always": 1, "never": 2}
_OPTIMISER_KEYS = {"coarse_views": int, "starts": int, "max_evals": int, "tol_deg": float,
                   "initial_step_deg": float, "speculate": bool, "scan_width": int, "scan_height": int,
                   "basin_sep_deg": float, "evals_per_start": int, "prune_rounds": int, "prune_margin": float,
                   "polish_evals": int, "plane_views": int}
#: Every keyword ``create_scene``/``update_scene`` take.
SCENE_KEYS = (["tf"] + list(_CAMERA_KEYS) + list(_METRIC_KEYS) +
              ["count", "colour", "estimator", "fixed_range", "nan_policy", "sampling", "empty_space_skipping"] +
              list(_OPTIMISER_KEYS) + ["objective", "history_size", "auto_best_view", "auto_search"] +
              list(_STEERING_KEYS))


def _enum(key: str, value: Any) -> int:
    _, table = _ENUMS[key]
    v = str(value).lower().replace("-", "_") if isinstance(value, str) else None
    if v not in table:
        raise invalid(key, "expected one of %s, got %r" % (", ".join(repr(k) for k in table), value))
    return table[v]


def _enum_name(key: str, number_: int) -> Optional[str]:
    for k, v in _ENUMS[key][1].items():
        if v == number_:
            return k
    return None


def _tf_message(tf: Any) -> "pb.TransferFunction":
    """A transfer function from the project's JSON (a dict, or a path to the
    file): ``{"points": [{"x": 0.0, "rgba": [r, g, b, a]}, ...],
    "table_size": 256, "density": 1.0}``; or a list of points, each a dict
    or an ``(x, r, g, b, a)`` tuple."""
    if isinstance(tf, (str, os.PathLike)):
        try:
            with open(tf) as f:
                tf = json.load(f)
        except (OSError, ValueError) as e:
            raise invalid("tf", "cannot read %s: %s" % (tf, e)) from None
    if isinstance(tf, (list, tuple)):
        tf = {"points": tf}
    if not isinstance(tf, dict):
        raise invalid("tf", "expected a dict, a list of points or a JSON file path, got %r" % (tf,))
    unknown = set(tf) - {"points", "table_size", "density", "name", "description", "comment"}
    if unknown:
        raise invalid("tf", "unknown key(s) %s" % ", ".join(sorted(unknown)))
    msg = pb.TransferFunction()
    for i, p in enumerate(tf.get("points", [])):
        if isinstance(p, dict):
            x, rgba = p.get("x"), p.get("rgba")
        else:
            try:
                x, rgba = p[0], list(p[1:])
            except (TypeError, IndexError):
                raise invalid("tf.points[%d]" % i, "expected {'x', 'rgba'} or (x, r, g, b, a), got %r" % (p,)) from None
        if rgba is None or len(rgba) != 4:
            raise invalid("tf.points[%d]" % i, "rgba needs 4 components, got %r" % (rgba,))
        msg.points.add(x=number(x, "tf.points[%d].x" % i), rgba=[number(c, "tf.points[%d].rgba" % i) for c in rgba])
    if "table_size" in tf:
        msg.table_size = integer(tf["table_size"], "tf.table_size")
    if "density" in tf:
        msg.density = number(tf["density"], "tf.density")
    return msg


def _typed(value: Any, key: str, kind: type) -> Any:
    if kind is int:
        return integer(value, key)
    if kind is float:
        return number(value, key)
    return boolean(value, key)


def _optimiser_message(opts: Dict[str, Any]) -> "pb.OptimiserOptions":
    msg = pb.OptimiserOptions()
    for key, kind in _OPTIMISER_KEYS.items():
        if opts.get(key) is None:
            continue
        v = _typed(opts[key], key, kind)
        wrapper = {int: wrappers_pb2.Int32Value, float: wrappers_pb2.DoubleValue, bool: wrappers_pb2.BoolValue}[kind]
        getattr(msg, key).CopyFrom(wrapper(value=v))
    if opts.get("objective") is not None:
        msg.objective = _enum("objective", opts["objective"])
    return msg


def _scene_config(config: Dict[str, Any]) -> "pb.SceneConfig":
    unknown = [k for k in config if k not in SCENE_KEYS]
    if unknown:
        raise invalid(unknown[0], "unknown scene option (known: %s)" % ", ".join(SCENE_KEYS))
    c = pb.SceneConfig()
    if config.get("tf") is not None:
        c.tf.CopyFrom(_tf_message(config["tf"]))
    for key, (field, kind) in _CAMERA_KEYS.items():
        if config.get(key) is not None:
            setattr(c.camera, field, _typed(config[key], key, kind))
    for key, kind in _METRIC_KEYS.items():
        if config.get(key) is not None:
            setattr(c.metric, key, _typed(config[key], key, kind))
    for key in ("count", "colour", "estimator", "nan_policy", "sampling"):
        if config.get(key) is not None:
            setattr(c.metric, key, _enum(key, config[key]))
    if config.get("fixed_range") is not None:
        try:
            lo, hi = config["fixed_range"]
        except (TypeError, ValueError):
            raise invalid("fixed_range", "expected (lo, hi), got %r" % (config["fixed_range"],)) from None
        c.metric.fixed_range.lo = number(lo, "fixed_range")
        c.metric.fixed_range.hi = number(hi, "fixed_range")
    if config.get("empty_space_skipping") is not None:
        c.metric.disable_empty_space_skipping = not boolean(config["empty_space_skipping"], "empty_space_skipping")
    c.optimiser.CopyFrom(_optimiser_message(config))
    if config.get("history_size") is not None:
        c.history_size = integer(config["history_size"], "history_size")
    if config.get("auto_best_view") is not None:  # the older spelling: True is "always", False "never"
        c.auto_search = _AUTO_SEARCH["always" if boolean(config["auto_best_view"], "auto_best_view") else "never"]
    if config.get("auto_search") is not None:
        if config["auto_search"] not in _AUTO_SEARCH:
            raise invalid("auto_search", "expected watched, always or never, got %r" % (config["auto_search"],))
        c.auto_search = _AUTO_SEARCH[config["auto_search"]]
    st = c.steering
    if config.get("switch_margin") is not None:
        st.switch_margin.value = number(config["switch_margin"], "switch_margin")
    if config.get("max_turn_deg") is not None:
        st.max_turn_deg = number(config["max_turn_deg"], "max_turn_deg")
    if config.get("path_points") is not None:
        st.path_points = integer(config["path_points"], "path_points")
    if config.get("min_change") is not None:
        st.min_change = number(config["min_change"], "min_change")
    return c


def _optimiser_dict(o: "pb.OptimiserOptions") -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for key in _OPTIMISER_KEYS:
        if o.HasField(key):
            out[key] = getattr(o, key).value
    out["objective"] = _enum_name("objective", o.objective) or "maximize"
    return out


def _config_dict(c: "pb.SceneConfig") -> Dict[str, Any]:
    m = c.metric
    out: Dict[str, Any] = {
        "tf": {"points": [{"x": p.x, "rgba": list(p.rgba)} for p in c.tf.points],
               "table_size": c.tf.table_size, "density": c.tf.density},
        "width": c.camera.width, "height": c.camera.height, "fov_y_deg": c.camera.fov_y_deg,
        "distance": c.camera.distance,
        "value_bins": m.value_bins, "colour_levels": m.colour_levels, "step_factor": m.step_factor, "ert": m.ert,
        "count": _enum_name("count", m.count), "colour": _enum_name("colour", m.colour),
        "estimator": _enum_name("estimator", m.estimator),
        "fixed_range": (m.fixed_range.lo, m.fixed_range.hi) if m.HasField("fixed_range") else None,
        "nan_policy": _enum_name("nan_policy", m.nan_policy), "sampling": _enum_name("sampling", m.sampling),
        "empty_space_skipping": not m.disable_empty_space_skipping,
    }
    out.update(_optimiser_dict(c.optimiser))
    out["history_size"] = c.history_size
    names = {v: k for k, v in _AUTO_SEARCH.items()}
    out["auto_search"] = "never" if c.disable_auto_best_view else names.get(c.auto_search, "watched")
    out["auto_best_view"] = out["auto_search"] == "always"
    st = c.steering
    out["switch_margin"] = st.switch_margin.value if st.HasField("switch_margin") else 0.01
    out["max_turn_deg"] = st.max_turn_deg
    out["path_points"] = st.path_points
    out["min_change"] = st.min_change
    return out


# ------------------------------------------------------------ replies


def _has(msg: Any, field: str) -> bool:
    return field in msg.DESCRIPTOR.fields_by_name and msg.HasField(field)


def _vec(v: Any) -> Tuple[float, float, float]:
    return (v.x, v.y, v.z)


def _camera(msg: Any) -> Dict[str, Any]:
    """The camera terms (world coordinates) where the server fills them."""
    if not _has(msg, "camera"):
        return {}
    cam = msg.camera
    return {"eye": _vec(cam.eye), "focal_point": _vec(cam.focal_point), "view_up": _vec(cam.view_up),
            "view_angle_deg": cam.view_angle_deg}


def _view(v: "pb.ViewMetrics", step: Optional[int]) -> View:
    return View(theta=v.pose.theta, phi=v.pose.phi, mi_bits=v.mi_bits, step=step, mi_plugin_bits=v.mi_plugin_bits,
                h_x_bits=v.h_x_bits, h_y_bits=v.h_y_bits, h_xy_bits=v.h_xy_bits, samples=v.samples,
                occupied_cells=v.occupied_cells, samples_marched=v.samples_marched,
                samples_skipped=v.samples_skipped, empty=v.empty, elapsed_ms=v.elapsed_ms, **_camera(v))


def _move(m: Any) -> Move:
    return Move(warm=m.warm, moved_deg=m.moved_deg, switched_basin=m.switched_basin, turn_limited=m.turn_limited,
                searched=m.searched, reason=m.reason, local_mi_bits=m.local_mi_bits,
                global_mi_bits=m.global_mi_bits, range_bits=m.range_bits,
                previous=(m.previous.theta, m.previous.phi) if m.warm else None,
                path=[(p.theta, p.phi) for p in m.path])


def _steering(s: Any, scene: str) -> SteeringPose:
    return SteeringPose(theta=s.pose.theta, phi=s.pose.phi, mi_bits=s.mi_bits, step=s.step, scene=scene,
                        evaluations=s.evaluations, converged=s.converged, elapsed_ms=s.elapsed_ms,
                        unix_ms=s.unix_ms, move=_move(s.move) if _has(s, "move") else None, **_camera(s))


def _timestep(t: "pb.TimestepInfo") -> TimestepInfo:
    return TimestepInfo(step=t.step, dims=(t.nx, t.ny, t.nz), spacing=(t.sx, t.sy, t.sz),
                        dtype=DTYPE_NAMES.get(pb.DataType.Name(t.dtype), pb.DataType.Name(t.dtype)),
                        bytes=t.bytes, value_min=t.value_min, value_max=t.value_max, nan_nodes=t.nan_nodes,
                        device_bytes=t.device_bytes, received_unix_ms=t.received_unix_ms,
                        origin=_vec(t.origin) if _has(t, "origin") else None)


def _scene(s: "pb.Scene") -> SceneInfo:
    return SceneInfo(name=s.name, config=_config_dict(s.config), has_timestep=s.has_timestep,
                     current=_timestep(s.current) if s.has_timestep else None,
                     history=[_steering(h, s.name) for h in s.history], engine=s.engine,
                     created_unix_ms=s.created_unix_ms)


def _to_dict(msg: Any) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for f in msg.DESCRIPTOR.fields:
        v = getattr(msg, f.name)
        if f.message_type is not None and f.label != f.LABEL_REPEATED:
            v = _to_dict(v)
        elif f.label == f.LABEL_REPEATED:
            v = [_to_dict(x) if f.message_type is not None else x for x in v]
        out[f.name] = v
    return out


def _health_modules():
    """grpcio's own health stubs (grpcio-health-checking) when installed,
    else the ones generated into vopt._proto at build time."""
    try:
        from grpc_health.v1 import health_pb2, health_pb2_grpc  # type: ignore
    except ImportError:
        from ._proto import health_pb2, health_pb2_grpc  # type: ignore
    return health_pb2, health_pb2_grpc


# ------------------------------------------------------------ the client


class Watch(Iterator[SteeringPose]):
    """The steering poses of one scene as they come (``Client.watch``).
    Iterate it; ``cancel()`` (or leaving a ``with`` block) ends it, after
    which iteration stops. The stream also ends when the scene is deleted or
    the server drains; other failures raise ``vopt.Error``."""

    def __init__(self, call: Any, scene: str) -> None:
        self._call = call
        self._scene = scene
        self._cancelled = False

    def __iter__(self) -> "Watch":
        return self

    def __next__(self) -> SteeringPose:
        try:
            msg = next(self._call)
        except grpc.RpcError as e:
            if self._cancelled and e.code() == grpc.StatusCode.CANCELLED:
                raise StopIteration from None
            raise from_rpc_error(e) from None
        return _steering(msg, self._scene)

    def cancel(self) -> None:
        """Ends the stream (safe from another thread, and more than once)."""
        self._cancelled = True
        self._call.cancel()

    def __enter__(self) -> "Watch":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.cancel()


def _pem(value: Any, param: str) -> bytes:
    """PEM bytes, or the contents of the PEM file a path names."""
    if isinstance(value, (bytes, bytearray)):
        return bytes(value)
    if isinstance(value, (str, os.PathLike)):
        try:
            with open(value, "rb") as f:
                return f.read()
        except OSError as e:
            raise invalid(param, "cannot read %s: %s" % (value, e)) from None
    raise invalid(param, "expected a PEM path or PEM bytes%s, got %r" % (" (or None, True)" if param == "tls" else "", value))


class Client(PushCalls):
    """A connection to a ``vopt-server``.

    ``address``: ``"HOST:PORT"`` or ``"unix:PATH"``; ``None``: ``$VOPT_SERVER``,
    else ``127.0.0.1:50051``. ``token``: the bearer token (``None``: the
    contents of ``token_file``, else ``$VOPT_TOKEN``, else none). ``tls``:
    ``None``/``False`` plaintext, ``True`` TLS with the system's roots, a
    path (str) to the server's root certificate (PEM), or the PEM bytes.
    ``tls_cert``, ``tls_key``: this client's certificate chain and private
    key (each a PEM path or PEM bytes; both or neither; they need ``tls``),
    for a server started with ``--tls-client-ca`` (mutual TLS).

    ``timeout`` is the deadline in seconds of every call but pushes
    (``push_timeout``) and watches (none). Calls that change nothing
    (``get_scene``, ``scenes``, ``evaluate``, ``best_view``, ``map``,
    ``render``, ``stats``, ``health``) are retried on UNAVAILABLE
    ``retries`` times with exponential backoff from ``backoff`` seconds; a
    broken push resumes from what the server holds, up to ``push_resumes``
    times (docs/service.md "Resumable pushes"); ``create_scene``,
    ``update_scene`` and ``delete_scene`` are never retried. Pushes are sent
    in chunks of ``chunk_bytes`` (at most 4 MiB, the server's limit) with
    the CRC-32C the server checks.
    """

    def __init__(self, address: Optional[str] = None, token: Optional[str] = None,
                 tls: Union[None, bool, str, bytes] = None, *, token_file: Optional[str] = None,
                 tls_cert: Union[None, str, bytes] = None, tls_key: Union[None, str, bytes] = None,
                 timeout: float = 60.0, push_timeout: float = 600.0, chunk_bytes: int = MAX_CHUNK_BYTES,
                 retries: int = 3, backoff: float = 0.1, push_resumes: int = 3) -> None:
        address = address or os.environ.get("VOPT_SERVER") or DEFAULT_ADDRESS
        self.address = _name(address, "address")
        if token is None and token_file is not None:
            try:
                with open(token_file) as f:
                    token = f.read().rstrip()
            except OSError as e:
                raise invalid("token_file", "cannot read %s: %s" % (token_file, e)) from None
        if token is None:
            token = os.environ.get("VOPT_TOKEN") or None
        if token is not None and not isinstance(token, str):
            raise invalid("token", "expected a string, got %r" % (token,))
        self.chunk_bytes = integer(chunk_bytes, "chunk_bytes", 1, MAX_CHUNK_BYTES)
        self.timeout = number(timeout, "timeout")
        self.push_timeout = number(push_timeout, "push_timeout")
        self.retries = integer(retries, "retries", 0)
        self.backoff = number(backoff, "backoff")
        self.push_resumes = integer(push_resumes, "push_resumes", 0)
        self._metadata = [("authorization", "Bearer " + token)] if token else []
        options = [("grpc.max_receive_message_length", 1 << 30), ("grpc.max_send_message_length", 64 << 20)]
        if (tls_cert is None) != (tls_key is None):
            raise invalid("tls_cert" if tls_cert is None else "tls_key",
                          "a client certificate needs both tls_cert and tls_key")
        if tls is None or tls is False:
            if tls_cert is not None:
                raise invalid("tls_cert", "a client certificate needs TLS: give tls (the server's root certificate)")
            self._channel = grpc.insecure_channel(self.address, options=options)
        else:
            root = None if tls is True else _pem(tls, "tls")
            cert = None if tls_cert is None else _pem(tls_cert, "tls_cert")
            key = None if tls_key is None else _pem(tls_key, "tls_key")
            creds = grpc.ssl_channel_credentials(root_certificates=root, private_key=key, certificate_chain=cert)
            self._channel = grpc.secure_channel(self.address, creds, options=options)
        self._stub = pbg.ViewOptimiserStub(self._channel)

    # -------------------------------------------------------- plumbing

    def close(self) -> None:
        """Closes the channel (watches end)."""
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return "vopt.Client(%r)" % self.address

    def _call(self, method: Callable[..., Any], request: Any, timeout: Optional[float], retry: bool) -> Any:
        delay = self.backoff
        attempts = self.retries + 1 if retry else 1
        for attempt in range(attempts):
            try:
                return method(request, metadata=self._metadata,
                              timeout=self.timeout if timeout is None else timeout)
            except grpc.RpcError as e:
                if effective_code(e) == grpc.StatusCode.UNAVAILABLE and attempt + 1 < attempts:
                    time.sleep(delay)
                    delay *= 2
                    continue
                raise from_rpc_error(e) from None
        raise AssertionError("unreachable")

    # -------------------------------------------------------- scenes

    def create_scene(self, name: str, **config: Any) -> SceneInfo:
        """Creates a scene and returns it with its resolved configuration.

        Keywords (each optional; unset: docs/spec.md's default):
        ``tf`` (a dict in the project's TF JSON form, a list of
        ``(x, r, g, b, a)`` points, or a path to a TF JSON file),
        ``width``, ``height``, ``fov_y_deg``, ``distance`` (bounding radii),
        ``value_bins``, ``colour_levels``, ``step_factor``, ``ert``,
        ``count`` ('visible' | 'all'), ``colour`` ('composite' | 'sample'),
        ``estimator`` ('miller_madow' | 'plugin'), ``fixed_range`` ((lo, hi)),
        ``nan_policy`` ('reject' | 'empty'), ``sampling`` ('exact' | 'fast'),
        ``empty_space_skipping`` (bool), the optimiser defaults
        ``coarse_views``, ``starts``, ``max_evals``, ``tol_deg``,
        ``initial_step_deg``, ``speculate``, ``objective`` ('maximize' |
        'minimize'), ``history_size``, ``auto_search`` (when the server
        searches after a push and streams the pose to watchers: 'watched',
        the default, while a watch is open; 'always'; 'never';
        ``auto_best_view=True``/``False`` is 'always'/'never'), and the
        steering options ``switch_margin`` (default 0.01 of the MI range),
        ``max_turn_deg``, ``path_points`` and ``min_change``. An unknown keyword
        raises ``InvalidArgument`` naming it. Raises ``AlreadyExists`` if the
        name is taken."""
        req = pb.CreateSceneRequest(name=_name(name, "name"), config=_scene_config(config))
        return _scene(self._call(self._stub.CreateScene, req, None, retry=False))

    def update_scene(self, name: str, **config: Any) -> SceneInfo:
        """Replaces a scene's configuration (the keywords of ``create_scene``;
        every keyword left out takes the default again: this is not a merge).
        The resident timestep stays."""
        req = pb.UpdateSceneRequest(name=_name(name, "name"), config=_scene_config(config))
        return _scene(self._call(self._stub.UpdateScene, req, None, retry=False))

    def delete_scene(self, name: str) -> None:
        """Deletes a scene (its watch streams end). Raises ``NotFound`` if unknown."""
        self._call(self._stub.DeleteScene, pb.DeleteSceneRequest(name=_name(name, "name")), None, retry=False)

    def get_scene(self, name: str) -> SceneInfo:
        """One scene: configuration, current timestep, result history."""
        return _scene(self._call(self._stub.GetScene, pb.GetSceneRequest(name=_name(name, "name")), None, retry=True))

    def scenes(self) -> List[SceneInfo]:
        """Every scene on the server."""
        return [_scene(s) for s in self._call(self._stub.ListScenes, pb.ListScenesRequest(), None, retry=True).scenes]

    # -------------------------------------------------------- queries

    def evaluate(self, scene: str, poses: Union[PoseLike, Iterable[PoseLike], np.ndarray], *,
                 timeout: Optional[float] = None) -> Evaluation:
        """The metric of one or more poses on the scene's current timestep.

        ``poses``: a ``Pose``, a ``(theta, phi)`` pair (radians), a dict, a
        list of those, or an ``(n, 2)`` array. Returns an ``Evaluation``: a
        float64 numpy array of MI in bits, shape ``(n,)``, with ``views``
        (every term of each) and ``step``. Raises ``FailedPrecondition``
        before the scene's first timestep."""
        items = pose_list(poses)
        if not items:
            raise invalid("poses", "at least one pose needed")
        req = pb.EvaluateViewRequest(scene=_name(scene, "scene"), poses=[pb.Pose(theta=t, phi=p) for t, p in items])
        r = self._call(self._stub.EvaluateView, req, timeout, retry=True)
        views = [_view(v, r.step) for v in r.views]
        return Evaluation(np.array([v.mi_bits for v in views], dtype=np.float64), views=views, step=r.step,
                          engine=r.engine, engine_ms=r.engine_ms, server_ms=r.server_ms)

    def best_view(self, scene: str, *, coarse_views: Optional[int] = None, starts: Optional[int] = None,
                  max_evals: Optional[int] = None, tol_deg: Optional[float] = None,
                  initial_step_deg: Optional[float] = None, speculate: Optional[bool] = None,
                  objective: Optional[str] = None, seeds: Iterable[PoseLike] = (), warm_start: bool = True,
                  include_views: bool = True, reference: bool = False, reference_views: int = 0,
                  setting_error: bool = False, setting_size: Tuple[int, int] = (1024, 1024),
                  setting_step: float = 0.25, timeout: Optional[float] = None) -> BestView:
        """The server's best-view search (Nelder-Mead after a coarse scan) on
        the current timestep; returns a ``BestView`` (a ``Pose``: ``theta``,
        ``phi`` in radians, ``mi_bits``, ``step``, the camera terms, and the
        search's facts).

        The optimiser options set here replace the scene's for this call,
        one by one (unset: the scene's; ``effective_options`` says what ran):
        ``coarse_views``, ``starts``, ``max_evals`` (Nelder-Mead evaluations
        after the scan), ``tol_deg``, ``initial_step_deg``, ``speculate``,
        ``objective``. ``seeds``: extra starting poses. ``warm_start``: seed
        with the scene's previous best. ``include_views``: return every
        evaluation. ``reference``: also run the dense reference scan and
        fill ``regret``. ``setting_error`` (with ``reference``): the same
        scan again at ``setting_size`` (width, height) and ray step
        ``setting_step``, and the returned pose under it, in
        ``setting_error``."""
        if boolean(setting_error, "setting_error") and not reference:
            raise invalid("setting_error", "needs reference=True: it is measured with the reference scan")
        sw, sh = (integer(setting_size[0], "setting_size[0]", 1), integer(setting_size[1], "setting_size[1]", 1)) \
            if setting_error else (0, 0)
        opts = {"coarse_views": coarse_views, "starts": starts, "max_evals": max_evals, "tol_deg": tol_deg,
                "initial_step_deg": initial_step_deg, "speculate": speculate, "objective": objective}
        req = pb.BestViewRequest(scene=_name(scene, "scene"), optimiser=_optimiser_message(opts),
                                 seeds=[pb.Pose(theta=t, phi=p) for t, p in pose_list(list(seeds), "seeds")],
                                 no_warm_start=not boolean(warm_start, "warm_start"),
                                 omit_views=not boolean(include_views, "include_views"),
                                 reference=boolean(reference, "reference"),
                                 reference_views=integer(reference_views, "reference_views", 0),
                                 setting_width=sw, setting_height=sh,
                                 setting_step_factor=number(setting_step, "setting_step") if setting_error else 0.0)
        r = self._call(self._stub.BestView, req, timeout, retry=True)
        best = _view(r.best, r.step)
        def regret_of(g):
            return Regret(regret_bits=g.regret_bits, regret_fraction=g.regret_fraction, angle_deg=g.angle_deg,
                          reference_theta=g.reference_pose.theta, reference_phi=g.reference_pose.phi,
                          reference_mi_bits=g.reference_mi_bits, reference_min_bits=g.min_bits,
                          reference_max_bits=g.max_bits, reference_evaluations=g.reference_evaluations,
                          returned_mi_bits=g.returned_mi_bits)
        regret = regret_of(r.regret) if r.HasField("regret") else None
        setting = regret_of(r.setting_error) if r.HasField("setting_error") else None
        return BestView(theta=r.pose.theta, phi=r.pose.phi, mi_bits=best.mi_bits, step=r.step, eye=best.eye,
                        focal_point=best.focal_point, view_up=best.view_up, view_angle_deg=best.view_angle_deg,
                        best=best, evaluations=r.evaluations, scan_evaluations=r.scan_evaluations, launches=r.launches,
                        starts=r.starts,
                        converged=r.converged, warm_started=r.warm_started,
                        views=[_view(v, r.step) for v in r.views], regret=regret, setting_error=setting,
                        effective_options=_optimiser_dict(r.effective_options), engine=r.engine,
                        engine_ms=r.engine_ms, server_ms=r.server_ms,
                        move=_move(r.move) if _has(r, "move") else None)

    def map(self, scene: str, grid: Tuple[int, int] = (36, 36), *, fibonacci: Optional[int] = None,
            timeout: Optional[float] = None) -> ViewMap:
        """MI over a view set of the sphere, as a ``ViewMap`` (a float64 numpy array).

        ``grid=(n_theta, n_phi)`` (default 36 x 36): shape ``(n_phi, n_theta)``,
        ``m[i, j]`` the view ``(m.theta[j], m.phi[i])``: rows are pitch from
        -pi/2 up, columns yaw from -pi, at cell centres. ``fibonacci=n``
        instead: shape ``(n,)``, ``m.theta``/``m.phi`` alike."""
        req = pb.MapViewsRequest(scene=_name(scene, "scene"))
        if fibonacci is not None:
            req.fibonacci = integer(fibonacci, "fibonacci", 1)
        else:
            try:
                n_theta, n_phi = grid
            except (TypeError, ValueError):
                raise invalid("grid", "expected (n_theta, n_phi), got %r" % (grid,)) from None
            req.grid.n_theta = integer(n_theta, "grid", 1)
            req.grid.n_phi = integer(n_phi, "grid", 1)
        r = self._call(self._stub.MapViews, req, timeout, retry=True)
        views = [_view(v, r.step) for v in r.views]
        mi = np.array([v.mi_bits for v in views], dtype=np.float64)
        theta = np.array([v.theta for v in views], dtype=np.float64)
        phi = np.array([v.phi for v in views], dtype=np.float64)
        if fibonacci is None:
            shape = (req.grid.n_phi, req.grid.n_theta)
            if mi.size != shape[0] * shape[1]:
                raise Error("INTERNAL", "MapViews returned %d views for a %dx%d grid" % (mi.size, shape[1], shape[0]))
            mi = mi.reshape(shape)
            theta = theta.reshape(shape)[0].copy()
            phi = phi.reshape(shape)[:, 0].copy()
        return ViewMap(mi, theta=theta, phi=phi, views=views,
                       best=views[r.best_index] if 0 <= r.best_index < len(views) else None,
                       worst=views[r.worst_index] if 0 <= r.worst_index < len(views) else None,
                       set_name=r.set_name, label=r.label, step=r.step, engine=r.engine, engine_ms=r.engine_ms,
                       server_ms=r.server_ms)

    def render(self, scene: str, pose: Optional[PoseLike] = None, *, width: int = 0, height: int = 0,
               best: bool = False, timeout: Optional[float] = None) -> Image:
        """Renders a pose (or, with ``best=True``, the scene's latest best
        pose) and returns an ``Image``: an ``(height, width, 4)`` uint8 RGBA
        numpy array, row 0 at the top, with ``.png`` (the PNG bytes),
        ``.pose`` and ``.step``. ``width``/``height`` 0: the scene's."""
        req = pb.RenderViewRequest(scene=_name(scene, "scene"), width=integer(width, "width"),
                                   height=integer(height, "height"), use_best_pose=boolean(best, "best"))
        if pose is not None:
            (t, p), = pose_list(pose, "pose")
            req.pose.theta, req.pose.phi = t, p
        elif not best:
            raise invalid("pose", "a pose is needed unless best=True")
        r = self._call(self._stub.RenderView, req, timeout, retry=True)
        rgba = decode_png(r.png)
        if rgba.shape[:2] != (r.height, r.width):
            raise Error("INTERNAL", "PNG is %dx%d, the reply says %dx%d" % (rgba.shape[1], rgba.shape[0],
                                                                         r.width, r.height))
        return Image(rgba, png=bytes(r.png), step=r.step, engine_ms=r.engine_ms,
                     pose=Pose(theta=r.pose.theta, phi=r.pose.phi, step=r.step, **_camera(r)))

    def watch(self, scene: str, *, latest: bool = False) -> Watch:
        """An iterator of ``SteeringPose``: one each time a timestep of
        ``scene`` lands and the server's search for it ends (``latest``:
        first the newest known one). No deadline; ``cancel()`` it or use it
        in a ``with`` block. An unknown scene raises ``NotFound`` on the
        first ``next()``."""
        req = pb.WatchBestViewRequest(scene=_name(scene, "scene"), send_latest=boolean(latest, "latest"))
        return Watch(self._stub.WatchBestView(req, metadata=self._metadata), scene)

    # -------------------------------------------------------- operations

    def stats(self, *, timeout: Optional[float] = None) -> Dict[str, Any]:
        """The server's counters (GetStats) as a dict with the proto's field names."""
        return _to_dict(self._call(self._stub.GetStats, pb.GetStatsRequest(), timeout, retry=True))

    def health(self, service: str = "", *, timeout: Optional[float] = None) -> str:
        """grpc.health.v1 Check: ``"SERVING"``, ``"NOT_SERVING"``, ... (needs no token)."""
        health_pb2, health_pb2_grpc = _health_modules()
        stub = health_pb2_grpc.HealthStub(self._channel)
        r = self._call(stub.Check, health_pb2.HealthCheckRequest(service=service), timeout, retry=True)
        return health_pb2.HealthCheckResponse.ServingStatus.Name(r.status)
