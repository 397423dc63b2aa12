"""FMU states as bytes: JSON with array placeholders, then the raw array bytes.

What ``fmi2SerializeFMUstate`` hands a host, shared by both FMUs (no pickle,
nothing executed on the way back), and exact: floats go through ``repr``, arrays
as their bytes.
"""

from __future__ import annotations

import json
import struct

import numpy as np

_MAGIC = b"cbv-fmu-state-1\n"


def encode_state(state) -> bytes:
    """Bytes of a state made of dicts, lists, tuples, str, numbers, None and arrays.

    Other objects (caches shared in process, identity tokens) become None: a
    restore rebuilds them. Floats go through ``repr`` and arrays as raw bytes,
    so the round trip is exact.
    """
    arrays: list[np.ndarray] = []

    def tree(obj):
        if obj is None or isinstance(obj, (bool, str)):
            return obj
        if isinstance(obj, (int, float)):
            return obj if type(obj) in (int, float) else float(obj)
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.floating):
            return float(obj)
        if isinstance(obj, np.ndarray):
            arrays.append(np.ascontiguousarray(obj))
            return {"__array__": len(arrays) - 1}
        if isinstance(obj, dict):
            return {str(k): tree(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [tree(v) for v in obj]
        return None

    header = {"tree": tree(state),
              "arrays": [[a.dtype.str, list(a.shape)] for a in arrays]}
    text = json.dumps(header, allow_nan=True).encode("utf-8")
    return b"".join([_MAGIC, struct.pack("<Q", len(text)), text, *(a.tobytes() for a in arrays)])


def decode_state(data: bytes):
    """The inverse of :func:`encode_state` (arrays come back writable and owned)."""
    data = bytes(data)
    if not data.startswith(_MAGIC):
        raise ValueError("not a serialized FMU state of this project")
    offset = len(_MAGIC)
    (n,) = struct.unpack_from("<Q", data, offset)
    offset += 8
    header = json.loads(data[offset:offset + n].decode("utf-8"))
    offset += n
    arrays = []
    for dtype, shape in header["arrays"]:
        dt = np.dtype(dtype)
        if dt.hasobject:
            raise ValueError("object arrays are not allowed in a state")
        count = int(np.prod(shape, dtype=np.int64))
        a = np.frombuffer(data, dtype=dt, count=count, offset=offset).reshape(shape).copy()
        offset += a.nbytes
        arrays.append(a)

    def tree(obj):
        if isinstance(obj, dict):
            if set(obj) == {"__array__"}:
                return arrays[obj["__array__"]]
            return {k: tree(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [tree(v) for v in obj]
        return obj

    return tree(header["tree"])


__all__ = ["decode_state", "encode_state"]
