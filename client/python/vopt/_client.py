"""vopt.Client: the service's calls over grpcio, with chunking, CRC-32C,
deadlines and retries inside."""
from __future__ import annotations

import os
import time
import warnings
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Tuple, Union

import grpc
import numpy as np

from ._errors import AlreadyExists, Error, NotFound, effective_code, from_rpc_error, invalid
from ._messages import (_camera, _flat_message, _has, _margin, _move, _optimiser_dict, _optimiser_message, _scene,
                        _scene_config, _steering, _tf_message, _to_dict, _view)
from ._png import decode_png
from ._proto import view_optimiser_pb2 as pb
from ._proto import view_optimiser_pb2_grpc as pbg
from ._push import PushCalls
from ._types import BestView, Evaluation, Image, Pose, Regret, SceneInfo, SteeringPose, ViewMap, pose_list
from ._volume import boolean, integer, name as _name, number
from ._warnings import FlatLandscapeWarning, SceneConfigWarning

DEFAULT_ADDRESS = "127.0.0.1:50051"
MAX_CHUNK_BYTES = 4 << 20  # the server's limit per PushTimestep chunk

PoseLike = Union[Pose, Tuple[float, float], Dict[str, float]]

def _health_modules():
    """grpcio's own health stubs (grpcio-health-checking) when installed,
    else the ones generated into vopt._proto at build time."""
    try:
        from grpc_health.v1 import health_pb2, health_pb2_grpc  # type: ignore
    except ImportError:
        from ._proto import health_pb2, health_pb2_grpc  # type: ignore
    return health_pb2, health_pb2_grpc


def _flat(best: Any, views: List[Any], move: Any, effective: Any) -> bool:
    """Whether a search's landscape is flat: the MI range of the views it
    saw is 0 (a warm move's range_bits, else the views returned), or, with
    neither at hand, the maximum it found is 0 bits or sees no visible
    sample (so every view does)."""
    if move is not None and move.warm and move.searched:
        return move.range_bits == 0.0
    if views:
        mis = [v.mi_bits for v in views]
        return max(mis) == min(mis)
    maximize = _optimiser_dict(effective).get("objective", "maximize") == "maximize"
    return bool(maximize and (best.empty or best.mi_bits == 0.0))


def _same_tf(asked: Any, held: Dict[str, Any]) -> bool:
    a = _tf_message(asked)
    points = [(p.x, list(p.rgba)) for p in a.points]
    held_points = [(p["x"], list(p["rgba"])) for p in held.get("points", [])]
    return (points == held_points and (a.table_size or 256) == (held.get("table_size") or 256)
            and (a.density or 1.0) == (held.get("density") or 1.0))


def _config_differences(asked: Dict[str, Any], held: Dict[str, Any]) -> List[str]:
    """The keywords of ``asked`` whose value differs from the resolved
    configuration ``held`` (as "key=held (asked value)"), compared on the
    wire's encoding (so 'Nearest' and 'nearest' agree)."""
    out = []
    asked = dict(asked)
    if "auto_best_view" in asked and "auto_search" not in asked and asked["auto_best_view"] is not None:
        asked["auto_search"] = "always" if asked.pop("auto_best_view") else "never"
    for key, value in asked.items():
        if value is None or key == "auto_best_view" or (key == "estimator" and value == "auto"):
            continue  # None: the default, whatever the scene holds; "auto": resolved by the server
        if key == "tf":
            same = _same_tf(value, held.get("tf") or {})
        else:
            same = (_scene_config({key: value}).SerializeToString(deterministic=True) ==
                    _scene_config({key: held.get(key)}).SerializeToString(deterministic=True)) \
                if held.get(key) is not None else False
        if not same:
            out.append("%s=%r (asked %r)" % (key, "<its own>" if key == "tf" else held.get(key), value))
    return out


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
        pose = _steering(msg, self._scene)
        if pose.flat_landscape:
            warnings.warn(_flat_message(self._scene, pose.step, "every view its search evaluated scored the same",
                                        pose.mi_bits), FlatLandscapeWarning, stacklevel=2)
        return pose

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

    def create_scene(self, name: str, *, exist_ok: bool = False, **config: Any) -> SceneInfo:
        """Creates a scene and returns it with its resolved configuration.

        ``exist_ok=True``: a scene of that name already on the server is
        returned as it is (get-or-create, so a script can run twice); where
        its configuration differs from the keywords given, a
        ``SceneConfigWarning`` names the keys (``update_scene`` changes it).

        Keywords (each optional; unset: docs/spec.md's default):
        ``tf`` (a dict in the project's TF JSON form, a list of
        ``(x, r, g, b, a)`` points, or a path to a TF JSON file),
        ``width``, ``height``, ``fov_y_deg``, ``distance`` (bounding radii),
        ``value_bins``, ``colour_levels``, ``step_factor``, ``ert``,
        ``count`` ('visible' | 'all'), ``colour`` ('composite' | 'sample'),
        ``estimator`` ('auto', the default: 'miller_madow' under nearest
        binning, 'plugin' under linear | 'miller_madow' | 'plugin'; the
        resolved configuration names the one in effect), ``fixed_range``
        ((lo, hi)), ``nan_policy`` ('reject' | 'empty'), ``sampling``
        ('exact' | 'fast'), ``binning`` ('linear', the default, | 'nearest'),
        ``sample_offset`` ('r2', the default, | 'centre'),
        ``empty_space_skipping`` (bool), the optimiser defaults
        ``coarse_views``, ``starts``, ``max_evals``, ``tol_deg``,
        ``initial_step_deg``, ``speculate``, ``objective`` ('maximize' |
        'minimize'), ``metric`` (what a view's score, ``mi_bits``, measures:
        'data_colour_mi', the default, | 'viewpoint_entropy' |
        'depth_entropy' | 'data_entropy' | 'dds' | 'vmi'; docs/spec.md §5
        "Other metrics"), ``pose_budget_ms`` (a latency budget for every search
        of the scene; 0, the default: none), ``history_size``,
        ``auto_search`` (when the server
        searches after a push and streams the pose to watchers: 'watched',
        the default, while a watch is open; 'always'; 'never';
        ``auto_best_view=True``/``False`` is 'always'/'never'),
        ``auto_budget_ms`` (the automatic search's budget when
        ``pose_budget_ms`` is 0: default 500 ms, a pose a second on the CPU;
        0: none), and the
        steering options ``switch_margin`` (default 0.01 of the MI range),
        ``max_turn_deg``, ``path_points`` and ``min_change``. An unknown keyword
        raises ``InvalidArgument`` naming it. Raises ``AlreadyExists`` if the
        name is taken (unless ``exist_ok``)."""
        req = pb.CreateSceneRequest(name=_name(name, "name"), config=_scene_config(config))
        if not boolean(exist_ok, "exist_ok"):
            return _scene(self._call(self._stub.CreateScene, req, None, retry=False))
        for _ in range(3):  # a scene deleted between the two calls is created again
            try:
                return _scene(self._call(self._stub.CreateScene, req, None, retry=False))
            except AlreadyExists:
                pass
            try:
                info = self.get_scene(name)
            except NotFound:
                continue
            differ = _config_differences(config, info.config)
            if differ:
                warnings.warn("scene %r already exists and is kept as it is (exist_ok=True), with %s; "
                              "update_scene(%r, ...) changes it" % (name, "; ".join(differ), name),
                              SceneConfigWarning, stacklevel=2)
            return info
        raise Error("ABORTED", "scene %r: created and deleted by someone else three times over" % name)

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
                 degrees: bool = False, timeout: Optional[float] = None) -> Evaluation:
        """The metric of one or more poses on the scene's current timestep.

        ``poses``: a ``Pose``, a ``(theta, phi)`` pair (radians), a dict, a
        list of those, or an ``(n, 2)`` array; ``degrees=True``: the numbers
        are degrees (radians otherwise: ``|theta| > 2*pi`` or ``|phi| > pi/2``
        then gives an ``AngleUnitWarning``). Returns an ``Evaluation``: a
        float64 numpy array of MI in bits, shape ``(n,)``, with ``views``
        (every term of each) and ``step``. Raises ``FailedPrecondition``
        before the scene's first timestep."""
        items = pose_list(poses, degrees=degrees, call="evaluate")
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
                  objective: Optional[str] = None, metric: Optional[str] = None,
                  pose_budget_ms: Optional[float] = None,
                  top: Optional[int] = None, min_separation_deg: Optional[float] = None,
                  seeds: Iterable[PoseLike] = (), warm_start: bool = True,
                  include_views: bool = True, reference: bool = False, reference_views: int = 0,
                  setting_error: bool = False, setting_size: Tuple[int, int] = (1024, 1024),
                  setting_step: float = 0.25, degrees: bool = False, timeout: Optional[float] = None) -> BestView:
        """The server's best-view search (Nelder-Mead after a coarse scan) on
        the current timestep; returns a ``BestView`` (a ``Pose``: ``theta``,
        ``phi`` in radians, ``mi_bits``, ``step``, the camera terms, and the
        search's facts).

        The optimiser options set here replace the scene's for this call,
        one by one (unset: the scene's; ``effective_options`` says what ran):
        ``coarse_views``, ``starts``, ``max_evals`` (Nelder-Mead evaluations
        after the scan), ``tol_deg``, ``initial_step_deg``, ``speculate``,
        ``objective``, ``metric`` (what ``mi_bits`` measures, as
        ``create_scene``'s), ``pose_budget_ms`` (a latency budget: the best view
        so far once it is spent, with ``budget_limited`` True; 0: none),
        ``top`` and ``min_separation_deg`` (best-N: ``top_views`` holds the
        search's answer and then each run's best view at least that many
        degrees from every view taken, up to ``top``; docs/spec.md §6).
        ``seeds``: extra starting poses. ``warm_start``: seed
        with the scene's previous best. ``include_views``: return every
        evaluation. ``reference``: also run the dense reference scan and
        fill ``regret``. ``setting_error`` (with ``reference``): the same
        scan again at ``setting_size`` (width, height) and ray step
        ``setting_step``, and the returned pose under it, in
        ``setting_error``. How sure the answer is (docs/spec.md §6):
        ``noise_bits`` and ``margin_bits`` (``None`` when the search
        evaluated no view a basin separation away). ``degrees=True``: the
        ``seeds`` are in degrees (the answer is radians, as always;
        ``theta_deg``/``phi_deg`` give degrees). ``flat_landscape``: every view the
        search evaluated scored the same MI, so the pose is arbitrary (a
        ``FlatLandscapeWarning`` says so too)."""
        if boolean(setting_error, "setting_error") and not reference:
            raise invalid("setting_error", "needs reference=True: it is measured with the reference scan")
        sw, sh = (integer(setting_size[0], "setting_size[0]", 1), integer(setting_size[1], "setting_size[1]", 1)) \
            if setting_error else (0, 0)
        opts = {"coarse_views": coarse_views, "starts": starts, "max_evals": max_evals, "tol_deg": tol_deg,
                "initial_step_deg": initial_step_deg, "speculate": speculate, "objective": objective, "metric": metric,
                "pose_budget_ms": pose_budget_ms, "top": top, "min_separation_deg": min_separation_deg}
        req = pb.BestViewRequest(scene=_name(scene, "scene"), optimiser=_optimiser_message(opts),
                                 seeds=[pb.Pose(theta=t, phi=p) for t, p in
                                        pose_list(list(seeds), "seeds", degrees=degrees, call="best_view")],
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
        move = _move(r.move) if _has(r, "move") else None
        views = [_view(v, r.step) for v in r.views]
        flat = _flat(best, views, move, r.effective_options)
        if flat:
            warnings.warn(_flat_message(scene, r.step, "every view the search evaluated scored the same",
                                        best.mi_bits, best.empty),
                          FlatLandscapeWarning, stacklevel=2)
        return BestView(theta=r.pose.theta, phi=r.pose.phi, mi_bits=best.mi_bits, step=r.step, eye=best.eye,
                        focal_point=best.focal_point, view_up=best.view_up, view_angle_deg=best.view_angle_deg,
                        best=best, evaluations=r.evaluations, scan_evaluations=r.scan_evaluations, launches=r.launches,
                        starts=r.starts,
                        converged=r.converged, warm_started=r.warm_started,
                        views=views, regret=regret, setting_error=setting,
                        effective_options=_optimiser_dict(r.effective_options), engine=r.engine,
                        engine_ms=r.engine_ms, server_ms=r.server_ms,
                        move=move, noise_bits=getattr(r, "noise_bits", 0.0), margin_bits=_margin(r), flat_landscape=flat,
                        budget_limited=getattr(r, "budget_limited", False),
                        top_views=[_view(v, r.step) for v in getattr(r, "top_views", [])])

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
        best = views[r.best_index] if 0 <= r.best_index < len(views) else None
        flat = bool(mi.size) and float(mi.max()) == float(mi.min())
        if flat:
            warnings.warn(_flat_message(scene, r.step, "all %d views of the map score the same" % mi.size,
                                        float(mi.reshape(-1)[0]), all(v.empty for v in views)),
                          FlatLandscapeWarning, stacklevel=2)
        return ViewMap(mi, theta=theta, phi=phi, views=views, best=best,
                       worst=views[r.worst_index] if 0 <= r.worst_index < len(views) else None,
                       set_name=r.set_name, label=r.label, step=r.step, engine=r.engine, engine_ms=r.engine_ms,
                       server_ms=r.server_ms, flat_landscape=flat)

    def render(self, scene: str, pose: Optional[PoseLike] = None, *, width: int = 0, height: int = 0,
               best: bool = False, degrees: bool = False, transparent: bool = False,
               timeout: Optional[float] = None) -> Image:
        """Renders a pose (or, with ``best=True``, the scene's latest best
        pose) and returns an ``Image``: an ``(height, width, 4)`` uint8 RGBA
        numpy array, row 0 at the top, with ``.png`` (the PNG bytes),
        ``.pose`` and ``.step``. ``width``/``height`` 0: the scene's.
        ``degrees=True``: ``pose`` is ``(theta, phi)`` in degrees (radians
        otherwise: ``|theta| > 2*pi`` or ``|phi| > pi/2`` then gives an
        ``AngleUnitWarning``). ``transparent=True``: alpha is the rays'
        accumulated opacity and the colour straight (docs/spec.md §3),
        instead of opaque over black."""
        req = pb.RenderViewRequest(scene=_name(scene, "scene"), width=integer(width, "width"),
                                   height=integer(height, "height"), use_best_pose=boolean(best, "best"),
                                   transparent=boolean(transparent, "transparent"))
        if pose is not None:
            items = pose_list(pose, "pose", degrees=degrees, call="render")
            if len(items) != 1:
                raise invalid("pose", "one pose needed, got %d" % len(items))
            (t, p), = items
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

    def watch(self, scene: str, *, latest: bool = False, rate_hz: float = 0.0) -> Watch:
        """An iterator of ``SteeringPose``: one each time a timestep of
        ``scene`` lands and the server's search for it ends (``latest``:
        first the newest known one). ``rate_hz`` > 0 (at most 120): a
        display track for a renderer that draws every frame: between two
        published poses, poses at that rate along the great circle
        (``interpolated`` True; the track ends on each published pose and
        lags the newest by one publication interval). No deadline;
        ``cancel()`` it or use it in a ``with`` block. An unknown scene
        raises ``NotFound`` on the first ``next()``."""
        rate = number(rate_hz, "rate_hz")
        if not 0.0 <= rate <= 120.0:
            raise invalid("rate_hz", "expected poses a second in [0, 120] (0: each published pose), got %r" % (rate_hz,))
        req = pb.WatchBestViewRequest(scene=_name(scene, "scene"), send_latest=boolean(latest, "latest"))
        if rate > 0:
            req.rate_hz = rate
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
