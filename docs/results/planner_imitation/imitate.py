"""Behaviour cloning of the full-knowledge planner over the scenario family: how far does imitating its tours go?

1. ``collect``: missions of params/family.yaml (row seeds 500 000+, below every evaluation seed), each flown by the
   planner's tour for a preference drawn uniformly on the simplex (the trainer's demonstrator, FamilyTours with
   guided_planned = 1), recording (observation, mask, preference, the tour's action) at every slot.
2. ``fit``: the generalist's actor (the pooled set function, 2 × 256 head, fresh weights) trained by cross-entropy on
   the tours' actions over the valid ones; written as a policy checkpoint with the shipped generalist's metadata.
The checkpoint is then measured by ``uav-morl across`` on placements used by nothing else (COMMAND beside this).

    python docs/results/planner_imitation/imitate.py collect --missions 3000 --out runs/imitation/tours.npz
    python docs/results/planner_imitation/imitate.py fit --data runs/imitation/tours.npz --steps 20000 \
        --out runs/imitation/policy.pt

``collect --learner`` and ``fit --init`` make the DAgger round (COMMAND beside this).
"""

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[3]


def collect(missions: int, rows: int, out: Path, seed: int, learner: Path | None = None, handover: int = 60) -> None:
    """With ``learner``, a policy checkpoint, each mission is flown greedily by it for its first h slots (h drawn
    uniformly in 0..``handover``) and by the planner's tour planned from where it then is: only the planner's slots
    are kept (DAgger's relabelling, one plan a mission)."""
    from uav_morl.references.demonstrator import FamilyTours
    from uav_morl.sim.batch import HarvestBatch
    from uav_morl.sim.family import Family
    family = Family.load(ROOT / "params" / "family.yaml")
    batch = HarvestBatch(rows, family=family)
    obs, info = batch.reset(seed=seed)
    mask = info["action_mask"]
    rng = np.random.default_rng(seed)
    tours = FamilyTours(family, rows, planned=1.0)
    preference = np.zeros((rows, 2), np.float32)

    def start(e):
        w = rng.exponential(size=2)
        preference[e] = w / w.sum()
        tours.start(int(e), rng, batch.missions[e])

    handed = np.zeros(rows, np.int64)
    slot = np.zeros(rows, np.int64)
    own_policy = None
    if learner is not None:            # a set function: it reads the batch's padded observations as they are
        from uav_morl.learn.policy import MosacPolicy
        own_policy = MosacPolicy.load(learner, greedy=True)
    for e in range(rows):
        start(e)
        handed[e] = rng.integers(handover + 1) if own_policy is not None else 0
    kept = {"obs": [], "mask": [], "preference": [], "action": []}
    done_missions, arrived = 0, 0
    running = np.ones(rows, np.bool_)
    t0 = time.time()
    with tqdm(total=missions, desc="planner's tours", unit="mission") as bar:
        while done_missions < missions:
            planned = running & (slot >= handed)
            actions, _, _ = tours.act(planned, obs, mask, batch.state, preference)
            if own_policy is not None and (~planned).any():
                actions = np.where(planned, actions, own_policy.act_batch(obs, mask, preference))
            for name, value in (("obs", obs), ("mask", mask), ("preference", preference), ("action", actions)):
                kept[name].append(np.array(value, copy=True)[planned])
            obs, _, terminated, _, info = batch.step(actions)
            mask = info["action_mask"]
            slot += 1
            for e in info.get("episode_done", []):
                done_missions += 1
                arrived += int(terminated[e])
                bar.update(1)
                start(e)
                slot[e] = 0
                handed[e] = rng.integers(handover + 1) if own_policy is not None else 0
    data = {k: np.concatenate(v) for k, v in kept.items()}
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **data)
    print(f"{done_missions} missions ({arrived} arrived), {len(data['action']):,} slots in {time.time() - t0:.0f} s "
          f"-> {out}")


def fit(data_paths: list[Path], steps: int, batch_size: int, lr: float, out: Path, seed: int,
        init: Path | None = None) -> None:
    from uav_morl.learn import checkpoint
    from uav_morl.learn.mosac import MASKED_LOGIT
    from uav_morl.learn.networks import Actor
    torch.set_num_threads(1)
    loaded = [np.load(p) for p in data_paths]
    data = {k: np.concatenate([d[k] for d in loaded]) for k in ("obs", "mask", "preference", "action")}
    obs = torch.from_numpy(data["obs"]).float()
    mask = torch.from_numpy(data["mask"]).bool()
    preference = torch.from_numpy(data["preference"]).float()
    action = torch.from_numpy(data["action"]).long()
    n = len(action)
    held = torch.zeros(n, dtype=torch.bool)
    held[torch.randperm(n, generator=torch.Generator().manual_seed(seed))[: n // 20]] = True   # 5 % to watch
    train_idx, held_idx = torch.nonzero(~held).squeeze(1), torch.nonzero(held).squeeze(1)
    shipped = checkpoint.load(ROOT / "params" / "policies" / "mosac_tau_generalist" / "policy.pt")
    meta = shipped["meta"]                             # the generalist's networks, fresh weights
    actor = Actor(obs.shape[1], meta["num_objectives"], meta["num_actions"], meta["hidden"], meta["device_order"],
                  torch.Generator().manual_seed(seed), meta["encoder"])
    if init is not None:
        checkpoint.load_state(actor, checkpoint.load(init)["actor"], init)
    optimizer = torch.optim.Adam(actor.parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed + 1)

    def loss_on(idx):
        logits = actor(obs[idx], preference[idx]).masked_fill(~mask[idx], MASKED_LOGIT)
        loss = torch.nn.functional.cross_entropy(logits, action[idx])
        return loss, (logits.argmax(-1) == action[idx]).float().mean()

    bar = tqdm(range(steps), desc="imitation", unit="step")
    for step in bar:
        idx = train_idx[torch.randint(len(train_idx), (batch_size,), generator=generator)]
        loss, _ = loss_on(idx)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        if step % 2000 == 0 or step == steps - 1:
            with torch.no_grad():
                held_loss, held_acc = loss_on(held_idx[:20000])
            bar.write(f"step {step}: train CE {loss.item():.3f}, held-out CE {held_loss.item():.3f}, "
                      f"agreement {held_acc.item():.3f}")
    meta = dict(meta, name="planner imitation (behaviour cloning)", step=steps,
                imitation={"data": [str(p) for p in data_paths], "init": str(init) if init else None, "slots": n,
                           "steps": steps, "batch": batch_size, "lr": lr})
    meta.pop("averaged", None)
    out.parent.mkdir(parents=True, exist_ok=True)
    checkpoint.save(out, {"meta": meta, "actor": actor.state_dict()})
    print(f"-> {out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="what", required=True)
    c = sub.add_parser("collect")
    c.add_argument("--missions", type=int, default=3000)
    c.add_argument("--rows", type=int, default=64)
    c.add_argument("--seed", type=int, default=500_000)
    c.add_argument("--out", type=Path, required=True)
    c.add_argument("--learner", type=Path, default=None, help="fly each mission's first slots by this policy")
    c.add_argument("--handover", type=int, default=60, help="the learner's slots: uniform in 0..this")
    f = sub.add_parser("fit")
    f.add_argument("--data", type=Path, nargs="+", required=True)
    f.add_argument("--init", type=Path, default=None, help="start from this policy's actor")
    f.add_argument("--steps", type=int, default=20000)
    f.add_argument("--batch", type=int, default=384)
    f.add_argument("--lr", type=float, default=1e-3)
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--out", type=Path, required=True)
    a = parser.parse_args()
    if a.what == "collect":
        collect(a.missions, a.rows, a.out, a.seed, a.learner, a.handover)
    else:
        fit(a.data, a.steps, a.batch, a.lr, a.out, a.seed, a.init)


if __name__ == "__main__":
    main()
