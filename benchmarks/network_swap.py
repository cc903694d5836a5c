"""PiPRL's programs over another trained network: does PiPRL's neural policy lose by what its network learnt?

Writes a ``policy.pt`` that runs as one policy (its agent, ablation, program and waypoint rule: by default the
shipped PiPRL's) with the network weights of another of the same shape (by default the shipped NPRL's, which
trained on every decision). Evaluate it as any policy::

    python benchmarks/network_swap.py --out runs/swap/piprl_with_nprl.pt
    piprl evaluate --agent piprl --checkpoint runs/swap/piprl_with_nprl.pt --maps P-U --repeats 20 \
        --oracle-from results/reproduce/eval/oracle --out runs/swap/eval
    piprl compare runs/swap/eval --reference results/reproduce/eval/piprl

``--untrained SEED`` puts in a network as PPO would start it instead (PyTorch's initialisation under that seed):
what the programs do with a network that learnt nothing. ``--guidance policy`` runs it with the SNR prior's
refused samples drawn from π over the allowed angles instead of uniformly (``LearnerConfig.guidance``; a trained
policy only, as training refuses it). The file records where each part came from (``swap``).
Nothing is trained.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from piprl.agents.encoding import encoding
from piprl.agents.guidance import GUIDANCE_RULES
from piprl.agents.learner import NUM_ANGLES
from piprl.agents.policy_agent import POLICY_FORMAT, load_policy, shipped_policy
from piprl.agents.ppo import RecurrentActorCritic


def swap(programs: Path, network: Path | None, out: Path, untrained_seed: int = 0, guidance: str = "uniform"
         ) -> Path:
    """``out``: the policy ``programs`` with the weights of ``network`` (the same network), or, for None, of a
    network as PPO starts it under ``untrained_seed``; it replaces refused samples by the rule ``guidance``."""
    _, own, meta = load_policy(programs)  # meta: the file's configuration and records, without the weights
    if network is None:
        torch.manual_seed(untrained_seed)
        weights = RecurrentActorCritic(encoding(own.encoding).size, NUM_ANGLES, own.ppo.hidden).state_dict()
    else:
        model, other, _ = load_policy(network)
        if (own.encoding, own.ppo.hidden) != (other.encoding, other.ppo.hidden):
            raise SystemExit(f"{network} is a {other.encoding} network of {other.ppo.hidden} units and {programs} "
                             f"a {own.encoding} one of {own.ppo.hidden}: the weights do not carry over")
        weights = model.state_dict()
    if meta.get("format") != POLICY_FORMAT:
        raise SystemExit(f"{programs}: a {POLICY_FORMAT} file is needed (train it again with this piprl)")
    source = str(network) if network is not None else f"untrained, seed {untrained_seed}"
    config = {**meta["config"], "learner": {**meta["config"]["learner"], "guidance": guidance}}
    meta = {**meta, "config": config, "model": weights,
            "swap": json.dumps({"programs": str(programs), "network": source, "guidance": guidance})}
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(meta, out)
    load_policy(out)  # it loads as a policy
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--programs", type=Path, default=None, help="the policy whose agent and programs run (default: "
                                                                  "the shipped PiPRL)")
    ap.add_argument("--network", type=Path, default=None, help="the policy whose weights run (default: the shipped "
                                                                 "NPRL)")
    ap.add_argument("--untrained", type=int, metavar="SEED", help="an untrained network instead of --network")
    ap.add_argument("--guidance", choices=GUIDANCE_RULES, default="uniform",
                    help="how the SNR prior's refused samples are replaced (default: uniformly, the paper's)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    network = None if args.untrained is not None else args.network or shipped_policy("nprl")
    path = swap(args.programs or shipped_policy("piprl"), network, args.out, args.untrained or 0, args.guidance)
    _, config, _ = load_policy(path)
    print(f"wrote {path}: runs as {config.agent} ({config.encoding}, waypoint_to_wall {config.waypoint_to_wall}, "
          f"guidance {config.guidance})")
