"""The command line: the city generator and the demo write what they announce."""

import os

import numpy as np

from uav_morl.cli import main
from uav_morl.scenario import PARAMS_DIR
from uav_morl.sim.city import City


def test_city_command(tmp_path, capsys):
    out = tmp_path / "city.npz"
    assert main(["city", "--seed", "9", "--out", str(out)]) == 0
    assert np.array_equal(City.load(out).heights, City.generate(9).heights)
    assert (tmp_path / "city.png").stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out
    stamp = out.stat().st_mtime_ns
    assert main(["city", "--seed", "9", "--out", str(out)]) == 0          # same city: the file is kept
    assert out.stat().st_mtime_ns == stamp and "kept" in capsys.readouterr().out


def test_demo_flies_four_missions_over_the_graph_and_writes_bags_rerun_and_pictures(tmp_path, capsys):
    from graph_support import unique_domain
    from msg_adapters.transition import parse_transition
    from uav_morl.bags.reader import read_bag
    from uav_morl.bags.transitions import transitions_from_bags
    from uav_morl.scenario import Scenario
    os.environ["ROS_DOMAIN_ID"] = str(unique_domain())
    assert main(["demo", "--out", str(tmp_path), "--placements", "1"]) == 0
    text = capsys.readouterr().out
    for name in ("energy first", "balanced", "data first", "switched mid-flight", "rerun ", "trajectories.png"):
        assert name in text
    bags = sorted((tmp_path / "bags").glob("mission*.mcap"))
    assert len(bags) == 4
    switched = [parse_transition(m.msg) for m in read_bag(bags[3], topics={"/mission/transition"})]
    prefs = [tuple(t["preference"]) for t in switched]
    assert prefs[0] == (0.0, 1.0) and prefs[-1] == (1.0, 0.0)              # switched on /preference mid-flight
    assert all(len(transitions_from_bags([b], Scenario.load())) > 20 for b in bags)
    for name in ("trajectories.png", "front.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert (tmp_path / "demo.rrd").stat().st_size > 50_000
    # the fifth mission: the generalist at K = 10 over the same graph, its own scenario given to every node
    assert "K = 10" in text and (tmp_path / "trajectory_k10.png").stat().st_size > 10_000
    k10 = [parse_transition(m.msg) for m in read_bag(tmp_path / "bags" / "k10.mcap", topics={"/mission/transition"})]
    assert len(k10) > 20 and k10[-1]["terminated"] and all(t["preference"] == [1.0, 0.0] for t in k10)
    assert len(k10[0]["collected_by_device"]) == 10 and sum(t["collected"] for t in k10) > 0


def test_the_demo_flies_the_scenario_it_is_given_and_refuses_one_its_policy_was_not_trained_for(tmp_path, capsys):
    code = main(["demo", "--out", str(tmp_path), "--params", str(PARAMS_DIR / "scenario_k10.yaml"), "--generalist", ""])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1         # the K = 6 specialist names what differs, on one line
    assert "num_devices" in err and "10" in err and "Traceback" not in err
    assert not (tmp_path / "bags" / "demo.mcap").exists()


def test_the_demo_splits_its_bag_by_mission_in_log_time_order(tmp_path):
    """The recorder writes a batch topic by topic: the next mission's positions may come first in the file."""
    from msg_adapters import conversions as cv
    from msg_adapters import topics as tp
    from msg_adapters.std_msgs import String
    from uav_morl.bags.reader import read_bag
    from uav_morl.bags.writer import BagWriter
    from uav_morl.drivers.demo import split_bag
    bag = tmp_path / "demo.mcap"
    positions = cv.device_poses(np.zeros((6, 2)), 0, 1.0)
    with BagWriter(bag) as writer:
        for topic, msg, t in [(tp.DEVICE_POSITIONS, positions, 1), (tp.STATUS, String("first a"), 2),
                              (tp.STATUS, String("first b"), 3), (tp.DEVICE_POSITIONS, positions, 5),
                              (tp.STATUS, String("first c"), 4), (tp.STATUS, String("second a"), 6)]:
            writer.write(topic, msg, t)
    first, second = split_bag(bag, tmp_path)
    said = [[m.msg.data for m in read_bag(p, topics={tp.STATUS})] for p in (first, second)]
    assert said == [["first a", "first b", "first c"], ["second a"]]
