"""``/mission/transition``: the account of one slot as a self-describing ``std_msgs/Float64MultiArray`` record.

One message per slot holds everything a replay buffer needs to rebuild (s, a, r, s', mask, mask', done) exactly —
the slot's position, battery and SNRs, the applied action, what each device delivered, the vector reward, both
masks, the next position and the next slot's SNRs — plus what a viewer wants (the action asked, refusals, the
preference in force).

**Layout.** One dimension whose ``label`` names the fields in record order — ``name`` for one number,
``name:n`` for n of them, separated by spaces (``slot mission step ... snr:6 next_snr:6 terminated truncated
preference:2``) — and whose ``size`` is the record's length, so ``ros2 topic echo`` shows what the numbers are.
(One dimension per field would say the same in ``MultiArrayDimension`` terms, but each costs ~10 µs to serialise
in cyclonedds' Python binding, 21 of them 240 µs a slot.) Integers and flags are exact in float64, floats are the
simulator's own float64 values, so the record crosses the wire bit for bit. A preference not (yet) known is NaN,
NaN. For K devices the record has 30 + 3K numbers and its CDR bytes differ between slots only in ``data`` — which
is what lets ``uav-morl collect`` write it vectorised (:mod:`msg_adapters.cdr_template`).

This replaces the JSON text of earlier versions: parsing JSON cost more than the rest of a slot, and bags of JSON
could not be written at 50 000 slots per second.
"""

import numpy as np

from msg_adapters.cdr_template import CdrTemplate
from msg_adapters.conversions import MalformedMessage
from msg_adapters.encoded import Encoded
from msg_adapters.quoting import quote
from msg_adapters.std_msgs import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

NUM_ACTIONS = 5
INTEGERS = ("slot", "mission", "step", "asked", "action")
FLAGS = ("refused", "timed_out", "terminated", "truncated")
INTEGER_LISTS = ("mask", "next_mask")
_VECTORS = ("collected_by_device", "snr", "next_snr")        # per device: written name:K even for K = 1


def fields(num_devices: int) -> tuple[tuple[str, int], ...]:
    """(name, length) of every field, in record order."""
    k = num_devices
    return (("slot", 1), ("mission", 1), ("step", 1), ("asked", 1), ("action", 1), ("refused", 1),
            ("timed_out", 1), ("collected", 1), ("collected_by_device", k), ("energy", 1), ("reward", 2),
            ("mask", NUM_ACTIONS), ("next_mask", NUM_ACTIONS), ("position", 2), ("next_position", 2),
            ("battery", 1), ("snr", k), ("next_snr", k), ("terminated", 1), ("truncated", 1), ("preference", 2))


def offsets(num_devices: int) -> dict[str, slice]:
    out, at = {}, 0
    for name, size in fields(num_devices):
        out[name] = slice(at, at + size)
        at += size
    return out


def record_size(num_devices: int) -> int:
    return sum(size for _, size in fields(num_devices))


def label(num_devices: int) -> str:
    return " ".join(name if size == 1 and name not in _VECTORS else f"{name}:{size}"
                    for name, size in fields(num_devices))


def layout(num_devices: int) -> MultiArrayLayout:
    return MultiArrayLayout([MultiArrayDimension(label(num_devices), record_size(num_devices), 1)], 0)


def transition_message(**values) -> Float64MultiArray:
    """The record of one slot from its fields (lists for the vector ones); ``preference`` may be None."""
    k = len(values["snr"])
    return Float64MultiArray(layout(k), _record(k, values).tolist())


def encoded_transition(**values) -> Encoded:
    """The same record as CDR bytes, without cyclonedds' serialiser (~5 µs instead of ~100 µs): what the
    simulator node publishes every slot."""
    k = len(values["snr"])
    template = cdr_template(k)
    at = template.columns["data"][0]
    example = template.example
    return Encoded(Float64MultiArray, example[:at] + _record(k, values).astype("<f8").tobytes()
                   + example[at + 8 * record_size(k):])


_TEMPLATES: dict[int, CdrTemplate] = {}


def cdr_template(num_devices: int) -> CdrTemplate:
    """The record's CDR with ``data`` located (one field of 30 + 3K float64), built once per K."""
    k = num_devices
    if k not in _TEMPLATES:
        _TEMPLATES[k] = CdrTemplate(lambda data: Float64MultiArray(layout(k), data), {"data": ("f8", record_size(k))})
    return _TEMPLATES[k]


def _record(k: int, values: dict) -> np.ndarray:
    data = np.full(record_size(k), np.nan)
    for name, where in offsets(k).items():
        value = values.get(name)
        if value is None:
            if name == "preference":
                continue
            raise ValueError(f"transition record without {name!r}")
        value = np.asarray(value, np.float64).ravel()
        if len(value) != where.stop - where.start:
            raise ValueError(f"transition record: {name!r} holds {len(value)} numbers, the {k}-device layout has "
                             f"{where.stop - where.start}")
        data[where] = value
    return data


def parse_transition(msg: Float64MultiArray) -> dict:
    """The record as a dict (ints, bools and lists as the fields' kinds say); ``preference`` None where unknown.

    Raises :class:`MalformedMessage` naming what does not fit the layout, or a value that no slot can have (a
    non-integer slot or action, a flag or mask entry other than 0/1, a non-finite number outside the preference,
    a negative delivery)."""
    dims = msg.layout.dim
    tokens = dims[0].label.split() if len(dims) == 1 and len(dims[0].label) <= 4 * len(label(64)) else []
    if not tokens or tokens[0] != "slot" or not any(t.startswith("snr:") for t in tokens):
        raise MalformedMessage(f"transition record: expected one dimension labelled 'slot mission step ... snr:<K> "
                               f"...', got {len(dims)} dimension(s), the first {quote(dims[0].label) if dims else ''}")
    count = next(t for t in tokens if t.startswith("snr:"))[4:]
    if not (count.isascii() and count.isdigit() and 0 < int(count) <= 1024):
        raise MalformedMessage(f"transition record: bad device count in {quote(dims[0].label)}")
    k = int(count)
    if dims[0].label != label(k) or dims[0].size != record_size(k):
        raise MalformedMessage(f"transition record: layout {quote(dims[0].label)} (size {dims[0].size}) is not the "
                               f"{k}-device layout")
    if len(msg.data) != record_size(k):
        raise MalformedMessage(f"transition record: {len(msg.data):,} numbers, the {k}-device layout has "
                               f"{record_size(k)}")
    data = np.asarray(msg.data, np.float64)
    out: dict = {}
    for name, where in offsets(k).items():
        v = data[where]
        if name == "preference":
            out[name] = None if np.isnan(v).any() else v.tolist()
            continue
        if not np.all(np.isfinite(v)):
            raise MalformedMessage(f"transition record: {name!r} holds non-finite values {quote(v)}")
        if name in INTEGERS or name in FLAGS or name in INTEGER_LISTS:
            low, high = _RANGES.get(name, (0, 1))
            if not np.all((v == np.round(v)) & (v >= low) & (v <= high)):
                raise MalformedMessage(f"transition record: {name!r} must hold integers in [{low:g}, {high:g}], got "
                                       f"{quote(v)}")
        if name in INTEGERS:
            out[name] = int(v[0])
        elif name in FLAGS:
            out[name] = bool(v[0])
        elif name in INTEGER_LISTS:
            out[name] = [int(x) for x in v]
        elif len(v) == 1 and name not in _VECTORS:
            out[name] = float(v[0])
        else:
            out[name] = v.tolist()
    if min(out["collected_by_device"]) < 0 or out["collected"] < 0:
        raise MalformedMessage(f"transition record: negative deliveries {quote(out['collected_by_device'])}")
    return out


_RANGES = {"slot": (0, 2.0 ** 53), "mission": (0, 2.0 ** 53), "step": (0, 2.0 ** 53), "asked": (-2.0 ** 53, 2.0 ** 53),
           "action": (0, NUM_ACTIONS - 1)}
"""Integer fields' ranges (flags and masks: 0 or 1). ``asked`` is what the command said (−1: no command), which
may be any integer: an action out of range is refused and recorded as asked."""
