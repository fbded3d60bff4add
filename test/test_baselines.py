"""morl-baselines' Envelope, GPI-LS and MORL/D runners (uav_morl.references.baselines): step budget, evaluation rows,
output files, a clean working directory, reproducibility and argument checks.

The budgets are tiny (the library's defaults start updating at step 100), and torch runs one thread here: on
two busy cores, two intra-op threads make GPI-LS's greedy ``eval`` (a batch of two rows per call) tens of times
slower.
"""

import csv
import inspect
import json
import sys

import pytest

pytest.importorskip("morl_baselines", reason="needs the baselines extra: pip install .[baselines] "
                                             "(pycddlib 2.1.6 builds from source and needs libgmp-dev)")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from uav_morl.references import baselines  # noqa: E402
from uav_morl.references.baselines import ALGORITHMS, METRIC_COLUMNS, train_baseline  # noqa: E402
from uav_morl.sim.env import HarvestEnv  # noqa: E402

TOTAL_STEPS = 120
EVAL_EVERY = 60
SEED = 7
LEARNING_STARTS = 100   # both learners' default; 1 gradient update per env step from there (GPI-LS: until 5000)


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def counting_env_class():
    """A HarvestEnv that counts its own steps, every instance listed (the first one is the training env)."""

    class CountingEnv(HarvestEnv):
        instances: list["CountingEnv"] = []

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.steps = 0
            CountingEnv.instances.append(self)

        def step(self, action):
            self.steps += 1
            return super().step(action)
    return CountingEnv


@pytest.fixture(scope="module", params=ALGORITHMS)
def run(request, world, tmp_path_factory):
    """One short run per algorithm, from an empty working directory, with its environments' own step counts."""
    name = request.param
    cwd = tmp_path_factory.mktemp(f"cwd-{name}")
    out = tmp_path_factory.mktemp(f"out-{name}")
    env_class = counting_env_class()
    messages: list[str] = []
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(cwd)
        mp.setattr(baselines, "HarvestEnv", env_class)
        rows = train_baseline(name, world, TOTAL_STEPS, SEED, EVAL_EVERY, 1, out, log=messages.append,
                              show_progress=False)
    return {"name": name, "rows": rows, "out": out, "cwd": cwd, "envs": env_class.instances, "messages": messages}


def test_trains_the_budget_and_reports_each_evaluation(run):
    train_env, *selection_envs = run["envs"]
    assert train_env.steps == TOTAL_STEPS
    rows = run["rows"]
    assert [r["step"] for r in rows] == [EVAL_EVERY, TOTAL_STEPS]
    if run["name"] == "morld":
        # MORL/D evaluates its 6 members (5 episodes each) before its first turn; its members learn from step 20 000
        assert len(selection_envs) == 1 and selection_envs[0].steps >= 30
        assert [r["updates"] for r in rows] == [0, 0]
    else:
        assert [env.steps for env in selection_envs] == [0] * len(selection_envs)   # none before 10 000 steps
        assert [r["updates"] for r in rows] == [max(0, r["step"] - LEARNING_STARTS + 1) for r in rows]
    assert 0.0 < rows[0]["wall_s"] < rows[1]["wall_s"]
    for r in rows:
        assert set(r) == set(METRIC_COLUMNS)
        values = np.array([r[k] for k in METRIC_COLUMNS], dtype=np.float64)
        assert np.isfinite(values).all()
        assert 0.0 <= r["greedy_hypervolume"] <= 1.0
        assert r["greedy_sparsity"] >= 0.0
        assert -1.0 <= r["greedy_eum"] <= r["greedy_eu_max"] + 1e-12 <= 1.0 + 1e-12


def test_writes_metrics_and_front(run):
    out, rows = run["out"], run["rows"]
    assert sorted(p.name for p in out.iterdir()) == ["front.csv", "metrics.csv", "metrics.jsonl"]
    assert [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()] == rows
    with open(out / "metrics.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [int(r["step"]) for r in table] == [r["step"] for r in rows]
    assert float(table[-1]["greedy_hypervolume"]) == pytest.approx(rows[-1]["greedy_hypervolume"])
    with open(out / "front.csv", newline="") as fh:
        front = list(csv.DictReader(fh))
    assert len(front) == 101 and {r["policy"] for r in front} == {baselines.LABELS[run["name"]]}
    assert float(front[0]["w_data"]) == 0.0 and float(front[-1]["w_data"]) == 1.0


def test_leaves_the_working_directory_alone(run):
    assert list(run["cwd"].iterdir()) == []


def test_same_seed_same_metrics_however_often_evaluated(run, world, tmp_path):
    """A second run with the same seed, evaluated only at the end, ends where the first did."""
    rows = train_baseline(run["name"], world, TOTAL_STEPS, SEED, TOTAL_STEPS, 1, tmp_path, log=lambda _: None,
                          show_progress=False)
    assert len(rows) == 1
    first, second = run["rows"][-1], rows[0]
    assert {k: v for k, v in second.items() if k != "wall_s"} == {k: v for k, v in first.items() if k != "wall_s"}
    assert (tmp_path / "front.csv").read_text() == (run["out"] / "front.csv").read_text()


def test_gpi_ls_runs_on_across_iterations_and_stops_at_the_budget(world, tmp_path, monkeypatch):
    """With 150-step iterations (the default is 10 000), 250 steps cross one iteration's end: GPI-LS's weight
    selection flies on its own environment, training goes on in the same run, and the budget cuts iteration 2."""
    from morl_baselines.multi_policy.gpi_pd.gpi_pd import GPIPD

    parameters = [p for p in inspect.signature(GPIPD.train).parameters.values() if p.default is not p.empty]
    defaults = [150 if p.name == "timesteps_per_iter" else p.default for p in parameters]
    monkeypatch.setattr(GPIPD.train, "__defaults__", tuple(defaults))
    env_class = counting_env_class()
    monkeypatch.setattr(baselines, "HarvestEnv", env_class)
    messages: list[str] = []
    rows = train_baseline("gpi-ls", world, 250, SEED, 250, 1, tmp_path, log=messages.append, show_progress=False)
    train_env, selection_env = env_class.instances
    assert train_env.steps == 250 and rows[-1]["step"] == 250
    assert rows[-1]["updates"] == 250 - LEARNING_STARTS + 1
    assert selection_env.steps > 0
    assert any(f"{selection_env.steps} weight-selection steps" in m for m in messages)


@pytest.mark.parametrize("changes, message", [
    ({"name": "dqn"}, "'dqn'.*envelope, gpi-ls"),
    ({"total_steps": 0}, "total_steps.*0"),
    ({"total_steps": 10.5}, "total_steps.*10.5"),
    ({"eval_every": -5}, "eval_every.*-5"),
    ({"eval_every": True}, "eval_every.*True"),
    ({"eval_placements": 0}, "eval_placements.*0"),
    ({"seed": -1}, "seed.*-1"),
    ({"seed": 999_999}, "seed.*999999"),
])
def test_bad_arguments(world, tmp_path, changes, message):
    arguments = {"name": "envelope", "world": world, "total_steps": 100, "seed": 0, "eval_every": 50,
                 "eval_placements": 1, "out": tmp_path / "run", **changes}
    with pytest.raises(ValueError, match=message):
        train_baseline(**arguments)
    assert not (tmp_path / "run").exists()


def test_missing_library_says_how_to_install(world, tmp_path, monkeypatch):
    for module in [m for m in sys.modules if m == "morl_baselines" or m.startswith("morl_baselines.")]:
        monkeypatch.setitem(sys.modules, module, None)
    with pytest.raises(ImportError, match=r"pip install \.\[baselines\].*libgmp-dev"):
        train_baseline("gpi-ls", world, 100, 0, 50, 1, tmp_path)


@pytest.mark.parametrize("kind", ["Envelope", "GPILS"])
def test_the_batched_greedy_policy_decides_as_the_learners_own_eval_row_by_row(world, kind):
    env = HarvestEnv(world=world)
    env.reset(seed=0)
    agent = baselines._import_library()[kind](env, log=False, seed=0, device="cpu")
    for net in baseline_nets(agent):
        torch.nn.init.normal_(next(net.parameters()), std=0.5, generator=torch.Generator().manual_seed(0))
    if kind == "GPILS":                                   # GPI over a support of three weights
        agent.set_weight_support([torch.tensor(w, dtype=torch.float32) for w in ([1, 0], [0, 1], [0.5, 0.5])])
    generator = np.random.default_rng(1)
    obs = generator.random((300, agent.observation_dim)).astype(np.float32)
    preference = generator.dirichlet([1.0, 1.0], size=300).astype(np.float32)
    batched = baselines.greedy_policy(agent)(obs, None, preference)
    one_by_one = np.array([agent.eval(o, w) for o, w in zip(obs, preference)])
    # the same argmax; a batched product may round a near-tie the other way (float32 blocking), rarely
    assert (batched == one_by_one).mean() >= 0.99 and len(set(batched)) > 1


def baseline_nets(agent) -> list:
    return list(agent.q_nets) if hasattr(agent, "q_nets") else [agent.q_net]
