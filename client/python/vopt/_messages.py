"""Conversion between the Python client's values (scene keywords, dicts,
the ``vopt`` result types) and the service's protobuf messages."""
from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional, Tuple

from google.protobuf import wrappers_pb2

from ._errors import invalid
from ._proto import view_optimiser_pb2 as pb
from ._types import Move, SceneInfo, SteeringPose, TimestepInfo, View
from ._volume import DTYPE_NAMES, boolean, integer, number

_ENUMS: Dict[str, Tuple[str, Dict[str, int]]] = {
    "count": ("COUNT_MODE", {"visible": pb.COUNT_MODE_VISIBLE, "all": pb.COUNT_MODE_ALL}),
    "colour": ("COLOUR_MODE", {"composite": pb.COLOUR_MODE_COMPOSITE, "sample": pb.COLOUR_MODE_SAMPLE}),
    # "auto" (UNSPECIFIED): Miller-Madow under nearest binning, plug-in under linear; replies name the one in effect.
    "estimator": ("ESTIMATOR", {"auto": pb.ESTIMATOR_UNSPECIFIED, "miller_madow": pb.ESTIMATOR_MILLER_MADOW,
                                "plugin": pb.ESTIMATOR_PLUGIN}),
    "nan_policy": ("NAN_POLICY", {"reject": pb.NAN_POLICY_REJECT, "empty": pb.NAN_POLICY_EMPTY}),
    "sampling": ("SAMPLING", {"exact": pb.SAMPLING_EXACT, "fast": pb.SAMPLING_FAST}),
    "binning": ("BINNING", {"nearest": pb.BINNING_NEAREST, "linear": pb.BINNING_LINEAR}),
    "sample_offset": ("SAMPLE_OFFSET", {"centre": pb.SAMPLE_OFFSET_CENTRE, "r2": pb.SAMPLE_OFFSET_R2}),
    "objective": ("OBJECTIVE", {"maximize": pb.OBJECTIVE_MAXIMIZE, "minimize": pb.OBJECTIVE_MINIMIZE}),
    # What a view's score (mi_bits) measures (docs/spec.md §5 "Other metrics"); unset (UNSPECIFIED): data_colour_mi.
    "metric": ("METRIC", {"data_colour_mi": pb.METRIC_DATA_COLOUR_MI, "viewpoint_entropy": pb.METRIC_VIEWPOINT_ENTROPY,
                          "depth_entropy": pb.METRIC_DEPTH_ENTROPY, "data_entropy": pb.METRIC_DATA_ENTROPY,
                          "dds": pb.METRIC_DDS, "vmi": pb.METRIC_VMI}),
}
_CAMERA_KEYS = {"width": ("width", int), "height": ("height", int), "fov_y_deg": ("fov_y_deg", float),
                "distance": ("distance", float)}
_METRIC_KEYS = {"value_bins": int, "colour_levels": int, "step_factor": float, "ert": float}
_STEERING_KEYS = {"switch_margin": float, "max_turn_deg": float, "path_points": int, "min_change": float}
_AUTO_SEARCH = {"watched": 0, "always": 1, "never": 2}
_OPTIMISER_KEYS = {"coarse_views": int, "starts": int, "max_evals": int, "tol_deg": float,
                   "initial_step_deg": float, "speculate": bool, "scan_width": int, "scan_height": int,
                   "basin_sep_deg": float, "evals_per_start": int, "prune_rounds": int, "prune_margin": float,
                   "polish_evals": int, "plane_views": int, "pose_budget_ms": float, "top": int,
                   "min_separation_deg": float}
#: Every keyword ``create_scene``/``update_scene`` take.
SCENE_KEYS = (["tf"] + list(_CAMERA_KEYS) + list(_METRIC_KEYS) +
              ["count", "colour", "estimator", "fixed_range", "nan_policy", "sampling", "binning", "sample_offset",
               "empty_space_skipping"] +
              list(_OPTIMISER_KEYS) + ["objective", "metric", "history_size", "auto_best_view", "auto_search",
                                       "auto_budget_ms"] +
              list(_STEERING_KEYS))


# The steering table's defaults (model/src/steering_table.cc; test_options_table checks them).
_SWITCH_MARGIN_DEFAULT = 0.01  # SteeringOptions.switch_margin unset (view_optimiser.proto)
_MAX_TURN_DEG_DEFAULT = 60.0  # SteeringOptions.max_turn_deg unset (view_optimiser.proto)
_AUTO_BUDGET_MS_DEFAULT = 500.0  # SceneConfig.auto_budget_ms unset (view_optimiser.proto)


def _is_message(msg: Any, field: str) -> bool:
    """Whether a field of msg is a message (a wrapper with presence) rather
    than a plain scalar: the package runs against either form of the proto."""
    f = msg.DESCRIPTOR.fields_by_name.get(field)
    return f is not None and f.message_type is not None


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
    if opts.get("metric") is not None:
        msg.metric = _enum("metric", opts["metric"])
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
    for key in ("count", "colour", "estimator", "nan_policy", "sampling", "binning", "sample_offset"):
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
    if config.get("auto_budget_ms") is not None:
        c.auto_budget_ms.value = number(config["auto_budget_ms"], "auto_budget_ms")
    st = c.steering
    if config.get("switch_margin") is not None:
        st.switch_margin.value = number(config["switch_margin"], "switch_margin")
    if config.get("max_turn_deg") is not None:
        v = number(config["max_turn_deg"], "max_turn_deg")
        if _is_message(st, "max_turn_deg"):  # a DoubleValue (unset: the server's default)
            st.max_turn_deg.value = v
        else:  # the older plain double
            st.max_turn_deg = v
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
    out["metric"] = _enum_name("metric", o.metric) or "data_colour_mi"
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
        "binning": _enum_name("binning", m.binning), "sample_offset": _enum_name("sample_offset", m.sample_offset),
        "empty_space_skipping": not m.disable_empty_space_skipping,
    }
    out.update(_optimiser_dict(c.optimiser))
    out["history_size"] = c.history_size
    names = {v: k for k, v in _AUTO_SEARCH.items()}
    out["auto_search"] = "never" if c.disable_auto_best_view else names.get(c.auto_search, "watched")
    out["auto_best_view"] = out["auto_search"] == "always"
    if _is_message(c, "auto_budget_ms"):
        out["auto_budget_ms"] = c.auto_budget_ms.value if c.HasField("auto_budget_ms") else _AUTO_BUDGET_MS_DEFAULT
    st = c.steering
    out["switch_margin"] = st.switch_margin.value if st.HasField("switch_margin") else _SWITCH_MARGIN_DEFAULT
    if _is_message(st, "max_turn_deg"):
        out["max_turn_deg"] = st.max_turn_deg.value if st.HasField("max_turn_deg") else _MAX_TURN_DEG_DEFAULT
    else:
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
                samples_skipped=v.samples_skipped, empty=v.empty, elapsed_ms=v.elapsed_ms,
                viewpoint_entropy_bits=v.viewpoint_entropy_bits, lightness_entropy_bits=v.lightness_entropy_bits,
                depth_entropy_bits=v.depth_entropy_bits, vmi_bits=v.vmi_bits, dds=v.dds, **_camera(v))


def _move(m: Any) -> Move:
    return Move(warm=m.warm, moved_deg=m.moved_deg, switched_basin=m.switched_basin, turn_limited=m.turn_limited,
                searched=m.searched, reason=m.reason, local_mi_bits=m.local_mi_bits,
                global_mi_bits=m.global_mi_bits, range_bits=m.range_bits,
                previous=(m.previous.theta, m.previous.phi) if m.warm else None,
                path=[(p.theta, p.phi) for p in m.path])


def _margin(msg: Any) -> Optional[float]:
    """A reply's margin_bits (a DoubleValue): None when unset or from a server without it."""
    return msg.margin_bits.value if _has(msg, "margin_bits") else None


def _steering(s: Any, scene: str) -> SteeringPose:
    move = _move(s.move) if _has(s, "move") else None
    return SteeringPose(theta=s.pose.theta, phi=s.pose.phi, mi_bits=s.mi_bits, step=s.step, scene=scene,
                        evaluations=s.evaluations, converged=s.converged, elapsed_ms=s.elapsed_ms,
                        unix_ms=s.unix_ms, move=move,
                        noise_bits=getattr(s, "noise_bits", 0.0), margin_bits=_margin(s),
                        budget_limited=getattr(s, "budget_limited", False),
                        interpolated=getattr(s, "interpolated", False),
                        flat_landscape=_steering_flat(s.mi_bits, move), **_camera(s))


def _steering_flat(mi_bits: float, move: Optional[Move]) -> Optional[bool]:
    """A steering pose's landscape is flat when its search saw an MI range
    of 0 (a warm move), or its best view scores exactly 0 bits (the first
    pose, under maximize); None where unknown (a pose kept without a search)."""
    if move is not None and not move.searched:
        return None
    if move is not None and move.warm:
        return move.range_bits == 0.0
    return mi_bits == 0.0


def _flat_message(scene: str, step: Optional[int], what: str, mi_bits: Optional[float],
                  empty: Optional[bool] = None) -> str:
    """FlatLandscapeWarning's text: what was flat, why it usually is, what to change."""
    why = "no view sees a visible sample" if empty else "every view scores %.4g bits" % (mi_bits or 0.0)
    return ("scene %r, step %s: the MI landscape is flat (%s: %s), so the pose is arbitrary. The field is constant, "
            "or the transfer function (tf) or fixed_range hides all of it: compare get_scene(%r).current's "
            "value_min/value_max with the scene's tf and fixed_range" % (scene, step, what, why, scene))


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
