"""The scenario family: what it draws stays inside its ranges and lists and is a valid scenario; membership names
the parameter, its value and the range; a bad family file is refused naming the key and the value."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from uav_morl.scenario import DEFAULT_SCENARIO_FILE, Scenario
from uav_morl.sim.city import City
from uav_morl.sim.family import Family, FamilyError, city_key, city_of_seed

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "params" / "family.yaml"


@pytest.fixture(scope="module")
def family() -> Family:
    return Family.load(SHIPPED)


def test_the_shipped_family_draws_valid_scenarios_over_its_whole_ranges(family):
    rng = np.random.default_rng(0)
    drawn = [family.sample(rng) for _ in range(400)]
    ks = {s.num_devices for s in drawn}
    assert ks == set(range(1, 17))
    batteries = [s.battery_capacity for s in drawn]
    assert 70.0 <= min(batteries) < 75.0 and 145.0 < max(batteries) <= 150.0
    assert {s.start for s in drawn} == set(family.starts) and {s.destination for s in drawn} == set(family.destinations)
    assert {city_key(s.city_path) for s in drawn} == set(family.cities) and len(family.cities) == 9
    assert all(s.start != s.destination and family.outside(s) is None for s in drawn)
    assert all(s.shortest_path_cost <= s.battery_capacity for s in drawn)


def test_the_same_seed_draws_the_same_scenarios(family):
    a = [family.sample(np.random.default_rng(5)).fingerprint() for _ in range(3)]
    assert a == [family.sample(np.random.default_rng(5)).fingerprint() for _ in range(3)]


def test_the_default_scenario_is_a_member_and_its_neighbours_are_named_when_they_are_not(family, tmp_path):
    base = Scenario.load()
    assert family.outside(base) is None
    # the same city under another spelling, and a copy of the file: the same member
    assert family.outside(base.replace(city_file=str(base.city_path.resolve()))) is None
    copy = tmp_path / "copy.npz"
    copy.write_bytes(base.city_path.read_bytes())
    assert family.outside(base.replace(city_file=str(copy))) is None
    assert family.outside(base.replace(battery_capacity=160.0)) == \
        "scenario parameter 'battery_capacity' = 160 lies outside the family's range [70, 150]"
    assert "'start' = [140.0, 200.0] is none of the family's [(120, 200), (0, 0), (300, 400)]" in \
        family.outside(base.replace(start=(140.0, 200.0)))
    assert family.outside(base.replace(altitude=70.0)) == \
        "scenario parameter 'altitude' = 70.0 differs from the family's 60.0"
    other = tmp_path / "city101.npz"                       # a city training never saw: a member too
    City.generate(101, (600.0, 800.0)).save(other)
    assert family.outside(base.replace(city_file=str(other))) is None and city_key(other) not in family.cities


def test_more_devices_than_the_family_holds_is_named(tmp_path):
    small = family_file(tmp_path, num_devices=[2, 8])
    assert Family.load(small).outside(Scenario.load().replace(num_devices=10)) == \
        "scenario parameter 'num_devices' = 10 lies outside the family's range [2, 8]"


def test_a_city_seed_gives_the_city_that_uav_morl_city_draws():
    path = city_of_seed(3, (600.0, 800.0))
    assert np.array_equal(City.load(path).heights, City.generate(3, (600.0, 800.0)).heights)
    assert city_of_seed(3, (600.0, 800.0)) == path


def family_file(tmp_path: Path, **values) -> Path:
    path = tmp_path / "family.yaml"
    path.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"scenario_file": str(DEFAULT_SCENARIO_FILE),
                                                                "city_files": [str(ROOT / "params" / "city.npz")],
                                                                **values}}}))
    return path


@pytest.mark.parametrize("values, message", [
    ({"num_devices": [8, 4]}, "'num_devices' = [8, 4] is inverted: low 8 > high 4"),
    ({"num_devices": [1, 17]}, "'num_devices' = [1, 17] must be integers within 1..16"),
    ({"num_devices": [0, 6]}, "'num_devices' = [0, 6] must be > 0"),
    ({"num_devices": [1.5, 6]}, "'num_devices' = [1.5, 6] must be integers within 1..16"),
    ({"battery_capacity": [150.0, 70.0]}, "'battery_capacity' = [150.0, 70.0] is inverted"),
    ({"battery_capacity": [70.0]}, "'battery_capacity' must be a range [low, high] of two numbers, got [70.0]"),
    ({"battery_capacity": [20.0, 100.0]}, "'battery_capacity': scenario parameter 'battery_capacity' = 20.0 "
                                          "cannot reach the destination"),
    ({"initial_data": "lots"}, "'initial_data' must be a range [low, high] of two numbers, got 'lots'"),
    ({"starts": []}, "'starts' must be x, y pairs in one flat list of numbers, got []"),
    ({"starts": [120.0, 200.0, 40.0]}, "'starts' must be x, y pairs"),
    ({"starts": [130.0, 200.0]}, "'starts': scenario parameter 'start' = (130.0, 200.0) is off the 20.0 m lattice"),
    ({"destinations": [520.0, 900.0]}, "'destinations': scenario parameter 'destination' = (520.0, 900.0) lies "
                                       "outside the area"),
    ({"starts": [300.0, 400.0], "destinations": [300.0, 400.0]}, "leave no start apart from its destination"),
    ({"city_files": [], "city_seeds": []}, "'city_files' and 'city_seeds' are both empty"),
    ({"city_files": ["nowhere.npz"]}, "'city_files': 'nowhere.npz' not found"),
    ({"city_seeds": [-1]}, "'city_seeds' must be a list of non-negative integers, got [-1]"),
    ({"cities": [1]}, "unknown family parameter 'cities' (value [1])"),
    ({"base_share": 1.5}, "'base_share' = 1.5 must be a number within [0, 1]"),
    ({"base_share": "half"}, "'base_share' = 'half' must be a number within [0, 1]"),
    ({"base_share": 0.3, "num_devices": [8, 16]}, "'base_share' = 0.3 draws the base scenario"),
    ({"base_share": 0.3, "city_files": [], "city_seeds": [3]}, "its city 'city.npz' is none of the family's cities"),
])
def test_a_bad_family_is_refused_naming_the_key_and_the_value(tmp_path, values, message):
    with pytest.raises(FamilyError) as err:
        Family.load(family_file(tmp_path, **values))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_start_in_a_building_is_refused_naming_the_point_and_the_city(tmp_path):
    h = City.load(ROOT / "params" / "city.npz").heights
    x, y = next((x, y) for x in range(20, 600, 20) for y in range(20, 800, 20)      # a lattice point on a roof
                if h[x // 5 - 1:x // 5 + 1, y // 5 - 1:y // 5 + 1].min() > 0)
    with pytest.raises(FamilyError, match=rf"'starts': point \({x:g}, {y:g}\) lies in a building"):
        Family.load(family_file(tmp_path, starts=[x, y]))


def test_a_city_file_that_does_not_parse_is_refused_naming_it(tmp_path):
    broken = tmp_path / "broken.npz"
    broken.write_text("not a city")
    with pytest.raises(FamilyError, match="family parameter 'city_files': .*broken.npz is not a city file .*: it is "
                                          "not an .npz archive"):
        Family.load(family_file(tmp_path, city_files=[str(broken)]))


def test_a_base_share_flies_that_share_of_missions_in_the_base_scenario_and_keeps_the_members(family):
    weighted = Family.load(ROOT / "params" / "family_base_weighted.yaml")
    assert weighted.base_share == 0.25 and weighted.as_dict() == family.as_dict()       # a weighting, not members
    base = Scenario.load()
    assert weighted.scenario(weighted.base_mission).fingerprint() == base.fingerprint()   # the base scenario itself
    drawn = [weighted.draw(np.random.default_rng(seed)) for seed in range(1200)]
    share = np.mean([m == weighted.base_mission for m in drawn])
    assert 0.21 < share < 0.29                                   # 0.25 ± 3 standard deviations of 1200 draws
    plain = [family.draw(np.random.default_rng(seed)) for seed in range(1200)]
    assert np.mean([m == weighted.base_mission for m in plain]) < 0.01
    others = [weighted.scenario(m) for m in drawn if m != weighted.base_mission]
    assert {s.num_devices for s in others} == set(range(1, 17)) and all(weighted.outside(s) is None for s in others)
    half = Family.load(ROOT / "params" / "family_base_half.yaml")
    assert half.base_share == 0.5 and half.as_dict() == family.as_dict()
    assert 0.45 < np.mean([half.draw(np.random.default_rng(seed)) == half.base_mission for seed in range(1200)]) < 0.55
