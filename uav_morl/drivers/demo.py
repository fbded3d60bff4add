"""``uav-morl demo``: the newcomer's tour — the node graph over DDS, flying the shipped MOSAC-τ policy.

One graph (four processes over Cyclone DDS on loopback, lockstep, paced so it can be watched) flies four missions
over one held-out placement: at w = (0, 1), (0.5, 0.5), (1, 0), and a fourth that starts at (0, 1) and is switched
to (1, 0) mid-flight by this process publishing on ``/preference``, as ``uav-morl preference 1 0`` would from
another terminal; the policy homes once every buffer is empty (:mod:`uav_morl.sim.homing`). A recorder node writes
everything to MCAP (split afterwards into one bag per mission); the bag becomes a Rerun recording; the trajectories
are drawn on the city map and the policy's Pareto front beside the Naive rule's; a table summarises each mission,
and the commands to open the results are printed. Then a second graph, every node given another scenario of the
generalist's family (``params/scenario_k10.yaml``: K = 10), flies the shipped generalist once at w = (1, 0), beside
Naive's rule for every device and the planner's answer on the same placement.
"""

import os
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters.transition import parse_transition
from uav_morl.bags.reader import read_bag
from uav_morl.bags.writer import BagWriter
from msg_adapters import topics as tp
from uav_morl.nodes.node import Node
from uav_morl.runtime.launcher import NODES, Graph

HOMING = True                 # the policy node's homing, and the in-process front's (uav_morl.sim.homing)
MISSIONS = [("energy first", (0.0, 1.0)), ("balanced", (0.5, 0.5)), ("data first", (1.0, 0.0)),
            ("switched mid-flight", (0.0, 1.0))]
SWITCH_TO = (1.0, 0.0)


class _Watcher(Node):
    name = "demo"


def start_watching(domain: int):
    """This process's DDS participant: the transitions' reader, the ``/preference`` writer and the watcher's
    status, which the simulator waits for; one for every graph the demo launches."""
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
    return dds, transitions


def fly_missions(out: Path, policy: str, seed: int, switch_slot: int | None, watching, console,
                 missions=MISSIONS, scenario_file: str | None = None, bag_name: str = "demo.mcap",
                 pace_hz: float = 60.0):
    """Run the graph over ``missions`` (the last switched to :data:`SWITCH_TO` at ``switch_slot``, unless None)
    in the scenario of ``scenario_file`` (the mission file's when None); returns the bag path and the
    transitions of each mission."""
    dds, transitions = watching
    bag = out / "bags" / bag_name
    peers = ["device_node", "scheduler_node", "policy_node", "recorder_node", "demo"]
    overrides = {"sim_node": {"seed": seed, "missions": len(missions), "repeat_seed": True, "mission_pause": 0.4,
                              "pace_hz": pace_hz, "wait_for": peers},
                 "policy_node": {"policy": policy, "preference": list(missions[0][1]), "homing": HOMING,
                                 # each mission's own preference, set by the node as the mission starts: a message
                                 # sent during the pause between missions could arrive late on a loaded machine
                                 "mission_preferences": [float(v) for _, w in missions for v in w]},
                 "recorder_node": {"path": str(bag)}}
    nodes = ("recorder_node",) + NODES
    if scenario_file is not None:
        for node in nodes:
            overrides.setdefault(node, {})["scenario"] = str(Path(scenario_file).resolve())
    log = open(out / "graph.log", "a")
    per_mission: list[list[dict]] = [[] for _ in missions]
    switched_at = None
    from rich.progress import Progress
    with Progress(console=console, transient=True) as progress, \
            Graph(overrides=overrides, stderr=log, nodes=nodes) as graph:
        task = progress.add_task("starting the node graph (4 processes + recorder over DDS) ...", total=None)
        while graph.procs["sim_node"].poll() is None:
            for msg in transitions.take(N=256):
                if not isinstance(msg, tp.TOPICS[tp.TRANSITION].type):
                    continue
                tr = parse_transition(msg)
                m = tr["mission"]
                if m >= len(missions):
                    continue
                per_mission[m].append(tr)
                name, w = missions[m]
                progress.update(task, description=f"mission {m + 1}/{len(missions)} ({name}, w = {w}): slot "
                                                  f"{tr['step'] + 1}, battery {tr['battery'] - tr['energy']:g}")
                if switch_slot is not None and m == len(missions) - 1 and switched_at is None \
                        and tr["step"] + 1 >= switch_slot:
                    dds.publish(tp.PREFERENCE, cv.preference_message(SWITCH_TO))
                    switched_at = tr["step"] + 1
            time.sleep(0.002)
        time.sleep(0.2)
        for msg in transitions.take(N=256):               # what arrived after the simulator's last poll
            if isinstance(msg, tp.TOPICS[tp.TRANSITION].type):
                tr = parse_transition(msg)
                if tr["mission"] < len(missions) and tr not in per_mission[tr["mission"]]:
                    per_mission[tr["mission"]].append(tr)
    log.close()
    return bag, per_mission


def split_bag(bag: Path, out_dir: Path) -> list[Path]:
    """One bag per mission (each with its /devices/positions), from the recorder's single bag, split in log-time
    order: the recorder writes a batch topic by topic, so on a loaded machine the next mission's positions can come
    before the last transitions of the one before in file order (what :func:`uav_morl.bags.transitions.missions_of`
    answers with the slots, for transitions only; here every topic is split)."""
    paths, writer, mission = [], None, -1
    latched = []
    for m in sorted(read_bag(bag), key=lambda m: m.log_time_ns):      # stable: file order within a timestamp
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


class Flown(NamedTuple):
    """One mission's line of the table, and its path for the map."""

    name: str
    preference: str
    data: float
    share: float
    battery: float
    slots: int
    arrived: bool
    path: np.ndarray | None


def _rows(scenario, missions, flown) -> list[Flown]:
    rows = []
    for (name, w), trs in zip(missions, flown):
        data = sum(t["collected"] for t in trs)
        battery = sum(t["energy"] for t in trs)
        arrived = bool(trs) and trs[-1]["terminated"]
        pref = f"{w}" if name != "switched mid-flight" else \
            f"{w} → {SWITCH_TO} at slot {next((t['step'] for t in trs if t['preference'] != list(w)), '—')}"
        path = np.array([t["position"] for t in trs] + [trs[-1]["next_position"]]) if trs else None
        rows.append(Flown(name, pref, data, data / scenario.total_data, battery, len(trs), arrived, path))
    return rows


def fly_other_scenario(out: Path, generalist: str, scenario_file: str, seed: int, watching, console) -> list[Path]:
    """The generalist over the node graph in another scenario (another K), at w = (1, 0), beside Naive's rule
    for every device and the planner's answer on the same placement (the fast simulator)."""
    from rich.table import Table

    from uav_morl.learn.policy import MosacPolicy
    from uav_morl.references.naive import naive_results
    from uav_morl.references.planner import evaluate_planner
    from uav_morl.scenario import Scenario
    from uav_morl.sim.render import save_map
    from uav_morl.sim.world import world_for

    scenario = Scenario.load(scenario_file)
    policy = MosacPolicy.load(generalist, scenario)          # refuses a scenario outside its family, naming it
    world = world_for(scenario)
    name = f"data first, K = {scenario.num_devices}"
    console.print(f"\n[bold]another scenario[/bold]: {scenario_file} (K = {scenario.num_devices}, battery "
                  f"{scenario.battery_capacity:g}), the generalist {generalist} (trained {policy.meta['step']:,} "
                  f"steps over its family), one mission at w = (1, 0) over the node graph ...")
    bag, flown = fly_missions(out, str(Path(generalist).resolve()), seed, None, watching, console,
                              missions=[(name, (1.0, 0.0))], scenario_file=scenario_file,
                              bag_name=f"k{scenario.num_devices}.mcap")
    (row,) = _rows(scenario, [(name, (1.0, 0.0))], flown)
    naive = naive_results(world, [seed])[scenario.num_devices, 0]             # N = K: every device
    planner = evaluate_planner(world, placements=1, seed_base=seed, weights=np.array([[1.0, 0.0]]))
    planned = (float(planner.data[0]), float(planner.battery[0]))
    table = Table(title=f"K = {scenario.num_devices}, placement seed {seed}, w = (1, 0)")
    for column in ("who", "data collected", "of total", "battery used"):
        table.add_column(column, justify="right")
    table.add_row("generalist (node graph)", f"{row.data:,.0f}", f"{row.share:.1%}", f"{row.battery:g}")
    table.add_row(f"Naive, N = {scenario.num_devices}", f"{naive[0]:,.0f}", f"{naive[0] / scenario.total_data:.1%}",
                  f"{naive[1]:g}")
    table.add_row("planner", f"{planned[0]:,.0f}", f"{planned[0] / scenario.total_data:.1%}", f"{planned[1]:g}")
    console.print(table)
    device_xy = next(m.msg for m in read_bag(bag, topics={tp.DEVICE_POSITIONS}))
    picture = save_map(out / f"trajectory_k{scenario.num_devices}.png", world, cv.parse_device_poses(device_xy),
                       [row.path] if row.path is not None else [],
                       [f"generalist, w = (1, 0): {row.share:.0%} data, {row.battery:g} battery"],
                       title=f"The generalist at K = {scenario.num_devices} over the node graph, placement seed {seed}")
    return [bag, picture]


def run_demo(out: str | Path, policy: str, seed: int, switch_slot: int, placements: int, console,
             params: str | Path | None = None, generalist: str | None = None,
             other_params: str | Path | None = None) -> int:
    from rich.table import Table

    from uav_morl.evaluation.fronts import evaluate_preference_policy
    from uav_morl.references.naive import evaluate_naive
    from uav_morl.evaluation.figures import front_figure
    from uav_morl.learn.policy import MosacPolicy
    from uav_morl.rerun.recording import replay
    from uav_morl.scenario import DEFAULT_SCENARIO_FILE, Scenario
    from uav_morl.sim.render import save_map
    from uav_morl.sim.world import world_for

    started = time.perf_counter()
    out = Path(out)
    (out / "bags").mkdir(parents=True, exist_ok=True)
    (out / "graph.log").write_text("")
    params = str(params or DEFAULT_SCENARIO_FILE)
    scenario = Scenario.load(params)
    world = world_for(scenario)
    mosac = MosacPolicy.load(policy, scenario, homing=HOMING)      # as the graph's policy node flies it
    console.print(f"[bold]uav_morl demo[/bold]: {mosac.meta['algorithm']} ({policy}, trained "
                  f"{mosac.meta['step']:,} steps) on held-out placement seed {seed}; K = {scenario.num_devices} "
                  f"devices × {scenario.initial_data:g} data units, battery {scenario.battery_capacity:g}")
    watching = start_watching(200 + os.getpid() % 30)
    bag, missions = fly_missions(out, str(Path(policy).resolve()), seed, switch_slot, watching, console,
                                 scenario_file=params)
    bags = split_bag(bag, out / "bags")
    table = Table(title=f"Four missions over the node graph (placement seed {seed}, lockstep over DDS)")
    for column in ("mission", "preference", "data collected", "of total", "battery used", "slots", "arrived"):
        table.add_column(column, justify="right")
    paths, labels = [], []
    for name, pref, data, share, battery, slots, arrived, path in _rows(scenario, MISSIONS, missions):
        table.add_row(name, pref, f"{data:,.0f}", f"{share:.1%}", f"{battery:g}", str(slots),
                      "yes" if arrived else "NO")
        if path is not None:
            paths.append(path)
            labels.append(f"{name} {pref}: {share:.0%} data, {battery:g} battery")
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
    reports = [evaluate_preference_policy(world, mosac.act_batch, "MOSAC-τ (greedy, homing)",
                                          placements=placements),
               evaluate_naive(world, placements=placements), evaluate_planner(world, placements=placements)]
    written.append(front_figure(out / "front.png", reports,
                                "MOSAC-τ beside Naive and the full-knowledge planner, held-out placements"))
    for r in reports:
        console.print(f"  {r.name}: hypervolume {r.metrics['hypervolume']:.4f}")
    other = []
    if generalist and other_params:
        if Path(generalist).exists():
            other = fly_other_scenario(out, generalist, str(other_params), seed, watching, console)
        else:
            console.print(f"(no generalist policy at {generalist}: the mission in {other_params} is left out)")
    console.print(f"\nwrote {len(bags)} mission bags in {out / 'bags'} (and the whole run, {bag.name}), "
                  f"{rrd} ({counts['slots']} slots), {out / 'trajectories.png'}, {out / 'front.png'}, "
                  + "".join(f"{p}, " for p in other)
                  + f"node logs in {out / 'graph.log'}  ({time.perf_counter() - started:.0f} s)")
    console.print("[bold]open the results:[/bold]\n"
                  f"  rerun {rrd}                       # the 3-D replay with its time series (pip's rerun-sdk)\n"
                  f"  xdg-open {out / 'trajectories.png'}; xdg-open {out / 'front.png'}\n"
                  f"  .venv/bin/uav-morl replay {bags[-1]} --spawn   # one mission, live in a viewer\n"
                  "  .venv/bin/uav-morl launch --mode realtime --rate-hz 5 --missions 0   # fly; in another "
                  "terminal: .venv/bin/uav-morl preference 1 0")
    return 0
