"""Table arrays packed into two flat buffers, and unpacked by name inside compiled code.

The compiled loop, the strategies' per-step decisions and the backward model all need the
same curves and loss tables. Passing forty arrays to a compiled function that is called
every step (a strategy's decision, through a function pointer) would cost more than the
decision itself, so the tables travel as three arrays: a float64 buffer, an int64 buffer
and an index of (offset, shape) per table. :func:`unpack` turns them back into the
:class:`hatsim.sim.layout.Tables` namedtuple of views inside compiled code, at no cost for
the tables a caller does not touch. The order and shapes come from
:data:`hatsim.sim.layout.TABLE_GROUPS`.
"""

from __future__ import annotations

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic, overload

from hatsim.sim import layout

INDEX_COLUMNS = 5
"""Columns of the index: buffer (0 float, 1 int), offset, and up to three dimensions."""


def pack(arrays: dict[str, dict[str, np.ndarray]]):
    """Pack the tables into (float buffer, int buffer, index).

    Parameters
    ----------
    arrays : dict
        ``{group: {name: array}}`` holding every table of
        :data:`hatsim.sim.layout.TABLE_GROUPS`, each with the declared number of
        dimensions (an empty array where a truck has nothing to put).

    Returns
    -------
    fbuf : ndarray of float64, ibuf : ndarray of int64, index : ndarray of int64 (n, 5)
    """
    tables = layout.table_list()
    index = np.zeros((len(tables), INDEX_COLUMNS), dtype=np.int64)
    missing = [f"{g}.{n}" for g, n, _ in tables if n not in arrays.get(g, {})]
    if missing:
        raise ValueError(f"tables missing: {', '.join(missing)}")
    declared = {(g, n) for g, n, _ in tables}
    extra = [f"{g}.{n}" for g, names in arrays.items() for n in names
             if (g, n) not in declared]
    if extra:
        raise ValueError(f"tables not declared in hatsim.sim.layout: {', '.join(extra)}")
    foff = ioff = 0
    for k, (group, name, tab) in enumerate(tables):
        a = np.asarray(arrays[group][name])
        if a.ndim != tab.ndim:
            raise ValueError(f"table {group}.{name} has {a.ndim} dimensions, declared "
                             f"{tab.ndim}")
        is_int = np.dtype(tab.dtype).kind == "i"
        index[k, 0] = 1 if is_int else 0
        index[k, 1] = ioff if is_int else foff
        index[k, 2:2 + a.ndim] = a.shape
        if is_int:
            ioff += a.size
        else:
            foff += a.size
    fbuf = np.empty(foff)
    ibuf = np.empty(ioff, dtype=np.int64)
    for k, (group, name, _) in enumerate(tables):
        buf = ibuf if index[k, 0] else fbuf
        a = np.asarray(arrays[group][name])
        buf[index[k, 1]:index[k, 1] + a.size] = a.ravel()
    return fbuf, ibuf, index


def views(fbuf, ibuf, index) -> layout.Tables:
    """The packed tables as numpy views, for Python callers (tests, plots)."""
    groups = {}
    for k, (group, name, tab) in enumerate(layout.table_list()):
        buf = ibuf if index[k, 0] else fbuf
        shape = tuple(int(x) for x in index[k, 2:2 + tab.ndim])
        size = int(np.prod(shape)) if shape else 0
        off = int(index[k, 1])
        groups.setdefault(group, {})[name] = buf[off:off + size].reshape(shape)
    return layout.Tables(**{g: layout.TABLE_TUPLES[g](**groups[g]) for g in layout.TABLE_GROUPS})


@intrinsic
def _pointer(typingctx, address, like):
    """The integer ``address`` as a pointer to the dtype of the array ``like``."""
    sig = types.CPointer(like.dtype)(address, like)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

    return sig, codegen


@njit(cache=True, inline="always")
def _view1(buf, index, k):
    p = _pointer(buf.ctypes.data + index[k, 1] * buf.itemsize, buf)
    return carray(p, (index[k, 2],))


@njit(cache=True, inline="always")
def _view2(buf, index, k):
    p = _pointer(buf.ctypes.data + index[k, 1] * buf.itemsize, buf)
    return carray(p, (index[k, 2], index[k, 3]))


@njit(cache=True, inline="always")
def _view3(buf, index, k):
    p = _pointer(buf.ctypes.data + index[k, 1] * buf.itemsize, buf)
    return carray(p, (index[k, 2], index[k, 3], index[k, 4]))


@njit(cache=True, inline="always")
def scratch_row(a, n):
    """The first ``n`` values of the C-contiguous array ``a`` as a 1-D view without a
    reference count (see :func:`scratch`)."""
    return carray(_pointer(a.ctypes.data, a), (n,))


@njit(cache=True, inline="always")
def scratch(a):
    """A view of the array ``a`` that carries no reference count (see :func:`unpack`); the
    caller keeps ``a`` alive while it is used."""
    return carray(_pointer(a.ctypes.data, a), a.shape)


def unpack(fbuf, ibuf, index):
    """The :class:`hatsim.sim.layout.Tables` of packed buffers (its compiled implementation is
    generated from :data:`hatsim.sim.layout.TABLE_GROUPS`).

    The views it makes in compiled code point into the buffers without a reference count:
    the caller holds the buffers for as long as it uses the tables (the loop and a strategy's
    decision do, being called with them). Reference-counted views would cost an atomic
    increment and decrement for every table each time the namedtuple is handed to a helper,
    thousands per step."""
    return views(fbuf, ibuf, index)


def _unpack_source() -> tuple[str, dict]:
    ns = {"_view1": _view1, "_view2": _view2, "_view3": _view3, "Tables": layout.Tables}
    groups = []
    k = 0
    for group, tables in layout.TABLE_GROUPS.items():
        cls = f"_{group}"
        ns[cls] = layout.TABLE_TUPLES[group]
        args = []
        for tab in tables:
            buf = "ibuf" if np.dtype(tab.dtype).kind == "i" else "fbuf"
            args.append(f"_view{tab.ndim}({buf}, index, {k})")
            k += 1
        groups.append(f"{cls}({', '.join(args)})")
    src = "def impl(fbuf, ibuf, index):\n    return Tables(" + ", ".join(groups) + ")\n"
    return src, ns


@overload(unpack, inline="always")
def _unpack_impl(fbuf, ibuf, index):
    src, ns = _unpack_source()
    exec(src, ns)
    return ns["impl"]
