"""vopt.Client's pushes: a timestep in chunks with its CRC-32C, and a
broken stream resumed from the bytes the server holds (docs/service.md
"Resumable pushes")."""
from __future__ import annotations

import secrets
import time
from typing import Any, Callable, Iterator, Optional, Sequence, Tuple

import grpc

from . import _crc32c
from ._errors import Error, effective_code, from_rpc_error, invalid
from ._messages import _timestep
from ._proto import view_optimiser_pb2 as pb
from ._types import PushResult, UploadOffset
from ._volume import Volume, integer, name as _name, prepare_volume, vec3


class PushCalls:
    """The push calls of vopt.Client (which sets _stub, _metadata,
    chunk_bytes, timeout, push_timeout, backoff and push_resumes)."""

    _stub: Any
    _metadata: Any
    chunk_bytes: int
    timeout: float
    push_timeout: float
    backoff: float
    push_resumes: int


    def push(self, scene: str, array: Any, step: int, spacing: Sequence[float] = (1.0, 1.0, 1.0),
             origin: Sequence[float] = (0.0, 0.0, 0.0), *, layout: Optional[str] = None,
             progress: Optional[Callable[[int, int], None]] = None,
             timeout: Optional[float] = None, replace: bool = False) -> PushResult:
        """Sends ``array`` as timestep ``step`` of ``scene`` and returns once it landed.

        ``array``: a 3-D numpy array. ``layout`` says how it is indexed:
        ``"zyx"`` (``array[z, y, x]``, numpy's C order, x fastest) or
        ``"xyz"`` (``array[x, y, z]``, Fortran's), whatever its memory order
        (copied where that is not x fastest). ``layout=None`` (the default)
        reads it from the memory order: C-contiguous is ``[z, y, x]``,
        Fortran-contiguous ``[x, y, z]`` (the same bytes, sent as they are),
        a strided view (``a[::2, ::2, ::2]``) as the array it was cut from;
        a view in neither order is refused (give ``layout``). A C-ordered
        array indexed ``[x, y, z]`` cannot be told from its memory: push it
        with ``layout="xyz"``. dtype uint8, uint16, int16, int32, float32
        or float64, either byte order; any other dtype raises
        ``InvalidArgument`` (convert with ``.astype(numpy.float32)``).
        ``spacing`` (positive) and ``origin`` are ``(x, y, z)`` in world
        units. ``progress(bytes_sent, total)`` is called after each chunk
        (on gRPC's thread). A push whose stream breaks (UNAVAILABLE) asks
        the server how much of it arrived and sends the rest, up to
        ``push_resumes`` times (``PushResult.resumed_offset``: where the
        last stream began); with ``push_resumes=0`` it is sent once more,
        whole. Steps never go backwards per scene: a ``step`` lower than
        the scene's latest raises ``FailedPrecondition`` naming both, unless
        ``replace=True`` (the push then replaces the scene's timestep, e.g. a
        rerun); the same step again is accepted either way. Bad inputs raise
        ``InvalidArgument`` naming the parameter before anything is sent."""
        vol = prepare_volume(array, layout=layout)
        return self._push_volume(_name(scene, "scene"), integer(step, "step", -2 ** 63, 2 ** 63 - 1), vol,
                                 vec3(spacing, "spacing", positive=True), vec3(origin, "origin"),
                                 progress, timeout, replace=bool(replace))

    def _push_volume(self, scene: str, step: int, vol: Volume, spacing: Tuple[float, float, float],
                     origin: Tuple[float, float, float], progress: Optional[Callable[[int, int], None]],
                     timeout: Optional[float], replace: bool = False) -> PushResult:
        nx, ny, nz = vol.dims
        header = pb.TimestepHeader(scene=scene, step=step, nx=nx, ny=ny, nz=nz, dtype=pb.DataType.Value(vol.dtype),
                                   sx=spacing[0], sy=spacing[1], sz=spacing[2], total_bytes=vol.nbytes,
                                   crc32c=_crc32c.crc32c(vol.data))
        if origin != (0.0, 0.0, 0.0):
            if "origin" not in pb.TimestepHeader.DESCRIPTOR.fields_by_name:
                raise invalid("origin", "this build's proto has no TimestepHeader.origin")
            header.origin.x, header.origin.y, header.origin.z = origin
        if replace:
            if "replace" not in pb.TimestepHeader.DESCRIPTOR.fields_by_name:
                raise invalid("replace", "this build's proto has no TimestepHeader.replace")
            header.replace = True
        chunk = self.chunk_bytes
        data = vol.data
        total = vol.nbytes
        chunks = max(1, -(-total // chunk))

        def messages(first: int) -> Iterator[Any]:
            yield pb.PushTimestepRequest(header=header)
            for off in range(first, total, chunk):
                yield pb.PushTimestepRequest(chunk=data[off:off + chunk].tobytes())
                if progress is not None:
                    progress(min(off + chunk, total), total)

        resumable = self.push_resumes > 0 and "upload_id" in pb.TimestepHeader.DESCRIPTOR.fields_by_name
        if resumable:
            header.upload_id = secrets.token_hex(8)  # a fresh id per push
        start = time.monotonic()
        attempt, offset = 0, 0
        while True:
            attempt += 1
            if resumable:
                header.resume_offset = offset
            try:
                r = self._stub.PushTimestep(messages(offset), metadata=self._metadata,
                                            timeout=self.push_timeout if timeout is None else timeout)
                break
            except grpc.RpcError as e:
                # A broken stream (UNAVAILABLE), or a resume the server no
                # longer holds (FAILED_PRECONDITION): ask what it holds, go on
                # from there (0: the whole stream again).
                broken = effective_code(e) == grpc.StatusCode.UNAVAILABLE
                stale = offset > 0 and e.code() == grpc.StatusCode.FAILED_PRECONDITION
                budget = self.push_resumes if resumable else 1
                if not (broken or stale) or attempt > budget:
                    raise from_rpc_error(e) from None
                if not resumable:
                    time.sleep(self.backoff)
                    continue
                try:
                    held = self.upload_offset(scene, header.upload_id)
                except Error:
                    raise from_rpc_error(e) from None  # the push's own error says more
                offset = held.offset if held.total_bytes == total else 0
        return PushResult(timestep=_timestep(r.timestep), server_ms=r.elapsed_ms, receive_ms=r.receive_ms,
                          land_ms=r.land_ms, elapsed_ms=(time.monotonic() - start) * 1e3, chunks=chunks,
                          attempts=attempt, resumed_offset=getattr(r, "resumed_offset", 0))

    def upload_offset(self, scene: str, upload_id: str, *, timeout: Optional[float] = None) -> UploadOffset:
        """How many bytes of the broken resumable push ``upload_id`` to
        ``scene`` the server holds (``offset`` 0: none). Waits for the
        connection to come back (a broken push just lost it), up to
        ``timeout`` (default: 5 s, or the client's ``timeout`` if shorter)."""
        req = pb.GetUploadOffsetRequest(scene=_name(scene, "scene"), upload_id=_name(upload_id, "upload_id"))
        # The first ask can go out on the closing connection and fail with it
        # ("Socket closed"): UNAVAILABLE is asked again until the time is up.
        give_up = time.monotonic() + (min(self.timeout, 5.0) if timeout is None else timeout)
        while True:
            try:
                r = self._stub.GetUploadOffset(req, metadata=self._metadata, wait_for_ready=True,
                                               timeout=max(0.001, give_up - time.monotonic()))
                return UploadOffset(offset=r.offset, total_bytes=r.total_bytes)
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.UNAVAILABLE or time.monotonic() + 0.01 >= give_up:
                    raise from_rpc_error(e) from None
                time.sleep(0.01)
