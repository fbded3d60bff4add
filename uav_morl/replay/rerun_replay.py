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
"""

import json
from pathlib import Path

import numpy as np

from msg_adapters import conversions as cv
from uav_morl.bags.reader import read_bag
from uav_morl.nodes import topics as tp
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


def replay(bag: str | Path, scenario: Scenario | None = None, save: str | Path | None = None, spawn: bool = False,
           damage: list | None = None) -> dict:
    """Write (``save``) or show (``spawn``) the bag's missions; returns what was logged, counted."""
    import rerun as rr

    scenario = scenario or Scenario.load()
    rec = rr.RecordingStream("uav_morl", recording_id=f"replay-{Path(bag).stem}")
    if save is not None:
        Path(save).parent.mkdir(parents=True, exist_ok=True)
        rec.save(str(save), default_blueprint=blueprint())
    elif spawn:
        rec.spawn(default_blueprint=blueprint())
    else:
        raise ValueError("replay needs save=PATH or spawn=True")
    rr_ = _Bound(rr, rec)
    counts = {"buildings": log_city(rr_, scenario, City.load(scenario.city_path)), "missions": 0, "slots": 0}
    k = scenario.num_devices
    for name in ("battery", "collected"):
        rr_.log(f"plots/{name}", rr.SeriesLines(names=name), static=True)
    for d in range(k):
        rr_.log(f"plots/snr/device{d}", rr.SeriesLines(names=f"device {d}"), static=True)
    for name in ("w_data", "w_energy"):
        rr_.log(f"plots/preference/{name}", rr.SeriesLines(names=name), static=True)
    device_xy = remaining = None
    path: list = []
    collected_total = 0.0
    mission_start = None
    preference = None
    for m in read_bag(bag, topics={tp.DEVICE_POSITIONS, tp.TRANSITION, tp.PREFERENCE}, damage=damage):
        if m.topic == tp.PREFERENCE:
            try:
                preference = cv.parse_preference(m.msg)
            except cv.MalformedMessage:
                pass
            continue
        if m.topic == tp.DEVICE_POSITIONS:
            t0 = cv.slot_of(m.msg.header, scenario.slot)
            if mission_start is not None and t0 <= mission_start:
                continue
            mission_start, device_xy = t0, cv.parse_device_poses(m.msg)
            remaining = np.full(len(device_xy), scenario.initial_data)
            path, collected_total = [], 0.0
            counts["missions"] += 1
            continue
        tr = json.loads(m.msg.data)
        if device_xy is None:
            continue
        slot = tr["slot"]
        rec.set_time("slot", sequence=slot)
        x, y = tr["position"]
        path.append((x, y, scenario.altitude))
        served = int(np.argmax(tr["collected_by_device"])) if tr["collected"] > 0 else -1
        _log_slot(rr_, rr, scenario, device_xy, remaining, path, served, tr, collected_total,
                  tr.get("preference") or (preference.tolist() if preference is not None else None))
        remaining = remaining - np.asarray(tr["collected_by_device"])
        collected_total += tr["collected"]
        counts["slots"] += 1
        if tr["terminated"] or tr["truncated"]:
            rec.set_time("slot", sequence=slot + 1)
            nx, ny = tr["next_position"]
            path.append((nx, ny, scenario.altitude))
            rr_.log("world/uav", rr.Points3D([path[-1]], colors=[(220, 30, 30)], radii=5))
            rr_.log("world/trajectory", rr.LineStrips3D([path], colors=[(220, 30, 30)], radii=1.5))
            rr_.log("world/link", rr.Clear(recursive=False))
            _log_devices(rr_, rr, device_xy, remaining, scenario)
            rr_.log("plots/battery", rr.Scalars(tr["battery"] - tr["energy"]))
            rr_.log("plots/collected", rr.Scalars(collected_total))
    rec.flush()
    if save is not None:
        rec.disconnect()
    return counts


def _log_devices(rr_, rr, device_xy, remaining, s):
    left = np.clip(remaining / s.initial_data, 0.0, 1.0)[:, None]
    colours = (EMPTY + (FULL - EMPTY) * left).astype(np.uint8)
    rr_.log("world/devices", rr.Points3D([(x, y, 0.0) for x, y in device_xy], colors=colours, radii=5,
                                         labels=[f"{r:.0f}" for r in remaining]))


def _log_slot(rr_, rr, s, device_xy, remaining, path, served, tr, collected_total, preference):
    rr_.log("world/uav", rr.Points3D([path[-1]], colors=[(220, 30, 30)], radii=5))
    rr_.log("world/trajectory", rr.LineStrips3D([path], colors=[(220, 30, 30)], radii=1.5))
    _log_devices(rr_, rr, device_xy, remaining, s)
    if served >= 0:
        dx, dy = device_xy[served]
        rr_.log("world/link", rr.LineStrips3D([[path[-1], (dx, dy, 0.0)]], colors=[(40, 200, 255)], radii=1.0))
    else:
        rr_.log("world/link", rr.Clear(recursive=False))
    rr_.log("plots/battery", rr.Scalars(tr["battery"]))
    rr_.log("plots/collected", rr.Scalars(collected_total))
    for d, snr in enumerate(tr.get("snr", [])):
        rr_.log(f"plots/snr/device{d}", rr.Scalars(snr))
    if preference is not None:
        rr_.log("plots/preference/w_data", rr.Scalars(preference[0]))
        rr_.log("plots/preference/w_energy", rr.Scalars(preference[1]))


class _Bound:
    """``rr.log`` bound to one recording stream."""

    def __init__(self, rr, rec):
        self.rr, self.rec = rr, rec

    def log(self, path, entity, static: bool = False):
        self.rr.log(path, entity, static=static, recording=self.rec)

    def __getattr__(self, name):              # the archetypes: rr_.Points3D is rerun.Points3D
        return getattr(self.rr, name)
