"""``uav-morl select``: one policy out of runs' snapshots, chosen on validation placements by a rule fixed in advance.

A run trained with ``--snapshots`` keeps the deployed policy of every evaluation. Each snapshot is flown greedily
for the 101 test preferences on ``placements`` validation placements (seeds ``seed_base``+, the placements the
training-time evaluations draw from, disjoint from the held-out sets a shipped policy is reported on: 2e6+ and the
quality test's 3e6+). The rule:

1. the number of constraints the snapshot meets there: at w = (0, 1) it spends ≤ ``battery_units``; its front
   covers every Naive point (N = 0..K) on the same placements;
2. among those meeting the most, the highest data share at w = (1, 0), the target the learner is furthest from;
3. then the highest greedy hypervolume, then the earlier step, then the run's order.

The data end is maximised, not held to the 95 % target (``data_share``, which the table still reports as a
target met or not): what share is reachable depends on the placements. The full-knowledge planner collects
93.7 % at w = (1, 0) on the first 50 validation placements and 97.3 % on the 20 held-out ones, so a 95 % threshold
on validation would leave the data end out of the choice altogether. Training-time ``best.pt`` keeps the highest
hypervolume on 5 placements alone; on the data end that choice is a matter of chance (README, "Where the learner
stands"), which is why this rule looks at the data end, and on 10× as many placements.

Measured over seeds 3–6 of the shipped config at 700K steps (README, "A selection rule that weighs the data end"):
it chose a snapshot that collects 93.2 % on validation and 90.7 % on the 20 held-out placements, and seed by seed
it did no better than best.pt. The shipped policy is neither a selected snapshot nor a best.pt: it is the uniform
average of its run's snapshots in [700K, 1M], made by ``uav-morl average RUN --from 700000``
(:mod:`uav_morl.drivers.averaging`), of the seed whose average collects most at w = (1, 0) on the 50 validation
placements.
"""

import csv
import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

from tqdm import tqdm

from uav_morl.evaluation.fronts import EVAL_SEED_BASE, evaluate_preference_policy
from uav_morl.references.naive import evaluate_naive
from uav_morl.evaluation.metrics import covered
from uav_morl.learn.policy import MosacPolicy
from uav_morl.learn.trainer import snapshot_paths
from uav_morl.sim.world import World


@dataclass(frozen=True)
class Targets:
    """A shipped policy's targets: ≥ 95 % of the data at w = (1, 0), ≤ 34 battery units at w = (0, 1) (the shortest
    path home costs 32), and a front that covers every Naive point."""

    data_share: float = 0.95
    battery_units: float = 34.0

    def __post_init__(self):
        if not 0.0 < self.data_share <= 1.0:
            raise ValueError(f"selection parameter 'data_share' = {self.data_share!r}: a share of the data in (0, 1]")
        if not self.battery_units > 0.0:
            raise ValueError(f"selection parameter 'battery_units' = {self.battery_units!r}: must be > 0")


@dataclass
class Candidate:
    """One snapshot's greedy figures on the validation placements."""

    path: str
    run: str
    step: int
    hypervolume: float
    data_share: float          # at w = (1, 0)
    battery_units: float       # at w = (0, 1)
    naive_covered: int         # Naive points (N = 0..K) the front covers
    naive_points: int

    def constraints_met(self, targets: Targets) -> int:
        """The rule's first key: battery at w = (0, 1) and the Naive points covered."""
        return int(self.battery_units <= targets.battery_units) + int(self.naive_covered == self.naive_points)

    def targets_met(self, targets: Targets) -> int:
        """The three targets, the data threshold included (reported; the rule ranks by ``constraints_met``)."""
        return self.constraints_met(targets) + int(self.data_share >= targets.data_share)


def snapshots_of(runs: list[str | Path]) -> list[Path]:
    """Every snapshot of ``runs``, run by run, in step order; a run without any is an error naming it."""
    paths = []
    for run in runs:
        found = snapshot_paths(run)
        if not found:
            raise FileNotFoundError(f"run {run!s}: no snapshots/step_*.pt (train it with --snapshots)")
        paths.extend(found)
    return paths


def judge(world: World, paths: list[Path], placements: int = 50, seed_base: int = EVAL_SEED_BASE,
          show_progress: bool = True) -> list[Candidate]:
    """The greedy figures of each policy in ``paths`` on the same validation placements."""
    if placements < 1:
        raise ValueError(f"selection parameter 'placements' = {placements!r}: must be ≥ 1")
    naive = evaluate_naive(world, placements=placements, seed_base=seed_base).returns
    out = []
    for path in tqdm(paths, desc="validating snapshots", unit="policy", disable=not show_progress):
        policy = MosacPolicy.load(path, world.scenario, greedy=True)
        report = evaluate_preference_policy(world, policy.act_batch, str(path), placements=placements,
                                            seed_base=seed_base)
        data, battery = report.ends()
        out.append(Candidate(str(path), str(Path(path).parent.parent), int(policy.meta["step"]),
                             float(report.metrics["hypervolume"]), data, battery,
                             int(covered(report.front(), naive).sum()), len(naive)))
    return out


def ranked(candidates: list[Candidate], targets: Targets) -> list[Candidate]:
    """Best first, by the rule in the module's docstring."""
    if not candidates:
        raise ValueError("no candidates to select from")
    def key(i):
        c = candidates[i]
        return -c.constraints_met(targets), -c.data_share, -c.hypervolume, c.step, i
    order = sorted(range(len(candidates)), key=key)
    return [candidates[i] for i in order]


def write_selection(out: str | Path, candidates: list[Candidate], targets: Targets, placements: int,
                    seed_base: int) -> Candidate:
    """selection.csv (every candidate, best first), selection.json (the rule and the choice), policy.pt (a copy of
    the chosen snapshot); returns the choice."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    order = ranked(candidates, targets)
    with open(out / "selection.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=[*asdict(order[0]), "targets_met"])
        writer.writeheader()
        for c in order:
            writer.writerow({**asdict(c), "targets_met": c.targets_met(targets)})
    chosen = order[0]
    (out / "selection.json").write_text(json.dumps({
        "rule": "most constraints met on the validation placements (battery at w = (0, 1), Naive covered), then "
                "the highest data share at w = (1, 0), then the highest greedy hypervolume",
        "targets": asdict(targets), "placements": placements, "seed_base": seed_base,
        "candidates": len(candidates), "chosen": {**asdict(chosen), "targets_met": chosen.targets_met(targets)},
    }, indent=1))
    shutil.copyfile(chosen.path, out / "policy.pt")
    return chosen


def selection_table(candidates: list[Candidate], targets: Targets, top: int = 10):
    from rich.table import Table

    table = Table(title=f"snapshots on the validation placements, best first (top {top} of {len(candidates)})")
    for column in ("run", "step", "targets met", "hypervolume", "data at w=(1,0)", "battery at w=(0,1)",
                   "Naive covered"):
        table.add_column(column, justify="right")
    for c in ranked(candidates, targets)[:top]:
        table.add_row(c.run, f"{c.step:,}", f"{c.targets_met(targets)} of 3", f"{c.hypervolume:.3f}",
                      f"{c.data_share:.1%}", f"{c.battery_units:.1f}", f"{c.naive_covered} of {c.naive_points}")
    return table
