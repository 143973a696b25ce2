"""The results the client returns: poses with the CLI's JSON names as
attributes, and numpy arrays (with their metadata) for maps and renders."""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

Vec3 = Tuple[float, float, float]


def _asdict(obj: Any) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            v = _asdict(v)
        elif isinstance(v, list):
            v = [_asdict(x) if dataclasses.is_dataclass(x) else x for x in v]
        out[f.name] = v
    return out


@dataclass
class Pose:
    """A camera pose: yaw ``theta`` about +y and pitch ``phi`` from the
    xz-plane, in radians (canonical in results: theta in [-pi, pi), phi in
    [-pi/2, pi/2]). Results also fill ``mi_bits`` and ``step`` (the timestep
    it was computed on), and, where the server reports them, the camera terms
    for VTK/ParaView in world coordinates: ``eye`` (position),
    ``focal_point``, ``view_up`` (unit vector) and ``view_angle_deg`` (the
    vertical field of view); ``None`` where not reported."""

    theta: float
    phi: float
    mi_bits: Optional[float] = None
    step: Optional[int] = None
    eye: Optional[Vec3] = None
    focal_point: Optional[Vec3] = None
    view_up: Optional[Vec3] = None
    view_angle_deg: Optional[float] = None

    def to_dict(self) -> Dict[str, Any]:
        """The fields as a dict (the CLI's JSON names)."""
        return _asdict(self)

    @property
    def theta_deg(self) -> float:
        """``theta`` in degrees."""
        return math.degrees(self.theta)

    @property
    def phi_deg(self) -> float:
        """``phi`` in degrees."""
        return math.degrees(self.phi)

    def __iter__(self):  # theta, phi = pose
        yield self.theta
        yield self.phi


@dataclass
class View(Pose):
    """One evaluated pose (EvaluateView, BestView's path, MapViews): the
    metric's terms in bits, the sample counts and the time."""

    mi_plugin_bits: float = 0.0
    h_x_bits: float = 0.0
    h_y_bits: float = 0.0
    h_xy_bits: float = 0.0
    samples: int = 0
    occupied_cells: int = 0
    samples_marched: int = 0
    samples_skipped: int = 0
    empty: bool = False
    elapsed_ms: float = 0.0
    # docs/spec.md §5 "Other metrics": made when the metric in effect is not
    # data_colour_mi (0.0 otherwise), mi_bits then being that metric's value
    # and mi_plugin_bits still the data-colour MI. Entropies in bits of the
    # pixels' colours, lightness and depths; vmi_bits the divergence of what
    # the pixels show from what the rays meet; dds in [0, 1].
    viewpoint_entropy_bits: float = 0.0
    lightness_entropy_bits: float = 0.0
    depth_entropy_bits: float = 0.0
    vmi_bits: float = 0.0
    dds: float = 0.0


@dataclass
class Move:
    """How a steering pose moved from the previous one: ``moved_deg`` on the
    great circle, whether it ``switched_basin`` (and why: ``reason``),
    whether ``max_turn_deg`` held it back, whether it was ``searched`` at
    all (an identical or unchanged timestep keeps the pose), and ``path``:
    the scene's ``path_points`` poses (theta, phi) between the two."""

    warm: bool = False
    moved_deg: float = 0.0
    switched_basin: bool = False
    turn_limited: bool = False
    searched: bool = True
    reason: str = ""
    local_mi_bits: float = 0.0
    global_mi_bits: float = 0.0
    range_bits: float = 0.0
    previous: Optional[Tuple[float, float]] = None
    path: List[Tuple[float, float]] = field(default_factory=list)


@dataclass
class SteeringPose(Pose):
    """A step's best-view result: what ``watch`` yields and ``SceneInfo.history`` holds."""

    scene: str = ""
    evaluations: int = 0
    converged: bool = False
    elapsed_ms: float = 0.0
    unix_ms: int = 0
    move: Optional[Move] = None
    # How sure its search's answer is (docs/spec.md §6), as BestView's; 0.0
    # and None for a pose kept without a search.
    noise_bits: float = 0.0
    margin_bits: Optional[float] = None
    # The latency budget ran out (the scene's pose_budget_ms, else its
    # auto_budget_ms): the best view its search found in time.
    budget_limited: bool = False
    # A watch(rate_hz=...) track's pose between two published ones: pose and
    # camera interpolated, the rest the published pose's it moves towards.
    interpolated: bool = False
    # True when every view its search evaluated scored the same MI (the pose
    # is arbitrary: FlatLandscapeWarning); None when unknown (a pose kept
    # without a search, or a server that reports no move).
    flat_landscape: Optional[bool] = None


@dataclass
class Regret:
    """The returned pose against the server's dense reference scan."""

    regret_bits: float
    regret_fraction: float
    angle_deg: float
    reference_theta: float
    reference_phi: float
    reference_mi_bits: float
    reference_min_bits: float
    reference_max_bits: float
    reference_evaluations: int
    returned_mi_bits: float = 0.0  # the returned pose under the reference's configuration


@dataclass
class BestView(Pose):
    """``best_view``'s answer: the pose (with its MI and camera terms) and
    the search's facts. ``views`` is every evaluation in order (empty with
    ``include_views=False``); ``effective_options`` the optimiser options the
    search ran with."""

    best: Optional[View] = None
    evaluations: int = 0
    scan_evaluations: int = 0
    launches: int = 0  # engine calls (batches of views), the scan's included
    starts: int = 0
    converged: bool = False
    warm_started: bool = False
    views: List[View] = field(default_factory=list)
    regret: Optional[Regret] = None
    setting_error: Optional[Regret] = None  # with setting_error=True: against the finer configuration
    effective_options: Dict[str, Any] = field(default_factory=dict)
    engine: str = ""
    engine_ms: float = 0.0
    server_ms: float = 0.0
    move: Optional[Move] = None  # with warm start: how the steering pose moved
    # How sure the search's answer is (docs/spec.md §6 "How sure an answer
    # is"): the largest MI change under four 0.1-degree moves of it (views
    # closer in MI are a tie at this image), and its lead over the best view
    # evaluated a basin separation away (None: the search evaluated none).
    noise_bits: float = 0.0
    margin_bits: Optional[float] = None
    # pose_budget_ms ran out before the search's end: the best view so far.
    budget_limited: bool = False
    # True when every view the search evaluated scored the same MI (usually
    # 0 bits: no view sees a visible sample), so the pose is arbitrary; a
    # FlatLandscapeWarning says so too.
    flat_landscape: bool = False
    # The search's best distinct views (best_view's top, min_separation_deg),
    # best first, each with its MI and camera terms; the first is the
    # search's own answer (a warm-started steering pose may be another).
    top_views: List[View] = field(default_factory=list)


@dataclass
class TimestepInfo:
    """A scene's resident timestep as the server holds it. ``dims`` is
    ``(nx, ny, nz)`` (x fastest in memory); ``origin`` is ``None`` where the
    server does not report it."""

    step: int
    dims: Tuple[int, int, int]
    spacing: Vec3
    dtype: str
    bytes: int
    value_min: float
    value_max: float
    nan_nodes: int
    device_bytes: int
    received_unix_ms: int
    origin: Optional[Vec3] = None


@dataclass
class SceneInfo:
    """A scene: its resolved configuration (``config``, the keyword names
    ``create_scene`` takes, every default filled in), its current timestep
    (``None`` before the first push) and its result history, oldest first."""

    name: str
    config: Dict[str, Any]
    has_timestep: bool
    current: Optional[TimestepInfo]
    history: List[SteeringPose]
    engine: str
    created_unix_ms: int


@dataclass
class PushResult:
    """A landed timestep: the server's ``TimestepInfo`` and the times (ms):
    ``server_ms`` header to swap, ``receive_ms`` transport and CRC,
    ``land_ms`` conversion and upload, ``elapsed_ms`` the whole call here."""

    timestep: TimestepInfo
    server_ms: float
    receive_ms: float
    land_ms: float
    elapsed_ms: float
    chunks: int
    attempts: int  # streams sent: 1, or more after a broken stream
    resumed_offset: int = 0  # where the last stream began (0: from the start)

    @property
    def step(self) -> int:
        return self.timestep.step


@dataclass
class UploadOffset:
    """The bytes of a broken resumable push the server holds (0: none)."""

    offset: int
    total_bytes: int


class _Annotated(np.ndarray):
    """A numpy array carrying a call's metadata as attributes (slices and
    arithmetic results keep the attributes of the array they came from)."""

    _attrs: Tuple[str, ...] = ()

    def __new__(cls, data, **attrs):
        obj = np.asarray(data).view(cls)
        for k in cls._attrs:
            setattr(obj, k, attrs.get(k))
        return obj

    def __array_finalize__(self, obj):
        for k in self._attrs:
            setattr(self, k, getattr(obj, k, None))

    def __array_wrap__(self, obj, context=None):
        # Reductions (m.max(), m.sum()) give plain numpy scalars, not 0-d arrays.
        if obj.shape == ():
            return obj[()]
        return super().__array_wrap__(obj, context)

    def __reduce__(self):
        return (_rebuild, (type(self), np.asarray(self), {k: getattr(self, k) for k in self._attrs}))


def _rebuild(cls, data, attrs):
    return cls(data, **attrs)


class Evaluation(_Annotated):
    """``evaluate``'s answer: a float64 array of MI in bits, one per pose in
    the order given, with ``views`` (a ``View`` per pose: every term), and
    ``step``, ``engine``, ``engine_ms``, ``server_ms``."""

    _attrs = ("views", "step", "engine", "engine_ms", "server_ms")
    views: List[View]
    step: int
    engine: str
    engine_ms: float
    server_ms: float


class ViewMap(_Annotated):
    """``map``'s answer: MI in bits over the view set, float64. A grid gives
    shape ``(n_phi, n_theta)`` -- row ``i`` is pitch ``phi[i]`` (from -pi/2
    up), column ``j`` yaw ``theta[j]`` (from -pi) -- so ``m[i, j]`` is the
    view ``(theta[j], phi[i])``; a Fibonacci set shape ``(n,)`` with
    ``theta``/``phi`` of the same shape. ``views`` holds every ``View`` in
    the server's order (theta fastest), ``best``/``worst`` the extremes;
    ``flat_landscape``: every view has the same MI (a ``FlatLandscapeWarning``
    too)."""

    _attrs = ("theta", "phi", "views", "best", "worst", "set_name", "label", "step", "engine",
              "engine_ms", "server_ms", "flat_landscape")
    theta: np.ndarray
    phi: np.ndarray
    views: List[View]
    best: View
    worst: View
    set_name: str
    label: str
    step: int
    engine: str
    engine_ms: float
    server_ms: float
    flat_landscape: bool  # every view the same MI (FlatLandscapeWarning)


class Image(_Annotated):
    """``render``'s answer: an ``(height, width, 4)`` uint8 RGBA array (row
    0 at the top), with ``png`` (the server's PNG bytes), ``pose`` (the
    ``Pose`` rendered, with its camera terms where reported), ``step`` and
    ``engine_ms``."""

    _attrs = ("png", "pose", "step", "engine_ms")
    png: bytes
    pose: Pose
    step: int
    engine_ms: float

    def save(self, path: str) -> None:
        """Writes the PNG bytes to ``path``."""
        with open(path, "wb") as f:
            f.write(self.png)


def pose_list(poses: Any, param: str = "poses", *, degrees: bool = False, call: str = "",
              stacklevel: int = 3) -> List[Tuple[float, float]]:
    """Normalises a pose or a sequence of poses into ``[(theta, phi), ...]``
    in radians: a ``Pose``, a ``(theta, phi)`` pair, a dict with
    ``theta``/``phi``, a list of those, or an ``(n, 2)`` array.

    ``degrees``: the numbers given are degrees (converted here); a ``Pose``
    object is radians whatever ``degrees`` says, so it is refused then.
    In radians, a pose with ``|theta| > 2*pi`` or ``|phi| > pi/2`` gives one
    ``AngleUnitWarning`` per call (``call`` names it): most likely degrees
    by mistake. Such a pose is valid, taken as its canonical twin."""
    from ._errors import invalid
    from ._volume import boolean
    degrees = boolean(degrees, "degrees")

    def one(p: Any, where: str) -> Tuple[float, float]:
        if isinstance(p, Pose):
            if degrees:
                raise invalid(where, "a vopt.Pose is in radians (results are): degrees=True applies to "
                              "(theta, phi) pairs, dicts and arrays; pass the Pose with degrees=False, or "
                              "(pose.theta_deg, pose.phi_deg)")
            t, f = p.theta, p.phi
        elif isinstance(p, dict):
            if "theta" not in p or "phi" not in p:
                raise invalid(where, "a pose dict needs 'theta' and 'phi'")
            t, f = p["theta"], p["phi"]
        else:
            try:
                t, f = p
            except (TypeError, ValueError):
                raise invalid(where, "expected a Pose, a (theta, phi) pair or a dict, got %r" % (p,)) from None
        try:
            t, f = float(t), float(f)
        except (TypeError, ValueError):
            raise invalid(where, "theta and phi must be numbers, got %r" % ((t, f),)) from None
        if not (np.isfinite(t) and np.isfinite(f)):
            raise invalid(where, "theta and phi must be finite, got (%r, %r)" % (t, f))
        return t, f

    def items() -> List[Tuple[str, Any]]:
        if isinstance(poses, (Pose, dict)):
            return [(param, poses)]
        if isinstance(poses, np.ndarray):
            if poses.ndim == 1 and poses.shape == (2,):
                return [(param, poses)]
            if poses.ndim != 2 or poses.shape[1] != 2:
                raise invalid(param, "an array of poses must have shape (n, 2), got %s" % (poses.shape,))
            return [("%s[%d]" % (param, i), p) for i, p in enumerate(poses)]
        if isinstance(poses, Sequence) and len(poses) == 2 and all(
                isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool) for x in poses):
            return [(param, poses)]
        try:
            listed = list(poses)
        except TypeError:
            raise invalid(param, "expected a pose or a sequence of poses, got %r" % (poses,)) from None
        return [("%s[%d]" % (param, i), p) for i, p in enumerate(listed)]

    named = items()
    out = [one(p, where) for where, p in named]
    if degrees:
        return [(math.radians(t), math.radians(f)) for t, f in out]
    odd = [(where, tf) for (where, _), tf in zip(named, out)
           if abs(tf[0]) > 2 * math.pi or abs(tf[1]) > math.pi / 2]
    if odd:
        from ._warnings import AngleUnitWarning
        where, (t, f) = odd[0]
        what = "%s = (%g, %g)" % (where, t, f) if len(out) == 1 else \
            "%d of %d poses, the first %s = (%g, %g)," % (len(odd), len(out), where, t, f)
        warnings.warn("%s%s has |theta| > 2*pi or |phi| > pi/2 radians: degrees by mistake? Poses are radians; "
                      "pass degrees=True to give degrees (the pose is taken as its canonical twin)"
                      % (call + ": " if call else "", what), AngleUnitWarning, stacklevel=stacklevel)
    return out
