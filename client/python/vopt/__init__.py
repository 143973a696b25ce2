"""vopt: the Python client of vopt-server (best views of a resident volume
by mutual information).

    import vopt
    c = vopt.Client("127.0.0.1:50051")
    c.create_scene("run1", width=128, height=128)
    c.push("run1", field, step=0)          # numpy [z, y, x], x fastest
    pose = c.best_view("run1")             # pose.theta, pose.phi (radians), pose.mi_bits

See README.md for the axis order, units, retries and a steering loop.
"""
from ._client import DEFAULT_ADDRESS, MAX_CHUNK_BYTES, Client, Watch
from ._crc32c import BACKEND as CRC32C_BACKEND
from ._crc32c import crc32c
from ._errors import (Aborted, AlreadyExists, Cancelled, DataLoss, DeadlineExceeded, Error, FailedPrecondition,
                      Internal, InvalidArgument, NotFound, OutOfRange, PermissionDenied, ResourceExhausted,
                      Unauthenticated, Unavailable, Unimplemented, Unknown)
from ._messages import SCENE_KEYS
from ._png import decode_png
from ._pusher import AsyncPusher, Counters, PushOutcome
from ._types import (BestView, Evaluation, Image, Move, Pose, PushResult, Regret, SceneInfo, SteeringPose, TimestepInfo,
                     UploadOffset, View, ViewMap)
from ._warnings import AngleUnitWarning, FlatLandscapeWarning, SceneConfigWarning, VoptWarning

__version__ = "0.1.0"

__all__ = [
    "Client", "Watch", "AsyncPusher", "Counters", "PushOutcome",
    "Pose", "View", "SteeringPose", "Move", "BestView", "Regret", "Evaluation", "ViewMap", "Image",
    "SceneInfo", "TimestepInfo", "PushResult", "UploadOffset",
    "Error", "Cancelled", "Unknown", "InvalidArgument", "DeadlineExceeded", "NotFound", "AlreadyExists",
    "PermissionDenied", "ResourceExhausted", "FailedPrecondition", "Aborted", "OutOfRange", "Unimplemented",
    "Internal", "Unavailable", "DataLoss", "Unauthenticated",
    "VoptWarning", "AngleUnitWarning", "FlatLandscapeWarning", "SceneConfigWarning",
    "crc32c", "CRC32C_BACKEND", "decode_png", "DEFAULT_ADDRESS", "MAX_CHUNK_BYTES", "SCENE_KEYS",
]
