"""The command line: the city generator and the demo write what they announce."""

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


def test_demo_command(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "Naive N=0" in text and "Naive N=6" in text
    assert (tmp_path / "trajectories.png").stat().st_size > 10_000
