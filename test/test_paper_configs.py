"""The paper's MOSAC-τ and MOSAC configs (params/train/*_paper.yaml): the algorithm of the paper alone — no planner
demonstrations, no self-imitation, none of the shipped variant's other additions — differing from the demonstrated
configs only in keys their header documents."""

import re
from pathlib import Path

import pytest

from uav_morl.learn.config import TrainConfig

FOLDER = Path(__file__).resolve().parent.parent / "params" / "train"
VARIANTS = ("mosac_tau", "mosac_h01", "mosac_h03", "mosac_h05", "mosac_h07")
#: what the paper's H0 variants change of its MOSAC-τ (Sec. IV: H0 ∈ {0.1, 0.3, 0.5, 0.7}·H_max, τ = 1)
H0_KEYS = {"name", "entropy_start", "entropy_end", "temperature_start", "temperature_end"}


def load(stem: str) -> TrainConfig:
    return TrainConfig.load(FOLDER / f"{stem}.yaml")


def differing(a: TrainConfig, b: TrainConfig) -> set[str]:
    return {k for k, v in a.parameters().items() if b.parameters()[k] != v}


def documented(stem: str) -> set[str]:
    """The keys the header of ``stem``.yaml names as differing (``#   key: value[, key: value] — why``)."""
    header = (FOLDER / f"{stem}.yaml").read_text().split("mosac_trainer:")[0]
    keys = set()
    for line in header.splitlines():
        if re.match(r"#   [a-z_]+: ", line):
            keys |= set(re.findall(r"([a-z_]+): [^,—]+", line.split(" — ")[0]))
    return keys


@pytest.mark.parametrize("stem", VARIANTS)
def test_a_paper_config_flies_the_papers_algorithm_only(stem):
    paper = load(f"{stem}_paper")
    assert paper.guided_missions == 0 and paper.guided_planned == 0               # no planner demonstrations
    assert paper.self_imitation == 0 and paper.self_imitation_critic == 0 and not paper.imitates
    assert paper.exploring_starts == 0 and paper.actor_average == 0
    assert not paper.critic_layer_norm and paper.device_order == "fixed"
    assert paper.hidden == [256, 256] and paper.num_preferences == 3
    assert (paper.total_steps, paper.eval_every) == (500_000, 10_000)
    assert "(demonstrated)" not in paper.name and load(stem).name == f"{paper.name} (demonstrated)"
    assert (FOLDER / paper.scenario).resolve().exists()


def test_the_papers_mosac_tau_differs_from_the_shipped_config_only_in_documented_keys():
    paper, shipped = load("mosac_tau_paper"), load("mosac_tau")
    differ = differing(paper, shipped)
    assert differ == documented("mosac_tau_paper"), differ ^ documented("mosac_tau_paper")
    assert (paper.entropy_start, paper.entropy_end, paper.temperature_start, paper.temperature_end,
            paper.temperature_decay_steps) == (0.6, 0.3, 5.0, 1.5, 100_000)


@pytest.mark.parametrize("stem", VARIANTS[1:])
def test_the_papers_h0_variants_vary_h_and_tau_only(stem):
    paper, tau_paper = load(f"{stem}_paper"), load("mosac_tau_paper")
    h = int(stem[-2:]) / 10
    assert paper.entropy_start == paper.entropy_end == h and paper.temperature_start == paper.temperature_end == 1.0
    assert differing(paper, tau_paper) <= H0_KEYS
    # a paper variant and its demonstrated one differ as the two MOSAC-τ configs do
    assert differing(paper, load(stem)) == differing(tau_paper, load("mosac_tau"))


def test_every_config_has_its_own_name():
    names = [load(stem).name for stem in VARIANTS] + [load(f"{stem}_paper").name for stem in VARIANTS]
    assert len(set(names)) == len(names)


def test_the_attention_generalist_is_the_shipped_generalist_with_the_attention_encoder():
    attention, shipped = load("mosac_tau_family_attention"), load("mosac_tau_family")
    assert attention.encoder == "set" and shipped.encoder == "pooled"
    assert differing(attention, shipped) == documented("mosac_tau_family_attention") == {"name", "encoder"}
