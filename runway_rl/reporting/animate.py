"""One command for an animation of a 2-quad flight with a failure (``make animation``):

    python -m runway_rl.reporting.animate [--run results/outdoor2q | --guidance planner]
                                          [--fail-at 20] [--out figures/flight.gif]

Without ``--run`` the baseline flies the outdoor2q experiment's task.
"""

from __future__ import annotations

from pathlib import Path

import torch

from runway_rl.cli import ArgumentParser, run_argparse
from runway_rl.evaluation.initial_conditions import initial_positions
from runway_rl.experiments import experiment_env
from runway_rl.reporting.animation import animate_flight
from runway_rl.reporting.figures import eval_seed, failure_at
from runway_rl.reporting.record import record_flight


def main(argv=None) -> None:
    ap = ArgumentParser(description="Animate a flight (GIF)")
    ap.add_argument("--run", type=Path, default=None, help="trained run dir or results/NAME")
    ap.add_argument("--guidance", default="planner", help="baseline when no --run is given")
    ap.add_argument("--fail-at", type=float, default=8.0, help="quad 0 fails at (s); <0: never")
    ap.add_argument("--seed", type=int, default=None, help="worlds' seed (default eval.seed)")
    ap.add_argument("--out", type=Path, default=Path("figures/flight.gif"))
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    if args.run is not None:
        from runway_rl.training.artifacts import load_policy

        guidance, cfg = load_policy(args.run)
        cfg = cfg.replace(dynamics="dynamics")
        title = args.run.name
    else:
        from runway_rl.guidance import make_guidance

        cfg = experiment_env("outdoor2q")
        guidance, title = make_guidance(args.guidance, cfg), args.guidance
    fail = failure_at(cfg, args.fail_at) if args.fail_at >= 0 and cfg.n_agents > 1 else None
    seed = eval_seed() if args.seed is None else args.seed
    flight = record_flight(cfg, guidance, initial_positions(cfg, 1, seed), fail)
    print(animate_flight(flight, args.out, title))


if __name__ == "__main__":
    run_argparse(main)  # a bad argument or input: one line on stderr, exit status 2
