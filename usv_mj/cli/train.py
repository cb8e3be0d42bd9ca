"""``usv-mj train``: train the learning agent (paper §3.1.1 Stage 1) into a resumable run folder.

``--method dagger`` imitates the classical expert with batched DAgger (:mod:`training.dagger`); one iteration is
one DAgger round. The run folder (:class:`usv_mj.runs.Run`)::

    run.json                  arguments and status (running, interrupted, complete)
    config.json               task, model and DAgger configs, versions and git commit (usv_mj.runs.versions)
    rounds.jsonl              one line per finished round: collection, loss, evaluation, timings
    checkpoints/round_K.pt    the checkpoint after round K (training.checkpoint: rsl-rl's layout)
    model.pt                  the final model (the last round's checkpoint)
    curve.csv, curve.png      the evaluation curve: mean-action success and collisions on a fixed episode set
    partial/dataset.pt        the aggregated dataset at the last checkpoint (removed when the run completes)

``--resume DIR`` continues from the last checkpoint with the run's saved arguments; since round K depends only
on (task, seed, K), the weights and the dataset at its start, the final model equals an uninterrupted run's.
"""

from __future__ import annotations

import csv
import dataclasses
import shutil
from pathlib import Path

from usv_mj.cli import args as types
from usv_mj.runs import Run, command_arguments, guard, protected, to_jsonable, versions, write_json
from usv_mj.tasks import ALL_TASKS, task_config

METHODS = ("dagger", "ppo", "dagger+ppo")
AVAILABLE = ("dagger",)
MODELS = ("ggt", "mlp", "gnn")
ROUNDS = "rounds.jsonl"
DATASET = "dataset.pt"
CURVE_FIELDS = ("round", "samples", "labels_kept", "beta", "expert_share", "episodes_ended", "train_success_rate",
                "dataset",
                "loss_first", "loss_last", "eval_success_rate", "eval_collision_rate", "eval_episodes",
                "collect_s", "fit_s", "eval_s")

SCALES = {
    "smoke": {"envs": 8, "iterations": 2, "round_steps": 2000, "label_every": 2, "updates": 150, "batch_size": 256,
              "dataset_size": 50_000, "eval_episodes": 4},
    "full": {"envs": 64, "iterations": 4, "round_steps": 3000, "label_every": 4, "updates": 600, "batch_size": 512,
             "dataset_size": 200_000, "eval_episodes": 64},
}
"""Per scale, the defaults of the options left out (``--envs``, ``--iterations``, ``--round-steps``,
``--eval-episodes``) and the collection and fit settings. Every round starts fresh episodes (for reproducible
resumes), so a round must outlast the episodes for the student to see their ends: 200 s (smoke) and 300 s (full)
against episodes of about 170 s (crossing) to 265 s (open_ocean) under the expert, 400 s at most."""

DEFAULTS = {"task": None, "method": "dagger", "model": "ggt", "d_model": 128, "recurrent": False, "envs": None,
            "iterations": None, "seed": 0, "scale": "smoke", "round_steps": None, "eval_episodes": None,
            "time_limit": None}
"""The run-defining arguments and their defaults: saved in ``run.json`` and restored by ``--resume``."""


def register(subparsers) -> None:
    parser = subparsers.add_parser("train", help="train the learning agent (DAgger from the expert)",
                                   description="Train the GGT agent (or a variant) on a task into a resumable run "
                                               "folder: checkpoints per round, the final model, an evaluation "
                                               "curve (CSV and PNG).")
    parser.add_argument("--task", choices=list(ALL_TASKS), help="the task (required unless --resume)")
    parser.add_argument("--method", choices=METHODS, help="dagger (default); ppo and dagger+ppo are not available "
                                                          "yet")
    parser.add_argument("--model", choices=MODELS, help="scene encoder (default ggt)")
    parser.add_argument("--d-model", type=types.integer(4, 1024), help="token width (default 128, the paper's)")
    parser.add_argument("--recurrent", action="store_true", default=None, help="GRU context (not with dagger yet)")
    parser.add_argument("--envs", type=types.integer(1, 4096), help="sims collected together (smoke 8, full 64)")
    parser.add_argument("--iterations", type=types.integer(1, 100_000),
                        help="DAgger rounds (smoke 2, full 4)")
    parser.add_argument("--seed", type=types.seed, help="seed of the weights, rounds and evaluation set (default 0)")
    parser.add_argument("--scale", choices=tuple(SCALES), help="smoke (default, about 2 minutes) or full")
    parser.add_argument("--round-steps", type=types.integer(1, 1_000_000),
                        help="decisions per sim per round (0.1 s each; smoke 2000, full 3000)")
    parser.add_argument("--eval-episodes", type=types.integer(1, 100_000),
                        help="episodes of the fixed evaluation set after each round (smoke 4, full 64)")
    parser.add_argument("--time-limit", type=types.number(0.0, 1e6, low_open=True, high_open=True, unit="s"),
                        help="episode time limit in s, training and evaluation (default: the task's)")
    parser.add_argument("--out", type=types.output_dir, help="run folder (default runs/train-<timestamp>)")
    parser.add_argument("--overwrite", action="store_true", help="replace the earlier run in --out")
    parser.add_argument("--resume", type=types.input_dir, metavar="DIR",
                        help="continue the interrupted run in DIR from its last checkpoint")
    parser.set_defaults(func=train)


def _settings(arguments: dict):
    """The task config, its overrides, the model config and the DAgger config of the arguments."""
    from training import ModelConfig
    from training.dagger import DaggerConfig

    if arguments["method"] not in AVAILABLE:
        raise ValueError(f"--method {arguments['method']} is not available yet (only {', '.join(AVAILABLE)}); "
                         f"PPO fine-tuning of a DAgger checkpoint is the next step")
    scale = SCALES[arguments["scale"]]
    for name in ("envs", "iterations", "round_steps", "eval_episodes"):
        if arguments[name] is None:
            arguments[name] = scale[name]
    overrides = {} if arguments["time_limit"] is None else {"time_limit_s": arguments["time_limit"]}
    config = task_config(arguments["task"], **overrides)
    model = ModelConfig(encoder=arguments["model"], d_model=arguments["d_model"], recurrent=arguments["recurrent"])
    dagger = DaggerConfig(rounds=arguments["iterations"], steps_per_round=arguments["round_steps"],
                          label_every=scale["label_every"],
                          updates=scale["updates"], batch_size=scale["batch_size"],
                          dataset_size=scale["dataset_size"], eval_episodes=arguments["eval_episodes"],
                          eval_num_envs=min(16, arguments["eval_episodes"]))
    if model.recurrent:
        raise ValueError("--recurrent is not available with --method dagger yet (DAgger fits single decisions; a GRU "
                         "needs sequence batches): leave --recurrent out")
    return config, overrides, model, dagger


def _prepare(args):
    """Validate every argument, then create (or reopen) the run folder."""
    run, arguments = command_arguments(args, "train", DEFAULTS)
    if arguments["task"] is None:
        raise ValueError("--task is required (or --resume DIR)")
    config, overrides, model, dagger = _settings(arguments)
    if run is None:
        run = Run.start(args.out, "train", arguments, overwrite=args.overwrite)
        write_json(run.path / "config.json", {"command": "train", **arguments,
                                              "task_config": to_jsonable(dataclasses.asdict(config)),
                                              "model_config": dataclasses.asdict(model),
                                              "dagger_config": dataclasses.asdict(dagger), "versions": versions()})
    else:
        run.mark_running()
    return run, arguments, config, overrides, model, dagger


def _checkpoint(run: Run, k: int) -> Path:
    return run.path / "checkpoints" / f"round_{k:04d}.pt"


def _restore(run: Run, trainer, rows: list[dict]) -> list[dict]:
    """Load the last checkpoint and its dataset into ``trainer``; the rows it covers."""
    import torch

    if not rows:
        return rows
    k = len(rows) - 1
    path, data = _checkpoint(run, k), run.scratch / DATASET
    if not path.is_file() or not data.is_file():
        raise ValueError(f"--resume {run.path}: {ROUNDS} lists {len(rows)} rounds but {path.name} or "
                         f"partial/{DATASET} is missing")
    checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    dataset = torch.load(data, map_location="cpu", weights_only=False)
    if dataset["round"] != k + 1:
        raise ValueError(f"--resume {run.path}: partial/{DATASET} is of round {dataset['round']}, the last "
                         f"checkpoint of round {k + 1}; the run was cut during a write (start it again)")
    trainer.load(checkpoint, dataset["dataset"])
    return rows


def _write_curve(run: Run, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    with protected():
        temporary = run.path / ".curve.csv.tmp"
        with temporary.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, CURVE_FIELDS, extrasaction="ignore")
            writer.writeheader()
            writer.writerows(to_jsonable(rows))
        temporary.replace(run.path / "curve.csv")
        figure, axis = plt.subplots(figsize=(5, 3.2))
        rounds = [r["round"] for r in rows]
        axis.plot(rounds, [r["eval_success_rate"] for r in rows], "o-", label="success (mean action)")
        axis.plot(rounds, [r["eval_collision_rate"] for r in rows], "s--", label="collision")
        axis.set(xlabel="DAgger round", ylabel="rate", ylim=(-0.02, 1.02),
                 title=f"{run.arguments['task']}: {rows[-1]['eval_episodes']} fixed episodes")
        axis.xaxis.set_major_locator(MaxNLocator(integer=True))
        axis.legend(loc="best", fontsize=8)
        figure.tight_layout()
        figure.savefig(run.path / ".curve.tmp.png", dpi=100)
        plt.close(figure)
        (run.path / ".curve.tmp.png").replace(run.path / "curve.png")


def train(args) -> int:
    state: dict = {"run": None, "rounds": 0, "total": 0}

    def work() -> int:
        import torch
        from tqdm import tqdm

        from training.checkpoint import write_checkpoint
        from training.dagger import DaggerTrainer

        with protected():
            run, arguments, config, overrides, model, dagger = _prepare(args)
            state["run"], state["total"] = run, dagger.rounds
        torch.set_num_threads(1)  # deterministic, and the CPU is shared
        trainer = DaggerTrainer(arguments["task"], config, model, dagger, arguments["envs"], arguments["seed"],
                                overrides)
        rows = _restore(run, trainer, run.rows(ROUNDS)[:dagger.rounds])
        state["rounds"] = len(rows)
        steps = dagger.steps_per_round
        with tqdm(total=dagger.rounds * steps, initial=len(rows) * steps, desc=f"train {arguments['task']}",
                  unit="step", disable=None) as bar:
            if rows:
                bar.set_postfix(eval_success=f"{rows[-1]['eval_success_rate']:.2f}")
            while trainer.round < dagger.rounds:
                done = trainer.round * steps
                row = trainer.run_round(lambda n: bar.update(done + n - bar.n))
                with protected():
                    k = row["round"]
                    path = run.scratch / DATASET
                    torch.save({"round": k + 1, "dataset": trainer.dataset.state_dict()}, path.with_suffix(".tmp"))
                    path.with_suffix(".tmp").replace(path)
                    write_checkpoint(_checkpoint(run, k), trainer.actor, trainer.critic, k + 1, trainer.infos(),
                                     **trainer.state_dict())
                    rows.append(row)
                    run.append(ROUNDS, row)
                    state["rounds"] = len(rows)
                    _write_curve(run, rows)
                bar.set_postfix(eval_success=f"{row['eval_success_rate']:.2f}")
        with protected():
            shutil.copyfile(_checkpoint(run, dagger.rounds - 1), run.path / "model.pt")
            summary = {"task": arguments["task"], "method": arguments["method"], "rounds": len(rows),
                       "samples": sum(r["samples"] for r in rows), "final": rows[-1], "seconds": run.elapsed()}
            write_json(run.path / "summary.json", summary)
            run.complete()
        last = rows[-1]
        print(f"{arguments['task']}: {len(rows)} DAgger rounds, {summary['samples']} expert labels in "
              f"{summary['seconds']:.0f} s; evaluation success {last['eval_success_rate']:.2f}, collision "
              f"{last['eval_collision_rate']:.2f} over {last['eval_episodes']} episodes\n"
              f"model: {run.path / 'model.pt'}")
        return 0

    return guard(lambda: state["run"], work, lambda: f"{state['rounds']} of {state['total']} rounds", "train")


__all__ = ["DEFAULTS", "METHODS", "SCALES", "register", "train"]
