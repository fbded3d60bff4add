"""auto precision and threads (uav_morl.learn.arithmetic): bf16 only with both the CPU's bf16 units and a faster probe,
threads from the process's affinity; the CPU's flags and the probe's timings are injected, never this machine's."""

import math
import os

import pytest
import torch

from uav_morl.learn import arithmetic
from uav_morl.learn.arithmetic import AUTO, ProbeTimes, adopt, choose_precision, choose_threads, cpu_flags, resolve
from uav_morl.learn.config import TrainConfig
from uav_morl.learn.mosac import MosacHyperparameters

NO_BF16 = frozenset({"fpu", "avx2", "avx512f", "avx512_vnni"})      # this project's Xeon: AVX-512, no bf16 units
AMX = NO_BF16 | {"avx512_bf16", "amx_tile", "amx_bf16"}


def timings(float32_s: float, bfloat16_s: float):
    calls = []

    def probe() -> ProbeTimes:
        calls.append(1)
        return ProbeTimes(float32_s, bfloat16_s)
    return probe, calls


def test_auto_picks_float32_on_a_cpu_without_bf16_units_without_probing():
    probe, calls = timings(1.0, 0.1)                          # even a probe claiming bf16 is faster is not asked
    choice = choose_precision(AUTO, NO_BF16, probe)
    assert choice.chosen == "float32" and not calls and "no bf16 units" in choice.reason


@pytest.mark.parametrize("bf16_ms, chosen", [(20.0, "float32"), (9.5, "float32"), (9.0, "bfloat16"),
                                             (5.0, "bfloat16")])
def test_auto_picks_bf16_only_with_the_units_and_a_clearly_faster_probe(bf16_ms, chosen):
    probe, calls = timings(0.010, bf16_ms / 1e3)
    choice = choose_precision(AUTO, AMX, probe)
    assert choice.chosen == chosen and calls == [1]
    assert "avx512_bf16, amx_bf16" in choice.reason and "float32 10.0 ms" in choice.reason


@pytest.mark.parametrize("requested", ["float32", "bfloat16"])
def test_an_explicit_precision_is_kept_and_nothing_is_probed(requested):
    probe, calls = timings(1.0, 2.0)
    for flags in (NO_BF16, AMX):
        assert choose_precision(requested, flags, probe).chosen == requested
    assert not calls


def test_flags_are_read_from_cpuinfo(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: Xeon\nflags\t\t: fpu avx2 amx_bf16 amx_tile\n\n"
                       "processor\t: 1\nflags\t\t: fpu avx2 amx_bf16 amx_tile\n")
    assert cpu_flags(cpuinfo) == {"fpu", "avx2", "amx_bf16", "amx_tile"}
    assert arithmetic.bf16_units(cpu_flags(cpuinfo)) == ["amx_bf16"]
    assert cpu_flags(tmp_path / "absent") is None          # not Linux: torch is asked instead


def test_auto_threads_are_the_cores_this_process_may_use():
    assert choose_threads(AUTO).chosen == len(os.sched_getaffinity(0))
    assert choose_threads(AUTO, cores=3).chosen == 3
    assert choose_threads(1).chosen == 1 and choose_threads(1).reason == "as configured"


@pytest.mark.parametrize("flags, bf16_s, chosen", [("fpu avx2", 0.001, "float32"),
                                                    ("fpu avx512_bf16", 0.020, "float32"),
                                                    ("fpu avx512_bf16", 0.005, "bfloat16")])
def test_resolve_a_config(tmp_path, flags, bf16_s, chosen):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text(f"flags\t: {flags}\n")
    probe, _ = timings(0.010, bf16_s)
    config = TrainConfig(precision=AUTO, threads=AUTO)
    resolved, choices = resolve(config, 40, 5, 2, cpuinfo=cpuinfo, timings=probe)
    assert (resolved.precision, resolved.threads) == (chosen, len(os.sched_getaffinity(0)))
    assert [c.key for c in choices] == ["threads", "precision"]
    assert arithmetic.header(choices).startswith(f"# threads: {resolved.threads} (requested auto: the cores")
    explicit = TrainConfig(precision="float32", threads=1)
    assert resolve(explicit, 40, 5, 2, cpuinfo=cpuinfo, timings=probe) == (explicit, [])


def test_a_resumed_run_keeps_what_its_start_chose():
    saved = TrainConfig(precision="float32", threads=2).parameters()
    assert adopt(TrainConfig(), saved) == TrainConfig(precision="float32", threads=2)
    # explicit values are left alone (the resume check compares them); a run that recorded auto adopts nothing
    assert adopt(TrainConfig(precision="bfloat16", threads=1), saved) == TrainConfig(precision="bfloat16", threads=1)
    assert adopt(TrainConfig(), TrainConfig().parameters()) == TrainConfig()


def test_the_probe_times_the_agents_networks_and_leaves_the_process_as_it_was():
    hp = MosacHyperparameters(hidden=[32, 32], critic_layer_norm=True, device_order="nearest")
    threads, rng = torch.get_num_threads(), torch.random.get_rng_state()
    t = arithmetic.probe(hp, 40, 5, 2, rows=96, threads=1, seconds=0.05)
    assert 0 < t.float32_s < math.inf and 0 < t.bfloat16_s < math.inf         # both timed, neither skipped
    assert torch.get_num_threads() == threads and torch.equal(torch.random.get_rng_state(), rng)


def test_defaults_are_auto_and_configs_validate_them():
    assert MosacHyperparameters().precision == AUTO and TrainConfig().threads == AUTO
    assert TrainConfig(threads=3).threads == 3
