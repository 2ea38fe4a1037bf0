"""Named layouts of the flat arrays the compiled steps read and write.

A layout is declared once, as its field names in order; :func:`declare` turns the declaration into
a named tuple of integer offsets, which numba reads as compile-time constants: a kernel writes
``prm[SENSOR.lag_s]`` or ``st[po + P.r_stall]``, never ``prm[1]``. The last field, ``width``, is
the array's width in slots. A field ``name:n`` (``n`` an integer) reserves ``n`` slots starting
at ``L.name``.

Example::

    AD = declare("AD", "wf_tau wf_rate wf_ref a8_tau a8_rate a8_ref")
    prm = np.zeros(AD.width); prm[AD.wf_tau] = 0.1
"""

from __future__ import annotations

from collections import namedtuple


def declare(name: str, fields: str):
    """The layout ``name`` of the whitespace-separated ``fields`` (``field`` or ``field:n``):
    a named tuple of their offsets, and ``width`` the number of slots."""
    names, offsets, off = [], [], 0
    for f in fields.split():
        key, _, n = f.partition(":")
        names.append(key)
        offsets.append(off)
        off += int(n) if n else 1
    return namedtuple(name, [*names, "width"])(*offsets, off)


__all__ = ["declare"]
