"""CRC-32C (Castagnoli), as PushTimestep's header carries it.

Debian's ``python3-crc32c`` (module ``crc32c``) when installed; otherwise a
pure-Python/numpy fallback that runs the table-driven CRC over many lanes of
the data at once and joins the lanes' CRCs (the CRC is linear over GF(2)), a
few tens of milliseconds per MiB. ``BACKEND`` says which one is in use.
"""
from __future__ import annotations

from typing import Dict, List, Tuple

import numpy as np

_POLY = 0x82F63B78  # reflected Castagnoli polynomial
_LANE = 1024        # bytes per lane in the fallback


def _make_table() -> List[int]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ _POLY if c & 1 else c >> 1
        table.append(c)
    return table


_TABLE = _make_table()
_TABLE_NP = np.array(_TABLE, dtype=np.uint32)
_SHIFT: Dict[int, Tuple[List[int], List[int], List[int], List[int]]] = {}


def _bytes_loop(reg: int, data) -> int:
    t = _TABLE
    for b in data:
        reg = t[(reg ^ b) & 0xFF] ^ (reg >> 8)
    return reg


def _shift_tables(n: int):
    """Tables of the linear map 'feed n zero bytes into the register'."""
    tables = _SHIFT.get(n)
    if tables is None:
        basis = []
        for bit in range(32):
            basis.append(_bytes_loop(1 << bit, bytes(n)))
        tables = []
        for byte in range(4):
            tab = [0] * 256
            for v in range(1, 256):
                low = v & -v
                tab[v] = tab[v ^ low] ^ basis[8 * byte + low.bit_length() - 1]
            tables.append(tab)
        tables = tuple(tables)
        _SHIFT[n] = tables
    return tables


def crc32c_python(data, crc: int = 0) -> int:
    """CRC-32C of ``data`` (any buffer), continuing from ``crc``; no extension module needed."""
    buf = np.frombuffer(memoryview(data).cast("B"), dtype=np.uint8)
    reg = (crc ^ 0xFFFFFFFF) & 0xFFFFFFFF
    lanes = len(buf) // _LANE
    if lanes >= 4:
        block = np.ascontiguousarray(buf[:lanes * _LANE].reshape(lanes, _LANE).T)
        r = np.zeros(lanes, dtype=np.uint32)
        r[0] = reg  # lane 0 starts from the running register, the others from 0
        t = _TABLE_NP
        for i in range(_LANE):
            r = t[(r ^ block[i]) & 0xFF] ^ (r >> 8)
        s0, s1, s2, s3 = _shift_tables(_LANE)
        regs = r.tolist()
        reg = regs[0]
        for x in regs[1:]:
            reg = s0[reg & 0xFF] ^ s1[(reg >> 8) & 0xFF] ^ s2[(reg >> 16) & 0xFF] ^ s3[reg >> 24] ^ x
        buf = buf[lanes * _LANE:]
    reg = _bytes_loop(reg, buf.tobytes())
    return reg ^ 0xFFFFFFFF


try:  # Debian's python3-crc32c (hardware or software inside)
    import crc32c as _ext

    def crc32c(data, crc: int = 0) -> int:
        """CRC-32C of ``data`` (any buffer), continuing from ``crc``."""
        return _ext.crc32c(memoryview(data).cast("B"), crc)

    BACKEND = "crc32c"
except ImportError:  # pragma: no cover - depends on the machine
    crc32c = crc32c_python
    BACKEND = "python"
