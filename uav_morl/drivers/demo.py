"""``uav-morl demo``: the newcomer's tour — the node graph over DDS, flying the shipped MOSAC-τ policy.

One graph (four processes over Cyclone DDS on loopback, lockstep, paced so it can be watched) flies four missions
over one held-out placement: at w = (0, 1), (0.5, 0.5), (1, 0), and a fourth that starts at (0, 1) and is switched
to (1, 0) mid-flight by this process publishing on ``/preference``, as ``uav-morl preference 1 0`` would from
another terminal. A recorder node writes everything to MCAP (split afterwards into one bag per mission); the bag
becomes a Rerun recording; the trajectories are drawn on the city map and the policy's Pareto front beside the
Naive rule's; a table summarises each mission, and the commands to open the results are printed.
"""

import os
import time
from pathlib import Path

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters.transition import parse_transition
from uav_morl.bags.reader import read_bag
from uav_morl.bags.writer import BagWriter
from msg_adapters import topics as tp
from uav_morl.nodes.node import Node
from uav_morl.runtime.launcher import NODES, Graph

MISSIONS = [("energy first", (0.0, 1.0)), ("balanced", (0.5, 0.5)), ("data first", (1.0, 0.0)),
            ("switched mid-flight", (0.0, 1.0))]
SWITCH_TO = (1.0, 0.0)


class _Watcher(Node):
    name = "demo"


def fly_missions(out: Path, policy: str, seed: int, switch_slot: int, domain: int, console, pace_hz: float = 60.0):
    """Run the graph; returns the bag path and the transitions of each mission."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(domain))
    from uav_morl.runtime.dds import DdsParticipant
    dds = DdsParticipant()
    transitions = dds.reader(tp.TRANSITION)
    dds.writer(tp.PREFERENCE)     # made before the graph starts: /preference is volatile, and a writer made at the
    #                               moment of the switch might not be matched to the policy node yet (sample lost)
    watcher = _Watcher()
    watcher.start(dds)
    watcher.bus.log = lambda level, text: None
    watcher.publish_status("watching")
    bag = out / "bags" / "demo.mcap"
    peers = ["device_node", "scheduler_node", "policy_node", "recorder_node", "demo"]
    overrides = {"sim_node": {"seed": seed, "missions": len(MISSIONS), "repeat_seed": True, "mission_pause": 0.4,
                              "pace_hz": pace_hz, "wait_for": peers},
                 "policy_node": {"policy": policy, "preference": list(MISSIONS[0][1])},
                 "recorder_node": {"path": str(bag)}}
    log = open(out / "graph.log", "w")
    per_mission: list[list[dict]] = [[] for _ in MISSIONS]
    switched_at = None
    from rich.progress import Progress
    with Progress(console=console, transient=True) as progress, \
            Graph(overrides=overrides, stderr=log, nodes=("recorder_node",) + NODES) as graph:
        task = progress.add_task("starting the node graph (4 processes + recorder over DDS) ...", total=None)
        while graph.procs["sim_node"].poll() is None:
            for msg in transitions.take(N=256):
                if not isinstance(msg, tp.TOPICS[tp.TRANSITION].type):
                    continue
                tr = parse_transition(msg)
                m = tr["mission"]
                per_mission[m].append(tr)
                name, w = MISSIONS[m]
                progress.update(task, description=f"mission {m + 1}/{len(MISSIONS)} ({name}, w = {w}): slot "
                                                  f"{tr['step'] + 1}, battery {tr['battery'] - tr['energy']:g}")
                if m == len(MISSIONS) - 1 and switched_at is None and tr["step"] + 1 >= switch_slot:
                    dds.publish(tp.PREFERENCE, cv.preference_message(SWITCH_TO))
                    switched_at = tr["step"] + 1
                if (tr["terminated"] or tr["truncated"]) and m + 1 < len(MISSIONS):
                    dds.publish(tp.PREFERENCE, cv.preference_message(MISSIONS[m + 1][1]))   # during the pause
            time.sleep(0.002)
        time.sleep(0.2)
        for msg in transitions.take(N=256):               # what arrived after the simulator's last poll
            if isinstance(msg, tp.TOPICS[tp.TRANSITION].type):
                tr = parse_transition(msg)
                if tr not in per_mission[tr["mission"]]:
                    per_mission[tr["mission"]].append(tr)
    log.close()
    return bag, per_mission


def split_bag(bag: Path, out_dir: Path) -> list[Path]:
    """One bag per mission (each with its /devices/positions), from the recorder's single bag."""
    paths, writer, mission = [], None, -1
    latched = []
    for m in read_bag(bag):
        if m.topic == tp.DEVICE_POSITIONS:
            mission += 1
            if writer is not None:
                writer.close()
            name, _ = MISSIONS[min(mission, len(MISSIONS) - 1)]
            paths.append(out_dir / f"mission{mission + 1}_{name.replace(' ', '_')}.mcap")
            writer = BagWriter(paths[-1])
            for topic, msg, t in latched:
                writer.write(topic, msg, t)
        if writer is None:
            if m.topic == tp.MARKERS:
                latched.append((m.topic, m.msg, m.log_time_ns))
            continue
        writer.write(m.topic, m.msg, m.log_time_ns)
    if writer is not None:
        writer.close()
    return paths


def run_demo(out: str | Path, policy: str, seed: int, switch_slot: int, placements: int, console) -> int:
    from rich.table import Table

    from uav_morl.evaluation.fronts import evaluate_preference_policy
    from uav_morl.references.naive import evaluate_naive
    from uav_morl.evaluation.figures import front_figure
    from uav_morl.learn.policy import MosacPolicy
    from uav_morl.rerun.recording import replay
    from uav_morl.scenario import Scenario
    from uav_morl.sim.render import save_map
    from uav_morl.sim.world import world_for

    started = time.perf_counter()
    out = Path(out)
    (out / "bags").mkdir(parents=True, exist_ok=True)
    scenario = Scenario.load()
    world = world_for(scenario)
    mosac = MosacPolicy.load(policy, scenario)
    console.print(f"[bold]uav_morl demo[/bold]: {mosac.meta['algorithm']} ({policy}, trained "
                  f"{mosac.meta['step']:,} steps) on held-out placement seed {seed}; K = {scenario.num_devices} "
                  f"devices × {scenario.initial_data:g} data units, battery {scenario.battery_capacity:g}")
    bag, missions = fly_missions(out, str(Path(policy).resolve()), seed, switch_slot, 200 + os.getpid() % 30,
                                 console)
    bags = split_bag(bag, out / "bags")
    table = Table(title=f"Four missions over the node graph (placement seed {seed}, lockstep over DDS)")
    for column in ("mission", "preference", "data collected", "of total", "battery used", "slots", "arrived"):
        table.add_column(column, justify="right")
    paths, labels = [], []
    for (name, w), trs in zip(MISSIONS, missions):
        data = sum(t["collected"] for t in trs)
        battery = sum(t["energy"] for t in trs)
        arrived = bool(trs) and trs[-1]["terminated"]
        pref = f"{w}" if name != "switched mid-flight" else \
            f"{w} → {SWITCH_TO} at slot {next((t['step'] for t in trs if t['preference'] != list(w)), '—')}"
        table.add_row(name, pref, f"{data:,.0f}", f"{data / scenario.total_data:.1%}", f"{battery:g}",
                      str(len(trs)), "yes" if arrived else "NO")
        if trs:
            paths.append(np.array([t["position"] for t in trs] + [trs[-1]["next_position"]]))
            labels.append(f"{name} {pref}: {data / scenario.total_data:.0%} data, {battery:g} battery")
    console.print(table)
    device_xy = next(m.msg for m in read_bag(bags[0], topics={tp.DEVICE_POSITIONS}))
    written = [save_map(out / "trajectories.png", world, cv.parse_device_poses(device_xy), paths, labels,
                        title=f"MOSAC-τ over the node graph, placement seed {seed}")]
    rrd = out / "demo.rrd"
    counts = replay(bag, scenario, save=rrd)
    written.append(rrd)
    console.print(f"evaluating the front on {placements} held-out placements × 101 preferences, with Naive and "
                  f"the planner ...")
    from uav_morl.references.planner import evaluate_planner
    reports = [evaluate_preference_policy(world, mosac.act_batch, "MOSAC-τ (greedy)", placements=placements),
               evaluate_naive(world, placements=placements), evaluate_planner(world, placements=placements)]
    written.append(front_figure(out / "front.png", reports,
                                "MOSAC-τ beside Naive and the full-knowledge planner, held-out placements"))
    for r in reports:
        console.print(f"  {r.name}: hypervolume {r.metrics['hypervolume']:.4f}")
    console.print(f"\nwrote {len(bags)} mission bags in {out / 'bags'} (and the whole run, {bag.name}), "
                  f"{rrd} ({counts['slots']} slots), {out / 'trajectories.png'}, {out / 'front.png'}, "
                  f"node logs in {out / 'graph.log'}  ({time.perf_counter() - started:.0f} s)")
    console.print("[bold]open the results:[/bold]\n"
                  f"  rerun {rrd}                       # the 3-D replay with its time series (pip's rerun-sdk)\n"
                  f"  xdg-open {out / 'trajectories.png'}; xdg-open {out / 'front.png'}\n"
                  f"  .venv/bin/uav-morl replay {bags[-1]} --spawn   # one mission, live in a viewer\n"
                  "  .venv/bin/uav-morl launch --mode realtime --rate-hz 5 --missions 0   # fly; in another "
                  "terminal: .venv/bin/uav-morl preference 1 0")
    return 0
