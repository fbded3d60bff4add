"""CDR bytes of many messages of one fixed shape at once: a serialised example with its variable fields located.

Messages whose strings and sequence lengths are fixed (a pose, a battery state, a K-device array, a transition
record) serialise to the same bytes except where their numbers go. A :class:`CdrTemplate` serialises one example
built with sentinel values — numbers drawn at random, so their bytes occur once — finds each field's bytes, and
then writes N messages as an (N, size) ``uint8`` array: the example tiled, each field's column filled from a numpy
array. The bytes are those ``serialize()`` would give message by message (tested byte for byte); a sentinel found
more than once (a one-digit label may occur inside another field's bytes) is drawn again, and a field that cannot
be located is an error at construction, never a wrong byte later. ``make`` gets a float for a field of count 1:
one that is a list of length 1 (a one-device array) must wrap it itself.
"""

from typing import Callable

import numpy as np

_KINDS = {"f8": np.dtype("<f8"), "f4": np.dtype("<f4"), "i4": np.dtype("<i4"), "u4": np.dtype("<u4")}


class CdrTemplate:
    """``CdrTemplate(make, {"x": ("f8", 1), "snr": ("f8", K), "slot": ("digits", 3)})``.

    ``make(**values)`` builds the message from a value per field (a float, an int, a list, or for ``digits`` a
    string of that many decimal digits); :meth:`fill` takes an array per field, (N,) or (N, count).
    """

    def __init__(self, make: Callable, fields: dict[str, tuple[str, int]], seed: int = 0x5EED, tries: int = 32):
        for attempt in range(tries):            # a short sentinel (one digit) may also occur elsewhere: draw again
            located = self._locate(make, fields, seed + attempt)
            if isinstance(located, dict):
                self.columns = located
                return
        raise ValueError(f"CDR template: field {located!r} is not found exactly once in the example")

    def _locate(self, make: Callable, fields: dict[str, tuple[str, int]], seed: int):
        """The columns of every field, or the name of one whose sentinel is absent or ambiguous."""
        rng = np.random.default_rng(seed)
        sentinels: dict[str, np.ndarray | str] = {}
        values = {}
        for name, (kind, count) in fields.items():
            if kind == "digits":
                digits = "".join(str(d) for d in rng.integers(1, 10, count))
                sentinels[name], values[name] = digits, digits
                continue
            dtype = _KINDS[kind]
            if kind in ("f8", "f4"):
                raw = rng.uniform(1.0, 2.0, count).astype(dtype) * dtype.type(1 + rng.integers(1, 1000))
            else:
                raw = rng.integers(100_000_000, 2_000_000_000, count).astype(dtype)
            sentinels[name] = raw
            values[name] = raw.tolist() if count > 1 else raw.tolist()[0]
        self.example = make(**values).serialize()
        self.size = len(self.example)
        columns: dict[str, tuple[int, np.dtype | None, int]] = {}
        for name, (kind, count) in fields.items():
            s = sentinels[name]
            pattern = s.encode() if isinstance(s, str) else s.tobytes()
            at = self.example.find(pattern)
            if at < 0 or self.example.find(pattern, at + 1) >= 0:
                return name
            columns[name] = (at, None if kind == "digits" else _KINDS[kind], count)
        return columns

    def fill(self, n: int, **arrays) -> np.ndarray:
        """(n, size) uint8: row i is the message with row i of every field's array."""
        out = np.empty((n, self.size), np.uint8)
        out[:] = np.frombuffer(self.example, np.uint8)
        for name, (at, dtype, count) in self.columns.items():
            value = arrays[name]
            if dtype is None:                                    # decimal digits of non-negative integers
                powers = 10 ** np.arange(count - 1, -1, -1, dtype=np.int64)
                digits = (np.asarray(value, np.int64)[:, None] // powers) % 10
                out[:, at:at + count] = (digits + 48).astype(np.uint8)
                continue
            column = np.ascontiguousarray(np.asarray(value).reshape(n, count), dtype=dtype)
            out[:, at:at + count * dtype.itemsize] = column.view(np.uint8).reshape(n, count * dtype.itemsize)
        return out
