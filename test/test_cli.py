"""The command line: the city generator and the demo write what they announce."""

import os

import numpy as np

from uav_morl.cli import main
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
