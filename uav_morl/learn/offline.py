"""Offline training: MOSAC from recorded bags, no simulator in the loop (evaluation still flies it).

The replay buffer is filled once with every transition the bags hold (:mod:`uav_morl.bags.transitions`) — its
capacity is the config's ``buffer_size`` or the data's size, whichever is larger — and the trainer then only
updates: each loop step advances the schedules by ``num_envs`` steps and, once past ``warmup_steps``, does
``num_envs × updates_per_step`` updates — the cadence of an online run of the same config, so the two compare at
equal budgets (the same number of updates at the same schedule values). A damaged
bag is reported (file, byte, messages read) and what it held before the damage is used; the other bags are used
whole.
"""

from pathlib import Path

from uav_morl.bags.transitions import transitions_from_bags
from uav_morl.learn.config import TrainConfig
from uav_morl.learn.replay import ReplayBuffer
from uav_morl.learn.trainer import Trainer
from uav_morl.scenario import Scenario


def bag_files(source: str | Path) -> list[Path]:
    source = Path(source)
    files = sorted(source.glob("**/*.mcap")) if source.is_dir() else [source]
    if not files:
        raise FileNotFoundError(f"no .mcap bags in {source}")
    return files


class OfflineTrainer(Trainer):
    def __init__(self, config: TrainConfig, scenario: Scenario, out, bags: str | Path, log=print,
                 snapshots: bool = False):
        if config.guided_missions > 0:
            raise ValueError(f"training parameter 'guided_missions' = {config.guided_missions}: offline training "
                             f"flies no missions; set it to 0")
        if config.imitates:
            raise ValueError(f"training parameters 'self_imitation' = {config.self_imitation} and "
                             f"'self_imitation_critic' = {config.self_imitation_critic}: offline training has no "
                             f"missions' returns-to-go; set both to 0")
        super().__init__(config, scenario, out, snapshots=snapshots)
        self.damage: list = []
        files = bag_files(bags)
        data = transitions_from_bags(files, scenario, damage=self.damage)
        for d in self.damage:
            log(f"warning: {d}; its first {d.messages:,} messages are used")
        if not len(data):
            raise ValueError(f"no transitions in {len(files)} bag(s) under {bags}")
        arrays = data.arrays()
        self.buffer = ReplayBuffer(max(config.buffer_size, len(data)), self.buffer.obs.shape[1],
                                   self.buffer.mask.shape[1], 2, seed=config.seed + 1)
        self.buffer.add(arrays["obs"], arrays["action"], arrays["reward"], arrays["next_obs"], arrays["terminated"],
                        arrays["mask"], arrays["next_mask"])
        self.source = {"bags": [str(f) for f in files], "transitions": len(data), "missions": data.missions,
                       "skipped": data.skipped, "malformed": len(data.malformed),
                       "damaged": [str(d) for d in self.damage]}
        log(f"replay filled from {len(files)} bag(s): {len(data):,} transitions of {data.missions:,} missions"
            + (f"; {data.skipped:,} transitions left out (missions recorded from the middle, or incomplete "
               f"records)" if data.skipped else ""))
        if data.malformed:
            log(f"warning: {len(data.malformed):,} transition record(s) refused as malformed (first: "
                f"{data.malformed[0]})")

    def collect_and_update(self) -> None:
        self.progress.step += self.cfg.num_envs          # no simulator: the schedules advance as online
        if self.progress.step >= self.cfg.warmup_steps:  # and, as online, no update during the warm-up
            self.update_for_steps(self.cfg.num_envs)

    def state_dict(self):
        state = super().state_dict()
        state["offline_source"] = self.source
        return state
