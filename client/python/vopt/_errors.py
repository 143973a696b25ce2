"""vopt.Error and one subclass per gRPC status code."""
from __future__ import annotations

from typing import Dict, Optional, Type

import grpc


class Error(Exception):
    """A failed call: ``code`` is the gRPC status name (``"NOT_FOUND"``, ...),
    ``message`` the server's message (or the client's, for a bad local input,
    which raises before any network call)."""

    #: The gRPC status name this class stands for (``Error`` itself: any).
    CODE: str = "UNKNOWN"

    def __init__(self, code: str, message: str) -> None:
        super().__init__("%s: %s" % (code, message))
        self.code = code
        self.message = message

    def __reduce__(self):  # picklable despite the two-argument constructor
        return (_make, (self.code, self.message))


def _make(code: str, message: str) -> "Error":
    return error(code, message)


class Cancelled(Error):
    CODE = "CANCELLED"


class Unknown(Error):
    CODE = "UNKNOWN"


class InvalidArgument(Error):
    CODE = "INVALID_ARGUMENT"


class DeadlineExceeded(Error):
    CODE = "DEADLINE_EXCEEDED"


class NotFound(Error):
    CODE = "NOT_FOUND"


class AlreadyExists(Error):
    CODE = "ALREADY_EXISTS"


class PermissionDenied(Error):
    CODE = "PERMISSION_DENIED"


class ResourceExhausted(Error):
    CODE = "RESOURCE_EXHAUSTED"


class FailedPrecondition(Error):
    CODE = "FAILED_PRECONDITION"


class Aborted(Error):
    CODE = "ABORTED"


class OutOfRange(Error):
    CODE = "OUT_OF_RANGE"


class Unimplemented(Error):
    CODE = "UNIMPLEMENTED"


class Internal(Error):
    CODE = "INTERNAL"


class Unavailable(Error):
    CODE = "UNAVAILABLE"


class DataLoss(Error):
    CODE = "DATA_LOSS"


class Unauthenticated(Error):
    CODE = "UNAUTHENTICATED"


_BY_CODE: Dict[str, Type[Error]] = {
    cls.CODE: cls
    for cls in (Cancelled, Unknown, InvalidArgument, DeadlineExceeded, NotFound, AlreadyExists,
                PermissionDenied, ResourceExhausted, FailedPrecondition, Aborted, OutOfRange,
                Unimplemented, Internal, Unavailable, DataLoss, Unauthenticated)
}


def error(code: str, message: str) -> Error:
    """The ``Error`` subclass for ``code`` (``Error`` for an unknown name)."""
    cls = _BY_CODE.get(code, Error)
    if cls is Error:
        return Error(code, message)
    return cls(code, message)


SERVER_ENDED = "the server ended the call (it is shutting down, or dropped a stalled stream); gRPC said CANCELLED: "


def effective_code(e: grpc.RpcError) -> Optional[grpc.StatusCode]:
    """The code a caller should act on: a CANCELLED this package did not
    cause (it cancels only a watch it ends, and drops that error; a deadline
    gives DEADLINE_EXCEEDED) comes from the server's side: gRPC core ends
    with CANCELLED the calls that reach a server after its shutdown began and
    before the client got its GOAWAY, and the server cancels a push stream
    that stalled. The server is going or gone: UNAVAILABLE."""
    code: Optional[grpc.StatusCode] = e.code() if hasattr(e, "code") else None
    return grpc.StatusCode.UNAVAILABLE if _server_ended(e, code) else code


# grpcio's details for a CANCELLED made in this process: the call cancelled,
# or the channel closed (Client.close) under it.
_LOCAL_CANCEL_DETAILS = ("Locally cancelled by application!", "Channel closed!")


def _server_ended(e: grpc.RpcError, code: Optional[grpc.StatusCode]) -> bool:
    if code is not grpc.StatusCode.CANCELLED:
        return False
    details = e.details() if hasattr(e, "details") else None
    return details not in _LOCAL_CANCEL_DETAILS


def from_rpc_error(e: grpc.RpcError) -> Error:
    """Converts a grpc.RpcError (a grpc.Call) into a vopt.Error (a CANCELLED
    from the server's side as UNAVAILABLE, see effective_code)."""
    code: Optional[grpc.StatusCode] = e.code() if hasattr(e, "code") else None
    details = (e.details() if hasattr(e, "details") else None) or str(e)
    if _server_ended(e, code):
        return error("UNAVAILABLE", SERVER_ENDED + details)
    name = code.name if code is not None else "UNKNOWN"
    return error(name, details)


def invalid(param: str, what: str) -> InvalidArgument:
    """A bad local input, naming the parameter."""
    return InvalidArgument("INVALID_ARGUMENT", "%s: %s" % (param, what))
