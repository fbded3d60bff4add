"""Quoting a value in a refusal or an error message: a short prefix, never the whole value.

A refused input can be as large as its sender likes (a 4 MB preference, a YAML alias bomb that expands to
gigabytes, a string of a million characters). Every refusal and error text in the project quotes values through
:func:`quote`, which looks at no more of the value than it prints: the repr of its first few items, cut to
``limit`` characters, and, when something was left out, "…" and the value's length.
"""

import reprlib

import numpy as np

LIMIT = 60
"""Characters of a quoted value at most (the "…" and the length note come on top)."""

_repr = reprlib.Repr()
_repr.maxlevel, _repr.maxtuple, _repr.maxlist, _repr.maxarray, _repr.maxdict = 2, 6, 6, 6, 4
_repr.maxset, _repr.maxfrozenset, _repr.maxdeque, _repr.maxstring, _repr.maxlong, _repr.maxother = 6, 6, 6, 40, 40, 40


def quote(value, limit: int = LIMIT) -> str:
    """``repr(value)`` cut to ``limit`` characters; a shortened string or sequence says how long it was."""
    try:
        return _quote(value, limit)
    except Exception:                                     # quoting must never be what fails
        return f"<a {type(value).__name__}>"


def _quote(value, limit: int) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        return f"<an integer of about {int(value.bit_length() * 0.30103) + 1:,} digits>"
    if isinstance(value, np.ndarray):
        return _cut(_repr.repr(value.ravel()[:8].tolist()), limit, value.size, "values", value.size > 8)
    if isinstance(value, (str, bytes, bytearray)):
        unit = "characters" if isinstance(value, str) else "bytes"
        return _cut(repr(value[:limit]), limit, len(value), unit, len(value) > limit)
    if isinstance(value, (list, tuple, dict, set, frozenset)):
        return _cut(_repr.repr(value), limit, len(value), "items", False)
    return _cut(_repr.repr(value), limit, None, "", False)


def _cut(text: str, limit: int, size: int | None, unit: str, shortened: bool) -> str:
    shortened = shortened or len(text) > limit or "..." in text
    if not shortened:
        return text
    return text[:limit] + "…" + (f" ({size:,} {unit})" if size is not None else "")
