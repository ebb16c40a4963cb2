"""The training loop the three networks share: resume from last.pt, take steps, validate every so
often, keep the best checkpoint (lowest validation loss), and follow the run in log.csv and
curves.png. What a step and a validation are is each network's own (`completion.train`,
`voxelcnn.train`, `floorplan.train`).

A run resumes only with the options it was started with (its checkpoint keeps them): only
`steps` and `val_every` may change, to lengthen a run or validate more often. A loss that stops
being finite ends the run with an error, never with a checkpoint of NaN weights."""

import csv
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dataset_tools.errors import InputError
from dataset_tools.files import write_text

from . import checkpoints
from .networks import kind_of
from .pictures import training_curves


@dataclass
class Run:
    out: Path  # the run folder
    steps: int
    val_every: int
    seed: int
    description: str  # of the progress bar
    columns: tuple = ("train_loss",)  # what a step returns, its loss first
    ylabel: str = "loss"  # of curves.png
    extra: dict = field(default_factory=dict)  # saved in every checkpoint (train_config)
    fresh_rng: object = None  # rng of a run from step 0 (default: seeded with [seed, 0] as a resumed one)


def run_training(run: Run, model, make_optimizer, step, validate, progress: bool = True) -> Path:
    """`step(model, optimizer, step_index, rng)` updates the model once and returns the values
    of `run.columns`; `validate(model)` returns the validation loss. Returns best.pt's path."""
    out = Path(run.out)
    optimizer = make_optimizer(model)
    done, best = 0, float("inf")
    if (out / "last.pt").exists():  # resume an interrupted run
        asked = model
        model, state = checkpoints.load(out / "last.pt", kind_of(asked))
        if (problem := _resume_problem(state, asked, run)) is not None:
            raise InputError(f"{out} holds a run {problem}; resume it with the options it was started with, "
                             "or choose another --out")
        optimizer = make_optimizer(model)
        optimizer.load_state_dict(state["optimizer"])
        done, best = int(state["step"]), float(state["best_val"])
    rng = run.fresh_rng if done == 0 and run.fresh_rng is not None else np.random.default_rng([run.seed, done])
    log_path = out / "log.csv"
    if done:
        _forget_steps_after(log_path, done)
    # a run from step 0 starts its log afresh: one killed before its first checkpoint may have left
    # a log.csv whose header never reached the disk
    with open(log_path, "a" if done else "w", newline="") as handle:
        log = csv.writer(handle)
        if not done:
            log.writerow(["step", *run.columns, "val_loss", "seconds"])
        bar = tqdm(total=run.steps, initial=done, desc=run.description, unit="step", disable=not progress)
        started = time.perf_counter()
        while done < run.steps:
            model.train()
            values = step(model, optimizer, done, rng)
            if not np.isfinite(values[0]):
                raise InputError(f"{out}: the training loss is {values[0]} at step {done + 1}: non-finite values in "
                                 "the data, or a learning rate too high; the last checkpoint is the last finite one")
            done += 1
            bar.update(1)
            bar.set_postfix(loss=f"{values[0]:.3f}")
            validating = done % run.val_every == 0 or done == run.steps
            val = validate(model) if validating else None
            if validating and not np.isfinite(val):
                raise InputError(f"{out}: the validation loss is {val} at step {done}: non-finite values in the "
                                 "validation records, or a learning rate too high")
            log.writerow([done, *(f"{v:.5f}" for v in values), f"{val:.5f}" if validating else "",
                          f"{time.perf_counter() - started:.1f}"])
            if validating:
                handle.flush()
                if val < best:
                    best = val
                    checkpoints.save(out / "best.pt", model, step=done, best_val=best, **run.extra)
                checkpoints.save(out / "last.pt", model, optimizer, step=done, best_val=best, **run.extra)
                training_curves(log_path, out / "curves.png", run.ylabel)
        bar.close()
    return out / "best.pt"


def _forget_steps_after(log_path: Path, done: int) -> None:
    """Drop the log's rows of steps an interrupted run took after its last checkpoint: the
    resumed run takes those steps again, and the curves would show them twice."""
    if not log_path.exists():
        return
    rows = log_path.read_text().splitlines(keepends=True)
    kept = rows[:1] + [row for row in rows[1:] if int(row.split(",", 1)[0]) <= done]
    if len(kept) < len(rows):
        write_text(log_path, "".join(kept))


def descend(optimizer, loss) -> float:
    """One gradient step on `loss`, weights kept out of the slow denormal range; its value."""
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    checkpoints.flush_denormals(p for group in optimizer.param_groups for p in group["params"])
    return loss.item()


RESUMABLE = ("steps", "val_every")  # the only options a resumed run may change


def _resume_problem(state: dict, asked, run: Run) -> str | None:
    """How the run in a checkpoint differs from the one asked for (the network's config, the
    training options but RESUMABLE), or None."""
    def plain(value):
        return json.loads(json.dumps(value))

    if plain(state.get("config")) != plain(asked.config.to_dict()):
        written, wanted = state.get("config") or {}, asked.config.to_dict()
        key = next((k for k in wanted if plain(written.get(k)) != plain(wanted[k])), "config")
        return f"of a network with {key} {written.get(key)!r}, not {wanted.get(key)!r}"
    written, wanted = plain(state.get("train_config") or {}), plain(run.extra.get("train_config") or {})
    for key, value in wanted.items():
        if key not in RESUMABLE and written.get(key) != value:
            return f"trained with {key} {written.get(key)!r}, not {value!r}"
    return None
