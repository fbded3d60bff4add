"""A bag (from the graph or from ``collect``) as a Rerun recording (DESIGN.md §8): ``uav-morl replay BAG``.

Entities, all on the ``slot`` timeline (sequence = the graph's slot counter):

* ``world/city`` — the buildings as 3-D boxes (static); ``world/start``, ``world/destination`` (static);
* ``world/devices`` — the devices as points coloured by what they still hold (orange full → grey empty), with
  their remaining data as labels;
* ``world/uav`` and ``world/trajectory`` — the UAV and the mission's path so far;
* ``world/link`` — the segment to the device served in the slot (cleared when nobody is served);
* ``plots/battery``, ``plots/collected`` (cumulative data units), ``plots/snr/device<k>`` (dB) and
  ``plots/preference/w_data``, ``plots/preference/w_energy`` — time series.

The default blueprint puts the 3-D view beside the four time-series views.

A message that does not decode or cannot be used (an empty PoseArray, a malformed transition record, another
number of devices than the scenario's) is skipped and counted (``refused``, with the reasons in
:attr:`RerunLogger.refusals`); the rest of the bag is replayed. ``replay`` writes its ``.rrd`` beside the target
and moves it into place only when the replay succeeded, so a failure leaves no partial recording behind.
"""

import os

from pathlib import Path

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters.transition import parse_transition
from uav_morl.bags.reader import read_bag
from msg_adapters import topics as tp
from uav_morl.scenario import Scenario
from uav_morl.sim.city import CELL, City

FULL, EMPTY = np.array([255, 140, 0]), np.array([150, 150, 150])


def blueprint():
    import rerun.blueprint as rrb
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="city"),
            rrb.Vertical(rrb.TimeSeriesView(origin="plots/battery", name="battery"),
                         rrb.TimeSeriesView(origin="plots/collected", name="collected data"),
                         rrb.TimeSeriesView(origin="plots/snr", name="SNR per device (dB)"),
                         rrb.TimeSeriesView(origin="plots/preference", name="preference")),
            column_shares=[3, 2]),
        collapse_panels=True)


def log_city(rr, scenario: Scenario, city: City) -> int:
    boxes = city.buildings()
    centers = [((a + c) * CELL / 2, (b + d) * CELL / 2, h / 2) for a, b, c, d, h in boxes]
    half = [((c - a) * CELL / 2, (d - b) * CELL / 2, h / 2) for a, b, c, d, h in boxes]
    shade = [(110 + int(h * 2), 115 + int(h * 2), 130 + int(h * 2)) for *_, h in boxes]
    rr.log("world/city", rr.Boxes3D(centers=centers, half_sizes=half, colors=shade, fill_mode="solid"), static=True)
    rr.log("world/start", rr.Points3D([(*scenario.start, scenario.altitude)], colors=[(50, 100, 255)], radii=6,
                                      labels=["p_I"]), static=True)
    rr.log("world/destination", rr.Points3D([(*scenario.destination, scenario.altitude)], colors=[(30, 180, 60)],
                                            radii=6, labels=["p_F"]), static=True)
    return len(boxes)


class RerunLogger:
    """Logs missions slot by slot to one Rerun recording stream: the bag replay's and the live view's core."""

    def __init__(self, rec, scenario: Scenario):
        import rerun as rr
        self.rec, self.s = rec, scenario
        self.rr = _Bound(rr, rec)
        self.counts = {"buildings": log_city(self.rr, scenario, City.load(scenario.city_path)), "missions": 0,
                       "slots": 0, "refused": 0}
        self.refusals: list[str] = []                            # the first few reasons
        for name in ("battery", "collected"):
            self.rr.log(f"plots/{name}", rr.SeriesLines(names=name), static=True)
        for d in range(scenario.num_devices):
            self.rr.log(f"plots/snr/device{d}", rr.SeriesLines(names=f"device {d}"), static=True)
        for name in ("w_data", "w_energy"):
            self.rr.log(f"plots/preference/{name}", rr.SeriesLines(names=name), static=True)
        self.device_xy = self.remaining = None
        self.mission_start = None
        self.path: list = []
        self.collected_total = 0.0
        self.preference = None

    def positions(self, msg) -> None:
        t0 = cv.slot_of(msg.header, self.s.slot)
        if self.mission_start is not None and t0 <= self.mission_start:
            return                                               # a latched copy of the mission in progress
        xy = cv.parse_device_poses(msg)
        if len(xy) != self.s.num_devices:
            raise cv.MalformedMessage(f"device positions: {len(xy):,} devices, the scenario has {self.s.num_devices}")
        self.mission_start, self.device_xy = t0, xy
        self.remaining = np.full(len(self.device_xy), self.s.initial_data)
        self.path, self.collected_total = [], 0.0
        self.counts["missions"] += 1

    def preference_message(self, msg) -> None:
        try:
            self.preference = cv.parse_preference(msg)
        except cv.MalformedMessage:
            pass                                                 # the policy node refuses it too

    def transition(self, msg) -> None:
        tr = parse_transition(msg)
        if self.device_xy is None:
            return
        if len(tr["snr"]) != self.s.num_devices:
            raise cv.MalformedMessage(f"transition record: {len(tr['snr'])} devices, the scenario has "
                                      f"{self.s.num_devices}")
        rr, s = self.rr, self.s
        slot = tr["slot"]
        self.rec.set_time("slot", sequence=slot)
        x, y = tr["position"]
        self.path.append((x, y, s.altitude))
        served = int(np.argmax(tr["collected_by_device"])) if tr["collected"] > 0 else -1
        preference = tr.get("preference") or (self.preference.tolist() if self.preference is not None else None)
        self._uav()
        self._devices()
        if served >= 0:
            dx, dy = self.device_xy[served]
            rr.log("world/link", rr.LineStrips3D([[self.path[-1], (dx, dy, 0.0)]], colors=[(40, 200, 255)],
                                                 radii=1.0))
        else:
            rr.log("world/link", rr.Clear(recursive=False))
        rr.log("plots/battery", rr.Scalars(tr["battery"]))
        rr.log("plots/collected", rr.Scalars(self.collected_total))
        for d, snr in enumerate(tr.get("snr", [])):
            rr.log(f"plots/snr/device{d}", rr.Scalars(snr))
        if preference is not None:
            rr.log("plots/preference/w_data", rr.Scalars(preference[0]))
            rr.log("plots/preference/w_energy", rr.Scalars(preference[1]))
        self.remaining = self.remaining - np.asarray(tr["collected_by_device"])
        self.collected_total += tr["collected"]
        self.counts["slots"] += 1
        if tr["terminated"] or tr["truncated"]:                  # the arrival, one slot later
            self.rec.set_time("slot", sequence=slot + 1)
            nx, ny = tr["next_position"]
            self.path.append((nx, ny, s.altitude))
            self._uav()
            rr.log("world/link", rr.Clear(recursive=False))
            self._devices()
            rr.log("plots/battery", rr.Scalars(tr["battery"] - tr["energy"]))
            rr.log("plots/collected", rr.Scalars(self.collected_total))

    def refuse(self, reason: str) -> None:
        self.counts["refused"] += 1
        if len(self.refusals) < 5:
            self.refusals.append(reason)

    def _uav(self):
        rr = self.rr
        rr.log("world/uav", rr.Points3D([self.path[-1]], colors=[(220, 30, 30)], radii=5))
        rr.log("world/trajectory", rr.LineStrips3D([self.path], colors=[(220, 30, 30)], radii=1.5))

    def _devices(self):
        rr = self.rr
        left = np.clip(self.remaining / self.s.initial_data, 0.0, 1.0)[:, None]
        colours = (EMPTY + (FULL - EMPTY) * left).astype(np.uint8)
        rr.log("world/devices", rr.Points3D([(x, y, 0.0) for x, y in self.device_xy], colors=colours, radii=5,
                                            labels=[f"{r:.0f}" for r in self.remaining]))


def open_stream(name: str, save: str | Path | None = None, spawn: bool = False):
    import rerun as rr
    rec = rr.RecordingStream("uav_morl", recording_id=name)
    if save is not None:
        Path(save).parent.mkdir(parents=True, exist_ok=True)
        rec.save(str(save), default_blueprint=blueprint())
    elif spawn:
        rec.spawn(default_blueprint=blueprint())
    else:
        raise ValueError("a Rerun view needs save=PATH or spawn=True")
    return rec


def replay(bag: str | Path, scenario: Scenario | None = None, save: str | Path | None = None, spawn: bool = False,
           damage: list | None = None) -> dict:
    """Write (``save``) or show (``spawn``) the bag's missions; returns what was logged, counted (``refused``:
    messages skipped, their first reasons under ``refusals``)."""
    scenario = scenario or Scenario.load()
    bag = Path(bag)
    if not bag.is_file():
        raise FileNotFoundError(f"bag not found: {bag}")
    with open(bag, "rb") as fh:
        fh.read(1)                                              # unreadable: fail before anything is written
    partial = None if save is None else Path(save).with_name(f".{Path(save).name}.{os.getpid()}.partial.rrd")
    rec = None
    try:
        rec = open_stream(f"replay-{bag.stem}", partial, spawn)
        logger = RerunLogger(rec, scenario)
        handlers = {tp.DEVICE_POSITIONS: logger.positions, tp.TRANSITION: logger.transition,
                    tp.PREFERENCE: logger.preference_message}
        undecodable: list = []
        for m in read_bag(bag, topics=set(handlers), damage=damage, undecodable=undecodable):
            try:
                handlers[m.topic](m.msg)
            except cv.MalformedMessage as err:
                logger.refuse(f"{m.topic} logged at {m.log_time_ns} ns: {err}")
        for u in undecodable:
            logger.refuse(str(u))
        if damage and damage[-1].offset == 0:                   # not a bag at all: nothing to show
            raise damage[-1]
        rec.flush()
        if save is not None:
            rec.disconnect()
            os.replace(partial, save)
            partial = None
    finally:
        if partial is not None:                                 # failed: no partial recording is left behind
            if rec is not None:
                rec.disconnect()
            partial.unlink(missing_ok=True)
    return {**logger.counts, "refusals": logger.refusals}


class _Bound:
    """``rr.log`` bound to one recording stream; the archetypes (``rr_.Points3D``) pass through."""

    def __init__(self, rr, rec):
        self.rr, self.rec = rr, rec

    def log(self, path, entity, static: bool = False):
        self.rr.log(path, entity, static=static, recording=self.rec)

    def __getattr__(self, name):
        return getattr(self.rr, name)
