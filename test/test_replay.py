"""Rerun: ``uav-morl replay`` writes a recording whose entities and row counts are read back with Rerun's
own CLI, and Rerun's MCAP importer accepts the project's bags."""

import os
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from uav_morl.drivers.collect import behaviour, collect

RERUN = shutil.which("rerun", path=os.path.dirname(sys.executable)) or shutil.which("rerun")
CHUNK = re.compile(r"Chunk\(\S+\) with (\d+) rows \([^)]*\) - (\S+) - data columns: \[([^\]]*)\]")
ENV = {**os.environ, "RERUN_ANALYTICS": "false"}


def rows(rrd: Path) -> Counter:
    out = subprocess.run([RERUN, "rrd", "print", str(rrd)], capture_output=True, text=True, env=ENV, check=True)
    counts: Counter = Counter()
    for n, entity, columns in CHUNK.findall(out.stdout):
        counts[(entity, columns.split(":")[0])] += int(n)
    return counts


@pytest.fixture(scope="module")
def bag(tmp_path_factory, world):
    out = tmp_path_factory.mktemp("bags")
    result = collect(world, behaviour("random", world.scenario, seed=5), episodes=3, out=out, num_envs=3, seed=5,
                     show_progress=False)
    return Path(result["path"]), result


def test_replay_writes_the_city_devices_uav_link_and_time_series(bag, tmp_path, scenario):
    path, result = bag
    rrd = tmp_path / "replay.rrd"
    done = subprocess.run([sys.executable, "-m", "uav_morl.cli", "replay", str(path), "--save", str(rrd)],
                          capture_output=True, text=True, env=ENV, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"3 mission(s), {result['slots']:,} slots" in done.stdout
    counts = rows(rrd)
    slots, missions = result["slots"], result["missions"]
    assert counts[("/world/city", "Boxes3D")] == 1
    assert counts[("/world/start", "Points3D")] == 1 and counts[("/world/destination", "Points3D")] == 1
    assert counts[("/world/uav", "Points3D")] == slots + missions          # every slot, and the arrival
    assert counts[("/world/devices", "Points3D")] == slots + missions
    assert counts[("/world/trajectory", "LineStrips3D")] == slots + missions
    link = counts[("/world/link", "LineStrips3D")] + counts[("/world/link", "Clear")]
    assert link == slots + missions and counts[("/world/link", "LineStrips3D")] > 0
    for k in range(scenario.num_devices):
        assert counts[(f"/plots/snr/device{k}", "Scalars")] == slots
    assert counts[("/plots/battery", "Scalars")] == slots + missions
    assert counts[("/plots/preference/w_data", "Scalars")] == slots
    blueprint = subprocess.run([RERUN, "rrd", "print", "-v", str(rrd)], capture_output=True, text=True, env=ENV)
    assert "Blueprint" in blueprint.stdout                                   # the default blueprint is in the file


def test_rerun_imports_the_bags_natively(bag, tmp_path):
    path, result = bag
    rrd = tmp_path / "native.rrd"
    done = subprocess.run([RERUN, "mcap", "convert", str(path), "-o", str(rrd)], capture_output=True, text=True,
                          env=ENV, timeout=120)
    assert done.returncode == 0, done.stderr
    counts = rows(rrd)
    assert counts[("/uav/pose", "CoordinateFrame")] == result["slots"]     # PoseStamped understood as poses
    assert sum(n for (entity, _), n in counts.items() if entity == "/mission/transition") >= result["slots"]


def test_the_launcher_shows_a_live_rerun_view(tmp_path):
    from graph_support import unique_domain
    rrd = tmp_path / "live.rrd"
    env = {**ENV, "ROS_DOMAIN_ID": str(unique_domain())}
    done = subprocess.run([sys.executable, "-m", "uav_morl.cli", "launch", "--rerun", str(rrd), "--policy", "naive",
                           "--seed", "1000004"], env=env, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    slots = int(re.search(r"mission 0 \(seed 1000004\): .* (\d+) slots", done.stderr).group(1))
    counts = rows(rrd)
    assert counts[("/world/uav", "Points3D")] == slots + 1
    assert counts[("/world/city", "Boxes3D")] == 1
